"""``formation.separation``: its two forms, and what ``check`` refuses before any solve."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rodplan.dsl import ScenarioError, check, load_scenario
from rodplan.dsl.loader import validate_data

CASE1 = Path(__file__).resolve().parents[2] / "scenarios" / "paper_case1_ellipse.yaml"


def with_formation(**formation):
    base = load_scenario(CASE1)
    data = base.model_dump(mode="json")
    data["formation"].update(formation)
    return validate_data(data, base.source)


def errors(scenario) -> list[str]:
    return [d.render() for d in check(scenario) if d.is_error]


def test_a_distance_or_an_ellipsoid():
    assert np.array_equal(with_formation(separation=0.025).formation.separation_scales(),
                          [0.025] * 3)
    ellipsoid = with_formation(separation={"horizontal": 0.02, "vertical": "0.05"})
    assert np.array_equal(ellipsoid.formation.separation_scales(), [0.02, 0.02, 0.05])
    assert with_formation().formation.separation_scales() is None
    assert errors(with_formation(separation=0.025)) == []


@pytest.mark.parametrize(("value", "message"), [
    (-0.1, "formation.separation: too small"),
    ({"horizontal": 0.02}, "formation.separation.vertical: required key is missing"),
    ({"horizontal": 0.02, "vertical": 0.05, "depth": 1},
     "formation.separation.depth: unknown key (expected one of 'horizontal', 'vertical')"),
])
def test_a_malformed_separation_names_its_key(value, message):
    with pytest.raises(ScenarioError) as caught:
        with_formation(separation=value)
    assert message in str(caught.value)


def test_check_refuses_a_separation_the_strain_bound_makes_impossible():
    # neighbours are at most nu_max s_f / (N - 1) = 2.25 * 0.24 / 9 = 0.06 m apart
    found = errors(with_formation(separation=0.07))
    assert any("neighbouring agents are at most nu_max s_f / (agents - 1) = 0.06 m apart" in line
               for line in found)


def test_check_refuses_formations_whose_own_agents_are_too_close():
    found = errors(with_formation(separation=0.03))  # the targets space them 0.0267 m
    assert any("agents 5 and 6 of the initial formation are 0.02667 m apart" in line
               for line in found)
    assert any("of the final formation" in line for line in found)
    vertical = errors(with_formation(separation={"horizontal": 0.02, "vertical": 0.03}))
    assert any("of the initial formation" in line for line in vertical)  # a vertical line
    assert not any("of the final formation are" in line and "agents 0 and 1" in line
                   for line in errors(with_formation(separation={"horizontal": 0.02,
                                                                 "vertical": 0.025})))


def test_more_agents_than_are_compared_pair_by_pair_are_checked_near_along_the_rod():
    """Above 5000 agents ``check`` compares the pairs up to 4 places apart (the certificate
    proves the others by its continuum bound)."""
    assert errors(with_formation(agents=5001, separation=1e-6)) == []
    assert errors(with_formation(agents=20_000, separation=1e-6)) == []
    from rodplan.dsl.check import _closest_near_pair, _closest_pair

    rng = np.random.default_rng(7)
    points = np.cumsum(rng.normal(size=(40, 3)), axis=0)
    gap, i, j = _closest_near_pair(points, 4)
    assert j - i <= 4
    near = min(np.linalg.norm(points[a] - points[b]) for a in range(40)
               for b in range(a + 1, min(a + 5, 40)))
    assert gap == pytest.approx(near)
    assert _closest_pair(points)[0] <= gap


def test_the_closest_pair_is_found_in_blocks_as_all_at_once():
    from rodplan.dsl.check import PAIR_ROWS, _closest_pair

    rng = np.random.default_rng(3)
    points = rng.normal(size=(PAIR_ROWS * 2 + 7, 3))
    gap, i, j = _closest_pair(points)
    first, second = np.triu_indices(len(points), 1)
    everything = np.linalg.norm(points[first] - points[second], axis=1)
    k = int(np.argmin(everything))
    assert (gap, i, j) == (pytest.approx(everything[k]), int(first[k]), int(second[k]))
