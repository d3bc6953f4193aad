"""Names of the files a run folder holds that more than one module writes or reads (one place).

The deck writes DECK_VALUES (the values it runs with, before its first `run`) and DECK_FINISHED:
`{"finished": false}` as its first command, `{"finished": true, ...}` as its last (the deck ran to
its end, also when it was run by hand with `lmp`); the analysis reads both (README "Running the
decks by hand")."""

from __future__ import annotations

DECK_VALUES = "deck_values.json"
DECK_FINISHED = "deck_finished.json"
