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

Files come from anyone, so nothing here trusts them: a variant's folder is
one safe name that resolves to a folder directly inside the output folder
(:func:`variant_folder`), and ``--resume`` re-certifies a stored solution
against its variant before it keeps it (:func:`finished_row`).

Interrupts (:class:`Interrupts`): while a sweep runs, SIGINT and SIGTERM only
set a flag that :func:`run_sweep` polls; it raises :class:`SweepInterrupted`
between results, never inside a write.  Local workers ignore SIGINT (a Ctrl-C
in the terminal reaches every process of its group, and only this process
decides), and are stopped by this process when the sweep ends: killed, with
the loggers silenced, so nothing they were doing prints a traceback.  A
variant cut off that way leaves no temporary file and no empty folder it made
(:func:`tidy`): its folder holds a whole solution or nothing new.
"""

from __future__ import annotations

import concurrent.futures as futures
import csv
import io
import json
import logging
import math
import os
import signal
import threading
import time
import traceback
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager, suppress
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from rodplan.compiler.bernstein import NotDecided
from rodplan.compiler.compile import resolve
from rodplan.dsl import Scenario
from rodplan.dsl.limits import MAX_WORKERS
from rodplan.dsl.sweep import Variant, component_rule, safe_component
from rodplan.interrupts import INTERRUPT_CODES
from rodplan.outputs import OutputError
from rodplan.pipeline import plan
from rodplan.solvers.certificate import CannotCertify, certify
from rodplan.solvers.files import atomic_write_text
from rodplan.solvers.solution_file import (
    SolutionFileError,
    load_document,
    solution_from,
    write_solution,
)

DISTRIBUTED_HINT = 'Dask is not installed: pip install ".[distributed]" (from the clone)'
RESULTS_JSON = "results.json"
RESULTS_CSV = "results.csv"
SOLUTION = "solution.json"
BASE_COLUMNS = ("variant", "index", "status", "return_status", "horizon", "cost", "iterations",
                "build_seconds", "setup_seconds", "solve_seconds", "certified", "warm_start",
                "error")
KEPT = "_kept"
"""Marks the row of a resumed variant whose stored solution was kept (not a column)."""
POLL_SECONDS = 0.2
"""How often the sweep loop looks for an interrupt while it waits for results."""


class SchedulerError(ValueError):
    """A ``--scheduler`` that cannot be used (unknown form, too many workers, or Dask missing)."""


class SweepInterrupted(BaseException):
    """SIGINT or SIGTERM during a sweep (``number``), raised between results."""

    def __init__(self, number: int) -> None:
        super().__init__(number)
        self.number = number


class Interrupts:
    """SIGINT and SIGTERM while a sweep runs, recorded rather than raised.

    A handler that raised would unwind from wherever the main thread happens
    to be: inside Dask's client, between the two files of the results table.
    This one only notes the first signal; :func:`run_sweep` polls
    :meth:`received` and stops between results.  Later signals change
    nothing while the sweep stops.
    """

    def __init__(self) -> None:
        self.number: int | None = None

    def _handle(self, number: int, frame: object) -> None:
        if self.number is None:
            self.number = number

    def received(self) -> int | None:
        """The first signal received, if any."""
        return self.number

    @contextmanager
    def installed(self) -> Iterator[Interrupts]:
        """Handle SIGINT and SIGTERM for the block (main thread only; elsewhere a no-op);
        the earlier handlers come back after it."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = {number: signal.signal(number, self._handle) for number in INTERRUPT_CODES}
        try:
            yield self
        finally:
            for number, handler in previous.items():
                signal.signal(number, handler)


@dataclass(frozen=True)
class Task:
    """What a worker needs to run one variant (plain data: it is pickled)."""

    index: int
    name: str
    values: dict[str, Any]
    scenario: dict[str, Any]
    folder: str
    warm_start: str | None = None
    resume: bool = False
    """A solution may be there from an earlier run: re-certify it, and solve only if it fails."""


def variant_folder(out: Path, name: str) -> Path:
    """``out/name``, absolute, once it is sure to be a folder directly inside ``out``.

    ``name`` must be one safe path component (:func:`dsl.sweep.safe_component`),
    and the path must still be ``out/name`` once resolved: a symbolic link
    there (to ``/etc``, to another variant) is refused, not followed.

    Raises
    ------
    OutputError
        With a one-line message naming the path.
    """
    if not safe_component(name):
        raise OutputError(f"{out}: the variant name {name!r} cannot name a folder "
                          f"(expected {component_rule()})")
    root = out.resolve()
    folder = root / name
    resolved = folder.resolve()
    if resolved != folder:
        raise OutputError(f"{out / name}: is a link to {resolved}, not a folder of the output "
                          "folder; remove it or choose another --out")
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{out / name}: is a file, not a variant's folder; remove it or "
                          "choose another --out")
    return folder


def task_of(variant: Variant, out: Path, resume: bool = False) -> Task:
    """The task of a valid variant, its solution to be written to ``out/<name>/``.

    Paths are made absolute (the output folder, and a warm-start file the base
    scenario names relative to its own folder), so that a worker in another
    working folder, or on another machine with the same file system, finds them.
    ``resume`` marks a task whose folder may hold an earlier solution (it is
    re-certified before it is kept).  Raises :class:`OutputError` as
    :func:`variant_folder` does.
    """
    scenario = variant.scenario
    assert scenario is not None
    data = scenario.model_dump(mode="json")
    guess = scenario.solver.warm_start_path
    if guess is not None:
        base = Path(scenario.source_file).parent if scenario.source_file else None
        data["solver"] = {**data["solver"], "initial_guess": str(resolve(guess, base).resolve())}
    return Task(variant.index, variant.name, variant.values, data,
                str(variant_folder(out, variant.name)), resume=resume)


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

    A task to resume first re-certifies the solution already there
    (:func:`finished_row`) and returns its row, marked :data:`KEPT`, when it
    holds.  A failure inside the pipeline becomes a ``failed`` row with the
    error (and no solution file); only a crash of the worker itself escapes.
    """
    if task.resume:
        kept = finished_row(task)
        if kept is not None:
            return {**kept, KEPT: True}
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
    made = not folder.exists()
    folder.mkdir(parents=True, exist_ok=True)
    try:
        write_solution(folder / SOLUTION, document)
    except BaseException:  # the write removed its temporary file; the folder goes too
        if made:
            tidy(folder, made=True)
        raise
    return row_of(task, document)


def finished_row(task: Task) -> dict[str, Any] | None:
    """The row of a variant solved by an earlier run of the same sweep, if its file holds.

    A solution file is not taken at its word: it must be a readable solution
    of exactly this variant's scenario, ``solved``, and its certificate,
    computed again here from its control points, must pass.  The row's
    certificate columns are those of the new certificate, computed as
    :func:`rodplan.pipeline.plan` does (for ``formation.agents`` agents) so
    that kept and new rows agree.  ``None`` (solve again) otherwise.
    """
    path = Path(task.folder) / SOLUTION
    if not path.is_file():  # not a FIFO, a device or a folder: those are not read
        return None
    try:
        document = load_document(path)
        if not isinstance(document, dict) or document.get("scenario") != task.scenario:
            return None
        solution = solution_from(document, str(path))
        if solution.status != "solved":
            return None
        with np.errstate(all="ignore"):  # huge control points overflow: then they fail
            certificate = certify(solution, Scenario.model_validate(task.scenario))
    except (SolutionFileError, ValidationError, CannotCertify, NotDecided, OSError,
            RecursionError, MemoryError):  # malformed, or not decided: solved again
        return None
    if not certificate.passed:
        return None
    return row_of(task, {**document, "certificate": certificate.to_dict()})


def tidy(folder: Path, made: bool) -> None:
    """Remove what an interrupted write left in a variant's folder: temporary files of
    :mod:`solvers.files` (``.solution.json.*.tmp``), and the folder itself when it is
    empty and this run ``made`` it.  A complete ``solution.json`` is never touched."""
    try:
        for leftover in folder.glob(f".{SOLUTION}.*.tmp"):
            leftover.unlink(missing_ok=True)
        if made:
            folder.rmdir()
    except OSError:  # not there, or not empty: nothing of ours to remove
        pass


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
    """``local`` -> ("local", cores), ``local:N`` -> ("local", N), ``tcp://...`` -> ("tcp", it).

    Local workers are at most :data:`~dsl.limits.MAX_WORKERS` (``local`` takes
    as many as there are cores, up to that).
    """
    if text == "local":
        return "local", min(MAX_WORKERS, max(1, os.cpu_count() or 1))
    if text.startswith("local:"):
        try:
            count = int(text.removeprefix("local:"))
        except ValueError:
            count = 0
        if count < 1:
            raise SchedulerError(f"expected local:N with N >= 1 workers, found {text!r}")
        if count > MAX_WORKERS:
            raise SchedulerError(f"{text}: {count} workers, more than the limit of "
                                 f"{MAX_WORKERS}")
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


# --------------------------------------------------------------------------- quiet workers


def _ignore_interrupts() -> None:
    """In a local worker: Ctrl-C is for the sweep's own process, which stops the workers;
    SIGTERM kills at once (a forked worker would otherwise run the parent's handler)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "pthread_sigmask"):  # POSIX: blocked since the fork
        signal.pthread_sigmask(signal.SIG_UNBLOCK, set(INTERRUPT_CODES))


DASK_LOGGERS = ("distributed", "distributed.client", "distributed.gc", "tornado",
                "tornado.application", "asyncio")
"""The loggers of Dask and of the event loop under it (those Dask's configuration sets)."""


def _quiet_dask_logs() -> dict[str, int]:
    """Silence :data:`DASK_LOGGERS`; return their levels, to be restored."""
    levels = {}
    for name in DASK_LOGGERS:
        logger = logging.getLogger(name)
        levels[name] = logger.level
        logger.setLevel(logging.CRITICAL + 1)
    return levels


def dask_setup(worker: Any) -> None:
    """Run by each worker of the sweep's own ``LocalCluster`` as it starts (a Dask
    ``preload``), also by one the nanny starts again after a crash: ignore SIGINT, and
    say nothing of Dask's own troubles (a heartbeat that timed out under load, a lost
    scheduler as the sweep stops): a variant's failure comes back as its row."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    _quiet_dask_logs()


@contextmanager
def _signals_blocked(numbers: set[int]) -> Iterator[None]:
    """Hold ``numbers`` back in this thread (they are delivered after the block): a child
    forked meanwhile starts with them blocked, before it can run any handler."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, numbers)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


class QuietProcessPool(futures.ProcessPoolExecutor):
    """A process pool whose workers ignore SIGINT and die of SIGTERM without a word.

    Workers are forked when tasks are submitted, so a submission blocks both
    signals in this thread: the child starts with them blocked, resets their
    handlers, then unblocks them (:func:`_ignore_interrupts`).
    """

    def __init__(self, max_workers: int, mp_context: Any = None) -> None:
        super().__init__(max_workers=max_workers, mp_context=mp_context,
                         initializer=_ignore_interrupts)

    def submit(self, fn, /, *args, **kwargs):
        with _signals_blocked(set(INTERRUPT_CODES)):
            return super().submit(fn, *args, **kwargs)

    def kill(self) -> None:
        """Stop at once: cancel what waits, kill every worker (SIGKILL), wait for them and
        for the pool's own thread.  (Python 3.14 has ``kill_workers``; 3.10 to 3.13 keep
        the processes in ``_processes``, which ``shutdown`` forgets.)"""
        processes = list((getattr(self, "_processes", None) or {}).values())
        manager = getattr(self, "_executor_manager_thread", None)
        self.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            with suppress(OSError, ValueError, AttributeError):
                process.kill()
        for process in processes:
            process.join(timeout=5)
        if manager is not None:
            manager.join(timeout=5)


@contextmanager
def _silenced() -> Iterator[None]:
    """No logging record and no warning of any thread of this process for the block (what
    Dask's scheduler, nannies and comms say while a cluster is taken down)."""
    previous = logging.root.manager.disable
    logging.disable(logging.CRITICAL)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        logging.disable(previous)


def _gone(pid: int) -> bool:
    """Whether process ``pid`` has ended (a zombie has: it runs no more code)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    except (OSError, IndexError):
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            return False
        return False
    return state in ("Z", "X")


def _close_dask(client: Any, cluster: Any) -> None:
    """Take down the sweep's client and, if it made one, its local cluster, quietly.

    The nannies are told not to start workers again, the worker processes are
    killed (an idle worker loses nothing; a running variant's folder is tidied
    by the caller), and only then are the scheduler and nannies closed, so no
    worker is left to report a lost scheduler (the heartbeat traceback).
    """
    with _silenced():
        pids = []
        if cluster is not None:
            nannies = list(cluster.workers.values())

            async def no_restarts() -> None:
                for nanny in nannies:
                    if hasattr(nanny, "close_gracefully"):
                        nanny.close_gracefully(reason="rodplan-sweep-end")

            with suppress(Exception):  # a nanny already gone: nothing to restart
                cluster.sync(no_restarts)
            pids = [pid for pid in (getattr(nanny, "pid", None) for nanny in nannies) if pid]
            for pid in pids:
                with suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
            deadline = time.monotonic() + 5
            while not all(_gone(pid) for pid in pids) and time.monotonic() < deadline:
                time.sleep(0.02)
        with suppress(Exception):  # already closed, or the scheduler went away
            client.close(timeout=10)
        if cluster is not None:
            with suppress(Exception):
                cluster.close(timeout=10)


def _spawned_children() -> set[int]:
    """This process's children that run multiprocessing's ``spawn_main`` (exec'd already),
    from ``/proc``; an empty set where there is none."""
    me, found = os.getpid(), set()
    try:
        entries = [entry for entry in Path("/proc").iterdir() if entry.name.isdigit()]
    except OSError:
        return found
    for entry in entries:
        try:
            parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            if parent == me and b"spawn_main" in (entry / "cmdline").read_bytes():
                found.add(int(entry.name))
        except (OSError, IndexError, ValueError):
            continue
    return found


def _local_cluster(workers: int) -> Any:
    """The sweep's own ``LocalCluster`` of ``workers`` processes, which ignore SIGINT.

    Dask spawns its workers (fork and exec): a Python handler does not survive
    the exec, "ignore" does.  So SIGINT is ignored here while the cluster is
    built in a helper thread, but only until its worker processes have been
    spawned (watched in ``/proc``), so that a Ctrl-C during the
    rest of the start-up is not lost; a worker the nanny starts again later
    ignores it by the ``preload`` (:func:`dask_setup`).
    """
    from distributed import LocalCluster

    made: dict[str, Any] = {}

    def build() -> None:
        try:
            made["cluster"] = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.ERROR, preload=[__name__],
                # no dashboard, and its HTTP server on a free port of this host only
                scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"})
        except BaseException as error:
            made["error"] = error

    main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGINT) if main else None
    before = _spawned_children()
    builder = threading.Thread(target=build, name="rodplan sweep cluster", daemon=True)
    if main:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        builder.start()
        while builder.is_alive() and len(_spawned_children() - before) < workers:
            time.sleep(0.01)
    finally:
        if main:
            signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
    while builder.is_alive():  # a signal now is recorded by the sweep's handler
        builder.join(0.1)
    if "error" in made:
        raise made["error"]
    return made["cluster"]


@contextmanager
def executor(scheduler: str, use_dask: bool | None = None
             ) -> Iterator[tuple[futures.Executor, int, str]]:
    """A ``concurrent.futures`` executor for the scheduler: ``(executor, workers, kind)``.

    ``kind`` is ``"dask"`` or ``"process"``; ``use_dask`` forces the choice
    for ``local`` (default: Dask when it is installed).  Local workers are this
    process's children: they ignore SIGINT, and are killed when the block ends,
    so nothing of theirs runs after it; a local cluster's logs are silenced (a
    variant's failure comes back as its row).  The workers of a running scheduler
    (``tcp://``) are not ours: what they still run when the block ends
    finishes there (its files are written atomically).
    """
    kind, target = parse_scheduler(scheduler)
    dask = has_distributed() if use_dask is None else use_dask
    if kind == "tcp" and not has_distributed():
        raise SchedulerError(f"{scheduler}: {DISTRIBUTED_HINT}")
    if kind == "local" and not dask:
        pool = QuietProcessPool(int(target))
        try:
            yield pool, int(target), "process"
        except BaseException:
            pool.kill()
            raise
        pool.shutdown(wait=True)
        return
    from distributed import Client

    levels = _quiet_dask_logs() if kind == "local" else {}  # its scheduler and nannies
    try:
        if kind == "local":
            cluster = _local_cluster(int(target))
            try:
                client = Client(cluster)
            except BaseException:
                _close_dask(_Closed(), cluster)
                raise
        else:
            cluster = None
            client = Client(str(target), timeout=10)
        try:
            workers = max(1, len(client.scheduler_info().get("workers", {})))
            yield client.get_executor(pure=False), workers, "dask"
        finally:
            _close_dask(client, cluster)
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


class _Closed:
    """Stands in for a client that was never made."""

    def close(self, timeout: float | None = None) -> None:
        pass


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
    kept: int = 0
    """Resumed variants whose earlier solution was re-certified and kept."""


def run_sweep(
    tasks: list[Task],
    rows: list[dict[str, Any]],
    record: Callable[[list[dict[str, Any]]], None],
    submit_to: futures.Executor,
    workers: int,
    warm_start: bool = False,
    report: Callable[[Progress, dict[str, Any] | None], None] | None = None,
    retries: int = 1,
    interrupted: Callable[[], int | None] | None = None,
    progress: Progress | None = None,
) -> list[dict[str, Any]]:
    """Run ``tasks`` on the executor; every finished row is added to ``rows`` and
    ``record(rows)`` is called at once (so an interruption loses only the running ones).

    ``interrupted`` (:meth:`Interrupts.received`) is polled every
    :data:`POLL_SECONDS`: once it names a signal, the results already back are
    recorded, the rest is cancelled, and :class:`SweepInterrupted` is raised
    (the caller stops the workers).  Tasks to resume go first, so that their
    kept solutions can warm-start the others.  ``progress``, if given, is the
    :class:`Progress` to keep (its counts are set here).

    With ``warm_start``, each task is submitted when a worker is free and
    starts from the solution of its nearest finished, solved neighbour.  When
    a process pool breaks (a worker died), it is rebuilt, and every task that
    was in flight on it becomes a suspect, run again alone: only a task that
    breaks the pool when alone is charged, and after ``retries`` such crashes
    it is recorded ``failed``.  (Dask reschedules a dead worker's tasks by
    itself and reports a task that kills workers repeatedly as an error.)
    """
    progress = progress if progress is not None else Progress(total=0)
    progress.total, progress.done = len(tasks) + len(rows), len(rows)
    progress.solved = sum(row["status"] == "solved" for row in rows)
    progress.failed = sum(row["status"] != "solved" for row in rows)
    progress.started, progress.kept = time.perf_counter(), 0
    loop = _Loop(tasks, rows, record, submit_to, warm_start, report, retries, progress,
                 capacity=max(1, workers) * (1 if warm_start else 2))
    try:
        while loop.pending or loop.running or loop.suspects:
            loop.fill()
            done, _ = futures.wait(list(loop.running), timeout=POLL_SECONDS,
                                   return_when=futures.FIRST_COMPLETED)
            number = interrupted() if interrupted is not None else None
            if number is not None:
                loop.keep_what_is_back()
                raise SweepInterrupted(number)
            for future in done:
                loop.collect(future)
    except BaseException:
        for future in loop.running:
            future.cancel()
        if loop.pool is not submit_to:  # a pool this loop made: its owner is the loop
            _stop(loop.pool)
        raise
    if loop.pool is not submit_to:
        loop.pool.shutdown(wait=True)
    return rows


class _Loop:
    """The state of :func:`run_sweep`: what is pending, running and suspect, and the pool.

    A task in flight when its pool broke is a *suspect*: it is run again alone,
    one at a time, and only a task that breaks the pool alone is charged a crash.
    """

    def __init__(self, tasks: list[Task], rows: list[dict[str, Any]],
                 record: Callable[[list[dict[str, Any]]], None], pool: futures.Executor,
                 warm_start: bool, report: Callable[[Progress, dict[str, Any] | None], None]
                 | None, retries: int, progress: Progress, capacity: int) -> None:
        self.rows, self.record, self.report = rows, record, report
        self.given = self.pool = pool
        self.warm_start, self.retries, self.progress = warm_start, retries, progress
        self.capacity = capacity
        self.pending = sorted(tasks, key=lambda task: not task.resume)  # resumed go first
        self.suspects: list[Task] = []
        self.solved: list[Task] = []
        self.spans = spans_of(tasks)
        self.running: dict[futures.Future, tuple[Task, futures.Executor, bool]] = {}
        self.crashes: dict[int, int] = {}

    def fill(self) -> None:
        """Submit what may run now (a suspect alone, else pending tasks up to capacity)."""
        if self.suspects and not self.running:
            self.submit(self.suspects.pop(0), alone=True)
        while not self.suspects and self.pending and len(self.running) < self.capacity:
            self.submit(self.pending.pop(0), alone=False)
        self.progress.running = len(self.running)
        if self.report is not None:
            self.report(self.progress, None)

    def rebuild(self, broken: futures.Executor) -> None:
        if broken is self.pool:
            self.pool = _rebuilt(broken, shut=broken is not self.given)

    def submit(self, task: Task, alone: bool) -> None:
        if self.warm_start and task.warm_start is None:
            neighbour = nearest(task, self.solved, self.spans)
            if neighbour is not None:
                task = replace(task, warm_start=str(Path(neighbour.folder) / SOLUTION))
        for _ in range(2):
            pool = self.pool
            try:
                self.running[pool.submit(run_task, task)] = (task, pool, alone)
                return
            except BrokenProcessPool:  # a worker died since the last wait
                self.rebuild(pool)
        raise RuntimeError("the process pool keeps breaking")

    def finish(self, task: Task, row: dict[str, Any]) -> None:
        progress = self.progress
        progress.kept += bool(row.pop(KEPT, False))
        self.rows.append(row)
        progress.done += 1
        if row["status"] == "solved":
            progress.solved += 1
            self.solved.append(task)
        else:
            progress.failed += 1
        self.record(self.rows)

    def crashed(self, task: Task, alone: bool) -> dict[str, Any] | None:
        """A task whose pool broke: a suspect if it was not alone, else charged a crash."""
        if not alone:
            self.suspects.append(task)
            return None
        self.crashes[task.index] = self.crashes.get(task.index, 0) + 1
        if self.crashes[task.index] <= self.retries:
            self.suspects.append(task)
            return None
        return failed_row(task.index, task.name, task.values, "failed",
                          "the worker process died", task.warm_start)

    def collect(self, future: futures.Future) -> None:
        """The row of a finished future (a lost task is a failed row, a crash a suspect)."""
        task, used, alone = self.running.pop(future)
        try:
            row = future.result()
        except BrokenProcessPool:
            self.rebuild(used)
            row = self.crashed(task, alone)
            if row is None:
                return
        except Exception as error:  # KilledWorker and the like: the task is lost
            row = failed_row(task.index, task.name, task.values, "failed",
                             f"{type(error).__name__}: {error}", task.warm_start)
        self.finish(task, row)
        if self.report is not None:
            self.report(self.progress, row)

    def keep_what_is_back(self) -> None:
        """On an interrupt: the results already back are kept; the rest is lost."""
        for future in list(self.running):
            if future.done() and not future.cancelled() and future.exception() is None:
                self.finish(self.running.pop(future)[0], future.result())


def _stop(pool: futures.Executor) -> None:
    """Stop a pool at once (its workers killed when it is a :class:`QuietProcessPool`)."""
    if isinstance(pool, QuietProcessPool):
        pool.kill()
    else:
        pool.shutdown(wait=False, cancel_futures=True)


def _rebuilt(pool: futures.Executor, shut: bool) -> futures.Executor:
    """A fresh process pool in place of a broken one (same size); the broken one is shut
    down when this loop made it (``shut``), else its owner does."""
    if isinstance(pool, futures.ProcessPoolExecutor):
        size = pool._max_workers  # the public API has no getter
        if shut:
            pool.shutdown(wait=False, cancel_futures=True)
        if isinstance(pool, QuietProcessPool):
            return QuietProcessPool(size, pool._mp_context)
        return futures.ProcessPoolExecutor(max_workers=size)
    return pool
