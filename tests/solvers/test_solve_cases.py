"""The paper's two cases solved for real, and the motion checked on a dense grid.

The certified formulation must hold every bound for the motion itself (r and
theta and their derivatives, not the auxiliary fields) at every grid point.
"""

from __future__ import annotations

import numpy as np
import pytest

from rodplan.compiler import bernstein as bz
from rodplan.compiler.compile import compile_scenario
from rodplan.compiler.formations import edge_target
from rodplan.dsl import geometry
from rodplan.solvers.backends import SolveOptions, solve
from rodplan.solvers.certificate import certify, judge
from rodplan.solvers.margins import motion_margins
from rodplan.solvers.solution import invert
from rodplan.solvers.solution_file import solution_document, write_solution


def solved(scenario):
    nlp = compile_scenario(scenario)
    raw = solve(nlp, "ipopt", SolveOptions(max_time=300))
    return scenario, nlp, invert(nlp, raw)


def assert_certified_motion(scenario, solution):
    for margin in motion_margins(solution, scenario):
        if margin.key.startswith("obstacles"):
            assert margin.margin >= -1e-9, margin
        else:
            assert margin.margin >= -1e-6, margin
    certificate = certify(solution, scenario)
    assert certificate.passed, certificate.failures


def assert_formations_met(scenario, solution):
    s = np.linspace(0.0, solution.length, 201)
    start = solution.sample("r", s, [0.0])[:, 0]
    true_start = geometry.formation_points(scenario.formations.initial, s, solution.length)
    assert np.abs(start - true_start).max() <= 1e-9
    final = edge_target(scenario.formations.final, "formations.final", -1, solution.length,
                        solution.degree[0])
    end = solution.sample("r", s, [solution.horizon])[:, 0]
    true_end = geometry.formation_points(scenario.formations.final, s, solution.length)
    assert np.linalg.norm(end - true_end, axis=1).max() <= final.error + 1e-9
    assert np.abs(bz.evaluate_curve(final.position, s / solution.length) - end).max() <= 1e-8


@pytest.mark.parametrize("degree", [(4, 4), (6, 6)])
def test_case1_certified_holds_every_bound_for_the_motion(degree, load_case):
    scenario, _, solution = solved(load_case("paper_case1_ellipse", degree=degree))
    assert solution.status == "solved", solution.return_status
    assert_certified_motion(scenario, solution)
    assert_formations_met(scenario, solution)
    assert 0.9 < solution.horizon < 2.0


@pytest.mark.slow
def test_case1_certified_at_degree_8(load_case):
    scenario, _, solution = solved(load_case("paper_case1_ellipse", degree=(8, 8)))
    assert solution.status == "solved"
    assert_certified_motion(scenario, solution)
    assert_formations_met(scenario, solution)


def test_case1_paper_formulation_solves_and_its_motion_is_measured(load_case):
    paper = load_case("paper_case1_ellipse", degree=(4, 4), formulation="paper")
    scenario, _, solution = solved(paper)
    assert solution.status == "solved"
    speed = next(m for m in motion_margins(solution, scenario) if m.key == "bounds.speed")
    # the paper bounds v, not r_t: the motion's speed is whatever the collocation gives
    assert speed.value > 0.0
    # and the certificate says so: the auxiliary v holds its bound, the motion may not
    certificate = certify(solution, scenario)
    v = next(e for e in certificate.entries if e.quantity.startswith("norm(v)"))
    assert v.upper <= scenario.bounds.speed * (1 + 1e-6)
    motion = next(e for e in certificate.entries if e.quantity.startswith("norm(r_t)"))
    # the dense sample is a value the motion attains: at most the certified upper end,
    # and the certified interval is at most tol (1e-6) of the bound wide
    assert speed.value <= motion.upper + 1e-12
    assert motion.upper - motion.lower <= 1e-6 * motion.bound
    assert motion.lower > motion.bound
    assert judge(solution, certificate, scenario).status == (
        "solved" if certificate.passed else "failed")


def test_case2_at_the_papers_degree_is_infeasible_and_the_diagnosis_says_why(load_case):
    """The degree-6 projection of the 2.7-turn helix has a strain of 3.75 > nu_max itself."""
    _, _, solution = solved(load_case("paper_case2_helix"))
    assert solution.status == "infeasible"
    # the formations fix their edges (bounds, not rows): what breaks is the strain there
    violated = [item for item in solution.diagnosis if not item.tight]
    assert "bounds.strain" in {item.key for item in violated}
    assert all(item.s is not None for item in violated)
    assert all(item.violation > 1e-6 for item in violated)  # no solver noise
    tight = [item for item in solution.diagnosis if item.tight]
    assert all(item.multiplier > 1e-6 and item.advice for item in tight)


@pytest.mark.slow
@pytest.mark.parametrize(("elevate", "split"), [((1, 1), (1, 1)), ((0, 0), (2, 1)),
                                                ((0, 0), (2, 2)), ((2, 2), (1, 1))])
def test_case1_every_refinement_solves_no_dearer_than_unrefined(elevate, split, load_case):
    """Elevation and splitting tighten the hull around the true surface: every point the
    unrefined rows accept, the refined rows accept too, so the optimum can only improve."""
    _, _, plain = solved(load_case("paper_case1_ellipse"))
    scenario, _, refined = solved(load_case("paper_case1_ellipse", elevate=elevate, split=split))
    assert refined.status == "solved"
    assert refined.objective <= plain.objective + 1e-6
    assert_certified_motion(scenario, refined)


def test_case2_with_the_10x_helix_solves_and_holds_every_bound(load_case):
    scenario, _, solution = solved(load_case("paper_case2_helix_10x"))
    assert solution.status == "solved", solution.return_status
    assert_certified_motion(scenario, solution)
    assert_formations_met(scenario, solution)


@pytest.mark.slow
@pytest.mark.parametrize("degree", [(4, 4)])
def test_case2_10x_at_other_degrees(degree, load_case):
    scenario, _, solution = solved(load_case("paper_case2_helix_10x", degree=degree))
    assert solution.status == "solved", solution.return_status
    assert_certified_motion(scenario, solution)


@pytest.mark.slow
def test_case2_10x_at_degree_8_from_a_warm_start_at_degree_6(load_case, tmp_path):
    """A cold start at (8, 8) runs out of iterations; the (6, 6) solution, resampled, solves."""
    scenario, _, coarse = solved(load_case("paper_case2_helix_10x", degree=(6, 6)))
    assert coarse.status == "solved"
    path = write_solution(tmp_path / "solution.json", solution_document(coarse, scenario, None))
    fine = load_case("paper_case2_helix_10x", degree=(8, 8))
    # built in Python, without the source file: a warm start from anywhere (a scenario
    # loaded from a file may only name one inside its own folder, dsl.initial_guess)
    fine = type(fine).model_validate(fine.model_dump(mode="json"))
    fine = fine.model_copy(update={"solver": fine.solver.model_copy(
        update={"initial_guess": str(path)})})
    _, _, solution = solved(fine)
    assert solution.status == "solved", solution.return_status
    assert solution.iterations < 200
    assert_certified_motion(fine, solution)
    assert_formations_met(fine, solution)


@pytest.mark.slow
def test_the_infeasible_detour_is_reported_with_the_constraints_that_clash(load_case):
    """6 s at 0.35 m/s is not enough to go round the sphere (check passes: 2 m / 0.35 < 6).

    The clash is between reaching the final formation in time, the speed bound and the
    sphere: the diagnosis names one of the three, never an unrelated bound.
    """
    _, _, solution = solved(load_case("infeasible_detour"))
    assert solution.status in ("infeasible", "not_converged")
    assert solution.diagnosis[0].key in ("formations.final", "bounds.speed", "obstacles[0]")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bezier_fixed_horizon", "obstacle_course", "points_convoy",
                                  "paper_case2_helix_deg12"])
def test_the_other_shipped_scenarios_solve_and_hold_their_bounds(name, load_case):
    scenario, _, solution = solved(load_case(name))
    assert solution.status == "solved", solution.return_status
    assert_certified_motion(scenario, solution)


def test_the_papers_static_initial_guess_also_converges(load_case):
    scenario = load_case("paper_case1_ellipse", degree=(4, 4))
    static = scenario.model_copy(update={"solver": scenario.solver.model_copy(
        update={"initial_guess": "static"})})
    _, nlp, solution = solved(static)
    assert solution.status == "solved"
    # the static start is the initial line held still: far from the target
    start = nlp.layout.unpack(nlp.x0)["r"]
    assert np.allclose(start[:, 1:-1], start[:, :1])  # (the final edge is pinned to its target)
    _, _, interpolated = solved(scenario)
    assert np.isclose(solution.objective, interpolated.objective, rtol=1e-4)


def test_a_soft_final_formation_is_approached_not_imposed(load_case):
    scenario = load_case("paper_case1_ellipse", degree=(4, 4))
    final = scenario.formations.final.model_copy(update={"fit": "soft", "weight": 1000.0})
    soft = scenario.model_copy(update={"formations": scenario.formations.model_copy(
        update={"final": final})})
    _, nlp, solution = solved(soft)
    assert solution.status == "solved"
    assert "formations.final" not in nlp.rows_by_key()
    target = edge_target(final, "formations.final", -1, solution.length, 4).position
    gap = np.abs(solution.fields["r"][:, -1] - target).max()
    assert 0.0 < gap < 0.05
    assert_certified_motion(soft, solution)
