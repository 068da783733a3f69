"""Value types of the language: numbers (with expressions), integers, vectors, choices.

Each type is an ``Annotated`` pydantic type whose before-validator raises a
:class:`pydantic_core.PydanticCustomError` with a type of our own (listed in
:data:`ERROR_TYPES`), so the loader translates errors by type, never by text.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Sequence
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BeforeValidator, Field, Strict, WithJsonSchema
from pydantic_core import PydanticCustomError

from rodplan.dsl.expressions import ExpressionError, evaluate
from rodplan.dsl.limits import MAX_COORDINATE

LIMIT = 1e12
"""Largest magnitude of any number in a scenario."""

ERROR_TYPES = (
    "number_type",
    "number_expression",
    "number_range",
    "integer_type",
    "shape",
    "text",
    "choice",
    "cost_term",
    "rule",
)
"""The custom error types raised by the language's validators."""

NUMBER_SCHEMA: dict[str, Any] = {
    "anyOf": [
        {"type": "number"},
        {
            "type": "string",
            "description": "an expression of numbers and pi with + - * / ( ), "
            "or a number with a 'deg' suffix",
        },
    ]
}
INTEGER_SCHEMA: dict[str, Any] = {
    "anyOf": [{"type": "integer"}, {"type": "string", "description": "an integer expression"}]
}


def describe(value: Any) -> str:
    """How a found value is shown in a message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return repr(text)
    if isinstance(value, list | tuple):
        count = len(value)
        return f"a list of {count} item{'s' if count != 1 else ''}"
    if isinstance(value, dict):
        return "a mapping"
    return type(value).__name__


def _found(value: Any) -> dict[str, Any]:
    return {"found": describe(value)}


DATE = re.compile(r"^\s*[0-9]{4}-[0-9]{1,2}-[0-9]{1,2}([Tt ]|\s*$)")
"""Text that YAML 1.1 reads as a date (a timestamp): never a number, though
``2001-12-14`` is also arithmetic (1975)."""
YAML11_WORDS = frozenset({"yes", "no", "on", "off", "y", "n"})
"""Words YAML 1.1 reads as booleans; rodplan reads them as text (YAML 1.2)."""


def to_number(value: Any) -> float:
    """Validate a number: a literal, an expression or ``...deg`` (finite, |x| <= 1e12).

    Text that YAML 1.1 reads as a date (``2001-12-14``) or as a boolean
    (``yes``, ``off``) is refused with what it would have been taken for.
    """
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise PydanticCustomError("number_type", "expected a number", _found(value))
    if isinstance(value, str) and DATE.match(value):
        raise PydanticCustomError(
            "rule", "{message}",
            {"message": "a date, not a number (YAML 1.1 reads it as a timestamp)",
             "found": describe(value),
             "expected": "a number; for arithmetic, put spaces around '-': "
                         f"{' - '.join(value.strip().split('-'))!r}"})
    if isinstance(value, str) and value.strip().lower() in YAML11_WORDS:
        raise PydanticCustomError(
            "rule", "{message}",
            {"message": "not a number (YAML 1.1 would read it as a boolean)",
             "found": describe(value), "expected": "a number"})
    if isinstance(value, str):
        try:
            number = evaluate(value)
        except ExpressionError as error:
            raise PydanticCustomError(
                "number_expression",
                "{reason}",
                {"reason": error.reason, "offset": error.offset, "found": describe(value)},
            ) from None
    else:
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
    if not math.isfinite(number) or abs(number) > LIMIT:
        raise PydanticCustomError(
            "number_range", "the number is not finite or too large", _found(value)
        )
    return number


def to_integer(value: Any) -> int:
    """Validate an integer (an integral number or expression; not a boolean)."""
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise PydanticCustomError("integer_type", "expected an integer", _found(value))
    number = to_number(value)
    if number != int(number):
        raise PydanticCustomError("integer_type", "expected an integer", _found(value))
    return int(number)


Number = Annotated[float, BeforeValidator(to_number), WithJsonSchema(NUMBER_SCHEMA)]
"""A real number: a literal, an expression such as ``pi/2``, or ``90deg``."""
Integer = Annotated[int, BeforeValidator(to_integer), WithJsonSchema(INTEGER_SCHEMA)]
"""An integer (an expression is accepted when its value is integral)."""
PositiveNumber = Annotated[Number, Field(gt=0)]
NonNegativeNumber = Annotated[Number, Field(ge=0)]


def to_text(value: Any) -> Any:
    """Refuse control characters and lone surrogates (they cannot round-trip through YAML)."""
    if isinstance(value, str):
        for index, character in enumerate(value):
            if character in "\n\t":
                continue
            if not character.isprintable() or "\ud800" <= character <= "\udfff":
                raise PydanticCustomError(
                    "text",
                    "the text contains a control character",
                    {"found": f"{character!r} at character {index}", "expected": "printable text"},
                )
    return value


Text = Annotated[str, Strict(), BeforeValidator(to_text)]
Flag = Annotated[bool, Strict()]


def shaped(count: int | None, minimum: int = 0, what: str = "items") -> BeforeValidator:
    """A before-validator requiring a list of exactly ``count`` (or >= ``minimum``) items."""

    def check(value: Any) -> Any:
        if isinstance(value, list | tuple):
            size = len(value)
            if (count is not None and size == count) or (count is None and size >= minimum):
                return value
        expected = (
            f"a list of {count} {what}"
            if count is not None
            else (f"a list of at least {minimum} {what}")
        )
        message = "wrong number of items" if isinstance(value, list | tuple) else "not a list"
        raise PydanticCustomError(
            "shape", "{message}", {"message": message, "expected": expected, **_found(value)}
        )

    return BeforeValidator(check)


def _within_reach(value: tuple[float, float, float]) -> tuple[float, float, float]:
    """Refuse a point farther than :data:`~dsl.limits.MAX_COORDINATE` from the origin along
    any axis: at 10^12 m a certificate's 10^-6 m tolerance is below double precision, so
    ``solve`` would search in vain."""
    if max(abs(component) for component in value) > MAX_COORDINATE:
        raise PydanticCustomError("shape", "{message}", {
            "message": "a coordinate beyond the limit", "found": repr(list(value)),
            "expected": f"coordinates of at most {MAX_COORDINATE:g} m in magnitude"})
    return value


Vector = Annotated[tuple[Number, Number, Number], shaped(3, what="numbers"),
                   AfterValidator(_within_reach)]
"""Three numbers, e.g. a point or a direction (m), each at most 10^6 in magnitude."""
Pair = Annotated[tuple[Number, Number], shaped(2, what="numbers")]
PositivePair = Annotated[tuple[PositiveNumber, PositiveNumber], shaped(2, what="numbers")]
PositiveTriple = Annotated[
    tuple[PositiveNumber, PositiveNumber, PositiveNumber], shaped(3, what="numbers")
]


def point_list(minimum: int) -> Any:
    """A tuple of at least ``minimum`` vectors."""
    return Annotated[tuple[Vector, ...], shaped(None, minimum, what="points")]


def closest(word: str, choices: Sequence[str]) -> str | None:
    """The closest of ``choices`` to a misspelled ``word`` (difflib), if any is close."""
    matches = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return matches[0] if matches else None


def choice_validator(values: Sequence[str]) -> BeforeValidator:
    """A before-validator accepting exactly one of ``values`` (strings)."""

    def check(value: Any) -> Any:
        if isinstance(value, str) and value in values:
            return value
        ctx: dict[str, Any] = {
            "expected": "one of " + ", ".join(f"'{v}'" for v in values),
            **_found(value),
        }
        if isinstance(value, str):
            suggestion = closest(value, values)
            if suggestion is not None:
                ctx["suggestion"] = suggestion
        raise PydanticCustomError("choice", "not an accepted value", ctx)

    return BeforeValidator(check)


Parameterization = Annotated[
    Literal["arc_length", "uniform"], choice_validator(("arc_length", "uniform"))
]
Fit = Annotated[Literal["exact", "project", "soft"], choice_validator(("exact", "project", "soft"))]
Formulation = Annotated[Literal["certified", "paper"], choice_validator(("certified", "paper"))]


def rule(message: str, path: Sequence[str | int] | None = None, **details: Any) -> Exception:
    """A custom error for a rule between values; ``path`` overrides pydantic's location."""
    ctx: dict[str, Any] = {"message": message, **details}
    if path is not None:
        ctx["path"] = tuple(path)
    return PydanticCustomError("rule", "{message}", ctx)


