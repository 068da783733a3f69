"""``rodplan solve SCENARIO``: check, compile, solve, invert, check the motion, write.

Writes ``solution.json`` (``rodplan.solution/1``), ``recording.rrd`` (a rerun
recording of the plan, :mod:`rodplan.recording`; unless ``--no-record``) and,
when solved, ``agents.csv`` (``agents.parquet`` for a large table), as one
unit (:mod:`rodplan.outputs`: staged in the locked folder and committed
together).  Exit status: 0 solved, 2 scenario error
or an output folder that cannot be used, 3 not solved (the solution file and
the recording are still written, the former with its status and diagnosis;
into ``failed/`` when the folder holds a solved plan), 130 on SIGINT and 143 on
SIGTERM (the folder then holds the earlier set, or this run's whole set).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from rodplan.api import NotSaved, Stopped, solve_into, with_overrides
from rodplan.api import check as check_scenario
from rodplan.commands.verify import certificate_lines
from rodplan.dsl import load_scenario
from rodplan.dsl.limits import MAX_AGENTS
from rodplan.dsl.models import is_sheet
from rodplan.errors import NOT_SOLVED, CommandFailed
from rodplan.interrupts import INTERRUPT_CODES
from rodplan.preflight import check_rate
from rodplan.solvers.certificate import TOL, Certificate
from rodplan.solvers.findings import Finding
from rodplan.solvers.margins import Margin
from rodplan.solvers.solution import Solution

if TYPE_CHECKING:
    from rodplan.dsl.sheet import SheetScenario


class Table(str, Enum):
    auto = "auto"
    csv = "csv"
    parquet = "parquet"


def _pair(text: str | None, option: str, low: int) -> tuple[int, int] | None:
    """``"M,N"`` (or ``"K"`` for both) as two integers ``>= low``."""
    if text is None:
        return None
    parts = [part.strip() for part in text.split(",")]
    try:
        values = [int(part) for part in parts]
    except ValueError:
        values = []
    if len(values) == 1:
        values = values * 2
    if len(values) != 2 or min(values) < low:
        raise typer.BadParameter(
            f"expected two integers >= {low} as A,B (or one for both), found {text!r}",
            param_hint=option)
    return values[0], values[1]


class Progress:
    """What the command shows on stderr while it works.

    On a terminal: one line, overwritten, naming each stage as it begins and
    then each solver iteration.  Off a terminal (a log file, a pipe): one line
    per stage and no iterations.  With ``--quiet``: nothing.
    """

    def __init__(self, quiet: bool, terminal: bool) -> None:
        self.quiet, self.terminal, self.open = quiet, terminal, False

    @property
    def iteration(self) -> Callable[[dict[str, float]], None] | None:
        return self._iteration if self.terminal and not self.quiet else None

    def _iteration(self, values: dict[str, float]) -> None:
        self._show(f"iteration {values['iteration']:5d}  objective {values['objective']: .6e}  "
                   f"violation {values['violation']:.2e}  elapsed {values['elapsed']:7.2f} s")

    def stage(self, words: str) -> None:
        if self.quiet:
            return
        if self.terminal:
            self._show(f"{words} ...")
        else:
            sys.stderr.write(f"{words}\n")
            sys.stderr.flush()

    def _show(self, line: str) -> None:
        self.open = True
        sys.stderr.write(f"\r{line}\x1b[K")
        sys.stderr.flush()

    def close(self) -> None:
        """End the overwritten line, so what follows starts on its own."""
        if self.open:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self.open = False


def result_line(solution: Solution, certificate: Certificate | None, status: str,
                saved: str) -> str:
    """The one line ``--quiet`` prints: status, horizon, cost, certificate, where saved."""
    verdict = "" if certificate is None else \
        (" (certified)" if certificate.passed else " (certificate fails)")
    return (f"status: {status}{verdict}, horizon {solution.horizon:.6g} s, "
            f"cost {solution.objective:.6g}: {saved}")


UNITS = {"bounds.speed": "m/s", "bounds.acceleration": "m/s^2", "bounds.strain": "",
         "bounds.bending": "rad/m", "bounds.angular_rate": "rad/s", "bounds.pitch": "rad"}
"""The unit of each bound's quantity (strain is a ratio); obstacles' clearances are metres."""


def _margin_line(margin: Margin) -> str:
    """One bound of the dense check, in the certificate's convention: the margin is
    ``bound - value`` (upper) or ``value - bound`` (lower) in the quantity's unit, and a
    margin within the certificate's tolerance (relative for bounds) is not a violation."""
    relation = "<=" if margin.kind == "max" else ">="
    name = margin.key if margin.kind == "max" or not margin.key.startswith("bounds.") \
        else f"{margin.key} (min)"
    obstacle = not margin.key.startswith("bounds.")
    what = "clearance" if obstacle else "value"
    unit = "m" if obstacle else UNITS.get(margin.key, "")
    absolute = margin.bound - margin.value if margin.kind == "max" else \
        margin.value - margin.bound
    slack = TOL if obstacle else TOL * max(abs(margin.bound), 1.0)
    flag = "" if absolute >= -slack else "  VIOLATED"
    return (f"  {name:<26} {what} {margin.value:.6g} {relation} {margin.bound:.6g}  "
            f"margin {absolute:+.3g}{' ' + unit if unit else ''} at s={margin.s:.4g} m, "
            f"t={margin.t:.4g} s{flag}")


def _refinement_lines(refinement: dict | None) -> list[str]:
    """The patches the plan was solved on, and the rounds of ``split: auto``."""
    if not refinement:
        return []
    rounds = refinement["rounds"]
    patches = len(refinement["patches"])
    line = f"patches: {patches}"
    if refinement["split"] == "auto":
        steps = ", ".join(f"{r['patches']} ({r['status']}, {r['iterations']} iterations)"
                          for r in rounds)
        line += f" (split: auto, {len(rounds)} round{'s' if len(rounds) != 1 else ''}: {steps})"
    return [line]


def summary_lines(solution: Solution, margins: list[Margin]) -> list[str]:
    """The final summary: status, horizon, cost, iterations, times, margins."""
    lines = [
        f"status: {solution.status} ({solution.backend}: {solution.return_status})",
        f"horizon: {solution.horizon:.6g} s",
        f"cost: {solution.objective:.6g}",
        f"iterations: {solution.iterations}",
        f"build: {solution.build_seconds:.3f} s, solver setup (derivatives): "
        f"{solution.setup_seconds:.3f} s, solve: {solution.solve_seconds:.3f} s",
        *_refinement_lines(solution.refinement),
        "margins of the motion (dense check on a 201 x 201 grid of (s, t)):",
        *(_margin_line(margin) for margin in margins),
    ]
    violated = [item for item in solution.diagnosis if not item.tight]
    tight = [item for item in solution.diagnosis if item.tight]
    for title, items in (("most violated constraints:", violated),
                         ("tightest constraints (largest multipliers: what holds the plan "
                          "back):", tight)):
        if items:
            lines.append(title)
            lines.extend(_diagnosis_line(item) for item in items)
    return lines


def _diagnosis_line(item: Finding) -> str:
    where = ", ".join(f"{axis}={value:.4g}" for axis, value in (("s", item.s), ("t", item.t))
                      if value is not None)
    if item.tight:
        amount = f" tight (multiplier {item.multiplier:.3g})"
    else:
        amount = "" if item.violation is None else f" violated by {item.violation:.3g}"
    relax = f"\n      to relax: {item.advice}" if item.advice else ""
    return (f"  {item.position or '-'}: {item.key}: "
            f"{item.constraint}{amount}{' at ' + where if where else ''}{relax}")


def solve_command(
    scenario_file: Annotated[str, typer.Argument(help="Scenario file (YAML).",
                                                 metavar="SCENARIO")],
    out: Annotated[str | None, typer.Option("--out", help="Output folder (default runs/<name>).",
                                            metavar="DIR")] = None,
    agents: Annotated[int | None, typer.Option(
        "--agents", min=2, max=MAX_AGENTS,
        help="Agents in agents.csv and the recording (default formation.agents).")] = None,
    rate: Annotated[float | None, typer.Option(
        "--rate", help="Samples per second of agents.csv and the recording (default 20).",
        metavar="HZ")] = None,
    no_record: Annotated[bool, typer.Option(
        "--no-record", help="Do not write recording.rrd.")] = False,
    degree: Annotated[str | None, typer.Option(
        "--degree", help="Bernstein degrees along s and t.", metavar="M,N")] = None,
    elevate: Annotated[str | None, typer.Option(
        "--elevate", help="Degree elevation before bounding (K, or KS,KT).", metavar="K")] = None,
    split: Annotated[str | None, typer.Option(
        "--split", help="De Casteljau splits along s and t before bounding: P,Q, or auto "
                        "(adaptive refinement).",
        metavar="P,Q|auto")] = None,
    solver: Annotated[str | None, typer.Option("--solver", help="NLP backend.",
                                               metavar="NAME")] = None,
    max_time: Annotated[float | None, typer.Option(
        "--max-time", help="Wall-time limit of the solve, seconds.",
        metavar="S")] = None,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="Print only the result line (errors still go to stderr).")] = False,
    table: Annotated[Table, typer.Option(
        "--table", help="The agent table: agents.csv, agents.parquet, or auto (Parquet above "
                        "200 000 rows).")] = Table.auto,
) -> None:
    """Solve a scenario: write solution.json, recording.rrd and (when solved) the agent table.

    Exits with 0 when solved, 2 for a scenario error, 3 when the solve did not
    succeed (solution.json is still written, with its diagnosis), 130 when
    interrupted.
    """
    samples_per_second = check_rate(rate)
    loaded = load_scenario(scenario_file)
    if is_sheet(loaded):
        return _solve_sheet(loaded, out, samples_per_second, no_record, quiet,
                            degree=degree, elevate=elevate, split=split, solver=solver,
                            max_time=max_time)
    overrides = _overrides(degree, elevate, split, solver, max_time)
    scenario = with_overrides(loaded, **overrides)  # validated alike
    diagnostics = check_scenario(scenario)
    for diagnostic in diagnostics:
        if not diagnostic.is_error:  # the errors are the ScenarioError solve_into raises
            typer.echo(diagnostic.render(), err=True)
    folder = Path(out) if out is not None else Path("runs") / scenario.name
    progress = Progress(quiet, sys.stderr.isatty())
    try:
        saved = solve_into(scenario, folder, agents=agents, rate=samples_per_second,
                           record=not no_record, progress=progress.iteration,
                           stage=progress.stage, diagnostics=diagnostics,
                           table=table.value)
    except Stopped as stopped:
        progress.close()
        where = f"the files of this run were written to {folder}" if stopped.committed else \
            f"stopped the solve; {folder} is as it was"
        raise CommandFailed(f"interrupted: {where}",
                            code=INTERRUPT_CODES.get(stopped.signal, 130)) from None
    except NotSaved as error:
        progress.close()
        if error.plan is not None:  # the plan is shown, though it could not be saved
            for line in plan_lines(error.plan, quiet, "not saved"):
                typer.echo(line)
        raise CommandFailed(error.reason, f"no files written: {folder} is as it was") from None
    finally:
        progress.close()
    written = saved.written
    where = f"wrote {written[0].parent if written else folder}" if quiet else \
        f"wrote {', '.join(str(path) for path in written)}"
    for line in plan_lines(saved.plan, quiet, "; ".join([where, *saved.notes]) if quiet
                           else where, saved.notes):
        typer.echo(line)
    if saved.plan.document["status"] != "solved":
        raise typer.Exit(code=NOT_SOLVED)


def _solve_sheet(scenario: SheetScenario, out: str | None, rate: float, no_record: bool,
                 quiet: bool, **options: str | float | None) -> None:
    """``rodplan solve`` of a sheet (issue 18): check, plan, certify, write one set."""
    from rodplan.sheets import sheet_solve_into, summary_lines

    given = [f"--{name.replace('_', '-')}" for name, value in options.items()
             if value is not None and name != "max_time"]
    if given:
        raise CommandFailed(f"{', '.join(given)}: not for a sheet; set "
                            "discretization.degree and discretization.cells in the file")
    if options.get("max_time") is not None:
        scenario = scenario.model_copy(update={"solver": scenario.solver.model_copy(
            update={"max_time": float(options["max_time"])})})
    folder = Path(out) if out is not None else Path("runs") / scenario.name
    try:
        planned, written, notes = sheet_solve_into(scenario, folder, rate=rate,
                                                   record=not no_record)
    except Stopped as stopped:
        where = f"the files of this run were written to {folder}" if stopped.committed else \
            f"stopped the solve; {folder} is as it was"
        raise CommandFailed(f"interrupted: {where}",
                            code=INTERRUPT_CODES.get(stopped.signal, 130)) from None
    except NotSaved as error:
        raise CommandFailed(error.reason, f"no files written: {folder} is as it was") from None
    if quiet:
        typer.echo(f"status: {planned.status}, horizon {planned.horizon:.6g} s: wrote "
                   f"{folder}")
    else:
        for line in [*summary_lines(planned), *notes]:
            typer.echo(line)
        typer.echo(f"wrote {', '.join(str(path) for path in written)}")
    if planned.status != "solved":
        raise typer.Exit(code=NOT_SOLVED)


def _overrides(degree: str | None, elevate: str | None, split: str | None,
               solver: str | None, max_time: float | None) -> dict:
    """The options that override the scenario's discretization and solver (validated as in
    a file by :func:`rodplan.api.with_overrides`)."""
    if max_time is not None and not max_time > 0:
        raise typer.BadParameter(f"expected seconds > 0, found {max_time:g}",
                                 param_hint="--max-time")
    automatic = split is not None and split.strip() == "auto"
    return {"degree": _pair(degree, "--degree", 1), "elevate": _pair(elevate, "--elevate", 0),
            "split": "auto" if automatic else _pair(split, "--split", 1), "solver": solver,
            "max_time": max_time}


def plan_lines(planned, quiet: bool, saved: str, notes: tuple[str, ...] = ()) -> list[str]:
    """What ``rodplan solve`` prints of a plan: the one result line (``quiet``), or the
    summary, the certificate, what changed the status, the notes and ``saved``."""
    solution, certificate, status = planned.solution, planned.certificate, \
        planned.document["status"]
    if quiet:
        return [result_line(solution, certificate, status, saved)]
    lines = summary_lines(solution, planned.margins)
    if certificate is not None:
        lines.extend(certificate_lines(certificate))
        if not certificate.passed:
            lines.append("status set to failed: the solver converged, but the certificate "
                         "fails (see the FAILS lines)")
    if status != solution.status:
        lines.append(f"status set to {status}: the solver returned non-finite values")
    return [*lines, *notes, saved]
