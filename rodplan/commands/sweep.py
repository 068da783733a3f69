"""``rodplan sweep SWEEP.yaml``: every variant of a scenario, as tasks on local or Dask workers.

Writes ``<out>/<variant>/solution.json`` for each variant that ran and the
table ``<out>/results.csv`` and ``<out>/results.json`` (rewritten atomically as
results come in).  Exit status: 0 when every variant is solved, 3 when some
are not (or are invalid: reported, not run), 2 for a sweep file or scheduler
error, 130 when interrupted (finished results stay).
"""

from __future__ import annotations

import sys
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Annotated, Any

import typer

from dsl import ScenarioError
from dsl.sweep import load_sweep, variants
from rodplan.sweep import (
    Progress,
    SchedulerError,
    executor,
    failed_row,
    finished_row,
    parse_scheduler,
    run_sweep,
    task_of,
    throttled,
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


def sweep_command(
    sweep_file: Annotated[str, typer.Argument(help="Sweep file (YAML).", metavar="SWEEP")],
    out: Annotated[str | None, typer.Option(
        "--out", help="Output folder (default runs/<sweep file name>).", metavar="DIR")] = None,
    scheduler: Annotated[str, typer.Option(
        "--scheduler", help="local (a worker per core), local:N, or tcp://HOST:PORT "
                            "(a running Dask scheduler).")] = "local",
    resume: Annotated[bool, typer.Option(
        "--resume", help="Skip the variants whose solution is already written and valid.")
    ] = False,
    warm_start: Annotated[bool, typer.Option(
        "--warm-start", help="Start each variant from the solution of its nearest finished "
                             "neighbour.")] = False,
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress display.")] = False,
) -> None:
    """Run every variant of a sweep and write one table of results.

    Exits with 0 when every variant is solved, 3 when some are not, 2 for a bad
    sweep file or scheduler, 130 when interrupted.
    """
    try:
        parse_scheduler(scheduler)
        loaded = load_sweep(sweep_file)
    except SchedulerError as error:
        raise typer.BadParameter(str(error), param_hint="--scheduler") from None
    except ScenarioError as error:
        typer.echo(str(error), err=True)
        raise typer.Exit(code=2) from None
    folder = Path(out) if out is not None else Path("runs") / Path(sweep_file).stem
    folder.mkdir(parents=True, exist_ok=True)
    built = variants(loaded)
    rows: list[dict[str, Any]] = []
    tasks = []
    for variant in built:
        if not variant.valid:
            for diagnostic in variant.diagnostics:
                typer.echo(diagnostic.render(), err=True)
            rows.append(failed_row(variant.index, variant.name, variant.values, "invalid",
                                   "; ".join(d.render() for d in variant.diagnostics)))
            continue
        task = task_of(variant, folder)
        done = finished_row(task) if resume else None
        if done is not None:
            rows.append(done)
        else:
            tasks.append(task)
    skipped = sum(1 for row in rows if row["status"] != "invalid")
    written = f"{skipped} already written, " if resume else ""
    typer.echo(f"{len(built)} variants: {len(tasks)} to run, {written}"
               f"{len(built) - len(tasks) - skipped} invalid", err=True)
    write_table(folder, rows, sweep_file)
    show = not quiet and sys.stderr.isatty()
    try:
        if tasks:
            with ExitStack() as stack:
                try:
                    pool, workers, kind = stack.enter_context(executor(scheduler))
                except SchedulerError as error:
                    typer.echo(f"--scheduler: {error}", err=True)
                    raise typer.Exit(code=2) from None
                except OSError as error:
                    typer.echo(f"--scheduler {scheduler}: cannot connect ({error})", err=True)
                    raise typer.Exit(code=2) from None
                typer.echo(f"running on {workers} {kind} worker(s)", err=True)
                try:
                    run_sweep(tasks, rows,
                              throttled(lambda r: write_table(folder, r, sweep_file)), pool,
                              workers, warm_start=warm_start, report=_printer(show))
                finally:  # the rows the throttle held back, also when interrupted
                    write_table(folder, rows, sweep_file)
    except KeyboardInterrupt:
        if show:
            sys.stderr.write("\n")
        typer.echo(f"interrupted: {len(rows)} results kept in {folder / 'results.csv'}",
                   err=True)
        raise typer.Exit(code=130) from None
    if show:
        sys.stderr.write("\n")
    solved = sum(row["status"] == "solved" for row in rows)
    typer.echo(f"{solved} of {len(rows)} variants solved; wrote {folder / 'results.csv'}, "
               f"{folder / 'results.json'}")
    if solved != len(rows):
        raise typer.Exit(code=3)
