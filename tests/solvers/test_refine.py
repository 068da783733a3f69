"""Adaptive refinement (``split: auto``): where it splits, when it stops, what it reports."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rodplan.compiler.compile import compile_scenario, patches_of
from rodplan.compiler.hull import Patches
from rodplan.pipeline import plan
from rodplan.solvers import refine
from rodplan.solvers.backends import SolveOptions
from rodplan.solvers.certificate import certify
from rodplan.solvers.refine import patch_scores, refine_patches, solve_refined


def test_only_the_highest_scoring_patches_are_halved():
    patches = Patches.grid(3, 2)
    scores = np.array([0.0, 1.0, 0.2, 0.9, 0.3, 0.5])
    refined = refine_patches(patches, scores)
    # 0.25 of the best (1.0) admits 1.0, 0.9, 0.3 and 0.5; at most four are split
    assert len(refined) == 6 + 3 * 4
    area = sum((s1 - s0) * (t1 - t0) for s0, s1, t0, t1 in refined.rectangles)
    assert area == pytest.approx(1.0)
    assert patches.rectangles[0] in refined.rectangles  # score 0: kept whole
    assert patches.rectangles[1] not in refined.rectangles
    assert refine_patches(patches, np.zeros(6)) is None


def test_at_most_four_patches_are_split_in_one_round():
    refined = refine_patches(Patches.grid(3, 3), np.ones(9))
    assert len(refined) == 9 + 4 * 3


def test_scores_follow_the_rows_of_each_patch(load_case):
    scenario = load_case("paper_case1_ellipse", degree=(4, 4), split=(2, 1))
    nlp = compile_scenario(scenario)
    block = next(b for b in nlp.blocks if b.origin.label.startswith("speed"))
    assert set(block.patches.tolist()) == {0, 1}
    # patch 1 lies in s in [0.5, 1]
    assert np.all(block.points[block.patches == 1, 0] >= 0.5)
    edges = [b for b in nlp.blocks if b.origin.key.startswith("formations")]
    assert all(np.all(b.patches == -1) for b in edges)
    g = np.zeros(nlp.constraints)
    lam = np.zeros(nlp.constraints)
    lam[block.start + int(np.flatnonzero(block.patches == 1)[0])] = 2.0

    class Raw:
        lam_g = lam

    scores = patch_scores(nlp, Raw(), np.clip(g, nlp.lbg, nlp.ubg))
    assert scores.tolist() == [0.0, 2.0]


def test_split_auto_starts_from_the_pieces_the_fixed_edges_need(load_case):
    assert len(patches_of(load_case("paper_case2_helix_deg12", split="auto"))) == 3
    assert patches_of(load_case("paper_case1_ellipse")).is_whole
    assert len(patches_of(load_case("paper_case1_ellipse", split=(2, 3)))) == 6


def test_a_fixed_split_is_one_round(load_case):
    result = solve_refined(load_case("paper_case1_ellipse", degree=(4, 4), split=(1, 1)),
                           SolveOptions())
    assert len(result.rounds) == 1
    assert result.to_dict()["split"] == "fixed"


def test_a_baton_turn_is_refined_until_it_solves_and_is_certified(load_case):
    """One bilinear direction field cannot follow r_s turning 180 degrees in t."""
    scenario = load_case("baton_turn")
    assert scenario.discretization.adaptive
    planned = plan(scenario)
    refinement = planned.document["refinement"]
    assert planned.solution.status == "solved"
    assert planned.certificate.passed
    assert refinement["split"] == "auto"
    assert len(refinement["rounds"]) >= 2
    assert refinement["rounds"][0]["status"] != "solved"
    assert refinement["rounds"][-1]["status"] == "solved"
    assert len(refinement["patches"]) == refinement["rounds"][-1]["patches"] > 1
    # the rounds' iterations add up to what the solution reports
    assert planned.solution.iterations == sum(r["iterations"] for r in refinement["rounds"])


def test_the_cap_of_a_round_never_is_the_reported_status(load_case, monkeypatch):
    """A horizon too short for the speed bound: refinement cannot help, IPOPT says so."""
    monkeypatch.setattr(refine, "ROUND_ITERATIONS", 20)
    monkeypatch.setattr(refine, "TIME_BUDGET", (0.0, 0.0))  # no refining round: continue
    scenario = load_case("paper_case1_ellipse", degree=(4, 4))
    short = scenario.model_copy(update={"time": scenario.time.model_copy(
        update={"horizon": 1.1})})
    result = solve_refined(short, SolveOptions())
    assert result.raw.status == "infeasible"
    # the first round stopped at the cap; the same problem was continued from its iterate
    assert [r.patches for r in result.rounds] == [1, 1]
    assert result.rounds[0].iterations == 20
    assert result.rounds[1].status == "infeasible"


def test_max_time_bounds_every_round_together(load_case):
    result = solve_refined(load_case("baton_turn"), SolveOptions(max_time=0.5))
    spent = sum(r.build_seconds + r.setup_seconds + r.solve_seconds for r in result.rounds)
    assert result.raw.status != "solved"
    assert spent < 0.5 + 1.5  # the last round's setup and the solver's own check overrun


@pytest.mark.parametrize("name", ["arc_past_ball", "gate_between_boxes", "tight_curl",
                                  "strain_no_lower_limit"])
def test_brittle_scenarios_solve_by_default_and_are_certified(load_case, name):
    scenario = load_case(name)
    planned = plan(scenario)
    assert planned.solution.status == "solved", planned.solution.diagnosis
    assert certify(planned.solution, scenario).passed


def test_an_interrupted_round_ends_the_refinement(load_case, monkeypatch):
    """Ctrl-C reaches IPOPT as User_Requested_Stop: no further round is started."""
    real = refine.solve
    calls = []

    def interrupted(nlp, name, options):
        calls.append(nlp)
        raw = real(nlp, name, options)
        return dataclasses.replace(raw, status="not_converged",
                                   return_status="User_Requested_Stop")

    monkeypatch.setattr(refine, "solve", interrupted)
    result = solve_refined(load_case("paper_case1_ellipse", degree=(4, 4)), SolveOptions())
    assert len(calls) == 1
    assert len(result.rounds) == 1
