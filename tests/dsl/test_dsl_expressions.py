"""Number expressions: what is accepted, what is refused and where."""

from __future__ import annotations

import math

import pytest

from rodplan.dsl.expressions import ExpressionError, evaluate


@pytest.mark.parametrize(
    ("text", "value"),
    [
        ("0.24", 0.24),
        ("pi/2", math.pi / 2),
        ("0.02*pi", 0.02 * math.pi),
        ("-3*pi/4", -3 * math.pi / 4),
        ("(1 + 2) * 3", 9.0),
        ("90deg", math.pi / 2),
        ("-45 deg", -math.pi / 4),
        ("1e-6", 1e-6),
        ("+2", 2.0),
        ("--1", 1.0),
        ("1_000", 1000.0),
        ("pi/4 deg", math.pi / 4 * math.pi / 180),
    ],
)
def test_accepted_expressions_have_their_value(text, value):
    assert evaluate(text) == pytest.approx(value, rel=1e-15)


@pytest.mark.parametrize(
    ("text", "reason", "offset"),
    [
        ("2 ** 3", "the operator '**' is not allowed", 2),
        ("2 ** 100000", "the operator '**' is not allowed", 2),
        ("sqrt(2)", "function calls are not allowed", 0),
        ("().__class__", "attribute access is not allowed", 0),
        ("math.pi", "attribute access is not allowed", 0),
        ("e", "the name 'e' is not allowed (only 'pi')", 0),
        ("1 + x", "the name 'x' is not allowed (only 'pi')", 4),
        ("pi / (1 - 1)", "division by zero", 3),
        ("7 // 2", "the operator '//' is not allowed", 2),
        ("'a'", "a string is not a number", 0),
        ("1j", "a complex number is not a number", 0),
        ("True", "'True' is not a number", 0),
        ("[1]", "a list is not allowed", 0),
        ("1 < 2", "a comparison is not allowed", 0),
        ("1e400", "the value is not finite", 0),
        ("", "empty expression", 0),
        ("deg", "'deg' needs a number before it", 0),
        ("__import__('os').system('ls')", "function calls are not allowed", 0),
    ],
)
def test_refused_expressions_say_why_and_where(text, reason, offset):
    with pytest.raises(ExpressionError) as caught:
        evaluate(text)
    assert caught.value.reason == reason
    assert caught.value.offset == offset


def test_syntax_errors_are_expression_errors():
    with pytest.raises(ExpressionError) as caught:
        evaluate("1.55 +")
    assert caught.value.reason == "not a number or arithmetic expression"


def test_long_and_deeply_nested_texts_are_refused():
    with pytest.raises(ExpressionError):
        evaluate("(" * 300 + "1" + ")" * 300)
    with pytest.raises(ExpressionError):
        evaluate("1+" * 200 + "1")
