"""`rodplan sweep`: variants on Dask and process workers, tables, resume, failures, crashes."""

from __future__ import annotations

import csv
import json
import os
import signal
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rodplan import sweep as sweep_module
from rodplan.cli import app
from rodplan.dsl.sweep import load_sweep, variants
from rodplan.recording import as_scenario
from rodplan.solvers.certificate import certify
from rodplan.solvers.solution_file import read_solution

CASE1 = Path(__file__).resolve().parents[2] / "scenarios" / "paper_case1_ellipse.yaml"
TWELVE = """\
scenario: BASE
product:
  discretization.degree: [[3, 4], [4, 4]]
  obstacles[0].sphere.radius: {start: 0.02, stop: 0.035, num: 6}
"""
MIXED = """\
scenario: BASE
product:
  discretization.degree: [[4, 4]]
zip:
  obstacles[0].sphere.radius: [0.03, 0.03, -0.01]
  time.horizon: [free, 1.1, free]
"""
"""Three variants: solved, failed and invalid.  The second's horizon is too short for a
certified plan at every refinement tried but not provably (the pre-solve check needs at
least 1.046 s); on 4 patches IPOPT needs about as many iterations as a round may take to
find it infeasible, so the verdict follows rounding: infeasible, or not converged after a
third round (with MUMPS's AMD ordering).  A horizon below 1.046 s is invalid instead."""
runner = CliRunner()


def write(folder: Path, text: str) -> Path:
    path = folder / "sweep.yaml"
    path.write_text(text.replace("BASE", str(CASE1)))
    return path


def table(out: Path) -> list[dict[str, str]]:
    with (out / "results.csv").open() as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def twelve(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep")
    path = write(folder, TWELVE)
    out = folder / "out"
    result = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--scheduler",
                                 "local:2", "--quiet"], catch_exceptions=False)
    return path, out, result


def test_a_12_variant_sweep_on_two_dask_workers_matches_its_solutions(twelve):
    _, out, result = twelve
    assert result.exit_code == 0, result.output
    assert "running on 2 dask worker(s)" in result.output
    rows = table(out)
    assert [row["index"] for row in rows] == [str(i) for i in range(12)]
    assert {row["status"] for row in rows} == {"solved"}
    document = json.loads((out / "results.json").read_text())
    assert document["format"] == "rodplan.sweep/1"
    assert len(document["rows"]) == 12
    for row in rows:
        solution, stored = read_solution(out / row["variant"] / "solution.json")
        assert solution.status == row["status"]
        assert float(row["cost"]) == solution.objective
        assert float(row["horizon"]) == solution.horizon
        assert json.loads(row["discretization.degree"]) == list(solution.degree)
        scenario = as_scenario(stored)
        assert scenario.obstacles[0].shape.radius == pytest.approx(
            float(row["obstacles[0].sphere.radius"]))
        assert certify(solution, scenario).passed
        assert row["certified"] == "True"
        assert float(row["margin obstacles[0] clearance (m) (min)"]) >= 0


def test_the_same_sweep_resumed_solves_nothing_again(twelve):
    # every stored solution is re-certified on the workers (issue 14), none is re-solved
    path, out, _ = twelve
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/solution.json")}
    result = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--resume",
                                 "--scheduler", "local:2"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "12 variants: 12 to run (12 written earlier: re-certified" in result.output
    assert "12 of 12 variants solved (12 kept from an earlier run)" in result.output
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/solution.json")} == stamps
    assert len(table(out)) == 12


def test_an_infeasible_and_an_invalid_variant_are_reported_and_the_rest_runs(tmp_path):
    path = write(tmp_path, MIXED)
    out = tmp_path / "out"
    result = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--scheduler",
                                 "local:2", "--quiet"], catch_exceptions=False)
    assert result.exit_code == 3
    assert "obstacles[0].sphere.radius: in variant 2" in result.output
    rows = table(out)
    assert [row["status"] for row in rows[::2]] == ["solved", "invalid"]
    assert rows[1]["status"] in ("infeasible", "not_converged")  # see MIXED
    assert "too small (found -0.01" in rows[2]["error"]
    assert not (out / rows[2]["variant"]).exists()
    assert (out / rows[1]["variant"] / "solution.json").is_file()


def test_an_invalid_sweep_file_exits_2_without_traceback(tmp_path):
    path = write(tmp_path, "scenario: BASE\nprodct: {}\n")
    result = runner.invoke(app, ["sweep", str(path)])
    assert result.exit_code == 2
    assert "did you mean 'product'?" in result.output
    assert "Traceback" not in result.output


def test_a_remote_scheduler_without_dask_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setattr(sweep_module, "has_distributed", lambda: False)
    path = write(tmp_path, "scenario: BASE\nproduct: {bounds.speed: [0.3]}\n")
    result = runner.invoke(app, ["sweep", str(path), "--out", str(tmp_path / "o"),
                                 "--scheduler", "tcp://127.0.0.1:8786"])
    assert result.exit_code == 2
    assert 'pip install ".[distributed]"' in result.output
    result = runner.invoke(app, ["sweep", str(path), "--scheduler", "mars"])
    assert result.exit_code == 2
    assert "unknown scheduler 'mars'" in result.output


def _grandchildren() -> list[int]:
    """Pids of the processes whose parent is a child of this process (Dask's workers under
    their nannies; a process pool's workers are children, listed too)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            parents[int(entry.name)] = int(fields[1])
    def worker(pid: int) -> bool:  # not multiprocessing's resource tracker
        try:
            return b"resource_tracker" not in (Path("/proc") / str(pid) / "cmdline").read_bytes()
        except OSError:
            return False

    children = {pid for pid, parent in parents.items() if parent == os.getpid() and worker(pid)}
    return sorted(pid for pid, parent in parents.items() if parent in children and worker(pid)) \
        or sorted(children)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("dask", [True, False])
def test_killing_a_worker_loses_no_finished_result(tmp_path, dask):
    loaded = load_sweep(write(tmp_path, TWELVE.replace("num: 6", "num: 3")))
    out = tmp_path / "out"
    out.mkdir()
    tasks = [sweep_module.task_of(v, out) for v in variants(loaded)]
    recorded: list[list[dict]] = []
    killed: list[int] = []

    def record(rows):
        sweep_module.write_table(out, rows, "sweep.yaml")
        recorded.append([dict(row) for row in rows])
        if len(rows) == 1 and not killed:
            victims = _grandchildren()
            if victims:
                os.kill(victims[0], signal.SIGKILL)
                killed.append(victims[0])

    with sweep_module.executor("local:2", use_dask=dask) as (pool, workers, _):
        rows = sweep_module.run_sweep(tasks, [], record, pool, workers)
    assert killed
    assert len(rows) == len(tasks)
    first = recorded[0][0]
    final = {row["variant"]: row for row in table(out)}
    assert final[first["variant"]]["status"] == first["status"]  # kept
    assert set(final) == {task.name for task in tasks}
    assert sum(row["status"] == "solved" for row in rows) >= len(tasks) - 1


def test_warm_starts_come_from_the_nearest_finished_neighbour(tmp_path):
    loaded = load_sweep(write(tmp_path, TWELVE.replace("num: 6", "num: 2")
                              .replace("[[3, 4], [4, 4]]", "[[4, 4], [5, 5]]")))
    out = tmp_path / "out"
    out.mkdir()
    tasks = [sweep_module.task_of(v, out) for v in variants(loaded)]
    with sweep_module.executor("local:1", use_dask=False) as (pool, workers, _):
        rows = sweep_module.run_sweep(tasks, [], lambda rows: None, pool, workers,
                                      warm_start=True)
    by_index = {row["index"]: row for row in rows}
    assert by_index[0]["warm_start"] is None
    assert by_index[1]["warm_start"].endswith(f"{tasks[0].name}/solution.json")
    assert by_index[2]["warm_start"].endswith(f"{tasks[0].name}/solution.json")  # same radius
    assert all(row["status"] == "solved" for row in rows)


def test_a_running_dask_scheduler_is_used_by_its_address(tmp_path):
    from distributed import LocalCluster

    path = write(tmp_path, "scenario: BASE\nproduct: {discretization.degree: [[4, 4]]}\n")
    out = tmp_path / "out"
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        assert address.startswith("tcp://")
        result = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--scheduler",
                                     address, "--quiet"], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "running on 1 dask worker(s)" in result.output
    assert [row["status"] for row in table(out)] == ["solved"]


def fake_run_task(task):
    """Stands in for a solve: 'crash' kills its worker, the others sleep and succeed."""
    import time

    if task.values["kind"] == "crash":
        time.sleep(0.3)
        os._exit(1)
    time.sleep(0.1 if task.values["kind"] == "quick" else 1.0)
    return {"variant": task.name, "index": task.index, "status": "solved", **task.values}


def fake_tasks(kinds):
    return [sweep_module.Task(i, f"v{i}", {"kind": kind}, {}, f"/nowhere/v{i}")
            for i, kind in enumerate(kinds)]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forked workers")
def test_a_variant_that_kills_its_worker_fails_alone(monkeypatch):
    import concurrent.futures as cf

    monkeypatch.setattr(sweep_module, "run_task", fake_run_task)
    tasks = fake_tasks(["crash", "slow", "slow", "slow"])
    with cf.ProcessPoolExecutor(2, mp_context=__import__("multiprocessing")
                                .get_context("fork")) as pool:
        rows = sweep_module.run_sweep(tasks, [], lambda rows: None, pool, 2)
    status = {row["variant"]: (row["status"], row.get("error")) for row in rows}
    assert status == {"v0": ("failed", "the worker process died"), "v1": ("solved", None),
                      "v2": ("solved", None), "v3": ("solved", None)}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="forked workers")
def test_a_pool_broken_while_the_table_is_written_does_not_end_the_sweep(monkeypatch):
    import concurrent.futures as cf
    import time

    monkeypatch.setattr(sweep_module, "run_task", fake_run_task)
    tasks = fake_tasks(["quick", "crash", *(["slow"] * 4)])
    calls = []

    def slow_record(rows):  # the crash happens while the first row is being recorded
        calls.append(len(rows))
        if len(calls) == 1:
            time.sleep(0.6)

    with cf.ProcessPoolExecutor(2, mp_context=__import__("multiprocessing")
                                .get_context("fork")) as pool:
        rows = sweep_module.run_sweep(tasks, [], slow_record, pool, 1)
    assert len(rows) == len(tasks)
    assert [row["variant"] for row in rows if row["status"] != "solved"] == ["v1"]


def test_resume_keeps_warm_started_variants(tmp_path):
    path = write(tmp_path, TWELVE.replace("num: 6", "num: 2")
                 .replace("[[3, 4], [4, 4]]", "[[4, 4]]"))
    out = tmp_path / "out"
    first = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--scheduler",
                                "local:1", "--warm-start", "--quiet"], catch_exceptions=False)
    assert first.exit_code == 0, first.output
    warm = [row for row in table(out) if row["warm_start"]]
    assert warm
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("*/solution.json")}
    again = runner.invoke(app, ["sweep", str(path), "--out", str(out), "--resume",
                                "--scheduler", "local:1"], catch_exceptions=False)
    assert "(2 kept from an earlier run)" in again.output
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/solution.json")} == stamps
    assert [row["warm_start"] for row in table(out)] == [row["warm_start"]
                                                         for row in table(out)]
    assert table(out)[1]["warm_start"] == warm[0]["warm_start"]


def test_a_relative_warm_start_of_the_base_is_found_from_any_folder(tmp_path, monkeypatch,
                                                                     case1_solved):
    from rodplan.solvers.solution_file import solution_document, write_solution

    solution, scenario = case1_solved
    base_folder = tmp_path / "base"
    (base_folder / "earlier").mkdir(parents=True)
    write_solution(base_folder / "earlier" / "solution.json",
                   solution_document(solution, scenario, None))
    base = base_folder / "case.yaml"
    base.write_text(CASE1.read_text().replace(
        "discretization:", "solver:\n  initial_guess: earlier/solution.json\ndiscretization:"))
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {base}\nproduct: {{discretization.degree: [[4, 4]]}}\n")
    (variant,) = variants(load_sweep(path))
    assert variant.valid
    task = sweep_module.task_of(variant, tmp_path / "out")
    monkeypatch.chdir(tmp_path)  # a worker elsewhere
    row = sweep_module.run_task(task)
    assert row["status"] == "solved", row
    assert row["iterations"] < 50  # from the optimum (a cold start takes 73)
    assert Path(task.folder).is_absolute()


def test_errors_of_the_base_scenario_are_not_lost(tmp_path):
    base = tmp_path / "base.yaml"
    base.write_text(CASE1.read_text().replace("  speed: 0.35", "  speed: 0.35\n  speed: 0.3"))
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {base}\nproduct: {{bounds.angular_rate: [2.0]}}\n")
    result = runner.invoke(app, ["sweep", str(path)])
    assert result.exit_code == 2
    assert "duplicate key" in result.output
    path.write_text(f"scenario: {base}\nproduct: {{bounds.speed: [\x07]}}\n")
    result = runner.invoke(app, ["sweep", str(path)])
    assert result.exit_code == 2
    assert "Traceback" not in result.output
    assert "character YAML does not allow" in result.output


def test_the_table_is_rewritten_at_most_once_per_interval():
    written, now = [], [0.0]
    save = sweep_module.throttled(lambda rows: written.append(len(rows)), every=2.0,
                                  clock=lambda: now[0])
    for step, moment in enumerate([0.0, 0.5, 1.9, 2.0, 2.1, 5.0]):
        now[0] = moment
        save(list(range(step + 1)))
    assert written == [1, 4, 6]  # at 0, 2.0 and 5.0 s
