"""The continuum bound on every pair's separation: below the exact minimum of every pair
(checked against all pairs where that is feasible), tight, and proving nothing for a rod
that folds onto itself."""

from __future__ import annotations

import numpy as np
import pytest

import rodplan
from rodplan.dsl.loader import validate_data
from rodplan.solvers.separation_bound import chord_bound, continuum_separation


def all_pairs(solution, agents: int, scales: np.ndarray) -> float:
    """The smallest scaled distance of any two agents on a dense grid of t."""
    positions = solution.agents(agents, np.linspace(0.0, solution.horizon, 401))["position"]
    first, second = np.triu_indices(agents, 1)
    return float(np.linalg.norm((positions[first] - positions[second]) / scales,
                                axis=-1).min())


@pytest.mark.parametrize("agents", [8, 40, 150])
def test_the_bound_is_below_and_close_to_every_pairs_minimum(case1_solved, agents):
    solution, _ = case1_solved
    scales = np.array([0.4, 0.4, 0.3]) * solution.length / (agents - 1)
    lower, _chords, far = continuum_separation(solution.fields["r"], scales, agents, 1e-9)
    exact = all_pairs(solution, agents, scales)
    assert lower <= exact + 1e-9
    assert lower >= 0.99 * exact  # the neighbours are the closest pair, and tight
    assert far >= 1.0 or agents <= 5


def test_a_rod_folded_onto_itself_proves_nothing():
    """A closed loop: its two ends are one point, whatever the chords say."""
    angles = np.linspace(0.0, 2.0 * np.pi, 200)
    loop = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    from rodplan.compiler import bernstein as bz

    curve = bz.project_curve(np.linspace(0, 1, 200), loop, 12)
    curve[-1] = curve[0]  # closed
    r = np.repeat(curve[:, None, :], 3, axis=1) + np.array([0.0, 0.0, 1.0]) * \
        np.linspace(0, 1, 3)[None, :, None]
    scales = np.full(3, 0.005)  # the agents are 6.3 mm apart along the loop
    lower, chords, far = continuum_separation(r, scales, 1000, 1e-9)
    assert chords > 1.0  # the agents close along the rod are apart
    assert far < 1e-9
    assert lower < 1e-9


def test_a_chord_bound_is_the_chords_minimum(case1_solved):
    solution, _ = case1_solved
    low, high = chord_bound(solution.fields["r"], np.ones(3), 30, 2, 1e-9)
    s = np.linspace(0, 1 - 2 / 29, 301)
    from rodplan.compiler import bernstein as bz

    t = np.linspace(0, 1, 301)
    r = solution.fields["r"]
    chord = bz.evaluate_surface(r, s + 2 / 29, t) - bz.evaluate_surface(r, s, t)
    sampled = np.linalg.norm(chord, axis=-1).min()
    assert low <= sampled + 1e-12
    assert high >= low
    assert sampled - high < 1e-6


def test_the_certificate_judges_twenty_thousand_agents_by_the_bound(case1_solved, load_case):
    solution, _ = case1_solved
    base = load_case("paper_case1_ellipse", degree=(4, 4))
    data = base.model_dump(mode="json")
    data["formation"].update(agents=20_000, separation=1e-5)
    scenario = validate_data(data, base.source)
    entries = {e.quantity: e for e in rodplan.verify(solution, scenario).entries
               if e.key == "formation.separation"}
    pairs = entries["separation of any two agents (m)"]
    assert pairs.passed
    assert 1e-5 <= pairs.lower <= pairs.upper
    tight = validate_data({**data, "formation": {**data["formation"], "separation": 2e-5}},
                          base.source)
    (failed,) = [e for e in rodplan.verify(solution, tight).failures
                 if e.key == "formation.separation" and "any two" in e.quantity]
    assert failed.lower < 2e-5
