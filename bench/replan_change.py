"""A replanning change side by side: ``python bench/replan_change.py --old REV [--new REV]
[--case case1|disturbed] [--out NAME]``.

Runs one case of ``bench/replan.py`` (this checkout's) in fresh processes, each importing
the ``rodplan`` of a ``git worktree`` of one commit (``--old``; ``--new``, default ``HEAD``),
alternating old, new, ``--rounds`` times so that the load of a shared machine falls on
both.  Set ``OPENBLAS_NUM_THREADS=1``.

* ``case1`` (default): Case 1 at (6, 6), its sphere moved by 1 cm, 15 warm replans
  against cold plans; every run's warm median and 95th percentile, its parts (compile,
  solve, setup, certify) and cold median; the median of each commit's run medians and
  their ratio (old / new).
* ``disturbed``: the twelve disturbed closed loops; every run's wall time, replans,
  accepted ones, second solves, median and largest replan time after each loop's
  first and most iterations; the medians of the runs' wall times and their ratio.

Writes ``bench/results/replan-change.json`` (``--out NAME``: ``NAME.json``).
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
sys.path.insert(0, sys.argv[1])
import replan
if sys.argv[2] == "case1":
    result = replan.case1(int(sys.argv[3]))
    print(json.dumps({
        "median": result["warm_replan_seconds"]["median"],
        "p95": result["warm_replan_seconds"]["p95"],
        "iterations": result["warm_iterations"]["median"],
        "parts": {name: part["median"] for name, part in result["warm_parts_seconds"].items()},
        "cold": result["cold_plan_seconds"]["median"]}))
else:
    result = replan.disturbed()
    after = result["replan_seconds_after_the_first"]
    print(json.dumps({
        "wall_seconds": result["wall_seconds"], "replans": result["replans"],
        "accepted": result["accepted"], "second_solves": result["second_solves"],
        "polished": result["polished"],
        "replan_median": after["median"], "replan_max": after["max"],
        "most_iterations": result["most_iterations"]}))
"""


def run(root: Path, case: str, repeat: int) -> dict:
    """One run of ``case`` with the ``rodplan`` of the tree ``root`` (a fresh interpreter)."""
    env = os.environ | {"PYTHONPATH": str(import_path(root))}
    done = subprocess.run([sys.executable, "-c", CHILD, str(HERE), case, str(repeat)],
                          capture_output=True, text=True, env=env, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old", required=True, metavar="REV")
    parser.add_argument("--new", default="HEAD", metavar="REV")
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--case", choices=("case1", "disturbed"), default="case1")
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
                runs[name].append(run(roots[name], args.case, args.repeat))
                print(name, round_ + 1, json.dumps(runs[name][-1]), flush=True)
    finally:
        remove_views()
        for root in roots.values():
            remove_worktree(root)
    measure = "median" if args.case == "case1" else "wall_seconds"
    medians = {name: statistics.median(r[measure] for r in found) for name, found in runs.items()}
    path = write_results(args.out, {
        "old_commit": commits["old"], "new_commit": commits["new"],
        "case": args.case, "rounds": args.rounds, "repeat": args.repeat,
        "method": f"bench/replan.py {args.case} (this checkout's) in fresh processes "
                  "importing the rodplan of a worktree of each commit, alternating old, new; "
                  "medians of the runs' medians (disturbed: of their wall seconds)",
        "old": {"median_of_medians": medians["old"], "runs": runs["old"]},
        "new": {"median_of_medians": medians["new"], "runs": runs["new"]},
        "ratio": medians["old"] / medians["new"],
    })
    unit, scale = ("ms", 1e3) if args.case == "case1" else ("s", 1.0)
    print(f"old {medians['old'] * scale:.1f} {unit}, new {medians['new'] * scale:.1f} {unit}, "
          f"ratio {medians['old'] / medians['new']:.2f}; written to {path}")


if __name__ == "__main__":
    main()
