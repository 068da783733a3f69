"""Replanning: warm replans against cold solves of the same problems, in one run.

``python bench/replan.py [--repeat N]``

1. Case 1 at (6, 6) with its sphere moved by 1 cm (alternately +x and -x):
   ``Planner.replan`` (warm: the solver built for the first replan, the previous
   replan's primal-dual point) against ``rodplan.plan`` of the same scenario with
   the sphere moved (cold: the default start, the solver cache cleared first, so
   CasADi derives again), alternating warm and cold so that a shared machine's
   load falls on both.  Each replan's seconds are split into compile (building
   the replanned scenario and compiling it), solve (IPOPT, setup excluded),
   setup and certify.
2. ``scenarios/crossing_ball.yaml`` (a ball crossing the formation's path at
   constant velocity) flown in a closed loop replanning every 0.2 s
   (``rodplan.simulate``): each replan's time and status, the closest approach to
   the ball against its margin, the replan rate.
3. Disturbed closed loops: ``crossing_ball`` and ``thrown_ball``, six seeds each, the
   balls' true velocities off by 2 cm/s per axis (``simulate(..., disturb=0.02)``),
   replanning every 0.25 s: how many replans were accepted, how many took a second
   solve (``Replan.attempts``, less a polish) and how many a polish
   (``Replan.polished``), their times after each loop's first replan, the most
   iterations, and the loops' wall time.

Writes ``bench/results/replan.json``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results" / "replan.json"


def summary(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "p95": float(np.percentile(values, 95)),
            "min": min(values), "max": max(values), "count": len(values)}


def moved(scenario, dx: float) -> list[dict]:
    data = scenario.model_dump(mode="json")["obstacles"]
    data[0]["sphere"]["center"][0] += dx
    return data


def case1(repeat: int) -> dict:
    import rodplan
    from rodplan.dsl.loader import load_scenario, validate_data
    from rodplan.planner import Planner
    from rodplan.solvers.backends import SOLVERS

    scenario = load_scenario(ROOT / "scenarios" / "paper_case1_ellipse.yaml")
    planner = Planner(scenario)  # compiles the replans and builds their solvers (since
    planner.replan(0.0, obstacles=moved(scenario, 0.01))  # 2e5d223; before, these two
    planner.replan(0.0, obstacles=moved(scenario, -0.01))  # replans did), and is warm
    warm, parts, cold, iterations, cold_iterations, statuses = [], {}, [], [], [], []
    for k in range(repeat):
        dx = 0.01 if k % 2 == 0 else -0.01
        replan = planner.replan(planner.started, obstacles=moved(scenario, dx))
        statuses.append(replan.status)
        warm.append(replan.seconds)
        iterations.append(replan.iterations)
        for name in ("compile", "solve", "setup", "certify"):
            parts.setdefault(name, []).append(getattr(replan, f"{name}_seconds"))
        data = scenario.model_dump(mode="json")
        data["obstacles"] = moved(scenario, dx)
        variant = validate_data(data, scenario.source)
        SOLVERS.clear()
        began = time.perf_counter()
        result = rodplan.plan(variant)
        cold.append(time.perf_counter() - began)
        cold_iterations.append(result.solution.iterations)
    return {
        "case": "paper_case1_ellipse (6, 6), sphere moved by 1 cm",
        "warm_replan_seconds": summary(warm),
        "warm_parts_seconds": {name: summary(values) for name, values in parts.items()},
        "warm_iterations": summary([float(i) for i in iterations]),
        "warm_statuses": sorted(set(statuses)),
        "cold_plan_seconds": summary(cold),
        "cold_iterations": summary([float(i) for i in cold_iterations]),
        "cold_over_warm_median": statistics.median(cold) / statistics.median(warm),
    }


def crossing(every: float) -> dict:
    from rodplan.dsl.loader import load_scenario
    from rodplan.simulate import simulate

    scenario = load_scenario(ROOT / "scenarios" / "crossing_ball.yaml")
    began = time.perf_counter()
    simulation = simulate(scenario, every)
    wall = time.perf_counter() - began
    seconds = [replan.seconds for replan in simulation.replans]
    return {
        "case": f"crossing_ball, replanning every {every} s",
        "replans": len(seconds),
        "certified": sum(bool(r.certificate and r.certificate.passed)
                         for r in simulation.replans),
        "statuses": [r.status for r in simulation.replans],
        "replan_seconds": summary(seconds) if seconds else None,
        "replan_iterations": [r.iterations for r in simulation.replans],
        "closest_approach_m": simulation.clearance[0],
        "margin_m": scenario.obstacle_margin(scenario.obstacles[0]),
        "mission_seconds": simulation.end,
        "replans_per_mission_second": len(seconds) / simulation.end,
        "wall_seconds": wall,
    }


def disturbed(seeds: int = 6, every: float = 0.25, sigma: float = 0.02) -> dict:
    from rodplan.dsl.loader import load_scenario
    from rodplan.simulate import simulate

    loops, seconds, began = [], [], time.perf_counter()
    for name in ("crossing_ball", "thrown_ball"):
        scenario = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        for seed in range(seeds):
            replans = simulate(scenario, every, disturb=sigma, seed=seed).replans
            seconds.extend(replan.seconds for replan in replans[1:])
            loops.append({
                "scenario": name, "seed": seed, "replans": len(replans),
                "accepted": sum(replan.accepted for replan in replans),
                # a polish (rodplan.planner.POLISH) is not a second solve
                "second_solves": sum(getattr(replan, "attempts", 1)
                                     - getattr(replan, "polished", False) > 1
                                     for replan in replans),
                "polished": sum(getattr(replan, "polished", False) for replan in replans),
                "iterations": [replan.iterations for replan in replans],
                "seconds": [replan.seconds for replan in replans],
            })
    return {
        "case": f"crossing_ball and thrown_ball, {seeds} seeds each, disturb {sigma} m/s, "
                f"replanning every {every} s",
        "replans": sum(loop["replans"] for loop in loops),
        "accepted": sum(loop["accepted"] for loop in loops),
        "second_solves": sum(loop["second_solves"] for loop in loops),
        "polished": sum(loop["polished"] for loop in loops),
        "replan_seconds_after_the_first": summary(seconds),
        "most_iterations": max(max(loop["iterations"]) for loop in loops),
        "wall_seconds": time.perf_counter() - began,
        "loops": loops,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--every", type=float, default=0.2)
    args = parser.parse_args(argv)
    results = {"python": sys.version.split()[0], "repeat": args.repeat,
               "case1_moved_sphere": case1(args.repeat), "crossing_ball": crossing(args.every),
               "disturbed_loops": disturbed()}
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    print(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
