"""Reading a scenario file's YAML within budgets: size, nodes, depth, duplicate keys.

A scenario is a few dozen keys, so the budgets are far above any real file and far
below what would hurt: the file is refused beyond `MAX_FILE_BYTES`; while the YAML is
composed (before any Python object is built) every node counts with its expansion, an
alias counting as the whole node it repeats, and the document is refused beyond
`MAX_NODES` nodes or `MAX_DEPTH` levels of nesting. A YAML anchor bomb (aliases of
aliases) is therefore refused after reading it once, never expanded. A key given twice
in one mapping is an error naming it and its lines (YAML would keep the last one).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, ScalarNode

__all__ = [
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "YamlInputError",
    "parse_yaml",
    "read_yaml",
    "short",
]

#: Largest scenario file, in bytes (the shipped ones are under 2 KiB).
MAX_FILE_BYTES = 1 << 20
#: Most YAML nodes (scalars, lists, mappings) in a file, aliases counted expanded.
MAX_NODES = 100_000
#: Deepest nesting of lists and mappings (a scenario needs 4).
MAX_DEPTH = 32
#: Longest echo of a value in an error message.
SHORT_REPR = 80


class YamlInputError(ValueError):
    """A file that is too large, not YAML, beyond a budget or with a duplicate key."""


def short(value: object, limit: int = SHORT_REPR) -> str:
    """``repr(value)`` cut to `limit` characters with ``...``, for error messages."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a repr that fails is still reported
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


_Base: type = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _check_budget(text: str) -> None:
    """Count nodes (aliases expanded) and depth from the parser's events alone.

    Nothing is composed or constructed here, so an alias bomb costs one pass over its
    text; the count stops at the first event beyond a budget.
    """
    sizes: dict[str, int] = {}  # anchor -> expanded size of the node it names
    stack: list[list[Any]] = []  # open collections: [anchor, size so far]
    total = 0
    for event in yaml.parse(text, Loader=_Base):
        size = 0
        if isinstance(event, yaml.AliasEvent):
            if any(frame[0] == event.anchor for frame in stack):
                raise YamlInputError(
                    f"line {event.start_mark.line + 1}: alias *{short(event.anchor, 40)} "
                    "refers to a list or mapping that contains it (recursive alias)"
                )
            size = sizes.get(event.anchor, 1)
        elif isinstance(event, yaml.ScalarEvent):
            size = 1
            if event.anchor is not None:
                sizes[event.anchor] = 1
        elif isinstance(event, yaml.CollectionStartEvent):
            stack.append([event.anchor, 1])
            total += 1
            if len(stack) > MAX_DEPTH:
                raise YamlInputError(
                    f"line {event.start_mark.line + 1}: nesting deeper than {MAX_DEPTH} "
                    "levels; a scenario needs at most 4"
                )
        elif isinstance(event, yaml.CollectionEndEvent):
            anchor, done = stack.pop()
            if anchor is not None:
                sizes[anchor] = done
            size, total = done, total - done  # counted into the parent below
        else:
            continue
        total += size
        if stack:
            stack[-1][1] += size
        if total > MAX_NODES:
            raise YamlInputError(
                f"line {event.start_mark.line + 1}: more than {MAX_NODES} values once "
                "aliases are expanded; a scenario needs a few hundred (an alias bomb?)"
            )


class _UniqueKeyLoader(_Base):  # type: ignore[misc, valid-type]
    """The safe loader, refusing a key given twice in one mapping."""

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            if not isinstance(key_node, ScalarNode) or key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node)
            line = key_node.start_mark.line + 1
            try:
                first = seen.get(key)
            except TypeError:
                continue  # unhashable: the base constructor reports it
            if first is not None:
                raise YamlInputError(
                    f"line {line}: key {short(key)} is given twice in one mapping "
                    f"(first on line {first}); give each key once"
                )
            seen[key] = line
        return super().construct_mapping(node, deep=deep)


def parse_yaml(text: str) -> Any:
    """The one YAML document in `text`, within the budgets.

    Raises:
        YamlInputError: too large, not YAML, beyond a budget, a duplicate key.
    """
    if len(text) > MAX_FILE_BYTES:
        raise YamlInputError(
            f"{len(text)} characters: larger than the limit of {MAX_FILE_BYTES} bytes"
        )
    try:
        _check_budget(text)
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a safe loader
    except yaml.YAMLError as exc:
        raise YamlInputError(f"not readable as YAML: {_one_line(exc)}") from None
    except RecursionError:  # pragma: no cover - the depth budget comes first
        raise YamlInputError(f"nesting deeper than {MAX_DEPTH} levels") from None


def _one_line(exc: yaml.YAMLError) -> str:
    problem = getattr(exc, "problem", None)
    mark = getattr(exc, "problem_mark", None)
    if problem and mark is not None:
        context = getattr(exc, "context", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}"
        return f"{where}: {context + ', ' if context else ''}{problem}"
    return " ".join(str(exc).split())[:200]


def read_yaml(path: str | Path) -> tuple[Any, str]:
    """Read a scenario file and parse it; returns the data and the text.

    Raises:
        YamlInputError: missing, not a file, too large, not UTF-8 text, or as `parse_yaml`.
    """
    path = Path(path)
    name = short(str(path))
    try:
        if path.is_dir():
            raise YamlInputError(f"scenario file {name} is a folder; give a YAML file")
        if not path.exists():
            raise YamlInputError(f"scenario file {name} does not exist")
        with path.open("rb") as handle:
            raw = handle.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise YamlInputError(f"scenario file {name} cannot be read: {exc.strerror}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise YamlInputError(
            f"scenario file {name} is larger than the limit of {MAX_FILE_BYTES} bytes"
        )
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise YamlInputError(
            f"scenario file {name} is not UTF-8 text (byte {exc.start}); is it binary?"
        ) from None
    if "\x00" in text:
        raise YamlInputError(f"scenario file {name} holds NUL bytes; is it binary?")
    try:
        return parse_yaml(text), text
    except YamlInputError as exc:
        raise YamlInputError(f"{path}: {exc}") from None
