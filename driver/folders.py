"""Run folders: which folder the driver may write, and who owns it while a run is in progress.

The rules (docs/run_folders.md):
- The driver only writes into a folder that is new, empty, or one of its own run folders of the
  same scenario that is unfinished (no summary.json). Its own folders carry the marker file
  `.tribodem-run` (written when the folder is claimed); "its own files" are the marker, the lock
  and the names matching OWN_PATTERNS. Anything else in the folder - a subfolder, a file of
  another name, a finished run, a run of another scenario, a folder without the marker - makes
  it foreign: the run is refused (exit 2) and nothing is touched.
- Redoing an unfinished run removes only its own files, never the folder, never anything else.
- While a run (or `analyze`) works in a folder, it holds an exclusive `flock` on `.tribodem-lock`
  in it. The kernel drops the lock when the process ends, however it ends (SIGKILL included), so
  a killed run never leaves a folder locked; a second process into the same folder is refused.
  A study's results folder is locked the same way by `study run` and `study submit` (claim_results).
- `check_out()` is read-only and runs on every rank before MPI starts (the same answer on every
  rank: it does not depend on locks); `claim()` takes the lock (rank 0, after MPI started; a
  folder in use is refused then, on every rank), re-checks the folder under the lock and prepares it.
- Every file the driver writes goes through `write_text_atomic` (a temporary file beside the
  destination, renamed over it when complete, removed on any error, e.g. a full disk).
"""

from __future__ import annotations

import datetime as _dt
import errno
import fcntl
import fnmatch
import hashlib
import json
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import files
from .console import ConfigError

MARKER = ".tribodem-run"
LOCK = ".tribodem-lock"
SUMMARY = "summary.json"
STATUS = "status.json"
PARAMS = "params.json"
# what a run (deck, data, LAMMPS outputs, analysis) writes into its folder; add new output kinds here
OWN_PATTERNS = ("in.*.lmp", "*.data", "log.lammps", "*.lammpstrj", "*.dat", "*.csv", "*.png", "*.parquet", "*.mp4", "*.gif",
                PARAMS, STATUS, SUMMARY, "wall_final.json", files.DECK_VALUES, files.DECK_FINISHED, ".*.tmp", ".*.tmp.*", MARKER, LOCK)
LOCK_WAIT = 1.0  # seconds a claim retries a held lock (a process that was just killed may still be exiting)


def own_name(name: str) -> bool:
    return any(fnmatch.fnmatchcase(name, pattern) for pattern in OWN_PATTERNS)


def file_digest(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def record_inputs(folder: Path, deck: str, names: list[str]) -> None:
    """Note in the folder's marker the deck and the other inputs the driver wrote (the grains'
    data files) with their SHA-256, so that a later redo can tell an input the user edited (the
    README invites editing the deck) from its own and leave the folder alone."""
    marker = read_json(folder / MARKER)
    inputs = {name: file_digest(folder / name) for name in [deck, *names]}
    write_json_atomic(folder / MARKER, {**marker, "deck": deck, "deck_sha256": inputs[deck], "inputs": inputs})


def edited_input(folder: Path, marker: dict) -> str | None:
    """The name of an input of the folder (the deck first) that differs from the one the driver
    wrote (record_inputs; older markers name the deck only)."""
    inputs = marker.get("inputs")
    if not isinstance(inputs, dict):
        inputs = {marker.get("deck"): marker.get("deck_sha256")}
    for name, digest in sorted(inputs.items(), key=lambda item: item[0] != marker.get("deck")):
        if not isinstance(name, str) or not isinstance(digest, str) or not (folder / name).is_file():
            continue
        try:
            if file_digest(folder / name) != digest:
                return name
        except OSError:
            return name
    return None


# ----------------------------------------------------------------------------------------------
# atomic writes
# ----------------------------------------------------------------------------------------------

def write_text_atomic(path: Path, text: str) -> None:
    """Write `text` to `path` through a temporary file beside it; on any failure (ENOSPC, EFBIG,
    a signal) the temporary file is removed and `path` keeps its previous content."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def _jsonable(value: Any) -> Any:
    if hasattr(value, "tolist"):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {value!r}")


def write_json_atomic(path: Path, data: Any) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False, default=_jsonable) + "\n")


def read_json(path: Path) -> dict:
    """A JSON object from `path`, {} if absent or unreadable."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


# ----------------------------------------------------------------------------------------------
# has the run's simulation finished?
# ----------------------------------------------------------------------------------------------

def simulation_finished(status: dict) -> bool:
    """The LAMMPS run of this status.json ended normally (older folders: state simulated/complete)."""
    return status.get("simulation") == "finished" or (
        "simulation" not in status and status.get("state") in ("simulated", "complete"))


def hand_run_result(folder: Path) -> bool | None:
    """What the deck says of its last run when that run started after the driver last wrote the
    status and the deck (a run by hand, `lmp -in ...`): True if it ran to its end, False if it
    started and did not end (killed, failed, still running: the deck's first command writes
    DECK_FINISHED `{"finished": false}`, its last `{"finished": true}`); None if the deck was not
    run since (the driver's status then tells)."""
    folder = Path(folder)
    marker = folder / files.DECK_FINISHED
    decks = list(folder.glob("in.*.lmp"))
    if not marker.is_file() or not decks:
        return None
    after = max(p.stat().st_mtime_ns for p in decks + [folder / STATUS] if p.is_file())
    if marker.stat().st_mtime_ns < after:
        return None
    return read_json(marker).get("finished") is True


def run_finished(folder: Path) -> bool:
    """The folder's simulation ran to its end: by the deck's own word if the deck was run by hand
    after the driver's last status (hand_run_result), else by status.json."""
    hand = hand_run_result(folder)
    return hand if hand is not None else simulation_finished(read_json(Path(folder) / STATUS))


# ----------------------------------------------------------------------------------------------
# checking a folder (read-only)
# ----------------------------------------------------------------------------------------------

@dataclass
class OutPlan:
    """A checked --out: where, and what claiming it will do ("new", "empty" or "redo")."""

    path: Path
    shown: str        # as the user typed it, for messages
    state: str
    scenario: str
    foreign: list[str] = field(default_factory=list)


def _refuse(shown: str, reason: str) -> ConfigError:
    return ConfigError(f"--out {shown}: {reason}")


def _lock_holder(folder: Path) -> dict | None:
    """The lock file's record if another process holds the lock, else None (read-only test)."""
    try:
        fd = os.open(folder / LOCK, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError:
            try:
                return json.loads(os.pread(fd, 4096, 0).decode() or "{}")
            except ValueError:
                return {}
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def _holder_text(holder: dict) -> str:
    who = f"pid {holder.get('pid', '?')} on {holder.get('host', '?')}"
    since = holder.get("since")
    return who + (f", since {since}" if since else "")


def _writable(place: Path, shown: str) -> None:
    try:
        read_only = bool(os.statvfs(place).f_flag & os.ST_RDONLY)
    except OSError:
        read_only = False
    if read_only:
        raise _refuse(shown, f"'{place}' is on a read-only file system")
    if not os.access(place, os.W_OK | os.X_OK):
        raise _refuse(shown, f"'{place}' is not writable (permission denied)")


def folder_state(folder: Path, scenario: str | None) -> tuple[str, list[str], str]:
    """(state, foreign names, reason) of an existing folder: state is "empty", "redo" (the
    driver's own unfinished run of `scenario`), "finished", "foreign", "other-scenario", "edited"
    (its deck changed by hand since the driver wrote it) or "busy"."""
    names = sorted(n for n in os.listdir(folder) if n != LOCK)  # a lock file alone is no content
    if not names:
        return "empty", [], ""
    marker = read_json(folder / MARKER)
    if (folder / SUMMARY).exists():
        return "finished", [], f"holds a finished run ({SUMMARY}); it is never overwritten: choose another folder"
    if not marker or marker.get("tool") != "tribodem":
        shown = ", ".join(repr(n + ("/" if (folder / n).is_dir() else "")) for n in names[:3])
        more = f" and {len(names) - 3} more" if len(names) > 3 else ""
        what = ("a run folder without the driver's marker (an older version's or a copy)" if (folder / PARAMS).exists()
                else "files the driver did not write")
        return "foreign", names, (f"holds {what}: {shown}{more}; nothing was touched: "
                                  "choose a new or empty folder")
    if run_finished(folder):
        return "finished", [], ("holds a finished simulation, not analysed yet (`python -m driver analyze` "
                                "analyses it); it is never overwritten: choose another folder")
    if scenario is not None and marker.get("scenario") != scenario:
        return "other-scenario", [], (f"holds an unfinished {marker.get('scenario')!r} run, not a {scenario!r} one; "
                                      "nothing was touched: choose another folder")
    foreign = [n for n in names if not own_name(n) or not (folder / n).is_file() or (folder / n).is_symlink()]
    if foreign:
        shown = ", ".join(repr(n + ("/" if (folder / n).is_dir() else "")) for n in foreign[:3])
        more = f" and {len(foreign) - 3} more" if len(foreign) > 3 else ""
        return "foreign", foreign, (f"holds an unfinished run and also files the driver did not write: {shown}{more}; "
                                    "nothing was touched: move them away or choose another folder")
    edited = edited_input(folder, marker)
    if edited is not None and edited == marker.get("deck"):
        return "edited", [edited], (f"holds a deck edited since the driver wrote it ({edited}); nothing was touched: "
                                    f"run it in that folder with `lmp -in {edited}` (then `python -m driver analyze`), "
                                    "or choose another folder")
    if edited:
        return "edited", [edited], (f"holds an input edited since the driver wrote it ({edited}); nothing was touched: "
                                    f"run its deck in that folder with `lmp -in {marker.get('deck')}` (then "
                                    "`python -m driver analyze`), or choose another folder")
    # (the inputs the driver wrote are told by their digests, above)
    inputs = marker.get("inputs") if isinstance(marker.get("inputs"), dict) else {}
    later = written_after_the_driver(folder, [n for n in names if n not in inputs])
    if later:
        shown = ", ".join(repr(n) for n in later[:3])
        more = f" and {len(later) - 3} more" if len(later) > 3 else ""
        return "foreign", later, (f"holds an unfinished run and files written since the driver last worked in it "
                                  f"(yours, or a run of its deck by hand): {shown}{more}; nothing was touched: move "
                                  "them away or choose another folder")
    holder = _lock_holder(folder)
    if holder is not None:
        return "busy", [], f"in use by another run ({_holder_text(holder)}); wait for it or choose another folder"
    return "redo", [], ""


def awaits_analysis(folder: str | os.PathLike) -> bool:
    """The folder is the driver's own run folder whose simulation finished and which has no
    summary.json yet (`--no-analysis`, its deck run by hand, or its analysis stopped, killed or
    failed): folder_state's "finished" without a summary. A new run into it is refused (the
    simulation is never overwritten); `python -m driver analyze` finishes it."""
    folder = Path(folder)
    try:
        return (folder.is_dir() and not (folder / SUMMARY).exists()
                and folder_state(folder, None)[0] == "finished")
    except OSError:
        return False


# the states whose status.json is the last thing the driver writes in a folder (its run ended or
# stopped there): whatever is newer is not the driver's
FINAL_STATES = ("rendered", "interrupted", "failed")


def written_after_the_driver(folder: Path, names: list[str]) -> list[str]:
    """Those of `names` (files named like the driver's own) modified after the driver's last
    status.json, when that status is one the driver writes last (FINAL_STATES): files of the
    user's, or of a run of the deck by hand, which a redo must not remove. A run killed by SIGKILL
    writes no final status: its folder keeps the name rule alone."""
    status_path = folder / STATUS
    if read_json(status_path).get("state") not in FINAL_STATES:
        return []
    last = status_path.stat().st_mtime_ns
    return [n for n in names if n not in (STATUS, MARKER) and (folder / n).stat().st_mtime_ns > last]


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if os.path.lexists(candidate):
            return candidate
    return Path("/")


def check_out(text: str | os.PathLike, scenario: str) -> OutPlan:
    """Check a run folder before any work (read-only, on every rank, before MPI starts).

    ConfigError (one line, `--out X: reason`) for: an empty name, control characters, the current
    folder or one above it, a name longer than the file system allows, an existing non-folder, a
    parent that is a file, a place that is not writable or read-only, a foreign, finished, busy or
    other-scenario folder."""
    text = os.fspath(text)
    shown = repr(text) if (not text or not text.isprintable() or " " in text) else text
    if len(shown) > 100:
        shown = shown[:60] + "..." + shown[-30:]
    if not text:
        raise _refuse(shown, "empty; give the name of a new folder")
    if any(not c.isprintable() for c in text):
        raise _refuse(shown, "contains a newline or another control character; give a plain folder name")
    path = Path(text).expanduser()
    try:
        absolute = Path(os.path.abspath(path))
        resolved = absolute.resolve()
    except (OSError, RuntimeError) as exc:
        raise _refuse(shown, f"cannot be resolved ({exc})") from None
    cwd = Path.cwd().resolve()
    if resolved == cwd or resolved in cwd.parents:
        raise _refuse(shown, "is the current folder or one above it; give the name of a new folder for the run")
    existing = _nearest_existing(absolute)
    probe = existing if existing.is_dir() else existing.parent
    try:
        name_max = os.pathconf(probe, "PC_NAME_MAX")
        path_max = os.pathconf(probe, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    for part in absolute.parts:
        if len(os.fsencode(part)) > name_max:
            raise _refuse(shown, f"the name '{part[:20]}...' is {len(os.fsencode(part))} bytes, longer than the "
                                 f"file system's limit of {name_max}")
    if len(os.fsencode(str(absolute))) + 64 > path_max:
        raise _refuse(shown, f"the path is {len(os.fsencode(str(absolute)))} bytes, too long for the file system "
                             f"(limit {path_max}, with room for the run's file names)")
    if os.path.lexists(absolute):
        if not absolute.is_dir():
            raise _refuse(shown, "exists and is not a folder")
        try:
            state, foreign, reason = folder_state(absolute, scenario)
        except OSError as exc:
            raise _refuse(shown, f"cannot be read ({exc.strerror or exc})") from None
        if state == "busy":
            # a lock is a matter of time: claim() decides it (rank 0, after MPI started, waiting a
            # moment for a process that is just ending), so that every rank decides here alike
            state = "redo"
        if state not in ("empty", "redo"):
            raise _refuse(shown, reason)
        _writable(absolute, shown)
        return OutPlan(absolute, shown, state, scenario)
    if not existing.is_dir():
        raise _refuse(shown, f"'{existing}' is a file, not a folder")
    _writable(existing, shown)
    return OutPlan(absolute, shown, "new", scenario)


# ----------------------------------------------------------------------------------------------
# owning a folder: the lock
# ----------------------------------------------------------------------------------------------

class FolderLock:
    """An exclusive flock on FOLDER/.tribodem-lock, held until `release()` or the process ends.
    `label` starts the one-line refusal (`--out run` for a run, the folder itself for `analyze`),
    `holder` names who holds it in that line."""

    def __init__(self, folder: Path, label: str | None = None, wait: float = LOCK_WAIT,
                 holder: str = "another run"):
        self.folder = Path(folder)
        self.fd: int | None = None
        label = label or str(folder)
        path = self.folder / LOCK
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + wait
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError as exc:
                if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    os.close(fd)
                    raise
                if time.monotonic() >= deadline:
                    try:
                        record = json.loads(os.pread(fd, 4096, 0).decode() or "{}")
                    except ValueError:
                        record = {}
                    os.close(fd)
                    raise ConfigError(f"{label}: in use by {holder} ({_holder_text(record)}); "
                                      "wait for it or choose another folder") from None
                time.sleep(0.1)
        record = json.dumps({"pid": os.getpid(), "host": socket.gethostname(),
                             "since": _dt.datetime.now().isoformat(timespec="seconds")}).encode()
        os.ftruncate(fd, 0)
        os.pwrite(fd, record, 0)
        self.fd = fd

    def release(self) -> None:
        if self.fd is not None:
            try:
                os.ftruncate(self.fd, 0)
                fcntl.flock(self.fd, fcntl.LOCK_UN)
            finally:
                os.close(self.fd)
                self.fd = None

    def __enter__(self) -> "FolderLock":
        return self

    def __exit__(self, *exc) -> None:  # None, not bool: never swallows an exception (as mypy sees it)
        self.release()


def claim(plan: OutPlan) -> FolderLock:
    """Create / lock the folder of a checked plan, check it again under the lock, remove the own
    files of an unfinished run, and write the marker. Rank 0 only. ConfigError if refused."""
    folder = plan.path
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _refuse(plan.shown, f"cannot create it: {exc.strerror or exc}") from None
    try:
        lock = FolderLock(folder, f"--out {plan.shown}")
    except OSError as exc:
        raise _refuse(plan.shown, f"cannot lock it: {exc.strerror or exc}") from None
    try:
        state, _, reason = folder_state(folder, plan.scenario)
        if state == "busy":  # our own lock: folder_state's test cannot tell it from another's
            state = "redo"
        if state not in ("empty", "redo"):
            raise _refuse(plan.shown, reason)
        if state == "redo":
            for name in os.listdir(folder):
                if name not in (LOCK, MARKER) and own_name(name) and (folder / name).is_file():
                    (folder / name).unlink()
        write_json_atomic(folder / MARKER, {"tool": "tribodem", "scenario": plan.scenario, "pid": os.getpid(),
                                            "host": socket.gethostname(),
                                            "claimed": _dt.datetime.now().isoformat(timespec="seconds")})
    except BaseException:
        lock.release()  # the lock file stays: removing it could split the lock between two processes
        raise
    return lock


def lock_run_folder(folder: Path) -> FolderLock:
    """The lock of an existing run folder (for `analyze`); ConfigError if another process holds it."""
    try:
        return FolderLock(folder, str(folder))  # analyze names the folder: it has no --out
    except OSError as exc:
        raise ConfigError(f"{folder}: cannot lock it: {exc.strerror or exc}") from None


# ----------------------------------------------------------------------------------------------
# a study's results folder
# ----------------------------------------------------------------------------------------------

STUDY_MARKER = ".tribodem-study"


def check_results(path: Path, study: str, *, create: bool) -> Path:
    """A study's results folder, checked (read-only): new, empty, or this study's own (its marker,
    or an index.json of this study from an older version). ConfigError (one line) otherwise.
    `create` False (collect, plot): it must exist already."""
    shown = str(path)
    if any(not c.isprintable() for c in shown):
        raise ConfigError(f"results folder {shown!r}: contains a newline or another control character")
    path = Path(os.path.abspath(Path(path).expanduser()))
    cwd = Path.cwd().resolve()
    if path.resolve() == cwd or path.resolve() in cwd.parents:
        raise ConfigError(f"results folder {shown}: is the current folder or one above it; give a folder of its own")
    if os.path.lexists(path):
        if not path.is_dir():
            raise ConfigError(f"results folder {shown}: exists and is not a folder")
        names = sorted(n for n in os.listdir(path) if n != LOCK)  # a lock file alone is no content
        marker = read_json(path / STUDY_MARKER)
        index = read_json(path / "index.json")
        if names and marker.get("study") != study and index.get("study") != study:
            other = marker.get("study") or index.get("study")
            what = f"the results of study {other!r}" if other else f"files this study did not write ({names[0]!r}...)"
            raise ConfigError(f"results folder {shown}: holds {what}; nothing was touched: choose another folder")
        if create:
            _writable(path, f"(results) {shown}")
        return path.resolve()
    if not create:
        raise ConfigError(f"results folder {shown}: does not exist (run or submit the study first)")
    existing = _nearest_existing(path)
    if not existing.is_dir():
        raise ConfigError(f"results folder {shown}: '{existing}' is a file, not a folder")
    _writable(existing, f"(results) {shown}")
    return path.resolve()


def claim_results(path: Path, study: str) -> FolderLock:
    """Create the checked results folder, lock it and mark it as this study's. `study run` and
    `submit` hold the lock for their whole work (they write index.json, the runs' launch.json and
    run.log), so a second one on the same folder is refused (ConfigError, one line)."""
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"results folder {path}: cannot create it: {exc.strerror or exc}") from None
    try:
        lock = FolderLock(path, f"results folder {path}", holder="another `study run` or `submit`")
    except OSError as exc:
        raise ConfigError(f"results folder {path}: cannot lock it: {exc.strerror or exc}") from None
    try:
        if read_json(path / STUDY_MARKER).get("study") != study:
            write_json_atomic(path / STUDY_MARKER, {"tool": "tribodem", "study": study,
                                                    "created": _dt.datetime.now().isoformat(timespec="seconds")})
    except BaseException:
        lock.release()
        raise
    return lock
