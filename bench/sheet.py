"""A sheet (issue 18) against the per-agent method: ``python bench/sheet.py``.

Options: ``--repeat N`` (default 3), ``--limit SECONDS`` (default 300: each per-agent
run's wall-clock limit, build included), ``--agents 5,10,20`` (the grid sides: 25, 100
and 400 agents).  Set ``OPENBLAS_NUM_THREADS=1`` (see the README).

``scenarios/sheet_dome.yaml`` (a 1 m square of drones settles from level into a
dome around a ball) at N x N agents, side by side in one run:

* **rodplan**: ``rodplan.sheets.plan_sheet`` (compile, CasADi's derivative setup,
  IPOPT over the obstacle's growth rounds, the certificate) and every agent's
  position at 100 times.  The NLP is the same at every N (823 variables, 1275 rows).
* **per-agent** (``bench/baselines/per_agent.py``, the method of Cichella et al. as
  BeBOT writes it): one Bernstein curve of the sheet's degree in t per agent from its
  place on the plane to its place on the cap, the same speed bound and ball (with its
  margin), and every pair of agents at least the smallest distance between two of the
  sheet plan's agents apart (measured on 201 times, less 0.1 %), the cost T plus the
  energy at the sheet's weights.  Each run is a fresh subprocess, killed at ``--limit``.

Writes ``bench/results/sheet.json`` (medians, min, max, iterations, sizes, statuses) and
prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from harness import write_results  # noqa: E402

ROOT = HERE.parent
DOME = ROOT / "scenarios" / "sheet_dome.yaml"


def scenario_at(side: int):
    from rodplan.dsl import load_scenario

    base = load_scenario(DOME)
    sheet = base.formation.sheet.model_copy(update={"agents": (side, side)})
    return base.model_copy(update={"formation": base.formation.model_copy(
        update={"sheet": sheet})})


def rodplan_run(side: int) -> dict[str, Any]:
    """One plan of the dome at side x side agents, and their positions at 100 times."""
    from rodplan.sheets import plan_sheet

    start = time.perf_counter()
    plan = plan_sheet(scenario_at(side))
    planned = time.perf_counter() - start
    positions = plan.agents(np.linspace(0.0, plan.horizon, 100))
    total = time.perf_counter() - start
    return {"total": total, "plan": planned, "build": plan.build_seconds,
            "setup": plan.setup_seconds, "solve": plan.solve_seconds,
            "rounds": len(plan.rounds),
            "certify": plan.certify_seconds, "status": plan.status,
            "iterations": sum(r["iterations"] for r in plan.rounds),
            "horizon": plan.horizon, "variables": plan.nlp.variables,
            "constraints": plan.nlp.constraints, "positions": list(positions.shape),
            "closest": closest_pair(plan)}


def closest_pair(plan) -> float:
    """The smallest distance between two of the plan's agents on 201 times."""
    flat = plan.agents(np.linspace(0.0, plan.horizon, 201))  # (N, 201, 3)
    best = np.inf
    for i in range(flat.shape[0] - 1):
        gaps = np.linalg.norm(flat[i + 1:] - flat[i], axis=-1)
        best = min(best, float(gaps.min()))
    return best


def per_agent_run(side: int, separation: float) -> dict[str, Any]:
    """The per-agent problem of the dome at side x side agents (in this process)."""
    from baselines.per_agent import per_agent_nlp, plan_of

    from rodplan.compiler.sheet import horizon_guess, initial_volume
    from rodplan.solvers.backends import SolveOptions, solve

    scenario = scenario_at(side)
    places = scenario.formation.agent_places()  # (N, 2), agent k = i N2 + j
    x, y = places[:, 0], places[:, 1]
    start_points = scenario.formations.initial.points(x, y, scenario.size).reshape(-1, 3)
    end_points = scenario.formations.final.points(x, y, scenario.size).reshape(-1, 3)
    guess = horizon_guess(scenario, initial_volume(scenario, scenario.discretization.degree))
    began = time.perf_counter()
    nlp = per_agent_nlp(scenario, side * side, separation,
                        degree=scenario.discretization.degree[2],
                        energy_weight=scenario.cost.energy.weight / (side * side),
                        boundary=(start_points, end_points), horizon_start=guess,
                        time_weight=scenario.cost.time.weight)
    build = time.perf_counter() - began
    raw = solve(nlp, "ipopt", SolveOptions(max_iter=3000))
    plan = plan_of(nlp, raw)
    return {"total": time.perf_counter() - began, "build": build,
            "setup": raw.setup_seconds, "solve": raw.solve_seconds, "status": raw.status,
            "iterations": raw.iterations, "horizon": plan.horizon,
            "variables": nlp.variables, "constraints": nlp.constraints,
            "violation": plan.violation}


def in_subprocess(kind: str, side: int, separation: float, limit: float) -> dict[str, Any]:
    """One run in a fresh interpreter, killed after ``limit`` seconds."""
    command = [sys.executable, str(Path(__file__).resolve()), "--one", kind, str(side),
               repr(separation)]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
    started = time.perf_counter()
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=limit,
                              env=env, check=False)
    except subprocess.TimeoutExpired:
        return {"status": f"not finished in {limit:g} s", "total": None,
                "wall": time.perf_counter() - started}
    if done.returncode != 0:
        return {"status": f"crashed ({done.returncode})", "total": None,
                "error": done.stderr[-2000:]}
    return json.loads(done.stdout.strip().splitlines()[-1])


def summarize(runs: list[dict[str, Any]]) -> dict[str, Any]:
    finished = [run for run in runs if run.get("total") is not None]
    out = dict(runs[-1])
    if finished:
        totals = [run["total"] for run in finished]
        out.update(total=statistics.median(totals), min=min(totals), max=max(totals),
                   runs=len(finished))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--limit", type=float, default=300.0)
    parser.add_argument("--agents", default="5,10,20")
    parser.add_argument("--one", nargs=3, metavar=("KIND", "SIDE", "SEPARATION"),
                        help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        kind, side, separation = args.one[0], int(args.one[1]), float(args.one[2])
        result = rodplan_run(side) if kind == "rodplan" else per_agent_run(side, separation)
        print(json.dumps(result))
        return
    sides = [int(part) for part in args.agents.split(",")]
    rows = []
    for side in sides:
        ours = summarize([in_subprocess("rodplan", side, 0.0, args.limit)
                          for _ in range(args.repeat)])
        separation = 0.999 * ours["closest"]
        theirs = []
        for _ in range(args.repeat):
            theirs.append(in_subprocess("per_agent", side, separation, args.limit))
            if theirs[-1].get("total") is None:  # a run past the limit is not repeated
                break
        theirs = summarize(theirs)
        ratio = theirs["total"] / ours["total"] if theirs.get("total") else None
        rows.append({"agents": side * side, "rodplan": ours, "per_agent": theirs,
                     "separation": separation, "ratio": ratio})
        print(json.dumps(rows[-1]), flush=True)
    path = write_results("sheet", {"repeat": args.repeat, "limit": args.limit,
                                   "scenario": str(DOME.relative_to(ROOT)), "rows": rows})
    print(f"wrote {path}\n")
    print("| agents | rodplan (plan + 100 poses) | per-agent | ratio |")
    print("| ---: | ---: | ---: | ---: |")
    for row in rows:
        ours, theirs = row["rodplan"], row["per_agent"]
        shown = (f"{theirs['total']:.3g} s ({theirs['iterations']} iterations, "
                 f"{theirs['constraints']} rows)" if theirs.get("total") else theirs["status"])
        ratio = f"{row['ratio']:.1f}x" if row["ratio"] else "-"
        print(f"| {row['agents']} | {ours['total']:.3g} s ({ours['iterations']} iterations) | "
              f"{shown} | {ratio} |")


if __name__ == "__main__":
    main()
