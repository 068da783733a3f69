"""Safe YAML reading that remembers where every key and value is.

PyYAML's :func:`yaml.compose` builds the node graph without constructing any
object; this module turns those nodes into plain Python data (dicts, lists,
strings, numbers, booleans, ``None``) and a :class:`SourceMap` from key path to
position.  Only the standard safe tags (``str``, ``int``, ``float``, ``bool``,
``null``, ``seq``, ``map``, and the merge key ``<<``) are accepted; any other
tag (``!!python/object``, ``!!binary``, ``!custom``, ...) is an error with its
position and is never constructed.  Duplicate keys are errors.  Implicit
timestamps are kept as the text they were written as.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from dsl.errors import Diagnostic, KeyPath

MAX_NODES = 200_000
"""Largest number of values a document may expand to (aliases included)."""

_TAG = "tag:yaml.org,2002:"
_SCALAR_TAGS = {f"{_TAG}{name}" for name in ("str", "int", "float", "bool", "null", "timestamp")}


@dataclass(frozen=True)
class SourcePosition:
    """A 1-based position in a file."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


@dataclass(frozen=True)
class SourceEntry:
    """Where one value (and the key that names it, if any) was written.

    ``text_offset`` is the column shift from the value's position to the first
    character of its text (1 for a quoted scalar, 0 for a plain one) when the
    value is a one-line scalar, else ``None``.
    """

    value: SourcePosition
    key: SourcePosition | None = None
    text_offset: int | None = None


@dataclass(frozen=True)
class SourceMap:
    """Key path -> :class:`SourceEntry` for one file.

    The empty path ``()`` is the top level.  :meth:`position` falls back to
    the deepest enclosing key that was written, so a default value (not in the
    file) is reported at the mapping it belongs to.
    """

    file: str
    entries: dict[KeyPath, SourceEntry] = field(default_factory=dict)

    def entry(self, path: KeyPath) -> SourceEntry | None:
        """The entry of exactly this path, if it was written in the file."""
        return self.entries.get(tuple(path))

    def position(self, path: KeyPath, *, key: bool = False) -> SourcePosition:
        """Where ``path`` is, or its deepest written ancestor.

        Parameters
        ----------
        path
            A key path such as ``("bounds", "speed")`` or ``("obstacles", 1)``.
        key
            Prefer the position of the key over that of its value.
        """
        path = tuple(path)
        while path:
            found = self.entries.get(path)
            if found is not None:
                if key and found.key is not None:
                    return found.key
                return found.value
            path = path[:-1]
        root = self.entries.get(())
        return root.value if root is not None else SourcePosition(self.file, 1, 1)

    def __iter__(self) -> Iterator[KeyPath]:
        return iter(self.entries)


@dataclass
class LoadedYaml:
    """The result of :func:`load_yaml`: data, source map and the errors found."""

    data: Any
    source: SourceMap
    errors: list[Diagnostic]
    invalid_paths: set[KeyPath]


def position_of(file: str, node: Node) -> SourcePosition:
    """The 1-based start position of a node."""
    mark = node.start_mark
    return SourcePosition(file, mark.line + 1, mark.column + 1)


def load_yaml(text: str, file: str) -> LoadedYaml:
    """Compose ``text`` and convert it to plain data with a source map.

    Raises
    ------
    yaml.YAMLError
        For a syntax error (the loader turns it into a diagnostic).
    """
    root = yaml.compose(text, Loader=yaml.SafeLoader)
    converter = _Converter(file)
    if root is None:
        return LoadedYaml(None, SourceMap(file, {}), [], set())
    data = converter.convert(root, (), None)
    return LoadedYaml(data, SourceMap(file, converter.entries), converter.errors, converter.invalid)


class _Converter:
    """Walks composed nodes; collects data, positions and errors."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.entries: dict[KeyPath, SourceEntry] = {}
        self.errors: list[Diagnostic] = []
        self.invalid: set[KeyPath] = set()
        self.count = 0
        self._active: set[int] = set()
        self._constructor = SafeConstructor()

    def error(
        self,
        node: Node,
        path: KeyPath,
        message: str,
        *,
        replaced: bool = True,
        **details: str | None,
    ) -> None:
        """Record an error; ``replaced``: the value at ``path`` was dropped (set to None)."""
        pos = position_of(self.file, node)
        self.errors.append(
            Diagnostic(
                "error",
                message,
                path,
                pos.file,
                pos.line,
                pos.column,
                details.get("found"),
                details.get("expected"),
                details.get("suggestion"),
            )
        )
        if replaced:
            self.invalid.add(path)

    def convert(self, node: Node, path: KeyPath, key: SourcePosition | None) -> Any:
        self.count += 1
        if self.count > MAX_NODES:
            if self.count == MAX_NODES + 1:
                self.error(node, path, f"the document expands to more than {MAX_NODES} values")
            return None
        if id(node) in self._active:
            self.error(node, path, "recursive alias")
            return None
        offset = None
        if isinstance(node, ScalarNode) and node.start_mark.line == node.end_mark.line:
            offset = 1 if node.style in ("'", '"') else 0 if not node.style else None
        self.entries[path] = SourceEntry(position_of(self.file, node), key, offset)
        if isinstance(node, ScalarNode):
            return self.scalar(node, path)
        self._active.add(id(node))
        try:
            if isinstance(node, SequenceNode):
                return self.sequence(node, path)
            if isinstance(node, MappingNode):
                return self.mapping(node, path)
        finally:
            self._active.discard(id(node))
        self.error(node, path, "unsupported YAML node")
        return None

    def scalar(self, node: ScalarNode, path: KeyPath) -> Any:
        tag = node.tag
        if tag not in _SCALAR_TAGS:
            self.unsafe_tag(node, path)
            return None
        if tag == f"{_TAG}str" or tag == f"{_TAG}timestamp":
            return node.value
        if tag == f"{_TAG}null":
            return None
        if tag == f"{_TAG}bool":
            return self._constructor.construct_yaml_bool(node)
        try:
            if tag == f"{_TAG}int":
                return self._constructor.construct_yaml_int(node)
            return self._constructor.construct_yaml_float(node)
        except (ValueError, OverflowError):
            self.error(node, path, "not a usable number", found=_short(node.value))
            return None

    def sequence(self, node: SequenceNode, path: KeyPath) -> list[Any] | None:
        if node.tag != f"{_TAG}seq":
            self.unsafe_tag(node, path)
            return None
        return [self.convert(item, (*path, index), None) for index, item in enumerate(node.value)]

    def mapping(self, node: MappingNode, path: KeyPath) -> dict[str, Any] | None:
        if node.tag != f"{_TAG}map":
            self.unsafe_tag(node, path)
            return None
        result: dict[str, Any] = {}
        first_seen: dict[str, Node] = {}
        merged: list[tuple[Node, Node]] = []
        for key_node, value_node in node.value:
            if isinstance(key_node, ScalarNode) and key_node.tag == f"{_TAG}merge":
                merged.extend(self.merge_pairs(value_node, path))
                continue
            if not isinstance(key_node, ScalarNode):
                self.error(
                    key_node,
                    path,
                    "a key must be a plain name",
                    replaced=False,
                    found="a " + _kind(key_node),
                )
                continue
            if key_node.tag not in _SCALAR_TAGS:
                self.unsafe_tag(key_node, path)
                continue
            name = key_node.value
            if name in first_seen:
                line = first_seen[name].start_mark.line + 1
                self.error(
                    key_node,
                    (*path, name),
                    f"duplicate key (first given on line {line})",
                    replaced=False,
                )
                continue
            first_seen[name] = key_node
            result[name] = self.convert(value_node, (*path, name), position_of(self.file, key_node))
        for key_node, value_node in merged:
            name = key_node.value
            if name not in result:
                result[name] = self.convert(
                    value_node, (*path, name), position_of(self.file, key_node)
                )
        return result

    def merge_pairs(self, node: Node, path: KeyPath) -> list[tuple[Node, Node]]:
        """The key/value nodes a merge key (``<<``) brings in, earlier ones first."""
        sources = node.value if isinstance(node, SequenceNode) else [node]
        pairs: list[tuple[Node, Node]] = []
        for source in sources:
            if not isinstance(source, MappingNode) or source.tag != f"{_TAG}map":
                self.error(source, path, "a merge key ('<<') needs a mapping or a list of mappings")
                continue
            for key_node, value_node in source.value:
                if isinstance(key_node, ScalarNode) and key_node.tag in _SCALAR_TAGS:
                    pairs.append((key_node, value_node))
                else:
                    self.error(key_node, path, "a key must be a plain name", replaced=False)
        return pairs

    def unsafe_tag(self, node: Node, path: KeyPath) -> None:
        tag = node.tag
        shown = "!!" + tag[len(_TAG) :] if tag.startswith(_TAG) else tag
        self.error(
            node,
            path,
            f"the tag '{shown}' is not allowed",
            expected="plain YAML values (safe tags only)",
        )


def _kind(node: Node) -> str:
    return "list" if isinstance(node, SequenceNode) else "mapping"


def _short(text: str, limit: int = 40) -> str:
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


__all__ = [
    "LoadedYaml",
    "SourceEntry",
    "SourceMap",
    "SourcePosition",
    "load_yaml",
    "position_of",
]
