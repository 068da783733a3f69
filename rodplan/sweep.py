"""Run the variants of a sweep as tasks: local processes, a local Dask cluster, or a remote one.

A variant becomes a :class:`Task` (plain, picklable data: the normalized
scenario, its folder, an optional warm start).  :func:`run_task` is what a
worker runs: the whole :func:`rodplan.pipeline.plan`, the variant's
``solution.json`` written atomically, and one result row returned.
:func:`run_sweep` keeps at most a few tasks per worker in flight, records each
row as it comes (``results.csv`` and ``results.json``, rewritten atomically),
and goes on when a variant fails or crashes its worker.

Schedulers (:func:`executor`): ``local`` (one worker per core) or ``local:N``
use a ``distributed.LocalCluster`` when Dask is installed, else a process
pool; ``tcp://HOST:PORT`` connects a ``distributed.Client`` to a running
scheduler.  Both are driven through the ``concurrent.futures`` interface.
"""

from __future__ import annotations

import concurrent.futures as futures
import csv
import io
import json
import logging
import math
import os
import time
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from compiler.compile import resolve
from dsl import Scenario
from dsl.sweep import Variant
from rodplan.pipeline import plan
from solvers.files import atomic_write_text
from solvers.solution_file import SolutionFileError, load_document, write_solution

DISTRIBUTED_HINT = 'Dask is not installed: pip install "rodplan[distributed]"'
RESULTS_JSON = "results.json"
RESULTS_CSV = "results.csv"
SOLUTION = "solution.json"
BASE_COLUMNS = ("variant", "index", "status", "return_status", "horizon", "cost", "iterations",
                "build_seconds", "setup_seconds", "solve_seconds", "certified", "warm_start",
                "error")


class SchedulerError(ValueError):
    """A ``--scheduler`` that cannot be used (unknown form, or Dask missing)."""


@dataclass(frozen=True)
class Task:
    """What a worker needs to run one variant (plain data: it is pickled)."""

    index: int
    name: str
    values: dict[str, Any]
    scenario: dict[str, Any]
    folder: str
    warm_start: str | None = None


def task_of(variant: Variant, out: Path) -> Task:
    """The task of a valid variant, its solution to be written to ``out/<name>/``.

    Paths are made absolute (the output folder, and a warm-start file the base
    scenario names relative to its own folder), so that a worker in another
    working folder, or on another machine with the same file system, finds them.
    """
    scenario = variant.scenario
    assert scenario is not None
    data = scenario.model_dump(mode="json")
    guess = scenario.solver.warm_start_path
    if guess is not None:
        base = Path(scenario.source_file).parent if scenario.source_file else None
        data["solver"] = {**data["solver"], "initial_guess": str(resolve(guess, base).resolve())}
    return Task(variant.index, variant.name, variant.values, data,
                str((out / variant.name).resolve()))


# --------------------------------------------------------------------------- rows


def _margin_columns(document: dict[str, Any]) -> dict[str, Any]:
    """``margin <key> <quantity> (<kind>)`` of every judged certificate entry."""
    out = {}
    for entry in (document.get("certificate") or {}).get("entries", []):
        if entry.get("passed") is None:
            continue
        out[f"margin {entry['key']} {entry['quantity']} ({entry['kind']})"] = entry["margin"]
    return out


def row_of(task: Task, document: dict[str, Any]) -> dict[str, Any]:
    """The result row of a written solution document."""
    solver = document.get("solver", {})
    certificate = document.get("certificate")
    return {
        "variant": task.name, "index": task.index, **task.values,
        "status": document["status"], "return_status": solver.get("return_status"),
        "horizon": document.get("horizon"), "cost": solver.get("objective"),
        "iterations": solver.get("iterations"), "build_seconds": solver.get("build_seconds"),
        "setup_seconds": solver.get("setup_seconds"), "solve_seconds": solver.get("solve_seconds"),
        "certified": None if certificate is None else bool(certificate.get("passed")),
        "warm_start": document.get("warm_start"), "error": None,
        **_margin_columns(document),
    }


def failed_row(index: int, name: str, values: dict[str, Any], status: str, error: str,
               warm_start: str | None = None) -> dict[str, Any]:
    """The row of a variant that produced no solution (``invalid``, or ``failed``)."""
    return {"variant": name, "index": index, **values, "status": status, "error": error,
            "warm_start": warm_start}


def run_task(task: Task) -> dict[str, Any]:
    """Solve one variant and write its ``solution.json``; return its row.

    A failure inside the pipeline becomes a ``failed`` row with the error (and
    no solution file); only a crash of the worker itself escapes.
    """
    scenario = Scenario.model_validate(task.scenario)
    if task.warm_start is not None:
        scenario = scenario.model_copy(update={"solver": scenario.solver.model_copy(
            update={"initial_guess": task.warm_start})})
    try:
        planned = plan(scenario)
    except Exception as error:  # a variant's failure is data, not the sweep's end
        detail = "".join(traceback.format_exception_only(type(error), error)).strip()
        return failed_row(task.index, task.name, task.values, "failed", detail,
                          task.warm_start)
    # the variant's own scenario: a warm start is how it was solved, not what it is
    document = {**planned.document, "scenario": task.scenario,
                "warm_start": task.warm_start}
    folder = Path(task.folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_solution(folder / SOLUTION, document)
    return row_of(task, document)


def finished_row(task: Task) -> dict[str, Any] | None:
    """The row of a variant already solved by an earlier run of the same sweep, if any.

    The solution must be readable and hold exactly this variant's scenario.
    """
    path = Path(task.folder) / SOLUTION
    if not path.is_file():
        return None
    try:
        document = load_document(path)
    except SolutionFileError:
        return None
    if document.get("scenario") != task.scenario:
        return None
    return row_of(task, document)


# --------------------------------------------------------------------------- the table


def columns(rows: list[dict[str, Any]]) -> list[str]:
    """Every column of the rows: the base ones, the swept values, then the margins."""
    seen = list(BASE_COLUMNS[:2])
    for row in rows:
        for key in row:
            if key not in seen and key not in BASE_COLUMNS and not key.startswith("margin "):
                seen.append(key)
    seen += list(BASE_COLUMNS[2:])
    for row in rows:
        seen += [key for key in row if key.startswith("margin ") and key not in seen]
    return seen


def _cell(value: Any) -> Any:
    if isinstance(value, list | tuple | dict):
        return json.dumps(value)
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return ""
    return value


def throttled(write: Callable[[list[dict[str, Any]]], None], every: float = 2.0,
              clock: Callable[[], float] = time.monotonic
              ) -> Callable[[list[dict[str, Any]]], None]:
    """``write`` at most once every ``every`` seconds; the caller writes the last rows.

    Rewriting the whole table after each of thousands of variants costs time
    quadratic in their number; every finished solution is on disk at once
    anyway, and ``--resume`` finds it.
    """
    last = -math.inf

    def call(rows: list[dict[str, Any]]) -> None:
        nonlocal last
        now = clock()
        if now - last >= every:
            write(rows)
            last = now

    return call


def write_table(out: Path, rows: list[dict[str, Any]], sweep_file: str) -> None:
    """``results.json`` and ``results.csv`` of the rows so far, each written atomically."""
    ordered = sorted(rows, key=lambda row: row["index"])
    names = columns(ordered)
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=names, lineterminator="\n")
    writer.writeheader()
    for row in ordered:
        writer.writerow({name: _cell(row.get(name)) for name in names})
    atomic_write_text(out / RESULTS_CSV, text.getvalue())
    document = {"format": "rodplan.sweep/1", "sweep": sweep_file, "columns": names,
                "rows": [_json_row(row) for row in ordered]}
    atomic_write_text(out / RESULTS_JSON, json.dumps(document, indent=1, allow_nan=False) + "\n")


def _json_row(row: dict[str, Any]) -> dict[str, Any]:
    return {key: (None if isinstance(value, float) and not math.isfinite(value) else value)
            for key, value in row.items()}


# --------------------------------------------------------------------------- schedulers


def parse_scheduler(text: str) -> tuple[str, int | str]:
    """``local`` -> ("local", cores), ``local:N`` -> ("local", N), ``tcp://...`` -> ("tcp", it)."""
    if text == "local":
        return "local", max(1, os.cpu_count() or 1)
    if text.startswith("local:"):
        try:
            count = int(text.removeprefix("local:"))
        except ValueError:
            count = 0
        if count < 1:
            raise SchedulerError(f"expected local:N with N >= 1 workers, found {text!r}")
        return "local", count
    if text.startswith("tcp://"):
        return "tcp", text
    raise SchedulerError(f"unknown scheduler {text!r}; expected local, local:N or "
                         "tcp://HOST:PORT")


def has_distributed() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


@contextmanager
def executor(scheduler: str, use_dask: bool | None = None
             ) -> Iterator[tuple[futures.Executor, int, str]]:
    """A ``concurrent.futures`` executor for the scheduler: ``(executor, workers, kind)``.

    ``kind`` is ``"dask"`` or ``"process"``; ``use_dask`` forces the choice
    for ``local`` (default: Dask when it is installed).
    """
    kind, target = parse_scheduler(scheduler)
    dask = has_distributed() if use_dask is None else use_dask
    if kind == "tcp" and not has_distributed():
        raise SchedulerError(f"{scheduler}: {DISTRIBUTED_HINT}")
    if kind == "local" and not dask:
        with futures.ProcessPoolExecutor(max_workers=int(target)) as pool:
            yield pool, int(target), "process"
        return
    from distributed import Client, LocalCluster

    if kind == "local":
        cluster = LocalCluster(n_workers=int(target), threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        cluster = None
        client = Client(str(target), timeout=10)
    try:
        workers = max(1, len(client.scheduler_info().get("workers", {})))
        yield client.get_executor(pure=False), workers, "dask"
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


# --------------------------------------------------------------------------- warm starts


def _numbers(value: Any) -> list[float]:
    if isinstance(value, bool):
        return [float(value)]
    if isinstance(value, int | float):
        return [float(value)]
    if isinstance(value, list | tuple):
        return [number for item in value for number in _numbers(item)]
    return []


def nearest(task: Task, finished: list[Task], spans: dict[str, float]) -> Task | None:
    """The finished task closest to ``task`` in the swept values (each scaled by its span)."""
    best, distance = None, math.inf
    for other in finished:
        total = 0.0
        for key, value in task.values.items():
            a, b = _numbers(value), _numbers(other.values.get(key))
            if a and len(a) == len(b):
                total += sum(((x - y) / spans.get(key, 1.0)) ** 2 for x, y in zip(a, b,
                                                                                   strict=True))
            else:
                total += 0.0 if value == other.values.get(key) else 1.0
        if total < distance:
            best, distance = other, total
    return best


def spans_of(tasks: list[Task]) -> dict[str, float]:
    """The range of each swept numeric value over the tasks (1 when it does not vary)."""
    spans: dict[str, float] = {}
    for key in {key for task in tasks for key in task.values}:
        numbers = [number for task in tasks for number in _numbers(task.values.get(key))]
        span = (max(numbers) - min(numbers)) if numbers else 0.0
        spans[key] = span if span > 0 else 1.0
    return spans


# --------------------------------------------------------------------------- the loop


@dataclass
class Progress:
    """Counts of a running sweep, for the progress display."""

    total: int
    done: int = 0
    solved: int = 0
    failed: int = 0
    running: int = 0
    started: float = 0.0


def run_sweep(
    tasks: list[Task],
    rows: list[dict[str, Any]],
    record: Callable[[list[dict[str, Any]]], None],
    submit_to: futures.Executor,
    workers: int,
    warm_start: bool = False,
    report: Callable[[Progress, dict[str, Any] | None], None] | None = None,
    retries: int = 1,
) -> list[dict[str, Any]]:
    """Run ``tasks`` on the executor; every finished row is added to ``rows`` and
    ``record(rows)`` is called at once (so an interruption loses only the running ones).

    With ``warm_start``, each task is submitted when a worker is free and
    starts from the solution of its nearest finished, solved neighbour.  When
    a process pool breaks (a worker died), it is rebuilt, and every task that
    was in flight on it becomes a suspect, run again alone: only a task that
    breaks the pool when alone is charged, and after ``retries`` such crashes
    it is recorded ``failed``.  (Dask reschedules a dead worker's tasks by
    itself and reports a task that kills workers repeatedly as an error.)
    """
    progress = Progress(total=len(tasks) + len(rows), done=len(rows),
                        solved=sum(row["status"] == "solved" for row in rows),
                        failed=sum(row["status"] != "solved" for row in rows),
                        started=time.perf_counter())
    pending = list(tasks)
    suspects: list[Task] = []  # in flight when a pool broke: run alone, one at a time
    solved_tasks: list[Task] = []
    spans = spans_of(tasks)
    running: dict[futures.Future, tuple[Task, futures.Executor, bool]] = {}
    crashes: dict[int, int] = {}
    capacity = max(1, workers) * (1 if warm_start else 2)
    state = {"pool": submit_to}

    def rebuild(broken: futures.Executor) -> None:
        if broken is state["pool"]:
            state["pool"] = _rebuilt(broken, shut=broken is not submit_to)

    def submit(task: Task, alone: bool) -> None:
        if warm_start and task.warm_start is None:
            neighbour = nearest(task, solved_tasks, spans)
            if neighbour is not None:
                task = replace(task, warm_start=str(Path(neighbour.folder) / SOLUTION))
        for _ in range(2):
            pool = state["pool"]
            try:
                running[pool.submit(run_task, task)] = (task, pool, alone)
                return
            except BrokenProcessPool:  # a worker died since the last wait
                rebuild(pool)
        raise RuntimeError("the process pool keeps breaking")

    def finish(task: Task, row: dict[str, Any]) -> None:
        rows.append(row)
        progress.done += 1
        if row["status"] == "solved":
            progress.solved += 1
            solved_tasks.append(task)
        else:
            progress.failed += 1
        record(rows)

    def crashed(task: Task, alone: bool) -> dict[str, Any] | None:
        """A task whose pool broke: a suspect if it was not alone, else charged a crash."""
        if not alone:
            suspects.append(task)
            return None
        crashes[task.index] = crashes.get(task.index, 0) + 1
        if crashes[task.index] <= retries:
            suspects.append(task)
            return None
        return failed_row(task.index, task.name, task.values, "failed",
                          "the worker process died", task.warm_start)

    try:
        while pending or running or suspects:
            if suspects and not running:
                submit(suspects.pop(0), alone=True)
            while not suspects and pending and len(running) < capacity:
                submit(pending.pop(0), alone=False)
            progress.running = len(running)
            if report is not None:
                report(progress, None)
            done, _ = futures.wait(list(running), return_when=futures.FIRST_COMPLETED)
            for future in done:
                task, used, alone = running.pop(future)
                try:
                    row = future.result()
                except BrokenProcessPool:
                    rebuild(used)
                    row = crashed(task, alone)
                    if row is None:
                        continue
                except Exception as error:  # KilledWorker and the like: the task is lost
                    row = failed_row(task.index, task.name, task.values, "failed",
                                     f"{type(error).__name__}: {error}", task.warm_start)
                finish(task, row)
                if report is not None:
                    report(progress, row)
    finally:
        for future in running:
            future.cancel()
        if state["pool"] is not submit_to:
            state["pool"].shutdown(wait=False, cancel_futures=True)
    return rows


def _rebuilt(pool: futures.Executor, shut: bool) -> futures.Executor:
    """A fresh process pool in place of a broken one (same size); the broken one is shut
    down when this loop made it (``shut``), else its owner does."""
    if isinstance(pool, futures.ProcessPoolExecutor):
        size = pool._max_workers  # the public API has no getter
        if shut:
            pool.shutdown(wait=False, cancel_futures=True)
        return futures.ProcessPoolExecutor(max_workers=size)
    return pool
