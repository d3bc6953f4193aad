"""The one way the driver reads YAML (--config files, study files, --set values).

`compose()` parses a document into its node graph with PyYAML's SafeLoader (no Python objects)
and, before anything is built from it, refuses
- a document that expands to more than MAX_YAML_NODES values through its aliases (the "billion
  laughs" alias bomb: the size is counted on the shared graph, in time linear in the file),
- recursive aliases (a value that contains itself),
- duplicate keys in any mapping (a later key would silently win).
Errors are `YamlError(message, line)`; callers prefix the file name.
"""

from __future__ import annotations

from typing import Any

import yaml

from .limits import MAX_YAML_NODES


class YamlError(ValueError):
    def __init__(self, message: str, line: int = 1):
        super().__init__(message)
        self.line = line


def _line(node) -> int:
    return node.start_mark.line + 1 if getattr(node, "start_mark", None) is not None else 1


def _expanded_size(root, limit: int) -> int:
    """Number of values of the document with every alias expanded (memoised over shared nodes)."""
    sizes: dict[int, int] = {}
    on_path: set[int] = set()
    # iterative post-order walk: (node, children visited?)
    stack: list[tuple[Any, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            on_path.discard(key)
            children = _children(node)
            sizes[key] = 1 + sum(sizes[id(c)] for c in children)
            if sizes[key] > limit:
                raise YamlError(f"the document expands to more than {limit:,} values (YAML aliases?), the limit "
                                "of driver/limits.py", _line(node))
            continue
        if key in sizes:
            continue
        if key in on_path:
            raise YamlError("recursive YAML alias (a value that contains itself)", _line(node))
        on_path.add(key)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in on_path:
                raise YamlError("recursive YAML alias (a value that contains itself)", _line(child))
            if id(child) not in sizes:
                stack.append((child, False))
    return sizes[id(root)]


def _children(node) -> list:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def duplicate_keys(root) -> list[tuple[str, int, int]]:
    """(key, line, line of its first occurrence) of every repeated key in every mapping."""
    found, seen_nodes, stack = [], set(), [root]
    while stack:
        node = stack.pop()
        if id(node) in seen_nodes:
            continue
        seen_nodes.add(id(node))
        if isinstance(node, yaml.MappingNode):
            first: dict[str, int] = {}
            for key_node, _ in node.value:
                if isinstance(key_node, yaml.ScalarNode):
                    if key_node.value in first and key_node.value != "<<":
                        found.append((key_node.value, _line(key_node), first[key_node.value]))
                    first.setdefault(key_node.value, _line(key_node))
        stack.extend(_children(node))
    return sorted(found, key=lambda item: item[1])


def compose(text: str):
    """The checked node graph of a YAML document (None for an empty one); YamlError if refused."""
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
    except RecursionError:
        raise YamlError("the document is nested too deeply") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise YamlError(f"cannot parse YAML: {getattr(exc, 'problem', None) or exc}",
                        mark.line + 1 if mark is not None else 1) from None
    finally:
        loader.dispose()
    if node is None:
        return None
    _expanded_size(node, MAX_YAML_NODES)
    duplicates = duplicate_keys(node)
    if duplicates:
        key, line, first = duplicates[0]
        raise YamlError(f"duplicate key '{key}' (first at line {first})", line)
    return node


def construct(node) -> Any:
    """Python data of a checked node graph (plain dicts, lists and scalars)."""
    if node is None:
        return None
    loader = yaml.SafeLoader("")
    try:
        return loader.construct_document(node)
    except RecursionError:
        raise YamlError("the document is nested too deeply") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise YamlError(f"cannot read YAML: {getattr(exc, 'problem', None) or exc}",
                        mark.line + 1 if mark is not None else 1) from None
    except (ValueError, OverflowError) as exc:  # e.g. an integer of more than 4300 digits
        raise YamlError(f"cannot read YAML: {str(exc)[:120]}", _line(node)) from None
    finally:
        loader.dispose()


def load(text: str) -> Any:
    """compose + construct."""
    return construct(compose(text))
