"""A plan with ``formation.separation`` keeps its agents apart; one without it does not."""

from __future__ import annotations

import numpy as np
import pytest

import rodplan
from rodplan.dsl.loader import validate_data

SEPARATION = 0.025
"""More than the closest pair of Case 1's unconstrained plan (2.24 cm)."""


def separated(load_case, separation):
    base = load_case("paper_case1_ellipse")
    data = base.model_dump(mode="json")
    data["formation"]["separation"] = separation
    return validate_data(data, base.source)


def closest_pair(solution, agents: int) -> float:
    """The closest two agents on a dense grid of t (a check, not the certificate)."""
    times = np.linspace(0.0, solution.horizon, 801)
    positions = solution.agents(agents, times)["position"]  # (N, T, 3)
    first, second = np.triu_indices(agents, 1)
    return float(np.linalg.norm(positions[first] - positions[second], axis=-1).min())


def test_a_separated_plan_certifies_every_pair_and_the_plain_one_falls_short(load_case):
    plain = rodplan.plan(load_case("paper_case1_ellipse"))
    assert plain.solution.status == "solved"
    assert closest_pair(plain.solution, 10) < SEPARATION

    scenario = separated(load_case, SEPARATION)
    planned = rodplan.plan(scenario)
    assert planned.solution.status == "solved", planned.solution.diagnosis
    assert closest_pair(planned.solution, 10) >= SEPARATION * (1 - 1e-6)
    entries = {entry.quantity: entry for entry in planned.certificate.entries
               if entry.key == "formation.separation"}
    pairs = entries["separation of any two agents (m)"]
    assert pairs.passed is True
    assert pairs.lower >= SEPARATION * (1 - 1e-6)
    assert entries["separation of neighbours along the whole rod (m)"].lower >= \
        SEPARATION * (1 - 1e-6)
    # the unconstrained plan, judged against the separation, fails: by the pair, with its key
    verdict = rodplan.verify(plain.solution, scenario)
    assert not verdict.passed
    assert [entry.key for entry in verdict.failures] == ["formation.separation"]
    from rodplan.solvers.certificate import judge

    (finding,) = judge(plain.solution, verdict, scenario).diagnosis
    assert finding.key == "formation.separation"
    assert finding.violation == pytest.approx(SEPARATION - 0.02235, abs=1e-4)
    assert "a smaller formation.separation or fewer agents" in finding.advice


def test_an_ellipsoidal_separation_is_judged_in_its_own_metric(load_case):
    planned = rodplan.plan(separated(load_case, SEPARATION))
    roomy = separated(load_case, {"horizontal": SEPARATION, "vertical": 0.02})
    tight = separated(load_case, {"horizontal": 0.03, "vertical": 0.026})
    assert rodplan.verify(planned.solution, roomy).passed
    verdict = rodplan.verify(planned.solution, tight)
    (pairs,) = [entry for entry in verdict.entries
                if entry.quantity == "ellipsoidal separation of any two agents (1 = the "
                                     "separation)"]
    assert pairs.passed is False
    assert pairs.bound == 1.0


def test_the_isotropic_separation_shares_the_certificates_pair_search(case1_solved, load_case):
    """One search of every pair serves both entries, as tight as a search of its own."""
    from rodplan.solvers.certificate import separation_entries

    solution, _ = case1_solved
    scenario = separated(load_case, 0.02)
    shared = next(entry for entry in rodplan.verify(solution, scenario).entries
                  if entry.quantity == "separation of any two agents (m)")
    alone = separation_entries(solution, scenario, 1e-6)[1]
    assert alone.quantity == shared.quantity
    assert shared.lower <= alone.upper
    assert alone.lower <= shared.upper
    assert shared.upper - shared.lower <= 1e-6 * 0.02 + 1e-15
    assert shared.passed == alone.passed
