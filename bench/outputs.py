"""The whole ``rodplan solve`` command at many agents: wall time, peak memory, file sizes.

``python bench/outputs.py [--agents 10,1000,10000,100000] [--repeat 3] [--against REV]``

Each run is a fresh ``python -m rodplan solve scenarios/paper_case1_ellipse.yaml
--agents N -q`` into a temporary folder, started from a small worker process
that reads the solve's own peak resident memory (``RUSAGE_CHILDREN``, the
solve being its only child).  The agent counts are interleaved in every repeat,
so the load of a shared machine falls on all alike; with ``--against REV`` the
same runs of an earlier commit (a ``git worktree``, imported as
``bench/solve.py`` does) are interleaved with them.  Writes
``bench/results/outputs.json``: per tree and N the median, min and max seconds,
the peak memory (MB), the files written and their sizes, and the ratio of each
N's median to the 10-agent one.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

SCRIPT = Path(__file__).resolve()
ROOT = SCRIPT.parents[1]
CASE1 = ROOT / "scenarios" / "paper_case1_ellipse.yaml"


def one(root: str, agents: int, python_path: str) -> dict[str, Any]:
    """``--one ROOT N PYTHONPATH``: run the command once; its seconds, memory and files."""
    import time

    env = {**os.environ, "PYTHONPATH": python_path} if python_path else dict(os.environ)
    with tempfile.TemporaryDirectory(prefix="rodplan-outputs-") as out:
        start = time.perf_counter()
        completed = subprocess.run([sys.executable, "-m", "rodplan", "solve", str(CASE1),
                                    "--agents", str(agents), "--out", out, "-q"],
                                   cwd=root, env=env, capture_output=True, text=True)
        seconds = time.perf_counter() - start
        files = {path.name: path.stat().st_size for path in Path(out).iterdir()
                 if path.is_file()}
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024  # kB -> MB (Linux)
    return {"seconds": seconds, "peak_mb": peak, "exit": completed.returncode,
            "files": files, "stdout": completed.stdout.strip()[-300:]}


def run_one(root: Path, agents: int, python_path: str) -> dict[str, Any]:
    completed = subprocess.run([sys.executable, str(SCRIPT), "--one", str(root), str(agents),
                                python_path], capture_output=True, text=True, check=True)
    return json.loads(completed.stdout)


def stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--agents", default="10,1000,10000,100000")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--against", metavar="REV", help="an earlier commit, run alongside")
    parser.add_argument("--one", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        root, agents, python_path = args.one
        print(json.dumps(one(root, int(agents), python_path)))
        return

    sys.path.insert(0, str(SCRIPT.parent))
    from harness import machine, write_results
    from solve import git, import_path, remove_views, remove_worktree

    counts = [int(part) for part in args.agents.split(",")]
    trees: dict[str, tuple[Path, str]] = {"new": (ROOT, "")}
    worktree = None
    if args.against:
        worktree = Path(tempfile.mkdtemp(prefix="rodplan-old-"))
        git("worktree", "add", "--detach", str(worktree), args.against)
        trees["old"] = (worktree, str(import_path(worktree)))
    runs: dict[str, dict[int, list[dict[str, Any]]]] = {
        tree: {n: [] for n in counts} for tree in trees}
    print(machine(), flush=True)
    try:
        for index in range(args.repeat):
            for n in counts:
                for tree, (root, python_path) in trees.items():
                    result = run_one(root, n, python_path)
                    runs[tree][n].append(result)
                    print(f"{index + 1}/{args.repeat} {tree} N={n:>7}: {result['seconds']:6.2f} s "
                          f"{result['peak_mb']:7.0f} MB exit {result['exit']} "
                          f"{result['files']}", flush=True)
    finally:
        remove_views()
        if worktree is not None:
            remove_worktree(worktree)
            shutil.rmtree(worktree, ignore_errors=True)
    results: dict[str, Any] = {}
    for tree, by_count in runs.items():
        base = statistics.median(run["seconds"] for run in by_count[counts[0]])
        results[tree] = {
            str(n): {"seconds": stats([run["seconds"] for run in done]),
                     "peak_mb": max(run["peak_mb"] for run in done),
                     "files": done[-1]["files"], "exits": [run["exit"] for run in done],
                     f"ratio_to_{counts[0]}": statistics.median(run["seconds"] for run in done)
                     / base}
            for n, done in by_count.items()}
    path = write_results("outputs", {"against": args.against, "repeat": args.repeat,
                                     "command": f"python -m rodplan solve {CASE1.name} "
                                                "--agents N -q", "trees": results})
    print(f"written to {path}")
    for tree, by_count in results.items():
        for n, entry in by_count.items():
            print(f"{tree} N={n:>7}: {entry['seconds']['median']:6.2f} s "
                  f"({entry[f'ratio_to_{counts[0]}']:.2f}x N={counts[0]}), "
                  f"{entry['peak_mb']:.0f} MB, {entry['files']}")


if __name__ == "__main__":
    main()
