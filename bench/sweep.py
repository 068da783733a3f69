"""Sweep throughput: ``python bench/sweep.py [--variants N]``.

The same variants of Case 1 (degree (4, 4), the sphere's radius swept) run
three ways in one run: one after the other in this process (a plain loop over
``rodplan.sweep.run_task``), on a ``distributed.LocalCluster`` of 1 worker and
of 2 workers, and on 2 workers with warm starts from the nearest finished
neighbour.  Reports variants per minute, the overhead per task (the cluster's
seconds per task beyond the loop's, with 1 worker, start-up excluded), the
cluster start-up time, and, for warm starts, the total IPOPT iterations.
Writes ``bench/results/sweep.json``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import machine, write_results

from rodplan.dsl.sweep import load_sweep, variants
from rodplan.sweep import executor, run_sweep, run_task, task_of

CASE1 = Path(__file__).resolve().parents[1] / "scenarios" / "paper_case1_ellipse.yaml"


def sweep_text(count: int) -> str:
    return (f"scenario: {CASE1}\nproduct:\n  discretization.degree: [[4, 4]]\n"
            f"  obstacles[0].sphere.radius: {{start: 0.02, stop: 0.035, num: {count}}}\n")


def tasks_in(folder: Path, count: int):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "sweep.yaml"
    path.write_text(sweep_text(count))
    out = folder / "out"
    out.mkdir(parents=True, exist_ok=True)
    return [task_of(v, out) for v in variants(load_sweep(path))]


def loop(folder: Path, count: int) -> dict:
    tasks = tasks_in(folder, count)
    start = time.perf_counter()
    rows = [run_task(task) for task in tasks]
    seconds = time.perf_counter() - start
    return {"seconds": seconds, "per_minute": 60 * count / seconds,
            "solved": sum(r["status"] == "solved" for r in rows),
            "iterations": sum(r.get("iterations") or 0 for r in rows)}


def cluster(folder: Path, count: int, workers: int, warm: bool) -> dict:
    tasks = tasks_in(folder, count)
    start = time.perf_counter()
    with executor(f"local:{workers}", use_dask=True) as (pool, size, _):
        ready = time.perf_counter()
        rows = run_sweep(tasks, [], lambda rows: None, pool, size, warm_start=warm)
        seconds = time.perf_counter() - ready
    return {"seconds": seconds, "startup_seconds": ready - start,
            "per_minute": 60 * count / seconds,
            "solved": sum(r["status"] == "solved" for r in rows),
            "iterations": sum(r.get("iterations") or 0 for r in rows)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--variants", type=int, default=16)
    args = parser.parse_args()
    print(machine())
    count = args.variants
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder)
        results["loop"] = loop(base / "loop", count)
        print("loop", results["loop"], flush=True)
        for name, workers, warm in (("dask 1 worker", 1, False), ("dask 2 workers", 2, False),
                                    ("dask 2 workers, warm starts", 2, True)):
            results[name] = cluster(base / name.replace(" ", "_").replace(",", ""), count,
                                    workers, warm)
            print(name, results[name], flush=True)
    overhead = (results["dask 1 worker"]["seconds"] - results["loop"]["seconds"]) / count
    summary = {
        "variants": count,
        "speedup_2_workers_vs_loop": results["dask 2 workers"]["per_minute"]
        / results["loop"]["per_minute"],
        "overhead_seconds_per_task": overhead,
        "warm_start_iterations_ratio": results["dask 2 workers, warm starts"]["iterations"]
        / max(results["dask 2 workers"]["iterations"], 1),
    }
    print(summary)
    path = write_results("sweep", {"cases": results, "summary": summary})
    print(f"written to {path}")


if __name__ == "__main__":
    main()
