"""Number expressions: ``pi/2``, ``0.02*pi``, ``-3*pi/4``, ``90deg``, ``-45 deg``.

The text is parsed with :mod:`ast` and walked, never evaluated as code.  Only
decimal numeric literals, the name ``pi``, the binary operators ``+ - * /``, unary
``-`` and ``+`` and parentheses are accepted.  A trailing ``deg`` multiplies the
whole expression by pi/180.  Anything else (other names, calls, ``**``,
attribute access, subscripts, comparisons, strings, complex numbers) is an
:class:`ExpressionError` that knows its character offset in the text.
"""

from __future__ import annotations

import ast
import math
import operator
import re
from collections.abc import Callable

MAX_LENGTH = 256
"""Longest expression accepted (characters); longer texts are refused."""

_DEG_SUFFIX = re.compile(r"^(?P<body>.*?)\s*deg\s*$", re.DOTALL)
_NON_DECIMAL = re.compile(r"^0[xXoObB]")
"""A literal Python reads as hexadecimal, octal or binary (``0x10`` is 16): refused, so
that a number is only ever read as the decimal number it shows."""

_BINARY: dict[type[ast.operator], Callable[[float, float], float]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
}
_UNARY: dict[type[ast.unaryop], Callable[[float], float]] = {
    ast.USub: operator.neg,
    ast.UAdd: operator.pos,
}
_OPERATOR_NAMES: dict[type[ast.AST], str] = {
    ast.Pow: "'**'",
    ast.FloorDiv: "'//'",
    ast.Mod: "'%'",
    ast.MatMult: "'@'",
    ast.BitAnd: "'&'",
    ast.BitOr: "'|'",
    ast.BitXor: "'^'",
    ast.LShift: "'<<'",
    ast.RShift: "'>>'",
    ast.Invert: "'~'",
    ast.Not: "'not'",
}


class ExpressionError(ValueError):
    """A number expression that is not accepted.

    Attributes
    ----------
    reason
        What is wrong, e.g. ``"the name 'e' is not allowed"``.
    offset
        0-based character offset of the offending part in the original text.
    """

    def __init__(self, reason: str, offset: int = 0) -> None:
        super().__init__(reason)
        self.reason = reason
        self.offset = offset


def evaluate(text: str) -> float:
    """Evaluate a number expression.

    Parameters
    ----------
    text
        E.g. ``"pi/2"``, ``"0.02*pi"``, ``"90deg"``, ``"-45 deg"``, ``"1e-6"``.

    Returns
    -------
    float
        The value; always finite.

    Raises
    ------
    ExpressionError
        For anything but ``+ - * / ( )``, numbers and ``pi`` (with an optional
        ``deg`` suffix), a division by zero or a non-finite result.
    """
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"the expression is longer than {MAX_LENGTH} characters", 0)
    body = text
    scale = 1.0
    match = _DEG_SUFFIX.match(text)
    if match is not None:
        body = match.group("body")
        scale = math.pi / 180.0
        if not body.strip():
            raise ExpressionError("'deg' needs a number before it", 0)
    lead = len(body) - len(body.lstrip())
    source = body.strip()
    if not source:
        raise ExpressionError("empty expression", 0)
    try:
        tree = ast.parse(source, mode="eval")
    except SyntaxError as error:
        offset = (error.offset or 1) - 1
        raise ExpressionError("not a number or arithmetic expression", lead + offset) from None
    except (ValueError, RecursionError, MemoryError):
        raise ExpressionError("not a number or arithmetic expression", lead) from None
    value = _walk(tree.body, lead, body) * scale
    if not math.isfinite(value):
        raise ExpressionError("the value is not finite", lead)
    return value


def _walk(node: ast.expr, lead: int, text: str) -> float:
    """Evaluate one accepted node; ``lead`` shifts offsets back into ``text``."""
    offset = lead + getattr(node, "col_offset", 0)
    if isinstance(node, ast.Constant):
        value = node.value
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ExpressionError(f"{_kind(value)} is not a number", offset)
        literal = ast.get_source_segment(text[lead:], node) or ""
        if _NON_DECIMAL.match(literal):
            raise ExpressionError(
                f"{literal} is not a decimal number (hexadecimal, octal and binary numbers "
                f"are not accepted): write {int(value)}", offset)
        try:
            return float(value)
        except OverflowError:
            raise ExpressionError("the number is too large", offset) from None
    if isinstance(node, ast.Name):
        if node.id == "pi":
            return math.pi
        raise ExpressionError(f"the name '{node.id}' is not allowed (only 'pi')", offset)
    if isinstance(node, ast.UnaryOp):
        unary = _UNARY.get(type(node.op))
        if unary is None:
            raise ExpressionError(f"the operator {_operator_name(node.op)} is not allowed", offset)
        return unary(_walk(node.operand, lead, text))
    if isinstance(node, ast.BinOp):
        binary = _BINARY.get(type(node.op))
        if binary is None:
            raise ExpressionError(
                f"the operator {_operator_name(node.op)} is not allowed",
                _op_offset(node, lead, text),
            )
        left = _walk(node.left, lead, text)
        right = _walk(node.right, lead, text)
        if isinstance(node.op, ast.Div) and right == 0.0:
            raise ExpressionError("division by zero", _op_offset(node, lead, text))
        return binary(left, right)
    if isinstance(node, ast.Call):
        raise ExpressionError("function calls are not allowed", offset)
    if isinstance(node, ast.Attribute):
        raise ExpressionError("attribute access is not allowed", offset)
    raise ExpressionError(f"{_node_name(node)} is not allowed", offset)


def _op_offset(node: ast.BinOp, lead: int, text: str) -> int:
    """Offset of the operator: the first character after the left operand and any
    closing parentheses or spaces."""
    end = getattr(node.left, "end_col_offset", None)
    offset = lead + (end if end is not None else node.col_offset)
    while offset < len(text) and text[offset] in " \t)":
        offset += 1
    return offset


def _operator_name(op: ast.AST) -> str:
    return _OPERATOR_NAMES.get(type(op), type(op).__name__)


def _node_name(node: ast.AST) -> str:
    names = {
        ast.Subscript: "indexing",
        ast.Compare: "a comparison",
        ast.BoolOp: "a boolean operation",
        ast.Lambda: "a lambda",
        ast.IfExp: "a conditional",
        ast.Tuple: "a tuple",
        ast.List: "a list",
        ast.Dict: "a mapping",
        ast.Set: "a set",
        ast.JoinedStr: "an f-string",
        ast.NamedExpr: "an assignment",
        ast.Starred: "unpacking",
    }
    return names.get(type(node), f"'{type(node).__name__}'")


def _kind(value: object) -> str:
    if isinstance(value, str):
        return "a string"
    if isinstance(value, complex):
        return "a complex number"
    if isinstance(value, bytes):
        return "a byte string"
    return f"'{value!r}'"
