"""The one filter between values and the generated batch scripts (templates/slurm.sh.j2, pbs.sh.j2).

Every `{{ value }}` of a batch template must pass through one of these filters; the Jinja
environment's `finalize` refuses any value that did not (so a template edit that forgets the
filter fails at once instead of pasting a raw value into a shell script):
- `sh`: a shell word, `shlex.quote`d (spaces, quotes, `$(...)`, globs are inert);
- `directive`: the value of a `#SBATCH` / `#PBS` line, which the scheduler (not the shell) parses:
  kept bare when it is plain, else put in double quotes; refused if it holds `"` or `\\`;
- `line`: one of the study's own `cluster.setup` shell lines, inserted as shell code by design;
- `comment`: text in a `#` comment line.
All four refuse newlines, carriage returns and every other control character: such a value
could end the line it is on and start a command of its own. `check_context` applies the same
test to every value of a template context first, so that the refusal names the setting.
"""

from __future__ import annotations

import re
import shlex
from typing import Any

from .console import ConfigError

PLAIN = re.compile(r"^[A-Za-z0-9_./:@%+=,-]*$")


class ScriptValue(str):
    """A value that went through one of the filters (the only kind `finalize` lets through)."""


class UnsafeValue(ConfigError):
    pass


def _text(value: Any) -> str:
    if isinstance(value, ScriptValue):
        return str(value)
    if value is None or isinstance(value, (bool, dict, list, tuple, set)):
        raise UnsafeValue(f"batch script value {value!r}: not a word or a number")
    text = str(value)
    bad = next((c for c in text if not c.isprintable()), None)
    if bad is not None:
        raise UnsafeValue(f"batch script value {text!r}: contains {_name(bad)}, which would end its line "
                          "in the script")
    return text


def _name(char: str) -> str:
    return {"\n": "a newline", "\r": "a carriage return", "\t": "a tab"}.get(char, f"the control character {char!r}")


def sh(value: Any) -> ScriptValue:
    """A shell word: the value quoted for bash (numbers as they are)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return ScriptValue(str(value))
    return ScriptValue(shlex.quote(_text(value)))


def directive(value: Any) -> ScriptValue:
    """The value of a scheduler directive line: bare when plain, else in double quotes."""
    if isinstance(value, int) and not isinstance(value, bool):
        return ScriptValue(str(value))
    text = _text(value)
    if PLAIN.match(text):
        return ScriptValue(text)
    if '"' in text or "\\" in text:
        raise UnsafeValue(f"batch script value {text!r}: a scheduler directive cannot hold \" or \\")
    return ScriptValue(f'"{text}"')


def line(value: Any) -> ScriptValue:
    """One shell line of the study's own (cluster.setup): inserted as it is, on one line."""
    return ScriptValue(_text(value))


def comment(value: Any) -> ScriptValue:
    """Text for a `# ...` comment line."""
    return ScriptValue(_text(value))


def finalize(value: Any) -> Any:
    """Jinja `finalize`: refuse any expression output that no filter produced."""
    if isinstance(value, ScriptValue):
        return value
    raise UnsafeValue(f"batch template: the value {value!r} is rendered without the sh/directive/line/comment "
                      "filter (templates must quote every value)")


def check_context(context: dict[str, Any], labels: dict[str, str] | None = None,
                  directives: tuple[str, ...] = ()) -> None:
    """Refuse (UnsafeValue naming the setting) any string in the context, or in its lists, that
    holds a newline or another control character, and a `"` or `\\` in the values of `directives`
    (those rendered into #SBATCH / #PBS lines)."""
    labels = labels or {}
    for key in directives:
        value = context.get(key)
        if isinstance(value, str) and ('"' in value or "\\" in value):
            raise UnsafeValue(f"{labels.get(key, key)} = {value!r}: a scheduler directive (#SBATCH, #PBS) cannot "
                              "hold \" or \\; rename it")
    for key, value in context.items():
        items = value if isinstance(value, (list, tuple)) else [value]
        for i, item in enumerate(items):
            if isinstance(item, str) and any(not c.isprintable() for c in item):
                label = labels.get(key, key) + (f"[{i}]" if isinstance(value, (list, tuple)) else "")
                bad = next(c for c in item if not c.isprintable())
                raise UnsafeValue(f"{label} = {item!r}: contains {_name(bad)}, which cannot be written into a "
                                  "batch script safely; rename it")


def environment(loader) -> Any:
    import jinja2

    env = jinja2.Environment(loader=loader, undefined=jinja2.StrictUndefined, trim_blocks=True,
                             lstrip_blocks=True, keep_trailing_newline=True, autoescape=False, finalize=finalize)
    env.filters.update(sh=sh, directive=directive, line=line, comment=comment)
    return env
