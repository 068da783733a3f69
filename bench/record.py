"""Seconds and bytes of rerun recordings: ``python bench/record.py [--repeat N]``.

Solves the paper's Case 1 at its degree (6, 6) once, then records it with 10,
10^3 and 10^4 agents at 100 and 500 time steps (``rodplan.recording.record``,
everything it draws, written to a file).  Writes ``bench/results/record.json``:
for each size the median, min and max seconds and the file's size in bytes.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import machine, timed, write_results

from rodplan.compiler.compile import compile_scenario
from rodplan.dsl import load_scenario
from rodplan.recording import record
from rodplan.solvers.backends import SolveOptions, solve
from rodplan.solvers.solution import invert

CASE1 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case1_ellipse.yaml"
AGENTS = (10, 1_000, 10_000)
STEPS = (100, 500)


def solved_case1():
    scenario = load_scenario(CASE1)
    nlp = compile_scenario(scenario)
    solution = invert(nlp, solve(nlp, "ipopt", SolveOptions()))
    return solution, scenario


def run(solution, scenario, agents: int, steps: int, repeat: int, folder: Path) -> dict:
    path = folder / f"recording-{agents}-{steps}.rrd"
    times = np.linspace(0.0, solution.horizon, steps)
    seconds = timed(lambda: record(solution, scenario, path, agents=agents, times=times),
                    repeat=repeat)
    return {"agents": agents, "steps": steps, "seconds": seconds, "bytes": path.stat().st_size}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(machine())
    solution, scenario = solved_case1()
    print(f"case1 (6, 6): {solution.status}, T = {solution.horizon:.4g} s", flush=True)
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        for steps in STEPS:
            for agents in AGENTS:
                entry = run(solution, scenario, agents, steps, args.repeat, Path(folder))
                results[f"{agents} agents x {steps} steps"] = entry
                print(f"{agents:6d} agents x {steps:4d} steps  "
                      f"{entry['seconds']['median']:7.3f} s  {entry['bytes'] / 1e6:9.2f} MB",
                      flush=True)
    path = write_results("record", {"repeat": args.repeat, "case": "paper_case1_ellipse 6x6",
                                    "cases": results})
    print(f"written to {path}")


if __name__ == "__main__":
    main()
