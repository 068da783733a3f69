"""Build and solve times of the paper's cases, this tree against an earlier commit.

``python bench/solve.py [--against REV] [--repeat N] [--max-time S] [--all] [--quick] [--out NAME]``
``python bench/solve.py --cli-only --against REV [--repeat N] --out NAME`` (the whole command only)

The earlier commit (``--against``, default ``745689e``, the state before the
certified transcription on r and theta) is checked out in a temporary
``git worktree``; each measurement runs in a fresh subprocess whose
``PYTHONPATH`` is that worktree (old) or a copy of this checkout (new; see
:func:`import_path` for trees that install as one package), and the runs
alternate old, new, old, new ... so that the load of a shared machine falls
on both alike.  One run loads the scenario, applies the case's
discretization, times ``compile_scenario`` (build), then solves with IPOPT
(the solver's own setup seconds, CasADi's derivatives, and solve seconds).

Cases: Case 1 at degrees (4, 4) to (10, 10) and (6, 6) with elevate 2 and with
split 2 x 2, the 10x helix at (6, 6), the obstacle course as shipped and
Case 2 at (6, 6) (infeasible on purpose); ``--all`` adds the paper-scale helix
at (12, 6) split 3 x 1.  Also the wall clock of the whole command
``rodplan solve scenarios/paper_case1_ellipse.yaml --no-record`` (this tree; both,
interleaved, with ``--cli-only``).

Writes ``bench/results/solve.json`` (``--out NAME``: ``NAME.json``): per case and tree
the median, min and max of the build, setup, solve and total seconds, the status, iterations, cost,
horizon and problem size, and old total / new total.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

SCRIPT = Path(__file__).resolve()
ROOT = SCRIPT.parents[1]
BASELINE = "745689e"
"""The state before the current work: the default of ``--against``."""

CASE1 = "paper_case1_ellipse.yaml"
VARIANTS = {
    "degree 4x4": {"degree": (4, 4)},
    "degree 6x6": {"degree": (6, 6)},
    "degree 8x8": {"degree": (8, 8)},
    "degree 10x10": {"degree": (10, 10)},
    "6x6 elevate 2": {"degree": (6, 6), "elevate": (2, 2)},
    "6x6 split 2x2": {"degree": (6, 6), "split": (2, 2)},
}
EXTRA = {
    "case2-10x 6x6": ("paper_case2_helix_10x.yaml", {"degree": (6, 6)}),
    "obstacle course": ("obstacle_course.yaml", {}),
    "case2 6x6 (infeasible)": ("paper_case2_helix.yaml", {"degree": (6, 6)}),
    # the brittle kinds of issue 13, each solved by default (split: auto) in the new tree
    "arc past a ball": ("arc_past_ball.yaml", {}),
    "gate between boxes": ("gate_between_boxes.yaml", {}),
    "baton turn": ("baton_turn.yaml", {}),
    "tight curl": ("tight_curl.yaml", {}),
    "strain without a lower limit": ("strain_no_lower_limit.yaml", {}),
}
SLOW = {
    # the paper-scale helix is only representable from degree 12, with 3 pieces along s
    "case2 12x6 split 3x1": ("paper_case2_helix_deg12.yaml", {}),
}
QUICK = ("degree 4x4", "degree 6x6")
TIMES = ("build", "setup", "solve", "total")


# --------------------------------------------------------------------------- one run (subprocess)


FLAT = False
"""Whether the tree this worker measures predates issue 15 (top-level ``dsl``, ``compiler``,
``solvers``): set by :func:`worker`.  Its modules are imported by their top-level names
first, since an editable install of this checkout answers for ``rodplan.*`` before
``PYTHONPATH`` is searched."""


def pipeline(name: str):
    """The module ``name`` of the tree this interpreter imports: ``rodplan.<name>`` where the
    tree installs everything under rodplan (since issue 15), else the top-level ``<name>``."""
    import importlib

    if FLAT:
        return importlib.import_module(name)
    try:
        return importlib.import_module(f"rodplan.{name}")
    except ModuleNotFoundError as error:
        if not (error.name or "").startswith("rodplan."):
            raise
        return importlib.import_module(name)


VIEWS: dict[Path, Path] = {}
"""Import folders made by :func:`import_path`, removed when the benchmark ends."""


def import_path(root: Path) -> Path:
    """The folder to put on ``PYTHONPATH`` so that a fresh interpreter imports the tree ``root``.

    Trees before issue 15 import as they lie (top-level ``dsl``, ``compiler``,
    ``solvers``, ``rodplan``).  Later trees keep ``app/``, ``dsl/``, ``compiler/``,
    ``solvers/`` and install them as ``rodplan``, ``rodplan.dsl``, ...: a folder of
    symbolic links gives that package without installing the tree.
    """
    if not (root / "app" / "__init__.py").is_file():
        return root
    if root not in VIEWS:
        view = Path(tempfile.mkdtemp(prefix="rodplan-import-"))
        package = view / "rodplan"
        package.mkdir()
        for entry in (root / "app").iterdir():
            if entry.name != "__pycache__":
                (package / entry.name).symlink_to(entry.resolve())
        for name in ("dsl", "compiler", "solvers"):
            (package / name).symlink_to((root / name).resolve())
        VIEWS[root] = view
    return VIEWS[root]


def remove_views() -> None:
    for view in VIEWS.values():
        shutil.rmtree(view, ignore_errors=True)
    VIEWS.clear()


def measure(scenario_path: str, update: dict[str, Any], max_time: float) -> dict[str, Any]:
    """One build and solve with whatever ``compiler``, ``dsl``, ``solvers`` import here.

    Where the tree has adaptive refinement (``solvers.refine``), the plan as
    ``rodplan solve`` makes it: every round, summed.  Otherwise what both trees
    offer: ``compile_scenario(scenario)`` and ``solve(nlp, "ipopt", ...)``.
    """
    compiler, dsl, solvers = (pipeline(name) for name in ("compiler", "dsl", "solvers"))
    compile_scenario = pipeline("compiler.compile").compile_scenario
    load_scenario = dsl.load_scenario
    backends = pipeline("solvers.backends")
    SolveOptions, solve = backends.SolveOptions, backends.solve
    try:
        solve_refined = pipeline("solvers.refine").solve_refined
    except ImportError:
        solve_refined = None

    scenario = load_scenario(Path(scenario_path))
    if update:
        update = {key: tuple(value) if isinstance(value, list) else value
                  for key, value in update.items()}
        scenario = scenario.model_copy(update={
            "discretization": scenario.discretization.model_copy(update=update)})
    rounds = 1
    start = time.perf_counter()
    edge_diagnostics = pipeline("compiler.presolve").edge_diagnostics

    if any(d.is_error for d in edge_diagnostics(scenario)):  # as rodplan solve: exit 2
        seconds = time.perf_counter() - start
        return {"build": seconds, "setup": 0.0, "solve": 0.0, "total": seconds,
                "status": "infeasible", "return_status": "proved before the solve",
                "iterations": 0, "objective": None, "horizon": None, "variables": None,
                "constraints": None, "rounds": 0,
                "modules": {module.__name__: str(Path(module.__file__).resolve().parent)
                            for module in (compiler, dsl, solvers)}}
    if solve_refined is not None:
        refined = solve_refined(scenario, SolveOptions(max_time=max_time))
        nlp, raw, build, rounds = (refined.nlp, refined.raw, refined.build_seconds,
                                   len(refined.rounds))
    else:
        start = time.perf_counter()
        nlp = compile_scenario(scenario)
        build = time.perf_counter() - start
        raw = solve(nlp, "ipopt", SolveOptions(max_time=max_time))
    horizon = raw.x[nlp.layout.block("horizon").slice][0] if "horizon" in nlp.layout else None
    return {
        "build": build,
        "setup": raw.setup_seconds,
        "solve": raw.solve_seconds,
        "total": build + raw.setup_seconds + raw.solve_seconds,
        "status": raw.status,
        "return_status": raw.return_status,
        "iterations": raw.iterations,
        "objective": None if raw.objective is None else float(raw.objective),
        "horizon": None if horizon is None else float(horizon),
        "variables": nlp.variables,
        "constraints": nlp.constraints,
        "rounds": rounds,
        "modules": {module.__name__: str(Path(module.__file__).resolve().parent)
                    for module in (compiler, dsl, solvers)},
    }


def measure_resolve(root: Path, repeat: int) -> dict[str, Any]:
    """Case 1 (6, 6) solved, then a variant with other numbers only (bounds, the sphere):
    built, and solved with the solver of the first (no derivative setup) cold; then from
    the first's primal-dual solution, once building the warm-start solver (its IPOPT
    options differ) and once more reusing it, as a sweep or a replanning loop does.
    New tree only (the old one has no parameters)."""
    import dataclasses

    compile_scenario = pipeline("compiler.compile").compile_scenario
    load_scenario = pipeline("dsl").load_scenario
    backends = pipeline("solvers.backends")
    Ipopt, SolveOptions = backends.Ipopt, backends.SolveOptions
    SolverCache, WarmStart = backends.SolverCache, backends.WarmStart

    base = load_scenario(root / "scenarios" / CASE1)
    sphere = base.obstacles[0]
    variant = base.model_copy(update={
        "bounds": base.bounds.model_copy(update={"speed": 0.33}),
        "obstacles": (sphere.model_copy(update={"sphere": sphere.shape.model_copy(
            update={"radius": 0.032, "center": (0.115, 0.05, 0.16)})}),)})
    out: dict[str, list[float]] = {"cold_first": [], "shared_cold": [], "warm_first": [],
                                   "shared_warm": []}
    iterations: dict[str, int] = {}
    for _ in range(repeat):
        cache = SolverCache()
        start = time.perf_counter()
        first = Ipopt().solve(compile_scenario(base), SolveOptions(), cache)
        out["cold_first"].append(time.perf_counter() - start)
        # warm_first builds the solver with IPOPT's warm-start options, shared_warm reuses it
        for label, warm in (("shared_cold", None), ("warm_first", WarmStart.of(first)),
                            ("shared_warm", WarmStart.of(first))):
            start = time.perf_counter()
            nlp = compile_scenario(variant)
            nlp = nlp if warm is None else dataclasses.replace(nlp, x0=first.x)
            raw = Ipopt().solve(nlp, SolveOptions(warm=warm), cache)
            out[label].append(time.perf_counter() - start)
            iterations[label] = raw.iterations
        iterations["cold_first"] = first.iterations
    return {label: {"seconds": stats(values), "iterations": iterations[label]}
            for label, values in out.items()}


def worker(spec: str, out: str) -> None:
    """``--worker SPEC OUT``: measure the run SPEC (JSON) and write the result to OUT."""
    global FLAT
    request = json.loads(spec)
    FLAT = not (Path(request["root"]) / "app" / "__init__.py").is_file()
    if request.get("resolve"):
        Path(out).write_text(json.dumps(measure_resolve(Path(request["root"]),
                                                        request["resolve"])))
        return
    result = measure(request["scenario"], request["update"], request["max_time"])
    root = Path(request["root"]).resolve()
    for name, folder in result["modules"].items():
        if not Path(folder).is_relative_to(root):
            raise RuntimeError(f"{name} imported from {folder}, not from {root}")
    Path(out).write_text(json.dumps(result))


# --------------------------------------------------------------------------- orchestration


def git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], check=True,
                          capture_output=True, text=True).stdout.rstrip("\n")


def run_tree(root: Path, scenario: str, update: dict[str, Any], max_time: float) -> dict[str, Any]:
    """One run in a fresh interpreter importing the project from ``root``.

    A scenario the tree does not ship (the old tree and the scenarios added since) is
    read from this checkout: the file is data, the same for both trees.
    """
    path = root / "scenarios" / scenario
    if not path.is_file():
        path = ROOT / "scenarios" / scenario
    spec = json.dumps({"root": str(root), "scenario": str(path),
                       "update": update, "max_time": max_time})
    handle, out = tempfile.mkstemp(prefix="rodplan-bench-", suffix=".json")
    os.close(handle)
    env = {**os.environ, "PYTHONPATH": str(import_path(root))}
    try:
        process = subprocess.run([sys.executable, str(SCRIPT), "--worker", spec, out],
                                 cwd=root, env=env, capture_output=True, text=True,
                                 timeout=max_time + 900)
        if process.returncode != 0:
            return {"error": process.stderr.strip().splitlines()[-1:] or
                    [f"exit {process.returncode}"]}
        return json.loads(Path(out).read_text())
    except subprocess.TimeoutExpired:
        return {"error": ["timed out"]}
    finally:
        Path(out).unlink(missing_ok=True)


def run_resolve(root: Path, repeat: int) -> dict[str, Any]:
    """:func:`measure_resolve` in a fresh interpreter importing the project from ``root``."""
    handle, out = tempfile.mkstemp(prefix="rodplan-bench-", suffix=".json")
    os.close(handle)
    try:
        subprocess.run([sys.executable, str(SCRIPT), "--worker",
                        json.dumps({"root": str(root), "resolve": repeat}), out],
                       cwd=root, env={**os.environ, "PYTHONPATH": str(import_path(root))},
                       check=True, timeout=900)
        return json.loads(Path(out).read_text())
    finally:
        Path(out).unlink(missing_ok=True)


def stats(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Median, min and max of the times; status, iterations, cost ... of the last good run."""
    good = [run for run in runs if "error" not in run]
    entry: dict[str, Any] = {f"{name}_seconds": stats([run[name] for run in good])
                             for name in TIMES}
    last = good[-1] if good else {}
    for key in ("status", "return_status", "iterations", "objective", "horizon",
                "variables", "constraints", "rounds"):
        entry[key] = last.get(key)
    statuses = sorted({run["status"] for run in good})
    iterations = sorted({run["iterations"] for run in good})
    if len(statuses) > 1 or len(iterations) > 1:
        entry["varied"] = {"statuses": statuses, "iterations": iterations}
    errors = [run["error"] for run in runs if "error" in run]
    if errors:
        entry["errors"] = errors
    entry["runs"] = len(good)
    return entry


def cases(quick: bool, everything: bool) -> dict[str, tuple[str, dict[str, Any]]]:
    chosen = {f"case1 {name}": (CASE1, update) for name, update in VARIANTS.items()
              if not quick or name in QUICK}
    if not quick:
        chosen.update(EXTRA)
        if everything:
            chosen.update(SLOW)
    return chosen


def snapshot(target: Path) -> str:
    """Copy this checkout's files as they are now (uncommitted edits too) into ``target``.

    Others may edit the checkout while the benchmark runs; every new run then
    measures this one copy.  Returns a SHA-256 of the copied files.
    """
    digest = hashlib.sha256()
    names = git("ls-files", "-z", "--cached", "--others", "--exclude-standard").split("\0")
    for name in sorted(filter(None, names)):
        source = ROOT / name
        if not source.is_file():
            continue  # deleted in the working tree
        data = source.read_bytes()
        digest.update(name.encode() + b"\0" + data)
        destination = target / name
        destination.parent.mkdir(parents=True, exist_ok=True)
        destination.write_bytes(data)
    return digest.hexdigest()


def remove_worktree(worktree: Path) -> None:
    try:
        git("worktree", "remove", "--force", str(worktree))
    except subprocess.CalledProcessError:
        shutil.rmtree(worktree, ignore_errors=True)
        git("worktree", "prune")


def time_cli(roots: dict[str, Path], repeat: int) -> dict[str, dict[str, Any]]:
    """Wall clock of ``rodplan solve scenarios/paper_case1_ellipse.yaml --no-record``, code
    from each tree of ``roots`` (by label), the trees interleaved in every repeat.

    Byte-code is written and used, as an installed package has it
    (``PYTHONDONTWRITEBYTECODE`` is dropped; a first untimed run per tree compiles)."""
    command = shutil.which("rodplan") or str(Path(sys.executable).parent / "rodplan")
    envs = {label: {**{key: value for key, value in os.environ.items()
                       if key != "PYTHONDONTWRITEBYTECODE"},
                    "PYTHONPATH": str(import_path(root))} for label, root in roots.items()}
    args = ["solve", f"scenarios/{CASE1}", "--no-record", "--out"]
    for label, root in roots.items():  # untimed: byte-compiles
        with tempfile.TemporaryDirectory(prefix="rodplan-bench-") as out:
            subprocess.run([command, *args, out], cwd=root, env=envs[label],
                           capture_output=True, check=False)
    seconds: dict[str, list[float]] = {label: [] for label in roots}
    codes: dict[str, list[int]] = {label: [] for label in roots}
    for _ in range(repeat):
        for label, root in roots.items():
            with tempfile.TemporaryDirectory(prefix="rodplan-bench-") as out:
                start = time.perf_counter()
                process = subprocess.run([command, *args, out], cwd=root, env=envs[label],
                                         capture_output=True, text=True)
                seconds[label].append(time.perf_counter() - start)
                codes[label].append(process.returncode)
            print(f"  {label:4s} rodplan solve {seconds[label][-1]:6.2f} s  "
                  f"exit {codes[label][-1]}", flush=True)
    return {label: {"command": f"rodplan solve scenarios/{CASE1} --out <tmp> --no-record",
                    "wall_seconds": stats(seconds[label]), "exit_codes": codes[label]}
            for label in roots}


def cell(entry: dict[str, Any], key: str) -> str:
    value = entry.get(key)
    if key == "total":
        seconds = entry["total_seconds"]
        return "error" if seconds is None else f"{seconds['median']:.2f} s"
    if value is None:
        return "-"
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def table(results: dict[str, dict[str, Any]]) -> str:
    lines = ["| case | old total | new total | ratio | old iterations | new iterations "
             "| old status | new status | old cost | new cost |",
             "|---|---:|---:|---:|---:|---:|---|---|---:|---:|"]
    for label, entry in results.items():
        old, new = entry["old"], entry["new"]
        ratio = "-" if entry["ratio"] is None else f"{entry['ratio']:.2f}"
        lines.append(f"| {label} | {cell(old, 'total')} | {cell(new, 'total')} | {ratio} "
                     f"| {cell(old, 'iterations')} | {cell(new, 'iterations')} "
                     f"| {cell(old, 'status')} | {cell(new, 'status')} "
                     f"| {cell(old, 'objective')} | {cell(new, 'objective')} |")
    return "\n".join(lines)


def compare(old_root: Path, new_root: Path, chosen: dict[str, tuple[str, dict[str, Any]]],
            repeat: int, max_time: float) -> dict[str, dict[str, Any]]:
    results = {}
    for label, (scenario, update) in chosen.items():
        runs: dict[str, list[dict[str, Any]]] = {"old": [], "new": []}
        for index in range(repeat):
            for tree, root in (("old", old_root), ("new", new_root)):
                run = run_tree(root, scenario, update, max_time)
                runs[tree].append(run)
                detail = (f"error {run['error']}" if "error" in run else
                          f"total {run['total']:7.2f} s  {run['status']:13s} "
                          f"iter {run['iterations']:4d}")
                print(f"{label:24s} {index + 1}/{repeat} {tree}  {detail}", flush=True)
        old_file = old_root / "scenarios" / scenario
        same_input = not old_file.is_file() or old_file.read_bytes() == \
            (new_root / "scenarios" / scenario).read_bytes()
        old, new = summary(runs["old"]), summary(runs["new"])
        ratio = (old["total_seconds"]["median"] / new["total_seconds"]["median"]
                 if old["total_seconds"] and new["total_seconds"] else None)
        results[label] = {"scenario": f"scenarios/{scenario}",
                          "discretization": update, "same_scenario_file": same_input,
                          "old": old, "new": new, "ratio": ratio}
    return results


def terminate(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def run_cli_only(args: argparse.Namespace) -> None:
    """``--cli-only``: the whole ``rodplan solve`` of this checkout against ``--against``."""
    from harness import write_results

    old_commit = git("rev-parse", "--verify", f"{args.against}^{{commit}}")
    old_root = Path(tempfile.mkdtemp(prefix="rodplan-old-"))
    new_root = Path(tempfile.mkdtemp(prefix="rodplan-new-"))
    try:
        git("worktree", "add", "--detach", str(old_root), old_commit)
        digest = snapshot(new_root)
        cli = time_cli({"old": old_root, "new": new_root}, args.repeat)
    finally:
        remove_views()
        remove_worktree(old_root)
        shutil.rmtree(new_root, ignore_errors=True)
    old, new = (cli[label]["wall_seconds"]["median"] for label in ("old", "new"))
    path = write_results(args.out, {
        "against": args.against, "old_commit": old_commit,
        "new_commit": git("rev-parse", "HEAD"), "new_snapshot_sha256": digest,
        "repeat": args.repeat,
        "method": "each run a fresh rodplan solve process importing the old commit's "
                  "worktree or a copy of this checkout (uncommitted edits included), "
                  "interleaved old, new per repeat; byte-code written and used",
        "rodplan_solve_case1": cli, "ratio": old / new})
    print(f"old {old:.3f} s, new {new:.3f} s, ratio {old / new:.2f}; written to {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--against", default=BASELINE, metavar="REV",
                        help=f"earlier commit to compare with (default {BASELINE})")
    parser.add_argument("--new", metavar="REV",
                        help="measure this commit instead of the checkout as it is at the start")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--max-time", type=float, default=60.0, help="seconds per solve")
    parser.add_argument("--all", action="store_true",
                        help="also the paper-scale helix at (12, 6) split 3 x 1 (slow)")
    parser.add_argument("--quick", action="store_true",
                        help="check the script: 1 repeat, Case 1 at 4x4 and 6x6")
    parser.add_argument("--cli-only", action="store_true",
                        help="only the whole command, this tree against --against, into "
                             "NAME.json")
    parser.add_argument("--resolve-only", action="store_true",
                        help="only the re-solve of Case 1 with other numbers, into the saved "
                             "results")
    parser.add_argument("--out", default="solve", metavar="NAME",
                        help="results file bench/results/NAME.json (default solve; e.g. "
                             "solve-change for a change against the commit before it)")
    parser.add_argument("--worker", nargs=2, metavar=("SPEC", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(*args.worker)
        return

    sys.path.insert(0, str(SCRIPT.parent))
    from harness import RESULTS, machine, write_results

    if args.resolve_only:
        saved = json.loads((RESULTS / "solve.json").read_text())
        saved.pop("machine", None)
        try:
            saved["resolve_case1"] = resolve = run_resolve(ROOT, max(args.repeat, 3))
        finally:
            remove_views()
        saved["resolve_commit"] = git("rev-parse", "HEAD")
        print(f"written to {write_results('solve', saved)}")
        for label, entry in resolve.items():
            print(f"Case 1 (6, 6) {label.replace('_', ' ')}: median "
                  f"{entry['seconds']['median']:.3f} s, {entry['iterations']} iterations")
        return

    if args.cli_only:
        run_cli_only(args)
        return

    repeat = 1 if args.quick else args.repeat
    old_commit = git("rev-parse", "--verify", f"{args.against}^{{commit}}")
    new_commit = git("rev-parse", "--verify", f"{args.new or 'HEAD'}^{{commit}}")
    dirty = [] if args.new else git(
        "status", "--porcelain", "--", "app", "compiler", "dsl", "solvers",
        "scenarios").splitlines()
    print(machine())
    signal.signal(signal.SIGTERM, terminate)
    old_root = Path(tempfile.mkdtemp(prefix="rodplan-old-"))
    new_root = Path(tempfile.mkdtemp(prefix="rodplan-new-"))
    try:
        git("worktree", "add", "--detach", str(old_root), old_commit)
        if args.new:
            git("worktree", "add", "--detach", str(new_root), new_commit)
            new_digest = None
        else:
            new_digest = snapshot(new_root)
        print(f"old {old_commit} ({args.against}), new {new_commit}"
              f"{' + uncommitted changes (snapshot at start)' if dirty else ''}", flush=True)
        results = compare(old_root, new_root, cases(args.quick, args.all), repeat,
                          args.max_time)
        cli = time_cli({"new": new_root}, repeat)["new"]
        resolve = run_resolve(new_root, max(repeat, 3))
    finally:
        remove_views()
        remove_worktree(old_root)
        if args.new:
            remove_worktree(new_root)
        else:
            shutil.rmtree(new_root, ignore_errors=True)
    path = write_results(args.out, {
        "against": args.against,
        "old_commit": old_commit,
        "new_commit": new_commit,
        "new_uncommitted": dirty,
        "new_snapshot_sha256": new_digest,
        "repeat": repeat,
        "max_time": args.max_time,
        "method": "each run a fresh subprocess importing compiler, dsl, solvers from a "
                  "worktree of the old commit or from a copy of this checkout taken at the "
                  "start (uncommitted edits included; a worktree with --new REV); runs "
                  "interleaved old, new per repeat; total = build + setup + solve; "
                  "ratio = old total median / new total median",
        "cases": results,
        "rodplan_solve_case1": cli,
        "resolve_case1": resolve,
    })
    print()
    print(table(results))
    print()
    wall = cli["wall_seconds"]
    print(f"rodplan solve {CASE1} (new): median {wall['median']:.2f} s "
          f"(min {wall['min']:.2f}, max {wall['max']:.2f}), exit codes {cli['exit_codes']}")
    for label, entry in resolve.items():
        print(f"Case 1 (6, 6) {label.replace('_', ' ')}: median "
              f"{entry['seconds']['median']:.3f} s, {entry['iterations']} iterations")
    print(f"written to {path}")


if __name__ == "__main__":
    main()
