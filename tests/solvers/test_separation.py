"""A plan with ``formation.separation`` keeps its agents apart; one without it does not."""

from __future__ import annotations

import json

import numpy as np
import pytest

import rodplan
from rodplan.dsl.loader import loads_scenario, validate_data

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


HAIRPIN = {
    "name": "hairpin",
    "description": "A line folds in half, its leaders ending 12 cm apart",
    "formation": {"agents": 3},
    "formations": {
        "initial": {"line": {"start": [0, 0, 1], "end": [1.2, 0, 1]}},
        "final": {"bezier": [[1.6, -0.06, 1], [0.7, -0.45, 1], [0.7, 0.45, 1], [1.6, 0.06, 1]],
                  "at_rest": True},
    },
    "bounds": {"strain": [0.7, 2.25], "bending": 10, "speed": 1, "angular_rate": 3},
    "time": {"horizon": "free", "bounds": [0.5, 60]},
    "discretization": {"degree": [8, 6]},
    "cost": {"leader_tracking": 1, "time": 0.1},
}
"""A fold: on its way the plan without a separation brings the two leaders (the pair
the first solve's rows do not reach) closer than where they end."""


def from_data(data):
    return loads_scenario(json.dumps(data), "hairpin.yaml")  # JSON is YAML


def test_a_fold_that_brings_far_agents_together_is_solved_again_for_every_pair():
    plain = rodplan.plan(from_data(HAIRPIN))
    assert plain.solution.status == "solved"
    assert closest_pair(plain.solution, 3) < 0.095

    data = {**HAIRPIN, "formation": {"agents": 3, "separation": 0.095}}
    planned = rodplan.plan(from_data(data))
    solution = planned.solution
    assert solution.status == "solved", solution.diagnosis
    assert planned.certificate.passed
    assert solution.refinement["pairs"] == "every"
    # the rounds of the first solve (solved, then failed by its certificate) come first
    assert solution.refinement["rounds"][0]["status"] == "solved"
    assert len(solution.refinement["rounds"]) >= 2
    assert solution.iterations == sum(r["iterations"] for r in solution.refinement["rounds"])
    assert closest_pair(solution, 3) >= 0.095 * (1 - 1e-6)
    assert planned.document["refinement"]["pairs"] == "every"


@pytest.mark.slow
@pytest.mark.parametrize(("name", "separation"), [("paper_case1_ellipse", 0.025),
                                                  ("tight_curl", 0.1)])
def test_rows_for_every_pair_solve_and_certify(load_case, name, separation):
    """The far pairs' rows (reach and segment planes) on Case 1 and on a 300-degree curl."""
    from rodplan.compiler.terms import far_pairs
    from rodplan.solvers.backends import SolveOptions
    from rodplan.solvers.certificate import certify
    from rodplan.solvers.refine import solve_refined
    from rodplan.solvers.solution import invert

    base = load_case(name)
    data = base.model_dump(mode="json")
    data["formation"]["separation"] = separation
    scenario = validate_data(data, base.source)
    refined = solve_refined(scenario, SolveOptions(max_iter=3000, tol=scenario.solver.tol),
                            pairs="every")
    assert far_pairs.PLANE_BLOCK in refined.nlp.layout
    solution = invert(refined.nlp, refined.raw, refined.build_seconds, scenario.solver.tol)
    assert solution.status == "solved"
    assert certify(solution, scenario).passed
    assert closest_pair(solution, scenario.formation.agents) >= separation * (1 - 1e-6)
