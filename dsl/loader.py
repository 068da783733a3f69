"""Load a scenario file: read, compose YAML, validate, and report every error at once.

:func:`load_scenario` and :func:`loads_scenario` return a frozen
:class:`~dsl.models.Scenario` (with its source map) or raise one
:class:`~dsl.errors.ScenarioError` holding every error of the file, each
placed at ``FILE:LINE:COLUMN`` through the source map.  Pydantic errors are
translated by their error ``type`` (see :data:`TRANSLATIONS`), never by their
English text.
"""

from __future__ import annotations

import re
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml
from pydantic import BaseModel, ValidationError

from rodplan.dsl.errors import Diagnostic, KeyPath, ScenarioError, sort_diagnostics
from rodplan.dsl.limits import MAX_NAME_LENGTH
from rodplan.dsl.models import UNION_TAGS, Scenario, is_sheet_data
from rodplan.dsl.types import closest, describe
from rodplan.dsl.untrusted import MAX_SCENARIO_BYTES, UntrustedFileError, read_bytes
from rodplan.dsl.yaml_source import MAX_DEPTH, DocumentTooLarge, LoadedYaml, SourceMap, load_yaml

if TYPE_CHECKING:
    from rodplan.dsl.sheet import SheetScenario

Translation = Callable[[dict[str, Any]], tuple[str, str | None]]
"""error -> (message, expected)"""


def _number(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def _ctx(error: dict[str, Any], name: str, default: Any = None) -> Any:
    return (error.get("ctx") or {}).get(name, default)


TRANSLATIONS: dict[str, Translation] = {
    "missing": lambda e: ("required key is missing", None),
    "extra_forbidden": lambda e: ("unknown key", None),
    "number_type": lambda e: ("not a number", "a number or an expression such as 'pi/2'"),
    "number_expression": lambda e: (
        f"invalid number expression: {_ctx(e, 'reason')}",
        "numbers, pi, + - * / ( ) and an optional 'deg' suffix",
    ),
    "number_range": lambda e: (str(e["msg"]), f"a finite number of magnitude at most {1e12:g}"),
    "integer_type": lambda e: ("not an integer", "an integer"),
    "shape": lambda e: (str(e["msg"]), _ctx(e, "expected")),
    "choice": lambda e: (str(e["msg"]), _ctx(e, "expected")),
    "text": lambda e: (str(e["msg"]), _ctx(e, "expected")),
    "cost_term": lambda e: ("not a cost term", _ctx(e, "expected")),
    "rule": lambda e: (str(_ctx(e, "message")), _ctx(e, "expected")),
    "greater_than": lambda e: ("too small", f"a value > {_number(_ctx(e, 'gt'))}"),
    "greater_than_equal": lambda e: ("too small", f"a value >= {_number(_ctx(e, 'ge'))}"),
    "less_than": lambda e: ("too large", f"a value < {_number(_ctx(e, 'lt'))}"),
    "less_than_equal": lambda e: ("too large", f"a value <= {_number(_ctx(e, 'le'))}"),
    "model_type": lambda e: ("not a mapping", "a mapping of keys"),
    "model_attributes_type": lambda e: ("not a mapping", "a mapping of keys"),
    "dict_type": lambda e: ("not a mapping", "a mapping of keys"),
    "tuple_type": lambda e: ("not a list", "a list"),
    "list_type": lambda e: ("not a list", "a list"),
    "too_short": lambda e: ("too few items", f"at least {_ctx(e, 'min_length')}"),
    "too_long": lambda e: (
        ("too long", f"at most {_ctx(e, 'max_length')} characters")
        if isinstance(e.get("input"), str)
        else ("too many items", f"at most {_ctx(e, 'max_length')}")
    ),
    "string_type": lambda e: ("not a string", "a string (quote it)"),
    "string_too_short": lambda e: ("empty string", "a non-empty string"),
    "string_too_long": lambda e: ("too long", f"at most {_ctx(e, 'max_length')} characters"),
    "string_pattern_mismatch": lambda e: (
        "not an accepted name",
        "letters, digits, '_', '.', '-' (starting with a letter or digit)",
    ),
    "bool_type": lambda e: ("not a boolean", "true or false"),
    "literal_error": lambda e: ("not an accepted value", None),
    "union_tag_not_found": lambda e: ("missing value", None),
    "union_tag_invalid": lambda e: ("not an accepted value", None),
}


SCENARIO_EXPECTED = "a mapping with at least 'formations' and 'bounds'"
"""What the top level of a scenario file must be."""


def load_scenario(path: str | Path) -> Scenario | SheetScenario:
    """Read, validate and normalize a scenario file.

    Parameters
    ----------
    path
        The file, named in messages exactly as given.

    Raises
    ------
    ScenarioError
        With every error of the file (or one line when the file cannot be read).
    """
    return loads_scenario(read_text(path), filename=str(path))


def read_text(path: str | Path) -> str:
    """The UTF-8 text of a file, named in messages exactly as given.

    The file is read as untrusted (:func:`dsl.untrusted.read_bytes`): it must be
    a regular file (not ``/dev/zero``, a FIFO or a folder) of at most
    :data:`~dsl.untrusted.MAX_SCENARIO_BYTES` bytes, checked before it is read.

    Raises
    ------
    ScenarioError
        One line when the file cannot be read; the line and column of the
        first byte that is not UTF-8.
    """
    name = str(path)
    try:
        raw = read_bytes(path, MAX_SCENARIO_BYTES)
    except UntrustedFileError as error:
        message = str(error)
        if message.startswith("is a folder"):
            message = "is a directory, not a scenario file"
        raise _file_error(name, message) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        line = raw[: error.start].count(b"\n") + 1
        column = error.start - (raw.rfind(b"\n", 0, error.start) + 1) + 1
        raise ScenarioError(
            [
                Diagnostic(
                    "error",
                    "the file is not UTF-8 text",
                    (),
                    name,
                    line,
                    column,
                    found=f"the byte 0x{raw[error.start]:02x}",
                )
            ]
        ) from None
    return text


def loads_scenario(text: str, filename: str = "<string>") -> Scenario | SheetScenario:
    """Validate and normalize a scenario given as YAML text.

    ``filename`` names the text in messages and gives the default ``name``
    (its stem).
    """
    loaded = read_scenario_data(text, filename)
    return validate_data(loaded.data, loaded.source, loaded.errors, loaded.invalid_paths)


def read_scenario_data(text: str, filename: str) -> LoadedYaml:
    """A scenario's YAML as plain data, not yet validated, its ``name`` defaulted.

    What :func:`loads_scenario` validates, and what a sweep puts its values
    into. Raises :class:`ScenarioError` as :func:`read_mapping` does.
    """
    loaded = read_mapping(text, filename, SCENARIO_EXPECTED)
    if "name" not in loaded.data:
        loaded.data["name"] = default_name(filename)
    return loaded


def read_mapping(text: str, filename: str, expected: str) -> LoadedYaml:
    """YAML text whose top level must be a mapping (``expected`` says of what).

    Raises
    ------
    ScenarioError
        A syntax or reader error, an empty text, or a top level that is not
        a mapping (with the reader's own errors). Other reader errors, such
        as duplicate keys, are returned in ``errors`` for the caller to report.
    """
    try:
        loaded = load_yaml(text, filename)
    except DocumentTooLarge as error:
        mark = error.mark
        raise ScenarioError([Diagnostic(
            "error", error.message, (), filename,
            mark.line + 1 if mark is not None else None,
            mark.column + 1 if mark is not None else None,
            expected=f"at most {MAX_DEPTH} levels" if "levels" in error.message else None,
        )]) from None
    except yaml.MarkedYAMLError as error:
        raise ScenarioError([yaml_error(filename, error)]) from None
    except yaml.YAMLError as error:
        raise ScenarioError([reader_error(filename, text, error)]) from None
    if loaded.data is None and not loaded.errors:
        raise ScenarioError([Diagnostic("error", "the file is empty", (), filename, 1, 1,
                                        expected=expected)])
    if not isinstance(loaded.data, dict):
        position = loaded.source.position(())
        raise ScenarioError([
            *loaded.errors,
            # never the text itself: a file named by another (a sweep's base) may be any
            # file, and its contents are not for printing
            Diagnostic("error", "the top level is not a mapping", (), filename,
                       position.line, position.column,
                       found="a text" if isinstance(loaded.data, str)
                       else describe(loaded.data), expected=expected),
        ])
    return loaded


def validate_data(data: dict[str, Any], source: SourceMap,
                  errors: list[Diagnostic] | tuple[Diagnostic, ...] = (),
                  invalid_paths: set[KeyPath] | None = None) -> Scenario | SheetScenario:
    """Validate plain scenario data whose positions ``source`` knows.

    ``errors`` are diagnostics already found while reading (they are raised
    with the validation's own); errors under ``invalid_paths`` (values the
    reader refused) are not reported twice.
    """
    diagnostics = list(errors)
    invalid = invalid_paths or set()
    try:
        root = _root_model(data)
        scenario = root.model_validate(data, context={"source": source})
    except ValidationError as error:
        for item in error.errors(include_url=False):
            diagnostic = translate(item, source, data)
            if not _under(diagnostic.path, invalid):
                diagnostics.append(diagnostic)
        if not diagnostics:
            raise
        raise ScenarioError(sort_diagnostics(diagnostics)) from None
    if diagnostics:
        raise ScenarioError(sort_diagnostics(diagnostics))
    return scenario


def default_name(filename: str) -> str:
    """The file stem made into a valid ``name`` (other characters become '_'; at most
    :data:`~dsl.limits.MAX_NAME_LENGTH` characters)."""
    stem = Path(filename).stem if filename and not filename.startswith("<") else "scenario"
    cleaned = re.sub(r"[^A-Za-z0-9_.-]", "_", stem).lstrip("_.-")
    return cleaned[:MAX_NAME_LENGTH] or "scenario"


def _under(path: KeyPath, invalid: set[KeyPath]) -> bool:
    return any(path[: len(prefix)] == prefix for prefix in invalid)


def _file_error(name: str, message: str) -> ScenarioError:
    return ScenarioError([Diagnostic("error", message, (), name)])


def yaml_error(filename: str, error: yaml.MarkedYAMLError) -> Diagnostic:
    """A YAML syntax error as a diagnostic at its mark."""
    mark = error.problem_mark or error.context_mark
    problem = error.problem or "invalid YAML"
    context = f" {error.context}" if error.context else ""
    message = f"YAML syntax error: {problem}{context}"
    line = mark.line + 1 if mark is not None else None
    column = mark.column + 1 if mark is not None else None
    return Diagnostic("error", message, (), filename, line, column)


def reader_error(filename: str, text: str, error: yaml.YAMLError) -> Diagnostic:
    """A character YAML does not allow, as a diagnostic at its line and column."""
    offset = getattr(error, "position", None)
    line = column = None
    if isinstance(offset, int):
        line = text.count("\n", 0, offset) + 1
        column = offset - (text.rfind("\n", 0, offset) + 1) + 1
    character = getattr(error, "character", None)
    if isinstance(character, int):
        character = chr(character)
    found = f"the character {character!r}" if character is not None else None
    return Diagnostic(
        "error",
        "the file contains a character YAML does not allow",
        (),
        filename,
        line,
        column,
        found=found,
    )


# --------------------------------------------------------------------------- translation


def _root_model(data: Any) -> type[Scenario] | type[SheetScenario]:
    """The model of a scenario's data: a sheet's (``formation.sheet`` given) or a rod's.

    ``dsl.sheet`` is imported only for a sheet: its models take a rod's run 40 ms to
    define (``python -X importtime``)."""
    if is_sheet_data(data):
        from rodplan.dsl.sheet import SheetScenario
        return SheetScenario
    return Scenario


def translate(error: dict[str, Any], source: SourceMap, data: Any) -> Diagnostic:
    """One pydantic error (a dict of ``ValidationError.errors()``) -> a diagnostic."""
    kind = str(error["type"])
    loc = tuple(part for part in error["loc"] if part not in UNION_TAGS)
    if kind == "extra_forbidden" and error["loc"]:  # the unknown key itself is never a tag
        *parents, key = error["loc"]
        loc = (*(part for part in parents if part not in UNION_TAGS), key)
    override = _ctx(error, "path")
    path: KeyPath = tuple(loc) + tuple(override) if override is not None else tuple(loc)
    translation = TRANSLATIONS.get(kind)
    if translation is not None:
        message, expected = translation(error)
    else:
        message, expected = str(error["msg"]), None
    found = _ctx(error, "found")
    if kind in ("too_long", "string_too_long") and isinstance(error.get("input"), str):
        found = f"{len(error['input'])} characters"
    if found is None and kind not in ("missing", "extra_forbidden"):
        found = describe(error.get("input"))
    suggestion = _ctx(error, "suggestion")
    if kind == "extra_forbidden":
        allowed = allowed_keys(path[:-1], _root_model(data))
        expected = "one of " + ", ".join(f"'{key}'" for key in allowed) if allowed else None
        suggestion = closest(str(path[-1]), allowed)
    if kind == "missing":
        position = source.position(path[:-1], key=True)
    else:
        at_key = kind == "extra_forbidden" or bool(_ctx(error, "at_key"))
        position = source.position(path, key=at_key)
    column = position.column
    offset = _ctx(error, "offset")
    entry = source.entry(path)
    if (
        kind == "number_expression"
        and isinstance(offset, int)
        and entry is not None
        and entry.text_offset is not None
        and entry.value == position
    ):
        column += entry.text_offset + offset
    return Diagnostic(
        "error",
        message,
        path,
        position.file,
        position.line,
        column,
        found=found,
        expected=expected,
        suggestion=suggestion,
    )


def allowed_keys(path: KeyPath, root: type[BaseModel] = Scenario) -> list[str]:
    """The keys a mapping at ``path`` of a ``root`` document accepts (its model's fields)."""
    candidates: list[Any] = [root]
    for part in path:
        following: list[Any] = []
        for candidate in candidates:
            following.extend(_children(candidate, part))
        candidates = following
    keys: list[str] = []
    for candidate in candidates:
        for model in _models(candidate):
            keys.extend(name for name in model.model_fields if name not in keys)
    return keys


def _children(annotation: Any, part: str | int) -> list[Any]:
    found: list[Any] = []
    for model in _models(annotation):
        if isinstance(part, str) and part in model.model_fields:
            found.append(model.model_fields[part].annotation)
    if isinstance(part, int):
        for inner in _unwrap(annotation):
            origin = typing.get_origin(inner)
            if origin in (tuple, list):
                args = [arg for arg in typing.get_args(inner) if arg is not Ellipsis]
                if args:
                    found.append(args[min(part, len(args) - 1)])
    return found


def _models(annotation: Any) -> list[type[BaseModel]]:
    return [
        inner
        for inner in _unwrap(annotation)
        if isinstance(inner, type) and issubclass(inner, BaseModel)
    ]


def _unwrap(annotation: Any) -> list[Any]:
    """Annotated, Optional and unions -> their member types."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0])
    if origin is typing.Union or origin is types.UnionType:
        result: list[Any] = []
        for arg in typing.get_args(annotation):
            result.extend(_unwrap(arg))
        return result
    return [annotation]
