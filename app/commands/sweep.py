"""``rodplan sweep SWEEP.yaml``: every variant of a scenario, as tasks on local or Dask workers.

Writes ``<out>/<variant>/solution.json`` for each variant that ran and the
table ``<out>/results.csv`` and ``<out>/results.json`` (rewritten atomically as
results come in).  Exit status: 0 when every variant is solved, 3 when some
are not (or are invalid: reported, not run), 2 for a sweep file, output folder
or scheduler error (before anything is solved), 130 on SIGINT and 143 on
SIGTERM: the workers are stopped, the results so far stay in the table, and
every variant folder holds a whole solution or nothing this run wrote.
"""

from __future__ import annotations

import os
import signal
import sys
import time
from contextlib import ExitStack
from dataclasses import replace
from pathlib import Path
from typing import Annotated, Any

import typer

from rodplan.dsl.sweep import load_sweep, variants
from rodplan.errors import NOT_SOLVED, CommandFailed, bad_option
from rodplan.outputs import locked
from rodplan.sweep import (
    INTERRUPT_CODES,
    SOLUTION,
    Interrupts,
    Progress,
    SchedulerError,
    SweepInterrupted,
    executor,
    failed_row,
    parse_scheduler,
    run_sweep,
    task_of,
    throttled,
    tidy,
    write_table,
)


def _printer(show: bool):
    def report(progress: Progress, row: dict[str, Any] | None) -> None:
        elapsed = time.perf_counter() - progress.started
        if show:
            width = 30
            filled = int(width * progress.done / max(progress.total, 1))
            sys.stderr.write(
                f"\r[{'#' * filled}{'.' * (width - filled)}] {progress.done}/{progress.total}"
                f"  solved {progress.solved}  not solved {progress.failed}"
                f"  running {progress.running}  {elapsed:7.1f} s\x1b[K")
            sys.stderr.flush()
        elif row is not None:
            typer.echo(f"{row['variant']}: {row['status']}"
                       f"{' (' + row['error'] + ')' if row.get('error') else ''}", err=True)

    return report


def _output_folder(folder: Path) -> None:
    """Make the output folder (and its parents) or exit 2 with one line, before any solve:
    an existing file, a dangling link or a folder that cannot be written is refused."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise CommandFailed(f"{folder}: --out is a file (or a broken link), not a "
                            "folder") from None
    except OSError as error:
        raise CommandFailed(f"{folder}: --out cannot be made ({error.strerror})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CommandFailed(f"{folder}: --out cannot be written (permission denied)")


def sweep_command(
    sweep_file: Annotated[str, typer.Argument(help="Sweep file (YAML).", metavar="SWEEP")],
    out: Annotated[str | None, typer.Option(
        "--out", help="Output folder (default runs/<sweep file name>).", metavar="DIR")] = None,
    scheduler: Annotated[str, typer.Option(
        "--scheduler", help="local (a worker per core), local:N, or tcp://HOST:PORT "
                            "(a running Dask scheduler).")] = "local",
    resume: Annotated[bool, typer.Option(
        "--resume", help="Keep the variants whose solution is already written and passes its "
                         "certificate again; run the others.")] = False,
    warm_start: Annotated[bool, typer.Option(
        "--warm-start", help="Start each variant from the solution of its nearest finished "
                             "neighbour.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress display.")] = False,
) -> None:
    """Run every variant of a sweep and write one table of results.

    Exits with 0 when every variant is solved, 3 when some are not, 2 for a bad
    sweep file, output folder or scheduler, 130 on SIGINT and 143 on SIGTERM
    (the results so far kept).
    """
    try:
        kind, _ = parse_scheduler(scheduler)
    except SchedulerError as error:
        raise typer.BadParameter(str(error), param_hint="--scheduler") from None
    loaded = load_sweep(sweep_file)
    folder = Path(out) if out is not None else Path("runs") / Path(sweep_file).stem
    _output_folder(folder)
    with locked(folder):  # another sweep or solve writing the folder: an OutputError
        _sweep(loaded, folder, sweep_file, scheduler, kind, resume, warm_start, quiet)


def _sweep(loaded, folder: Path, sweep_file: str, scheduler: str, kind: str, resume: bool,
           warm_start: bool, quiet: bool) -> None:
    """The sweep itself, with the output folder locked."""
    built = variants(loaded)
    rows: list[dict[str, Any]] = []
    tasks = []
    invalid = []
    for variant in built:  # a link or a file where a variant's folder would be: OutputError
        if not variant.valid:
            invalid.append(variant)
            continue
        task = task_of(variant, folder)
        tasks.append(replace(task, resume=resume and (Path(task.folder) / SOLUTION).exists()))
    for variant in invalid:
        for diagnostic in variant.diagnostics:
            typer.echo(diagnostic.render(), err=True)
        rows.append(failed_row(variant.index, variant.name, variant.values, "invalid",
                               "; ".join(d.render() for d in variant.diagnostics)))
    earlier = sum(task.resume for task in tasks)
    again = f" ({earlier} written earlier: re-certified, run again if that fails)" \
        if resume else ""
    typer.echo(f"{len(built)} variants: {len(tasks)} to run{again}, {len(invalid)} invalid",
               err=True)
    made = {task.folder for task in tasks if not Path(task.folder).exists()}
    show = not quiet and sys.stderr.isatty()
    interrupts = Interrupts()
    progress = Progress(total=len(built))
    stopped: SweepInterrupted | None = None
    try:
        write_table(folder, rows, sweep_file)
        if tasks:
            with interrupts.installed():
                try:
                    _run(tasks, rows, folder, sweep_file, scheduler, warm_start, show,
                         interrupts, progress)
                except SweepInterrupted as error:
                    stopped = error
                finally:
                    if kind == "local":  # our workers are gone: what they left is litter
                        for task in tasks:
                            tidy(Path(task.folder), made=task.folder in made)
                    write_table(folder, rows, sweep_file)
    except OSError as error:  # the table cannot be written (a full disk), or comms failed
        where = error.filename if error.filename else folder
        raise CommandFailed(f"{where}: the sweep stopped: {error.strerror or error}") from None
    if show:
        sys.stderr.write("\n")
    if stopped is not None:
        name = signal.Signals(stopped.number).name
        raise CommandFailed(f"interrupted ({name}): {len(rows)} of {len(built)} results kept "
                            f"in {folder / 'results.csv'}; --resume runs the rest",
                            code=INTERRUPT_CODES.get(stopped.number, 130))
    solved = sum(row["status"] == "solved" for row in rows)
    kept_text = f" ({progress.kept} kept from an earlier run)" if resume else ""
    typer.echo(f"{solved} of {len(rows)} variants solved{kept_text}; wrote "
               f"{folder / 'results.csv'}, {folder / 'results.json'}")
    if solved != len(rows):
        raise typer.Exit(code=NOT_SOLVED)


def _run(tasks: list, rows: list[dict[str, Any]], folder: Path, sweep_file: str,
         scheduler: str, warm_start: bool, show: bool, interrupts: Interrupts,
         progress: Progress) -> None:
    """Start the executor and run the tasks on it; exits 2 for a scheduler that cannot be
    used; raises :class:`SweepInterrupted` once the workers are stopped."""
    with ExitStack() as stack:
        try:
            pool, workers, kind = stack.enter_context(executor(scheduler))
        except SchedulerError as error:
            raise bad_option("--scheduler", str(error)) from None
        except OSError as error:
            raise CommandFailed(f"--scheduler {scheduler}: cannot connect ({error})") from None
        typer.echo(f"running on {workers} {kind} worker(s)", err=True)
        run_sweep(tasks, rows, throttled(lambda r: write_table(folder, r, sweep_file)), pool,
                  workers, warm_start=warm_start, report=_printer(show),
                  interrupted=interrupts.received, progress=progress)
