"""Build and solve times of the paper's cases: ``python bench/solve.py [--repeat N]``.

Writes ``bench/results/solve.json``: for Case 1 and Case 2, degrees (4, 4) to
(10, 10), and (6, 6) with elevate 2 and with split 2 x 2 (plus the paper-scale
helix at (12, 6) split 3 x 1, and the 10x helix), the median, min and max of
the build (transcription), the solver setup (CasADi's derivatives) and the
solve seconds, with the status, iterations, horizon and problem size.  All
cases run side by side in one process.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import machine, write_results

from compiler.compile import compile_scenario
from dsl import load_scenario
from solvers.backends import SolveOptions, solve

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CASES = {
    "case1": "paper_case1_ellipse.yaml",
    "case2": "paper_case2_helix.yaml",
}
EXTRA = {
    # the paper-scale helix is only representable from degree 12, with 3 pieces along s
    "case2 12x6 split 3x1": ("paper_case2_helix_deg12.yaml", {}),
    "case2-10x 6x6": ("paper_case2_helix_10x.yaml", {}),
}
VARIANTS = {
    "degree 4x4": {"degree": (4, 4)},
    "degree 6x6": {"degree": (6, 6)},
    "degree 8x8": {"degree": (8, 8)},
    "degree 10x10": {"degree": (10, 10)},
    "6x6 elevate 2": {"degree": (6, 6), "elevate": (2, 2)},
    "6x6 split 2x2": {"degree": (6, 6), "split": (2, 2)},
}


def stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def run(path: Path, update: dict, repeat: int, max_time: float) -> dict:
    scenario = load_scenario(path)
    scenario = scenario.model_copy(update={
        "discretization": scenario.discretization.model_copy(update=update)})
    builds, setups, solves, raw, nlp = [], [], [], None, None
    for _ in range(repeat):
        start = time.perf_counter()
        nlp = compile_scenario(scenario)
        builds.append(time.perf_counter() - start)
        raw = solve(nlp, "ipopt", SolveOptions(max_time=max_time))
        setups.append(raw.setup_seconds)
        solves.append(raw.solve_seconds)
    horizon = raw.x[nlp.layout.block("horizon").slice][0] if "horizon" in nlp.layout else None
    return {
        "build_seconds": stats(builds),
        "setup_seconds": stats(setups),
        "solve_seconds": stats(solves),
        "status": raw.status,
        "return_status": raw.return_status,
        "iterations": raw.iterations,
        "objective": raw.objective,
        "horizon": None if horizon is None else float(horizon),
        "variables": nlp.variables,
        "constraints": nlp.constraints,
    }


def report(label: str, entry: dict) -> None:
    print(f"{label:22s} build {entry['build_seconds']['median']:6.3f} s  "
          f"setup {entry['setup_seconds']['median']:6.2f} s  "
          f"solve {entry['solve_seconds']['median']:7.2f} s  {entry['status']:13s} "
          f"iter {entry['iterations']:4d}  vars {entry['variables']:5d}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--max-time", type=float, default=120.0)
    args = parser.parse_args()
    print(machine())
    results = {}
    for case, file in CASES.items():
        for variant, update in VARIANTS.items():
            entry = run(SCENARIOS / file, update, args.repeat, args.max_time)
            results[f"{case} {variant}"] = entry
            report(f"{case} {variant}", entry)
    for label, (file, update) in EXTRA.items():
        entry = run(SCENARIOS / file, update, args.repeat, args.max_time)
        results[label] = entry
        report(label, entry)
    path = write_results("solve", {"repeat": args.repeat, "cases": results})
    print(f"written to {path}")


if __name__ == "__main__":
    main()
