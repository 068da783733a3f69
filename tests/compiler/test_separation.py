"""The chords of ``formation.separation``: the right surfaces, and which of them get rows."""

from __future__ import annotations

import numpy as np
import pytest

from rodplan.compiler import bernstein as bz
from rodplan.compiler.compile import compile_scenario
from rodplan.compiler.terms.separation import MAX_CHORDS, chord_gaps, chord_operator, chord_surface


@pytest.mark.parametrize(("m", "agents", "gap"), [(4, 10, 1), (6, 10, 2), (6, 3, 1), (8, 50, 3),
                                                (6, 3, 2), (4, 2, 1)])
def test_the_chord_is_the_difference_of_the_two_agents_positions(m, agents, gap):
    rng = np.random.default_rng(16)
    r = rng.normal(size=(m + 1, 5, 3))
    chord = chord_surface(r, chord_operator(m, agents, gap))
    sigma, t = np.linspace(0, 1, 7), np.linspace(0, 1, 5)
    fraction = gap / (agents - 1)
    start = sigma * (1 - fraction)
    expected = bz.evaluate_surface(r, start + fraction, t) - bz.evaluate_surface(r, start, t)
    assert np.allclose(bz.evaluate_surface(chord, sigma, t), expected, atol=1e-12)


def test_the_chords_given_rows_first_are_those_a_straight_rod_does_not_separate():
    scales = np.full(3, 0.025)
    # delta = 0.24 / 9 = 0.0267: nu_min delta = 0.0187 < 0.025 <= 2 nu_min delta
    assert chord_gaps(10, 0.7, 0.24, scales) == [1]
    assert chord_gaps(10, 0.3, 0.24, scales) == [1, 2, 3]  # 3 * 0.3 * 0.0267 = 0.024 < 0.025
    assert chord_gaps(10, 0.0, 0.24, scales) == [1]  # no lower strain bound: neighbours only
    assert chord_gaps(10, 0.01, 0.24, scales) == list(range(1, MAX_CHORDS + 1))
    assert chord_gaps(2, 0.01, 0.24, scales) == [1]
    # every pair: every gap up to MAX_CHORDS, whatever the strain bound
    assert chord_gaps(10, 0.7, 0.24, scales, "every") == list(range(1, MAX_CHORDS + 1))
    assert chord_gaps(3, 0.7, 0.24, scales, "every") == [1, 2]


def test_a_separation_adds_its_rows_and_nothing_grows_with_the_agents(load_case):
    sizes = {}
    for agents in (10, 1000):
        scenario = load_case("paper_case1_ellipse", degree=(4, 4))
        data = scenario.model_dump(mode="json")
        from rodplan.dsl.loader import validate_data

        data["formation"].update(agents=agents, separation=0.0001)
        nlp = compile_scenario(validate_data(data, scenario.source))
        sizes[agents] = (nlp.variables, nlp.constraints)
        assert nlp.rows_by_key()["formation.separation"] > 0
        assert "directions[formation.separation][1]" in nlp.layout
    assert sizes[10] == sizes[1000]
