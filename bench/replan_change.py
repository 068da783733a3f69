"""A replanning change side by side: ``python bench/replan_change.py --old REV [--new REV]
[--out NAME]``.

Runs ``bench/replan.py``'s first case (Case 1 at (6, 6), its sphere moved by 1 cm, 15 warm
replans against cold plans) in fresh processes, each importing a ``git worktree`` of one
commit (``--old``; ``--new``, default ``HEAD``), alternating old, new, ``--rounds`` times so
that the load of a shared machine falls on both.  Set ``OPENBLAS_NUM_THREADS=1``.

Writes ``bench/results/replan-change.json`` (``--out NAME``: ``NAME.json``): every run's
warm median and 95th percentile,
its parts (compile, solve, setup, certify) and cold median, the median of each commit's
run medians and their ratio (old / new).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from harness import write_results  # noqa: E402
from solve import git, import_path, remove_views, remove_worktree  # noqa: E402

CHILD = r"""
import json, sys
sys.path.insert(0, sys.argv[1] + "/bench")
import replan
result = replan.case1(int(sys.argv[2]))
print(json.dumps({
    "median": result["warm_replan_seconds"]["median"],
    "p95": result["warm_replan_seconds"]["p95"],
    "iterations": result["warm_iterations"]["median"],
    "parts": {name: part["median"] for name, part in result["warm_parts_seconds"].items()},
    "cold": result["cold_plan_seconds"]["median"]}))
"""


def run(root: Path, repeat: int) -> dict:
    """One run of the case with the tree ``root`` (a fresh interpreter)."""
    env = os.environ | {"PYTHONPATH": str(import_path(root))}
    done = subprocess.run([sys.executable, "-c", CHILD, str(root), str(repeat)],
                          capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", required=True, metavar="REV")
    parser.add_argument("--new", default="HEAD", metavar="REV")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--out", default="replan-change", metavar="NAME",
                        help="results file bench/results/NAME.json (default replan-change)")
    args = parser.parse_args()
    commits = {name: git("rev-parse", "--verify", f"{rev}^{{commit}}")
               for name, rev in (("old", args.old), ("new", args.new))}
    roots = {name: Path(tempfile.mkdtemp(prefix=f"rodplan-{name}-")) for name in commits}
    runs: dict[str, list[dict]] = {"old": [], "new": []}
    try:
        for name, commit in commits.items():
            git("worktree", "add", "--detach", str(roots[name]), commit)
        for round_ in range(args.rounds):
            for name in ("old", "new"):
                runs[name].append(run(roots[name], args.repeat))
                print(name, round_ + 1, json.dumps(runs[name][-1]), flush=True)
    finally:
        remove_views()
        for root in roots.values():
            remove_worktree(root)
    medians = {name: statistics.median(r["median"] for r in found) for name, found in runs.items()}
    path = write_results(args.out, {
        "old_commit": commits["old"], "new_commit": commits["new"],
        "rounds": args.rounds, "repeat": args.repeat,
        "method": "bench/replan.py case1 in fresh processes importing a worktree of each "
                  "commit, alternating old, new; medians of the runs' medians",
        "old": {"median_of_medians": medians["old"], "runs": runs["old"]},
        "new": {"median_of_medians": medians["new"], "runs": runs["new"]},
        "ratio": medians["old"] / medians["new"],
    })
    print(f"old {medians['old'] * 1e3:.1f} ms, new {medians['new'] * 1e3:.1f} ms, ratio "
          f"{medians['old'] / medians['new']:.2f}; written to {path}")


if __name__ == "__main__":
    main()
