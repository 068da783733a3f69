"""`rodplan sweep` against hostile files and faults (issue 14).

Paths stay inside ``--out``; limits hold before any work; ``--resume`` keeps
only solutions whose certificate is recomputed and passes; SIGINT (Ctrl-C, to
the whole process group) and SIGTERM stop a sweep on a process pool or on Dask
with one line, exit 130 or 143, a complete table, no traceback, no worker
left, and no variant folder half-written.
"""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rodplan import sweep as sweep_module
from rodplan.cli import app
from rodplan.dsl.limits import MAX_WORKERS
from rodplan.recording import as_scenario
from rodplan.solvers.certificate import certify
from rodplan.solvers.solution_file import read_solution

HANG = 30.0
"""Seconds that tell bounded work from unbounded (reading /dev/zero, 10^12 agents):
a guard against a hang, not a measure of speed (benchmarks measure speed)."""

CASE1 = Path(__file__).resolve().parents[2] / "scenarios" / "paper_case1_ellipse.yaml"
runner = CliRunner()
linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc, forks")


def small(folder: Path, radii: list[float], name: str = "sweep.yaml") -> Path:
    """A sweep of Case 1 at degree (4, 4), one variant per sphere radius."""
    path = folder / name
    path.write_text(f"scenario: {CASE1}\nproduct:\n  discretization.degree: [[4, 4]]\n"
                    f"  obstacles[0].sphere.radius: {json.dumps(radii)}\n")
    return path


def table(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open() as handle:
        return list(csv.DictReader(handle))


def one_line(output: str) -> str:
    lines = output.strip().splitlines()
    assert len(lines) == 1, output
    assert "Traceback" not in output
    return lines[0]


# --------------------------------------------------------------------------- paths


def test_a_base_name_climbing_out_of_out_writes_nothing_anywhere(tmp_path):
    work = tmp_path / "a" / "b" / "c"
    work.mkdir(parents=True)
    (work / "base.yaml").write_text(re.sub(r"(?m)^name:.*$", 'name: "../../../x"',
                                           CASE1.read_text()))
    (work / "sweep.yaml").write_text("scenario: base.yaml\nproduct:\n  name: [harmless]\n"
                                     "  discretization.degree: [[4, 4]]\n")
    before = sorted(tmp_path.rglob("*"))
    result = runner.invoke(app, ["sweep", str(work / "sweep.yaml"), "--out", str(work / "out"),
                                 "--scheduler", "local:1", "--quiet"])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert line.startswith(f"{work / 'sweep.yaml'}:1:11: scenario: the base scenario's name")
    assert "'../../../x'" in line
    assert sorted(tmp_path.rglob("*")) == before  # not even the output folder


def test_a_variant_folder_that_is_a_link_out_is_refused_before_any_solve(tmp_path):
    path = small(tmp_path, [0.03])
    out = tmp_path / "out"
    out.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "paper_case1_ellipse-0000").symlink_to(elsewhere)
    result = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--scheduler",
                                 "local:1", "--quiet"])
    assert result.exit_code == 2
    line = one_line(result.output)
    assert line.startswith(f"{out / 'paper_case1_ellipse-0000'}: is a link to {elsewhere}")
    assert list(elsewhere.iterdir()) == []
    assert not (out / "results.csv").exists()


def test_a_file_where_a_variant_folder_goes_is_refused(tmp_path):
    path = small(tmp_path, [0.03])
    out = tmp_path / "out"
    out.mkdir()
    (out / "paper_case1_ellipse-0000").write_text("my notes\n")
    result = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 2
    assert "is a file, not a variant's folder" in one_line(result.output)
    assert (out / "paper_case1_ellipse-0000").read_text() == "my notes\n"


def test_out_an_existing_file_is_one_line_before_any_solve(tmp_path):
    path = small(tmp_path, [0.03])
    (tmp_path / "out").write_text("precious\n")
    result = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert "--out is a file" in one_line(result.output)
    assert (tmp_path / "out").read_text() == "precious\n"


@pytest.mark.skipif(sys.platform == "win32", reason="flock")
def test_a_folder_another_run_is_writing_is_refused_before_any_solve(tmp_path):
    from rodplan.outputs import locked

    path = small(tmp_path, [0.03])
    out = tmp_path / "out"
    out.mkdir()
    with locked(out):  # as a solve or sweep into the folder holds it
        result = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--quiet"])
    assert result.exit_code == 2
    assert "another rodplan run is writing" in one_line(result.output)
    assert list(out.iterdir()) == []


def test_variant_folders_are_checked_after_resolution(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    assert sweep_module.variant_folder(out, "v-0001") == out.resolve() / "v-0001"
    for name in ("..", "../x", "a/b", ".hidden", "/etc"):
        with pytest.raises(sweep_module.OutputError, match="cannot name a folder"):
            sweep_module.variant_folder(out, name)
    (out / "inside").mkdir()
    (out / "v-0002").symlink_to(out / "inside")  # a link, even to a folder of out
    with pytest.raises(sweep_module.OutputError, match="is a link to"):
        sweep_module.variant_folder(out, "v-0002")


# --------------------------------------------------------------------------- limits


def test_more_local_workers_than_the_limit_is_refused_before_the_file_is_read(tmp_path):
    result = runner.invoke(app, ["sweep", str(tmp_path / "missing.yaml"), "--scheduler",
                                 f"local:{MAX_WORKERS + 1}"])
    assert result.exit_code == 2
    flat = " ".join(re.sub(r"[\u2500-\u257f]", " ", result.output).split())  # typer's box
    assert f"local:{MAX_WORKERS + 1}: {MAX_WORKERS + 1} workers, more than the limit of " \
           f"{MAX_WORKERS}" in flat
    assert "Traceback" not in result.output


def test_local_takes_at_most_the_limit_of_workers(monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 10 * MAX_WORKERS)
    assert sweep_module.parse_scheduler("local") == ("local", MAX_WORKERS)
    assert sweep_module.parse_scheduler(f"local:{MAX_WORKERS}") == ("local", MAX_WORKERS)


def test_a_sweep_too_large_exits_2_at_once_without_an_output_folder(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {CASE1}\nproduct:\n"
                    + "".join(f"  obstacles[0].sphere.center[{i}]: {{start: 0, stop: 1, "
                              f"num: 10000}}\n" for i in range(3)))
    start = time.perf_counter()
    result = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "out")])
    assert time.perf_counter() - start < HANG
    assert result.exit_code == 2
    assert "the sweep has 1000000000000 variants, more than the limit" in one_line(result.output)
    assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- --resume


@linux
def test_resume_recertifies_and_solves_again_what_does_not_hold(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_module, "has_distributed", lambda: False)  # a process pool
    path = small(tmp_path, [0.02, 0.025, 0.03])
    out = tmp_path / "out"
    args = ["sweep", str(path), "--out", str(out), "--scheduler", "local:2", "--quiet"]
    first = runner.invoke(app, args, catch_exceptions=False)
    assert first.exit_code == 0, first.output
    names = [row["variant"] for row in table(out)]
    files = [out / name / "solution.json" for name in names]
    # 0: r moved into the sphere, still "solved" and with its passing certificate
    document = json.loads(files[0].read_text())
    center = as_scenario(document["scenario"]).obstacles[0].shape.center
    document["fields"]["r"] = [[list(center) for _ in row] for row in document["fields"]["r"]]
    assert document["status"] == "solved"
    assert document["certificate"]["passed"] is True
    files[0].write_text(json.dumps(document))
    # 1: cut short
    files[1].write_text(files[1].read_text()[:500])
    stamps = {file: file.stat().st_mtime_ns for file in files}
    again = runner.invoke(app, [*args, "--resume"], catch_exceptions=False)
    assert again.exit_code == 0, again.output
    assert "3 to run (3 written earlier: re-certified" in again.output
    assert "3 of 3 variants solved (1 kept from an earlier run)" in again.output
    assert files[2].stat().st_mtime_ns == stamps[files[2]]  # kept as it was
    for file in files[:2]:
        assert file.stat().st_mtime_ns != stamps[file]  # solved again
        solution, stored = read_solution(file)
        assert solution.status == "solved"
        assert certify(solution, as_scenario(stored)).passed
    rows = {row["variant"]: row for row in table(out)}
    assert rows[names[0]]["certified"] == "True"
    assert float(rows[names[0]]["margin obstacles[0] clearance (m) (min)"]) >= 0


def test_a_kept_row_carries_the_recomputed_certificate(tmp_path, case1_solved):
    from rodplan.solvers.solution_file import solution_document, write_solution

    solution, _ = case1_solved
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {CASE1}\nproduct: {{discretization.degree: [[4, 4]]}}\n")
    from rodplan.dsl.sweep import load_sweep, variants

    (variant,) = variants(load_sweep(path))
    task = sweep_module.task_of(variant, tmp_path, resume=True)
    document = solution_document(solution, variant.scenario, None,
                                 certificate=certify(solution, variant.scenario))
    document = {**document, "scenario": task.scenario}
    judged = next(entry for entry in document["certificate"]["entries"]
                  if entry["passed"] is not None)
    judged["margin"] = 123.0  # a claim, not a proof
    Path(task.folder).mkdir()
    write_solution(Path(task.folder) / "solution.json", document)
    row = sweep_module.finished_row(task)
    assert row is not None
    assert 123.0 not in [value for key, value in row.items() if key.startswith("margin ")]
    document["status"] = "infeasible"
    write_solution(Path(task.folder) / "solution.json", document)
    assert sweep_module.finished_row(task) is None  # not solved: run again
    (Path(task.folder) / "solution.json").unlink()
    os.mkfifo(Path(task.folder) / "solution.json")  # would block a reader
    assert sweep_module.finished_row(task) is None


# --------------------------------------------------------------------------- tidy


def test_tidy_removes_only_what_an_interrupted_write_left(tmp_path):
    made = tmp_path / "made"
    made.mkdir()
    (made / ".solution.json.abc123.tmp").write_text("{")
    sweep_module.tidy(made, made=True)
    assert not made.exists()
    earlier = tmp_path / "earlier"
    earlier.mkdir()
    (earlier / "solution.json").write_text("{}")
    (earlier / "notes.txt").write_text("mine")
    (earlier / ".solution.json.x.tmp").write_text("{")
    sweep_module.tidy(earlier, made=True)  # not empty: stays, with everything but the litter
    assert sorted(p.name for p in earlier.iterdir()) == ["notes.txt", "solution.json"]
    empty = tmp_path / "empty"
    empty.mkdir()
    sweep_module.tidy(empty, made=False)  # not ours to remove
    assert empty.is_dir()


def fake_run_task(task):
    time.sleep(0.05 if task.index == 0 else 30)
    return {"variant": task.name, "index": task.index, "status": "solved"}


@linux
def test_run_sweep_stops_between_results_on_an_interrupt(monkeypatch):
    import multiprocessing

    monkeypatch.setattr(sweep_module, "run_task", fake_run_task)
    tasks = [sweep_module.Task(i, f"v{i}", {}, {}, f"/nowhere/v{i}") for i in range(3)]
    recorded = []
    start = time.perf_counter()
    with sweep_module.QuietProcessPool(2, multiprocessing.get_context("fork")) as pool:
        with pytest.raises(sweep_module.SweepInterrupted) as caught:
            sweep_module.run_sweep(tasks, [], lambda rows: recorded.append(len(rows)), pool, 2,
                                   interrupted=lambda: signal.SIGTERM if recorded else None)
        pool.kill()
    assert caught.value.number == signal.SIGTERM
    assert recorded == [1]
    assert time.perf_counter() - start < HANG


# --------------------------------------------------------------------------- signals

LAUNCH = """\
import sys
import rodplan.sweep as sweep
if sys.argv[1] == "process":
    sweep.has_distributed = lambda: False
if sys.argv[2] == "slow-write":  # every write stops half-way: the worker is cut off in it
    import time
    from rodplan.solvers.files import atomic_path
    def write_solution(path, document):
        with atomic_path(path) as temporary:
            temporary.write_text('{"format": "rodplan.solution/1", "status": "sol')
            time.sleep(60)
    sweep.write_solution = write_solution
from rodplan.cli import main
sys.argv = ["rodplan", *sys.argv[3:]]
main()
"""
LINE = re.compile(r"^(\d+ variants: \d+ to run.*|running on \d+ (dask|process) worker\(s\)|"
                  r"paper_case1_ellipse-\d{4}: solved|interrupted \(SIG(INT|TERM)\): .*|"
                  r"\d+ of \d+ variants solved.*)$")
"""Every line a sweep may print: anything else (a warning, a traceback) is a fault."""


def launch(tmp_path: Path, sweep: Path, kind: str, *extra: str,
           mode: str = "plain") -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-c", LAUNCH, kind, mode, "sweep", str(sweep), "--out",
         str(tmp_path / "out"), "--scheduler", "local:2", "--quiet", *extra],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True)  # its own group: a Ctrl-C reaches it and its workers only


def descendants(pid: int) -> list[int]:
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parents[int(entry.name)] = int(
                    (entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError):
                continue
    found, frontier = [], [pid]
    while frontier:
        children = [child for child, parent in parents.items() if parent in frontier]
        found += children
        frontier = children
    return found


def alive(pid: int) -> bool:
    try:
        return (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0] \
            not in ("Z", "X")
    except OSError:
        return False


def wait_for(condition, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"not within {timeout} s"
        time.sleep(0.02)


def check_consistent(out: Path) -> list[dict[str, str]]:
    """The table parses, each row's variant has a whole solution, and no folder holds a
    temporary file or nothing at all."""
    rows = table(out)
    json.loads((out / "results.json").read_text())
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    for folder in (p for p in out.iterdir() if p.is_dir()):
        solution, _ = read_solution(folder / "solution.json")  # whole, or this raises
        assert solution.status == "solved"
    for row in rows:
        assert (out / row["variant"] / "solution.json").is_file()
    return rows


@linux
@pytest.mark.parametrize(("kind", "number", "group"), [
    ("process", signal.SIGINT, True), ("process", signal.SIGTERM, False),
    ("dask", signal.SIGINT, True), ("dask", signal.SIGTERM, False)])
def test_an_interrupt_stops_the_sweep_cleanly(tmp_path, kind, number, group):
    """Ctrl-C (SIGINT to the whole process group, as a terminal sends it) and SIGTERM (to
    the sweep's process alone, as `kill` sends it), once the first variant is written."""
    sweep = small(tmp_path, [0.02, 0.0225, 0.025, 0.0275, 0.03, 0.0325, 0.035, 0.0375])
    out = tmp_path / "out"
    process = launch(tmp_path, sweep, kind)
    wait_for(lambda: ((out / "results.csv").is_file() and table(out))
             or process.poll() is not None)  # the first result is in the table
    workers = descendants(process.pid)
    (os.killpg if group else os.kill)(process.pid, number)
    _, stderr = process.communicate(timeout=60)  # EOF: no process holds its stderr any more
    assert process.returncode == {signal.SIGINT: 130, signal.SIGTERM: 143}[number], stderr
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert [line for line in lines if not LINE.match(line)] == [], stderr
    assert lines[-1].startswith(f"interrupted ({signal.Signals(number).name}): ")
    rows = check_consistent(out)
    assert 1 <= len(rows) < 8
    assert f"{len(rows)} of 8 results kept" in lines[-1]
    assert workers
    wait_for(lambda: not any(alive(pid) for pid in workers), timeout=3)  # all gone
    if kind == "process" and number == signal.SIGTERM:  # and the rest runs on --resume
        again = launch(tmp_path, sweep, kind, "--resume")
        _, stderr = again.communicate(timeout=120)
        assert again.returncode == 0, stderr
        assert "Traceback" not in stderr
        assert len(check_consistent(out)) == 8


@linux
def test_a_successful_dask_sweep_prints_no_traceback(tmp_path):
    process = launch(tmp_path, small(tmp_path, [0.02, 0.03]), "dask")
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 0, stderr
    assert "Traceback" not in stderr
    assert [line for line in stderr.strip().splitlines() if not LINE.match(line)] == [], stderr
    assert "2 of 2 variants solved" in stdout


@linux
@pytest.mark.parametrize(("number", "group"), [(signal.SIGTERM, False), (signal.SIGINT, True)])
def test_a_variant_cut_off_in_its_write_leaves_no_partial_file(tmp_path, number, group):
    sweep = small(tmp_path, [0.02, 0.03])
    out = tmp_path / "out"
    earlier = out / "paper_case1_ellipse-0000"
    earlier.mkdir(parents=True)
    (earlier / "notes.txt").write_text("a user's notes\n")  # a folder that was there
    process = launch(tmp_path, sweep, "process", mode="slow-write")
    wait_for(lambda: len(list(out.glob("*/.solution.json.*.tmp"))) == 2
             or process.poll() is not None)
    (os.killpg if group else os.kill)(process.pid, number)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + number, stderr
    assert "Traceback" not in stderr
    assert not list(out.rglob("*.tmp"))
    assert sorted(p.name for p in out.iterdir()) == [earlier.name, "results.csv",
                                                      "results.json"]
    assert sorted(p.name for p in earlier.iterdir()) == ["notes.txt"]
    assert table(out) == []
