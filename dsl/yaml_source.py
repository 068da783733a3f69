"""Safe YAML reading that remembers where every key and value is.

PyYAML's composer builds the node graph without constructing any object; this
module turns those nodes into plain Python data (dicts, lists, strings,
numbers, booleans, ``None``) and a :class:`SourceMap` from key path to
position.  Only the standard safe tags (``str``, ``int``, ``float``, ``bool``,
``null``, ``seq``, ``map``, and the merge key ``<<``) are accepted; any other
tag (``!!python/object``, ``!!binary``, ``!custom``, ...) is an error with its
position and is never constructed.  Duplicate keys are errors.

Bounded: a document nests at most :data:`MAX_DEPTH` lists and mappings and
holds at most :data:`MAX_NODES` values (counted while composing, before the
composer could recurse or the values be built), so ``[`` x 10^4 is one error
at its line, not a ``RecursionError``.  The events come from libyaml when
PyYAML has it (its C parser is faster than pure PyYAML's); a syntax error of
a small text is reported in pure PyYAML's words, the same with or without
libyaml.

YAML 1.1's silent conversions are not made (see :func:`yaml11_problem`):
``010`` (octal 8), ``0x10`` (16), ``0b11`` and ``1:30`` (base 60: 90) are
errors that say what YAML 1.1 would have read and what to write instead;
``yes``/``no``/``on``/``off`` are text (only ``true`` and ``false`` are
booleans); an implicit date stays the text it was written as (a number
field refuses it, :func:`dsl.types.to_number`).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.events import MappingStartEvent, SequenceStartEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode
from yaml.resolver import Resolver

from rodplan.dsl.errors import Diagnostic, KeyPath

MAX_NODES = 100_000
"""Largest number of values a document may hold or expand to (aliases included)."""
MAX_DEPTH = 64
"""Deepest nesting of lists and mappings in a document (aliases included; a scenario
needs 6)."""
PURE_ERRORS_BELOW = 256 * 1024
"""Texts up to this many characters are parsed again by pure PyYAML after a syntax
error, so that the message is PyYAML's own whether or not libyaml is present."""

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
    DocumentTooLarge
        Nested deeper than :data:`MAX_DEPTH`, or more than :data:`MAX_NODES` values.
    yaml.YAMLError
        For a syntax error (the loader turns it into a diagnostic).
    """
    root = compose(text)
    converter = _Converter(file)
    if root is None:
        return LoadedYaml(None, SourceMap(file, {}), [], set())
    data = converter.convert(root, (), None)
    return LoadedYaml(data, SourceMap(file, converter.entries), converter.errors, converter.invalid)


class DocumentTooLarge(yaml.YAMLError):
    """A document nested deeper than :data:`MAX_DEPTH` or holding more than
    :data:`MAX_NODES` values; ``mark`` is where the limit was passed."""

    def __init__(self, message: str, mark: yaml.Mark | None) -> None:
        super().__init__(message)
        self.message = message
        self.mark = mark


class _BoundedComposer(Composer):
    """PyYAML's composer, refusing a document beyond :data:`MAX_DEPTH` or :data:`MAX_NODES`
    as it composes it (its recursion stays within ``MAX_DEPTH`` levels)."""

    _depth = 0
    _nodes = 0

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise DocumentTooLarge(f"the document holds more than {MAX_NODES} values",
                                   self.peek_event().start_mark)
        opening = self.check_event(SequenceStartEvent, MappingStartEvent)
        if opening:
            self._depth += 1
            if self._depth > MAX_DEPTH:
                raise DocumentTooLarge(
                    f"the document nests lists and mappings more than {MAX_DEPTH} levels deep",
                    self.peek_event().start_mark)
        try:
            return Composer.compose_node(self, parent, index)
        finally:
            if opening:
                self._depth -= 1


class _PureLoader(_BoundedComposer, yaml.SafeLoader):
    """Pure PyYAML: its scanner and parser, the bounded composer."""


_FastLoader: type | None = None
if getattr(yaml, "__with_libyaml__", False):  # pragma: no branch - libyaml is usual
    from yaml._yaml import CParser

    class _FastLoader(_BoundedComposer, CParser, Resolver):  # type: ignore[no-redef]
        """libyaml's parser (events only), the bounded composer, PyYAML's resolver."""

        def __init__(self, stream: str) -> None:
            CParser.__init__(self, stream)
            Composer.__init__(self)
            Resolver.__init__(self)


def _compose(text: str, loader_class: type) -> Node | None:
    loader = loader_class(text)
    try:
        return loader.get_single_node()
    finally:
        loader.dispose()


def compose(text: str) -> Node | None:
    """The node graph of ``text``, bounded (see :class:`DocumentTooLarge`).

    With libyaml, a syntax error of a text up to :data:`PURE_ERRORS_BELOW`
    characters is reported as pure PyYAML reports it; a reader error's
    ``position`` is a character offset either way.
    """
    if _FastLoader is None:
        return _compose(text, _PureLoader)
    try:
        return _compose(text, _FastLoader)
    except DocumentTooLarge:
        raise
    except yaml.YAMLError as error:
        if len(text) <= PURE_ERRORS_BELOW:
            try:
                _compose(text, _PureLoader)
            except yaml.YAMLError as pure:
                raise pure from None
        if getattr(error, "problem", None) == "exceeded maximum nesting depth":  # libyaml's
            raise DocumentTooLarge(f"the document nests lists and mappings more than "
                                   f"{MAX_DEPTH} levels deep", error.problem_mark) from None
        position = getattr(error, "position", None)
        if isinstance(position, int):  # libyaml counts bytes of the UTF-8 text
            error.position = len(text.encode("utf-8")[:position].decode("utf-8", "ignore"))
        raise


class _Converter:
    """Walks composed nodes; collects data, positions and errors."""

    def __init__(self, file: str) -> None:
        self.file = file
        self.entries: dict[KeyPath, SourceEntry] = {}
        self.errors: list[Diagnostic] = []
        self.invalid: set[KeyPath] = set()
        self.count = 0
        self._active: set[int] = set()
        self._depth = 0
        self._too_deep = False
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
        if self._depth >= MAX_DEPTH:  # only through aliases: the composer counted the rest
            if not self._too_deep:
                self._too_deep = True
                self.error(node, path, f"the document nests lists and mappings more than "
                                       f"{MAX_DEPTH} levels deep (through aliases)")
            return None
        self._active.add(id(node))
        self._depth += 1
        try:
            if isinstance(node, SequenceNode):
                return self.sequence(node, path)
            if isinstance(node, MappingNode):
                return self.mapping(node, path)
        finally:
            self._depth -= 1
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
            word = node.value.lower()
            return word == "true" if word in ("true", "false") else node.value
        problem = yaml11_problem(tag, node.value)
        if problem is not None:
            message, expected = problem
            self.error(node, path, message, found=_short(node.value), expected=expected)
            return None
        try:
            if tag == f"{_TAG}int":
                return int(node.value)  # decimal (yaml11_problem), '_' and a sign allowed
            try:  # the usual forms, read as YAML 1.1 reads them; .inf and .nan below
                return float(node.value)
            except ValueError:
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


_DECIMAL_INT = re.compile(r"^[-+]?(0|[1-9][0-9_]*)$")


def yaml11_problem(tag: str, text: str) -> tuple[str, str] | None:
    """Why a scalar YAML 1.1 resolved as ``int`` or ``float`` is not read as the number
    it shows, as ``(message, expected)``; ``None`` for a decimal number.

    ``010`` is octal 8, ``0x10`` hexadecimal 16, ``0b11`` binary 3 and ``1:30``
    base 60 (90) in YAML 1.1 but decimal (or text) in YAML 1.2: ambiguous, so
    refused with both readings.
    """
    if tag == f"{_TAG}int":
        if _DECIMAL_INT.match(text):
            return None
    elif ":" not in text:
        return None
    body = text.replace("_", "")
    sign = -1 if body.startswith("-") else 1
    body = body.lstrip("+-")
    if ":" in body:
        seconds = 0.0
        for part in body.split(":"):
            seconds = seconds * 60 + float(part)
        value: float = sign * seconds
        shown = _g(value)
        return (f"not a decimal number: YAML 1.1 reads it in base 60, as {shown}",
                f"{shown} if that is meant, or '{text}' (quoted) for text")
    if tag != f"{_TAG}int":
        return None
    if body.startswith("0b"):
        kind, number = "binary", sign * int(body[2:] or "0", 2)
    elif body.startswith("0x"):
        kind, number = "hexadecimal", sign * int(body[2:] or "0", 16)
    else:
        kind, number = "octal", sign * int(body or "0", 8)
    if number.bit_length() >= 64:
        return (f"not a decimal number: YAML 1.1 reads it as a (very large) {kind} number",
                "a decimal number, or the text quoted")
    if kind == "octal":
        decimal = str(sign * int(body.lstrip("0") or "0"))
        expected = f"{decimal} (no leading zero), or '{text}' (quoted) for text"
    else:
        expected = f"{number} in decimal, or '{text}' (quoted) for text"
    return f"not a decimal number: YAML 1.1 reads it as the {kind} number {number}", expected


def _g(value: float) -> str:
    return str(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)


def _kind(node: Node) -> str:
    return "list" if isinstance(node, SequenceNode) else "mapping"


def _short(text: str, limit: int = 40) -> str:
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


__all__ = [
    "MAX_DEPTH",
    "MAX_NODES",
    "DocumentTooLarge",
    "LoadedYaml",
    "SourceEntry",
    "SourceMap",
    "SourcePosition",
    "compose",
    "load_yaml",
    "position_of",
    "yaml11_problem",
]
