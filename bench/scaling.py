"""Rodplan against the per-agent method and against SLSQP: ``python bench/scaling.py``.

Options: ``--repeat N`` (default 5), ``--quick`` (a reduced set, about a minute,
to check that the script works; its results go to a temporary folder, not to
``bench/results/``), ``--replot`` (below), ``--limit SECONDS`` (default 300: the per-agent solves'
and SLSQP's time limit).  Set ``OPENBLAS_NUM_THREADS=1`` for repeatable IPOPT
iteration counts (see the README).

Everything runs in one process, one stage after the other, on the paper's
Case 1 (``scenarios/paper_case1_ellipse.yaml``, degree (6, 6)):

1. rodplan for N = 10, 10^2, ..., 10^6 agents: compile, solve (CasADi's
   derivative setup and IPOPT), certify with N agents, the N exact Bernstein
   trajectories (``Solution.agent_curves``), N agents' positions at 100
   times (``harness.stream_positions``), N agents' poses at 100 times
   (position, quaternion, velocity, body rate: ``Solution.agents`` streamed
   over batches of agents through one set of buffers, ``harness.stream_agents``:
   10^6 agent-samples, about 100 MB, a batch) and a recording (N <= 10^4).
   ``certify`` checks every pair of agents up to 5000 agents
   (``solvers.certificate.ALL_PAIRS_LIMIT``) and neighbours only beyond.
2. The per-agent baseline (``bench/baselines/per_agent.py``) for
   N = 5, 10, 20, 40, ... until a solve fails or passes the limit, each with
   d_min = rodplan's certified smallest distance between any two of its N
   agents (the certificate's lower bound), beside rodplan's time to N
   certified trajectories at the same N.
3. Case 1 at (4, 4) and (6, 6) through SLSQP with finite differences
   (``bench/baselines/slsqp.py``) against IPOPT.

Each stage is timed with ``harness.timed``: one warm-up call, then ``repeat``
calls, or as many as fit in 120 s (at least one); a call longer than 120 s is
timed once (its first call is its measurement).  Each entry records how many
calls its median, min and max come from.

Writes ``bench/results/scaling.json`` and ``bench/results/scaling.png`` (solve
seconds against N, log axes, both methods) and prints the tables in markdown;
``--replot`` makes the plot and the tables again from the saved results.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import require

require("scipy", "matplotlib")
from baselines.per_agent import per_agent_nlp, plan_of, sampled_check
from baselines.slsqp import raw_result, solve_slsqp
from harness import (
    RESULTS,
    STREAM_SAMPLES,
    machine,
    stream_agents,
    stream_positions,
    timed,
    write_results,
)

from rodplan.compiler.compile import compile_scenario
from rodplan.dsl import load_scenario
from rodplan.dsl.models import Scenario
from rodplan.recording import record
from rodplan.solvers import certificate as cert
from rodplan.solvers.backends import SOLVERS, SolveOptions, solve
from rodplan.solvers.solution import invert

CASE1 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case1_ellipse.yaml"
STAGE_BUDGET = 120.0
"""Seconds of timed calls per stage, at most (beyond the warm-up), when a call is long."""
TIMES = 100
"""Time samples of each agent's extracted trajectory."""
RECORD_LIMIT = 10_000
TOL = 1e-6

FULL = {
    "rodplan": (10, 100, 1_000, 10_000, 100_000, 1_000_000),
    "per_agent_start": 5,
    "per_agent_cap": 2560,
    "slsqp": ((4, 4), (6, 6)),
}
QUICK = {
    "rodplan": (10, 1_000),
    "per_agent_start": 5,
    "per_agent_cap": 10,
    "slsqp": ((4, 4),),
}


# --------------------------------------------------------------------------- timing


def stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "repeat": len(values)}


def measure(function: Callable[[], Any], repeat: int) -> tuple[dict[str, float], list[Any]]:
    """``harness.timed`` of ``function`` after a warm-up, and the results of the timed calls.

    ``repeat`` calls, or as many as fit in :data:`STAGE_BUDGET` seconds; a
    call longer than that is timed once, by the warm-up itself.
    """
    results: list[Any] = []

    def call() -> None:
        results.append(function())

    first = timed(call, repeat=1, warmup=0)
    count = min(repeat, int(STAGE_BUDGET // max(first["median"], 1e-9)))
    if count < 1:
        return first, results
    return timed(call, repeat=count, warmup=0), results[1:]


# --------------------------------------------------------------------------- rodplan


def case1(agents: int = 10, degree: tuple[int, int] = (6, 6)) -> Scenario:
    scenario = load_scenario(CASE1)
    return scenario.model_copy(update={
        "formation": scenario.formation.model_copy(update={"agents": agents}),
        "discretization": scenario.discretization.model_copy(update={"degree": degree})})


def cold_solve(nlp):
    """A solve that builds its solver: the process's cache is emptied first (a repeat
    would otherwise reuse the first's solver and skip the derivative setup)."""
    SOLVERS.clear()
    return solve(nlp, "ipopt", SolveOptions())


def solve_entry(nlp, repeat: int) -> tuple[dict[str, Any], Any]:
    timing, raws = measure(lambda: cold_solve(nlp), repeat)
    raw = raws[-1]
    return {
        "seconds": timing,
        "setup_seconds": stats([r.setup_seconds for r in raws]),
        "ipopt_seconds": stats([r.solve_seconds for r in raws]),
        "status": raw.status, "iterations": raw.iterations, "objective": raw.objective,
    }, raw


def rodplan_at(agents: int, repeat: int, folder: Path, times_count: int = TIMES) -> dict:
    """Compile, solve, certify, curves, extraction and recording for N agents, each timed."""
    scenario = case1(agents)
    compile_seconds, nlps = measure(lambda: compile_scenario(scenario), repeat)
    nlp = nlps[-1]
    solved, raw = solve_entry(nlp, repeat)
    solution = invert(nlp, raw)
    certify_seconds, certificates = measure(
        lambda: cert.certify(solution, scenario, agents=agents, tol=TOL), repeat)
    certificate = certificates[-1]
    pairs = {entry.quantity: {"lower": entry.lower, "upper": entry.upper}
             for entry in certificate.entries if entry.key == "formation.agents"}
    times = np.linspace(0.0, solution.horizon, times_count)
    curves_seconds, _ = measure(lambda: solution.agent_curves(agents), repeat)
    extract_seconds, _ = measure(lambda: stream_agents(solution, agents, times), repeat)
    positions_seconds, _ = measure(lambda: stream_positions(solution, agents, times), repeat)
    entry = {
        "agents": agents,
        "variables": nlp.variables, "constraints": nlp.constraints,
        "horizon": solution.horizon,
        "compile_seconds": compile_seconds,
        "solve": solved,
        "certify_seconds": certify_seconds,
        "certificate_passed": bool(certificate.passed),
        "all_pairs_checked": agents <= cert.ALL_PAIRS_LIMIT,
        "separation": pairs,
        "curves_seconds": curves_seconds,
        "extract_seconds": extract_seconds,
        "positions_seconds": positions_seconds,
        "extract_batch_agents": min(agents, max(1, STREAM_SAMPLES // times_count)),
        "record_seconds": None,
    }
    if agents <= RECORD_LIMIT:
        path = folder / f"recording-{agents}.rrd"
        entry["record_seconds"], _ = measure(
            lambda: record(solution, scenario, path, agents=agents, times=times), repeat)
        entry["record_bytes"] = path.stat().st_size
    entry["load_average"] = os.getloadavg()[0]
    entry["to_trajectories_seconds"] = sum(
        entry[key]["median"] for key in ("compile_seconds", "certify_seconds", "extract_seconds")
    ) + solved["seconds"]["median"]
    entry["_solution"] = solution
    return entry


def separation_of(entry: dict) -> float:
    """d_min: rodplan's certified lower bound on the distance between any two of its agents."""
    pairs = entry["separation"]
    return min(value["lower"] for value in pairs.values())


# --------------------------------------------------------------------------- per agent


def per_agent_at(agents: int, separation: float, repeat: int, limit: float) -> dict:
    scenario = case1(agents)

    def run():
        start = time.perf_counter()
        nlp = per_agent_nlp(scenario, agents, separation)
        build = time.perf_counter() - start
        SOLVERS.clear()  # every repeat builds its solver, as for rodplan
        raw = solve(nlp, "ipopt", SolveOptions(max_time=limit))
        return nlp, raw, build

    timing, runs = measure(run, repeat)
    nlp, raw, _ = runs[-1]
    plan = plan_of(nlp, raw)
    check = sampled_check(plan, scenario)
    clearances = [value for key, value in check.items() if key.startswith("obstacles")]
    feasible = (plan.violation <= TOL and check["separation_min"] >= separation * (1 - TOL)
                and check["speed_max"] <= scenario.bounds.speed * (1 + TOL)
                and min(clearances, default=0.0) >= -TOL)
    return {
        "agents": agents, "separation": separation, "degree": nlp.degree,
        "variables": nlp.variables, "constraints": nlp.constraints,
        "rows": nlp.rows_by_family(),
        "seconds": timing,
        "build_seconds": stats([b for _, _, b in runs]),
        "setup_seconds": stats([r.setup_seconds for _, r, _ in runs]),
        "ipopt_seconds": stats([r.solve_seconds for _, r, _ in runs]),
        "status": raw.status, "return_status": raw.return_status,
        "iterations": raw.iterations, "objective": raw.objective, "horizon": plan.horizon,
        "violation": plan.violation, "sampled": check, "feasible": bool(feasible),
        "load_average": os.getloadavg()[0],
    }


# --------------------------------------------------------------------------- SLSQP


def slsqp_at(degree: tuple[int, int], repeat: int, limit: float) -> dict:
    scenario = case1(degree=degree)
    nlp = compile_scenario(scenario)
    ipopt, raw = solve_entry(nlp, repeat)
    timing, results = measure(lambda: solve_slsqp(nlp, max_time=limit), repeat)
    result = results[-1]
    solution = invert(nlp, raw_result(result))
    certificate = cert.certify(solution, scenario, tol=TOL)
    return {
        "degree": list(degree), "variables": nlp.variables, "constraints": nlp.constraints,
        "ipopt": {**ipopt, "horizon": invert(nlp, raw).horizon},
        "slsqp": {**result.to_dict(), "seconds": timing, "horizon": solution.horizon,
                  "certificate_passed": bool(certificate.passed)},
        "ratio": timing["median"] / ipopt["seconds"]["median"],
    }


# --------------------------------------------------------------------------- output


def seconds(value: float) -> str:
    if value >= 100:
        return f"{value:.0f} s"
    if value >= 1:
        return f"{value:.3g} s"
    if value >= 1e-3:
        return f"{value * 1e3:.3g} ms"
    return f"{value * 1e6:.3g} µs"


def span(entry: dict | None) -> str:
    if entry is None:
        return "-"
    if entry["repeat"] == 1:
        return f"{seconds(entry['median'])} (1 run)"
    return f"{seconds(entry['median'])} ({seconds(entry['min'])}-{seconds(entry['max'])})"


def agents_label(n: int) -> str:
    return f"10^{round(math.log10(n))}" if n >= 100 and 10 ** round(math.log10(n)) == n else str(n)


def tables(results: dict) -> str:
    lines = ["| agents | compile | solve (setup + IPOPT) | iterations | certify | "
             "N exact trajectories | N x 100 positions | N x 100 poses | recording |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for entry in results["rodplan"]:
        lines.append(
            f"| {agents_label(entry['agents'])} | {span(entry['compile_seconds'])} | "
            f"{span(entry['solve']['seconds'])} | {entry['solve']['iterations']} | "
            f"{span(entry['certify_seconds'])}{'' if entry['all_pairs_checked'] else ' *'} | "
            f"{span(entry['curves_seconds'])} | {span(entry.get('positions_seconds'))} | "
            f"{span(entry['extract_seconds'])} | "
            f"{span(entry['record_seconds'])} |")
    lines += ["", "| agents | d_min | per-agent variables | rows | per-agent time "
              "(build + setup + IPOPT) | status | rodplan to N certified trajectories | ratio |",
              "| ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: |"]
    for entry in results["per_agent"]:
        status = entry["status"] + ("" if entry["feasible"] else ", infeasible iterate")
        if entry["status"] != "solved" and entry["feasible"]:
            status += ", feasible iterate"
        lines.append(
            f"| {entry['agents']} | {entry['separation'] * 1e3:.3g} mm | {entry['variables']} | "
            f"{entry['constraints']} | {span(entry['seconds'])} | {status} "
            f"({entry['iterations']} it.) | {seconds(entry['rodplan_seconds'])} | "
            f"{entry['ratio']:.3g}x |")
    lines += ["", "| Case 1 | variables | IPOPT, exact derivatives | cost | "
              "SLSQP, finite differences | cost | status | ratio |",
              "| --- | ---: | ---: | ---: | ---: | ---: | --- | ---: |"]
    for entry in results["slsqp"]:
        ipopt, slsqp = entry["ipopt"], entry["slsqp"]
        status = f"{slsqp['status']} ({slsqp['iterations']} it.)"
        if slsqp["time_limited"]:
            status += ", time limit"
        lines.append(
            f"| ({entry['degree'][0]}, {entry['degree'][1]}) | {entry['variables']} | "
            f"{span(ipopt['seconds'])} | {ipopt['objective']:.6g} | {span(slsqp['seconds'])} | "
            f"{slsqp['objective']:.6g} | {status} | {entry['ratio']:.3g}x |")
    return "\n".join(lines)


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    figure, axes = plt.subplots(figsize=(7.0, 4.5), dpi=120)

    def series(entries, get, label, **style):
        x = [e["agents"] for e in entries]
        y = [get(e)["median"] for e in entries]
        low = [get(e)["median"] - get(e)["min"] for e in entries]
        high = [get(e)["max"] - get(e)["median"] for e in entries]
        axes.errorbar(x, y, yerr=[low, high], label=label, capsize=3, **style)

    rodplan = sorted(results["rodplan"] + results["rodplan_at_baseline"],
                     key=lambda e: e["agents"])
    series(rodplan, lambda e: e["solve"]["seconds"], "rodplan: solve (setup + IPOPT)",
           marker="o", color="tab:blue")
    series(rodplan, lambda e: {"median": e["to_trajectories_seconds"],
                               "min": e["to_trajectories_seconds"],
                               "max": e["to_trajectories_seconds"]},
           "rodplan: compile + solve + certify + N x 100 poses", marker="o",
           linestyle="--", color="tab:cyan")
    baseline = results["per_agent"]
    series(baseline, lambda e: e["seconds"], "per-agent: build + setup + IPOPT",
           marker="s", color="tab:red")
    stopped = [e for e in baseline if e["status"] != "solved"]
    if stopped:
        axes.scatter([e["agents"] for e in stopped], [e["seconds"]["median"] for e in stopped],
                     s=120, marker="x", color="black", zorder=5,
                     label="per-agent: not solved (time limit or failure)")
    axes.axhline(results["limit"], color="grey", linewidth=0.8, linestyle=":",
                 label=f"per-agent time limit ({results['limit']:.0f} s)")
    axes.set_xscale("log")
    axes.set_yscale("log")
    axes.set_xlabel("agents N")
    axes.set_ylabel("seconds")
    axes.set_title("Case 1 (degree 6): one rod for N agents against one curve per agent")
    axes.grid(True, which="both", linewidth=0.3)
    axes.legend(fontsize=8, loc="lower right")
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)


def public(entry: dict) -> dict:
    return {key: value for key, value in entry.items() if not key.startswith("_")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=None,
                        help="timed calls per stage (default 5; 1 with --quick)")
    parser.add_argument("--quick", action="store_true", help="a reduced set, about a minute")
    parser.add_argument("--replot", action="store_true",
                        help="no runs: the plot and tables again from the saved results")
    parser.add_argument("--limit", type=float, default=None,
                        help="seconds allowed to a per-agent solve and to SLSQP (default 300; "
                             "20 with --quick)")
    args = parser.parse_args()
    if args.replot:
        saved = json.loads((RESULTS / "scaling.json").read_text())
        plot({**saved, "limit": saved["limit_seconds"]}, RESULTS / "scaling.png")
        print(tables(saved))
        print(f"written to {RESULTS / 'scaling.png'}")
        return
    plan = QUICK if args.quick else FULL
    repeat = args.repeat or (1 if args.quick else 5)
    limit = args.limit or (20.0 if args.quick else 300.0)
    facts = machine()
    extra = {name: metadata.version(name) for name in ("scipy", "matplotlib")}
    load_before = os.getloadavg()
    print(facts, extra, flush=True)
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}, "
          f"load average {load_before}", flush=True)
    started = time.perf_counter()
    results: dict[str, Any] = {"rodplan": [], "rodplan_at_baseline": [], "per_agent": [],
                               "slsqp": [], "limit": limit}
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        measured: dict[int, dict] = {}

        def rodplan_cached(agents: int) -> dict:
            if agents not in measured:
                measured[agents] = rodplan_at(agents, repeat, folder)
            return measured[agents]

        for agents in plan["rodplan"]:
            entry = rodplan_cached(agents)
            results["rodplan"].append(entry)
            print(f"rodplan N={agents:>8d}: compile {span(entry['compile_seconds'])}, "
                  f"solve {span(entry['solve']['seconds'])} ({entry['solve']['status']}, "
                  f"{entry['solve']['iterations']} it.), certify {span(entry['certify_seconds'])}"
                  f" ({'passed' if entry['certificate_passed'] else 'FAILED'}), "
                  f"curves {span(entry['curves_seconds'])}, "
                  f"positions {span(entry['positions_seconds'])}, "
                  f"poses {span(entry['extract_seconds'])}, "
                  f"record {span(entry['record_seconds'])}; load {entry['load_average']:.2f}",
                  flush=True)

        agents = plan["per_agent_start"]
        while agents <= plan["per_agent_cap"]:
            reference = rodplan_cached(agents)
            if agents not in plan["rodplan"]:
                results["rodplan_at_baseline"].append(reference)
            separation = separation_of(reference)
            entry = per_agent_at(agents, separation, repeat, limit)
            entry["rodplan_seconds"] = reference["to_trajectories_seconds"]
            entry["rodplan_solve_seconds"] = reference["solve"]["seconds"]["median"]
            entry["ratio"] = entry["seconds"]["median"] / entry["rodplan_seconds"]
            entry["solve_ratio"] = ((entry["setup_seconds"]["median"]
                                     + entry["ipopt_seconds"]["median"])
                                    / entry["rodplan_solve_seconds"])
            results["per_agent"].append(entry)
            print(f"per-agent N={agents:>5d}: d_min {separation:.4g} m, "
                  f"{entry['variables']} variables, {entry['constraints']} rows, "
                  f"{span(entry['seconds'])} ({entry['status']}, {entry['iterations']} it., "
                  f"feasible {entry['feasible']}); rodplan {seconds(entry['rodplan_seconds'])}, "
                  f"ratio {entry['ratio']:.3g}; load {entry['load_average']:.2f}", flush=True)
            ipopt = entry["setup_seconds"]["median"] + entry["ipopt_seconds"]["median"]
            if entry["status"] != "solved" or ipopt >= limit:
                results["stopped"] = (f"N={agents}: {entry['status']} "
                                      f"({entry['return_status']}) after {ipopt:.0f} s")
                break
            agents *= 2
        else:
            results["stopped"] = f"cap of {plan['per_agent_cap']} agents reached"

        for degree in plan["slsqp"]:
            entry = slsqp_at(degree, repeat, limit)
            results["slsqp"].append(entry)
            print(f"SLSQP {degree}: {span(entry['slsqp']['seconds'])} "
                  f"({entry['slsqp']['status']}, {entry['slsqp']['iterations']} it., cost "
                  f"{entry['slsqp']['objective']:.6g}); IPOPT {span(entry['ipopt']['seconds'])}"
                  f" (cost {entry['ipopt']['objective']:.6g}); ratio {entry['ratio']:.3g}",
                  flush=True)

    payload = {
        "repeat": repeat, "quick": args.quick, "limit_seconds": limit,
        "stage_budget_seconds": STAGE_BUDGET, "times": TIMES,
        "openblas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
        "versions": extra, "load_average": {"before": load_before, "after": os.getloadavg()},
        "wall_seconds": time.perf_counter() - started,
        "case": "paper_case1_ellipse, degree (6, 6)",
        "rodplan": [public(e) for e in results["rodplan"]],
        "rodplan_at_baseline": [public(e) for e in results["rodplan_at_baseline"]],
        "per_agent": results["per_agent"], "per_agent_stopped": results.get("stopped"),
        "slsqp": results["slsqp"],
    }
    if args.quick:
        out = Path(tempfile.mkdtemp(prefix="rodplan-scaling-"))
        json_path = out / "scaling.json"
        json_path.write_text(json.dumps({"machine": facts, **payload}, indent=2) + "\n")
    else:
        out = RESULTS
        json_path = write_results("scaling", payload)
    plot({**results, "limit": limit}, out / "scaling.png")
    print()
    print(tables(results))
    print()
    print(f"written to {json_path} and {out / 'scaling.png'}")


if __name__ == "__main__":
    main()
