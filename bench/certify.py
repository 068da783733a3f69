"""Seconds to certify solutions: ``python bench/certify.py [--repeat N]``.

Solves the paper's Case 1 at degrees (6, 6) and (10, 10), then times
``solvers.certificate.certify`` to 1e-6 on each (with the scenario's 10
agents), and the all-pairs distance check alone for 10^3 agents (499 500
pairs, each an exact Bernstein curve in t).  Writes
``bench/results/certify.json``: median, min and max seconds, and for each
certificate the slowest entries.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import machine, timed, write_results

from rodplan.compiler.compile import compile_scenario
from rodplan.dsl import load_scenario
from rodplan.solvers import certificate as cert
from rodplan.solvers.backends import SolveOptions, solve
from rodplan.solvers.solution import invert

CASE1 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case1_ellipse.yaml"
TOL = 1e-6


def solved(degree: tuple[int, int]):
    scenario = load_scenario(CASE1)
    scenario = scenario.model_copy(update={
        "discretization": scenario.discretization.model_copy(update={"degree": degree})})
    nlp = compile_scenario(scenario)
    solution = invert(nlp, solve(nlp, "ipopt", SolveOptions(max_time=300)))
    return solution, scenario


def parts(solution, scenario) -> dict[str, float]:
    """Seconds of each family of entries, once."""
    out = {}
    for name, run in (
            ("bounds", lambda: cert.bound_entries(solution, scenario, TOL)),
            ("obstacles", lambda: cert.obstacle_entries(solution, scenario, TOL)),
            ("formations", lambda: cert.formation_entries(solution, scenario, TOL)),
            ("kinematics", lambda: cert.kinematic_entries(solution)),
            ("agents", lambda: cert.agent_entries(solution, scenario.formation.agents, TOL))):
        start = time.perf_counter()
        run()
        out[name] = time.perf_counter() - start
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print(machine())
    results = {}
    for degree in ((6, 6), (10, 10)):
        solution, scenario = solved(degree)
        certificate = cert.certify(solution, scenario, tol=TOL)
        seconds = timed(lambda s=solution, c=scenario: cert.certify(s, c, tol=TOL),
                        repeat=args.repeat)
        results[f"case1 {degree[0]}x{degree[1]}"] = {
            "status": solution.status, "passed": certificate.passed, "seconds": seconds,
            "parts": parts(solution, scenario)}
        print(f"case1 {degree}: certify {seconds['median']:.3f} s "
              f"(passed: {certificate.passed})", flush=True)
        if degree == (6, 6):
            pairs = timed(lambda s=solution: cert.agent_entries(s, 1000, TOL),
                          repeat=args.repeat)
            results["all pairs of 1000 agents, case1 6x6"] = {"pairs": 499_500,
                                                              "seconds": pairs}
            print(f"1000 agents, every pair: {pairs['median']:.3f} s", flush=True)
    path = write_results("certify", {"repeat": args.repeat, "tol": TOL, "cases": results})
    print(f"written to {path}")


if __name__ == "__main__":
    main()
