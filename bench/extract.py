"""Seconds to sample N agents' trajectories: ``python bench/extract.py [--repeat N]``.

Case 1 at (6, 6) solved once (its solve timed in the same run, for the
fraction), then N agents at 100 times (positions, quaternions, velocities,
body rates) for N = 10^3 .. 10^6, six ways side by side:

- ``streamed``: the current ``Solution.agents`` on batches of agents written
  into one set of buffers (``harness.stream_agents``, 10^6 agent-samples a
  batch), as a tool writing a large formation to disk would;
- ``one_shot``: one call for all N (up to 10^5: it allocates the whole result,
  1.3 GB at 10^5);
- ``positions``: positions only, ``Solution.sample("r", s, times)`` on the
  same batches of agents (no trigonometry, 3 numbers a sample, not 13);
- ``floor``: only writing the 13 numbers of every sample into the same
  buffers (``fill``), no arithmetic: what any float64 implementation that
  hands out every pose pays at least;
- ``previous``: the implementation this one replaced (whole-grid einsum in the
  optimal order, quaternions in closed form, numpy's ``cos`` and ``sin``),
  on batches of times of at most 5 x 10^6 agent-samples, as it was measured;
- ``first``: the first implementation (einsum in the default order,
  quaternions through rotation matrices), up to 10^4.

Writes ``bench/results/extract.json``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import STREAM_SAMPLES, machine, stream_agents, stream_positions, timed, write_results

from rodplan.compiler import bernstein as bz
from rodplan.compiler import rotations
from rodplan.compiler.compile import compile_scenario
from rodplan.dsl import geometry, load_scenario
from rodplan.solvers.backends import SolveOptions, solve
from rodplan.solvers.sampling import SAMPLE_WIDTHS
from rodplan.solvers.solution import invert

CASE1 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case1_ellipse.yaml"
BATCH = 5_000_000
TIMES = 100
AGENTS = (1_000, 10_000, 100_000, 1_000_000)
LIMITS = {"streamed": 1_000_000, "one_shot": 100_000, "positions": 1_000_000,
          "floor": 1_000_000,
          "previous": 1_000_000, "first": 10_000}


@contextmanager
def libm_trigonometry() -> Iterator[None]:
    """``compiler.rotations`` with numpy's ``cos`` and ``sin``, as before ``cos_sin``."""
    fast = rotations.cos_sin
    rotations.cos_sin = lambda angle: (np.cos(angle), np.sin(angle))
    try:
        yield
    finally:
        rotations.cos_sin = fast


def grid(solution, agents: int, times: np.ndarray, optimize: bool):
    s = solution.agent_positions(agents)
    weights_s = bz.basis(solution.degree[0], s / solution.length)
    tau = times / solution.horizon

    def at(coefficients):
        n = coefficients.shape[1] - 1
        return np.einsum("ai,ijk,bj->abk", weights_s, coefficients, bz.basis(n, tau),
                         optimize=optimize)

    theta = at(solution.fields["theta"])
    theta_t = at(bz.derivative_surface(solution.fields["theta"], 1)) / solution.horizon
    rate = rotations.rate_entries(theta[..., 0], theta[..., 1])
    body_rate = np.stack(rotations.apply(rate, [theta_t[..., k] for k in range(3)]), axis=-1)
    position = at(solution.fields["r"])
    velocity = at(bz.derivative_surface(solution.fields["r"], 1)) / solution.horizon
    return theta, position, velocity, body_rate


def previous(solution, agents: int, times: np.ndarray) -> dict[str, np.ndarray]:
    with libm_trigonometry():
        theta, position, velocity, body_rate = grid(solution, agents, times, optimize=True)
        return {"position": position, "quaternion": rotations.quaternion_from_euler(theta),
                "velocity": velocity, "body_rate": body_rate}


def first(solution, agents: int, times: np.ndarray) -> dict[str, np.ndarray]:
    with libm_trigonometry():
        theta, position, velocity, body_rate = grid(solution, agents, times, optimize=False)
        quaternion = rotations.quaternion_from_matrix(geometry.euler_to_matrix(theta))
        return {"position": position, "quaternion": quaternion, "velocity": velocity,
                "body_rate": body_rate}


def floor(agents: int, times: np.ndarray) -> None:
    batch = max(1, min(agents, STREAM_SAMPLES // times.size))
    buffers = [np.empty((batch, times.size, width)) for width in SAMPLE_WIDTHS.values()]
    for start in range(0, agents, batch):
        for buffer in buffers:
            buffer[:min(batch, agents - start)].fill(1.0)


def batched_times(function, solution, agents: int, times: np.ndarray) -> None:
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
    ways = {
        "streamed": lambda n: stream_agents(solution, n, times),
        "one_shot": lambda n: solution.agents(n, times),
        "positions": lambda n: stream_positions(solution, n, times),
        "floor": lambda n: floor(n, times),
        "previous": lambda n: batched_times(previous, solution, n, times),
        "first": lambda n: batched_times(first, solution, n, times),
    }
    cases = {}
    for agents in AGENTS:
        repeat = args.repeat if agents < 1_000_000 else 1
        entry = {"agents": agents, "samples": agents * TIMES}
        for name, way in ways.items():
            if agents <= LIMITS[name]:
                entry[name] = timed(lambda w=way, n=agents: w(n), repeat=repeat)
        now = entry["streamed"]["median"]
        entry["fraction_of_solve"] = now / solve_seconds["median"]
        entry["speedup"] = {name: entry[name]["median"] / now
                            for name in ("previous", "first") if name in entry}
        cases[str(agents)] = entry
        print(agents, {k: (v["median"] if isinstance(v, dict) and "median" in v else v)
                       for k, v in entry.items()}, flush=True)
    path = write_results("extract", {"repeat": args.repeat, "times": TIMES,
                                     "solve_seconds": solve_seconds, "cases": cases})
    print(f"written to {path}")


if __name__ == "__main__":
    main()
