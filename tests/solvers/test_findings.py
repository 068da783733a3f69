"""The diagnosis item: one frozen type, written and read back the same."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rodplan.solvers.findings import MAX_TEXT, Finding

texts = st.text(min_size=1, max_size=40)
numbers = st.none() | st.floats(allow_nan=False, allow_infinity=False)


@given(key=texts, constraint=texts, position=st.none() | texts, violation=numbers, s=numbers,
       t=numbers, advice=st.just("") | texts, tight=st.booleans(), multiplier=numbers)
def test_a_finding_survives_its_json_object(key, constraint, position, violation, s, t, advice,
                                            tight, multiplier):
    finding = Finding(key, constraint, position, violation, s, t, advice, tight,
                      multiplier if tight else None)
    assert Finding.from_dict(finding.to_dict()) == finding


def test_the_object_holds_only_what_says_something():
    assert Finding("bounds.speed", "speed").to_dict() == {
        "key": "bounds.speed", "constraint": "speed", "position": None, "violation": None,
        "s": None, "t": None}
    tight = Finding("obstacles[0]", "clearance", tight=True, multiplier=2.0, advice="move it")
    assert tight.to_dict()["tight"] is True
    assert tight.to_dict()["multiplier"] == 2.0
    assert tight.to_dict()["advice"] == "move it"


@pytest.mark.parametrize(("data", "message"), [
    ("bounds.speed", "expected an object"),
    ({"constraint": "x"}, "key: expected a text"),
    ({"key": "", "constraint": "x"}, "key: expected a text"),
    ({"key": "k", "constraint": "x" * (MAX_TEXT + 1)}, "constraint: expected a text"),
    ({"key": "k", "constraint": "x", "s": math.inf}, "s: expected a finite number"),
    ({"key": "k", "constraint": "x", "t": True}, "t: expected a finite number"),
    ({"key": "k", "constraint": "x", "position": 3}, "position: expected a text"),
    ({"key": "k", "constraint": "x", "tight": 1}, "tight: expected true or false"),
])
def test_a_malformed_object_is_refused_naming_its_field(data, message):
    with pytest.raises(ValueError, match=message):
        Finding.from_dict(data)


def test_the_diagnosis_leaves_out_what_the_solvers_tolerance_accepts(load_case):
    """``invert(..., tol)``: violations below ``solver.tol`` are the solver's noise."""
    import numpy as np

    from rodplan.compiler.compile import compile_scenario
    from rodplan.solvers.backends import RawResult
    from rodplan.solvers.solution import invert

    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4)))
    g = nlp.g_at(nlp.x0)
    worst = float(np.max(np.maximum(nlp.lbg - g, g - nlp.ubg)))
    assert worst > 0  # the straight start violates something
    raw = RawResult(x=nlp.x0, lam_g=np.zeros(nlp.constraints), lam_x=np.zeros(nlp.variables),
                    objective=0.0, status="not_converged", return_status="x", iterations=0,
                    solve_seconds=0.0, backend="ipopt")
    assert any(item.violation == pytest.approx(worst) for item in invert(nlp, raw).diagnosis)
    assert invert(nlp, raw, tol=2 * worst).diagnosis == ()
