"""Seconds to sample N agents' trajectories: ``python bench/extract.py [--repeat N]``.

Case 1 at (6, 6) solved once (its solve timed in the same run, for the
fraction), then ``Solution.agents(N, 100 times)`` (positions, quaternions,
velocities, body rates) for N = 10^3 .. 10^6, in batches of at most 5 * 10^6
agent-samples, against the previous implementation side by side (quaternions
through rotation matrices, einsum in its default order; up to 10^5 agents).
Writes ``bench/results/extract.json``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import machine, timed, write_results

from compiler import bernstein as bz
from compiler import rotations
from compiler.compile import compile_scenario
from dsl import load_scenario
from solvers.backends import SolveOptions, solve
from solvers.solution import invert

CASE1 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case1_ellipse.yaml"
BATCH = 5_000_000
TIMES = 100


def previous(solution, agents: int, times: np.ndarray) -> None:
    """The implementation this benchmark replaced (for the side-by-side ratio)."""
    s = solution.agent_positions(agents)
    tau = times / solution.horizon
    weights_s = bz.basis(solution.degree[0], s / solution.length)

    def at(coefficients):
        n = coefficients.shape[1] - 1
        return np.einsum("ai,ijk,bj->abk", weights_s, coefficients, bz.basis(n, tau))

    theta = at(solution.fields["theta"])
    theta_t = at(bz.derivative_surface(solution.fields["theta"], 1)) / solution.horizon
    rate = rotations.rate_entries(theta[..., 0], theta[..., 1])
    np.stack(rotations.apply(rate, [theta_t[..., k] for k in range(3)]), axis=-1)
    at(solution.fields["r"])
    rotations.quaternion_from_matrix(rotations.rotation_matrix(theta))
    at(bz.derivative_surface(solution.fields["r"], 1))


def current(solution, agents: int, times: np.ndarray) -> None:
    solution.agents(agents, times)


def batched(function, solution, agents: int, times: np.ndarray) -> None:
    step = max(1, BATCH // agents)
    for start in range(0, times.size, step):
        function(solution, agents, times[start:start + step])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(machine())
    scenario = load_scenario(CASE1)
    nlp = compile_scenario(scenario)
    solve_seconds = timed(lambda: solve(nlp, "ipopt", SolveOptions()), repeat=args.repeat)
    solution = invert(nlp, solve(nlp, "ipopt", SolveOptions()))
    times = np.linspace(0.0, solution.horizon, TIMES)
    print(f"solve: {solve_seconds['median']:.3f} s", flush=True)
    cases = {}
    for agents in (1_000, 10_000, 100_000, 1_000_000):
        repeat = args.repeat if agents < 1_000_000 else 1
        now = timed(lambda n=agents: batched(current, solution, n, times), repeat=repeat)
        entry = {"agents": agents, "samples": agents * TIMES, "seconds": now,
                 "fraction_of_solve": now["median"] / solve_seconds["median"]}
        if agents <= 100_000:
            before = timed(lambda n=agents: batched(previous, solution, n, times),
                           repeat=repeat)
            entry["previous_seconds"] = before
            entry["speedup"] = before["median"] / now["median"]
        cases[str(agents)] = entry
        print(agents, {k: (v["median"] if isinstance(v, dict) else v) for k, v in entry.items()},
              flush=True)
    path = write_results("extract", {"repeat": args.repeat, "times": TIMES,
                                     "solve_seconds": solve_seconds, "cases": cases})
    print(f"written to {path}")


if __name__ == "__main__":
    main()
