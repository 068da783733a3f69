"""Warm starts: a scenario started from an earlier solution file, resampled across degrees."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.compile import compile_scenario, warm_start
from rodplan.dsl import load_scenario
from rodplan.solvers.backends import SolveOptions, solve
from rodplan.solvers.solution import invert
from rodplan.solvers.solution_file import solution_document, write_solution

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def solved_file(load_case, folder: Path, **discretization) -> tuple[Path, object]:
    scenario = load_case("paper_case1_ellipse", **discretization)
    nlp = compile_scenario(scenario)
    solution = invert(nlp, solve(nlp, "ipopt", SolveOptions()))
    path = folder / "solution.json"
    write_solution(path, solution_document(solution, scenario, "paper_case1_ellipse.yaml", []))
    return path, solution


def warm_scenario(folder: Path, degree: tuple[int, int]):
    """The shipped Case 1, in ``folder``, starting from ``solution.json`` beside it."""
    text = (SCENARIOS / "paper_case1_ellipse.yaml").read_text()
    text = text.replace("degree: [6, 6]", f"degree: [{degree[0]}, {degree[1]}]\n"
                        "solver:\n  initial_guess: solution.json")
    path = folder / "warm.yaml"
    path.write_text(text)
    return load_scenario(path)


def test_a_warm_start_at_the_same_degree_starts_at_the_solution(load_case, tmp_path):
    _, first = solved_file(load_case, tmp_path, degree=(4, 4))
    scenario = warm_scenario(tmp_path, (4, 4))
    nlp = compile_scenario(scenario)
    start = nlp.layout.unpack(nlp.x0)
    assert np.allclose(start["r"], first.fields["r"], atol=1e-9)
    assert np.isclose(start["horizon"][0], first.horizon)
    warm = solve(nlp, "ipopt", SolveOptions())
    assert warm.status == "solved"
    # the solution file holds the fields, not the direction fields of the certified rows,
    # which are guessed again from r: the re-solve agrees to IPOPT's tolerance (tol 1e-6
    # on the scaled optimality error, not on the cost; 1.2e-5 apart, relative, when the
    # direction fields were first fitted to the guess)
    assert np.isclose(warm.objective, first.objective, rtol=5e-5)


def test_a_warm_start_across_degrees_is_resampled(load_case, tmp_path):
    path, first = solved_file(load_case, tmp_path, degree=(4, 4))
    resampled = warm_start(path, (6, 6))
    assert resampled["r"].shape == (7, 7, 3)
    # a degree-4 surface is exactly representable at degree 6: the resampling is exact
    grid = np.linspace(0, 1, 9)
    assert np.allclose(bz.evaluate_surface(resampled["r"], grid, grid),
                       bz.evaluate_surface(first.fields["r"], grid, grid), atol=1e-9)
    # the start is the resampled surface, but where the formations pin the control points
    # (the edges, projected at degree 6, and the columns beside them, at rest)
    nlp = compile_scenario(warm_scenario(tmp_path, (6, 6)))
    start = nlp.layout.unpack(nlp.x0)
    assert np.allclose(start["r"][:, 2:-2], resampled["r"][:, 2:-2], atol=1e-12)
    assert solve(nlp, "ipopt", SolveOptions()).status == "solved"
