"""``rodplan solve SCENARIO``: check, compile, solve, invert, check the motion, write.

Writes ``solution.json`` (``rodplan.solution/1``), ``recording.rrd`` (a rerun
recording of the plan, :mod:`rodplan.recording`; unless ``--no-record``) and,
when solved, ``agents.csv``, as one unit (:mod:`rodplan.outputs`: staged in the
locked folder and committed together).  Exit status: 0 solved, 2 scenario error
or an output folder that cannot be used, 3 not solved (the solution file and
the recording are still written, the former with its status and diagnosis;
into ``failed/`` when the folder holds a solved plan), 130 on SIGINT and 143 on
SIGTERM (the folder then holds the earlier set, or this run's whole set).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Annotated

import typer

from dsl import ScenarioError, load_scenario
from dsl.limits import MAX_AGENTS
from rodplan.api import check as check_scenario
from rodplan.api import with_overrides
from rodplan.commands.record import check_rate
from rodplan.commands.verify import certificate_lines
from rodplan.interrupts import INTERRUPT_CODES, interrupt_flag
from rodplan.outputs import OutputError, Outputs, write_set
from rodplan.pipeline import plan
from solvers.backends import UnknownBackend, backend
from solvers.margins import Margin
from solvers.solution import Solution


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


def _fail(lines: list[str], code: int) -> typer.Exit:
    for line in lines:
        typer.echo(line, err=True)
    return typer.Exit(code=code)


def _progress_printer() -> tuple[Callable[[dict[str, float]], None], Callable[[], None]]:
    shown = {"any": False}

    def report(values: dict[str, float]) -> None:
        shown["any"] = True
        sys.stderr.write(
            f"\riteration {values['iteration']:5d}  objective {values['objective']: .6e}  "
            f"violation {values['violation']:.2e}  elapsed {values['elapsed']:7.2f} s\x1b[K")
        sys.stderr.flush()

    def close() -> None:
        if shown["any"]:
            sys.stderr.write("\n")
            sys.stderr.flush()

    return report, close


def _margin_line(margin: Margin) -> str:
    relation = "<=" if margin.kind == "max" else ">="
    name = margin.key if margin.kind == "max" or not margin.key.startswith("bounds.") \
        else f"{margin.key} (min)"
    what = "clearance" if margin.key.startswith("obstacles") else "value"
    unit = "m" if margin.key.startswith("obstacles") else "relative"
    flag = "" if margin.margin >= 0 else "  VIOLATED"
    return (f"  {name:<26} {what} {margin.value:.6g} {relation} {margin.bound:.6g}  "
            f"margin {margin.margin:+.3g} ({unit}) at s={margin.s:.4g} m, t={margin.t:.4g} s"
            f"{flag}")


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
    violated = [item for item in solution.diagnosis if not item.get("tight")]
    tight = [item for item in solution.diagnosis if item.get("tight")]
    for title, items in (("most violated constraints:", violated),
                         ("tightest constraints (largest multipliers: what holds the plan "
                          "back):", tight)):
        if items:
            lines.append(title)
            lines.extend(_diagnosis_line(item) for item in items)
    return lines


def _diagnosis_line(item: dict) -> str:
    where = ", ".join(f"{axis}={item[axis]:.4g}" for axis in ("s", "t")
                      if item.get(axis) is not None)
    if item.get("tight"):
        amount = f" tight (multiplier {item['multiplier']:.3g})"
    else:
        amount = "" if item.get("violation") is None else f" violated by {item['violation']:.3g}"
    relax = f"\n      to relax: {item['advice']}" if item.get("advice") else ""
    return (f"  {item.get('position') or '-'}: {item['key']}: "
            f"{item['constraint']}{amount}{' at ' + where if where else ''}{relax}")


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
    quiet: Annotated[bool, typer.Option("--quiet", help="No progress display.")] = False,
) -> None:
    """Solve a scenario: write solution.json, recording.rrd and (when solved) agents.csv.

    Exits with 0 when solved, 2 for a scenario error, 3 when the solve did not
    succeed (solution.json is still written, with its diagnosis), 130 when
    interrupted.
    """
    if max_time is not None and not max_time > 0:
        raise typer.BadParameter(f"expected seconds > 0, found {max_time:g}",
                                 param_hint="--max-time")
    samples_per_second = check_rate(rate)
    overrides = {
        "degree": _pair(degree, "--degree", 1),
        "elevate": _pair(elevate, "--elevate", 0),
        "split": "auto" if split is not None and split.strip() == "auto" else _pair(
            split, "--split", 1),
        "solver": solver,
        "max_time": max_time,
    }
    try:
        scenario = with_overrides(load_scenario(scenario_file), **overrides)
    except ScenarioError as error:  # a file's mistake, or an override's (validated alike)
        raise _fail([str(error)], 2) from None
    diagnostics = check_scenario(scenario)
    for diagnostic in diagnostics:
        typer.echo(diagnostic.render(), err=True)
    if any(d.is_error for d in diagnostics):
        raise typer.Exit(code=2)
    try:
        backend(scenario.solver.name)
    except UnknownBackend as error:
        raise _fail([f"{scenario_file}: solver.name: {error}"], 2) from None

    folder = Path(out) if out is not None else Path("runs") / scenario.name
    count = agents if agents is not None else scenario.formation.agents
    show = not quiet and sys.stderr.isatty()
    try:  # before any solving: a folder that cannot take the outputs would lose the plan
        outputs = Outputs.open(folder)
    except OutputError as error:
        raise _fail([str(error)], 2) from None
    solution: Solution | None = None
    with outputs, interrupt_flag() as flag:
        try:
            report, close = _progress_printer() if show else (None, lambda: None)
            try:
                planned = plan(scenario, scenario_file, agents=count, progress=report)
            except ScenarioError as error:
                raise _fail([str(error)], 2) from None
            finally:
                close()
            if flag["interrupted"]:
                raise KeyboardInterrupt
            solution, certificate = planned.solution, planned.certificate
            margins, document = planned.margins, planned.document
            written, notes = write_set(outputs, planned, scenario, count, samples_per_second,
                                       record=not no_record)
        except KeyboardInterrupt:
            code = INTERRUPT_CODES.get(flag["signal"], 130)
            if outputs.committed:
                raise _fail([f"interrupted: the files of this run were written to {folder}"],
                            code) from None
            raise _fail([f"interrupted: stopped the solve; {folder} is as it was"],
                        code) from None
        except (OutputError, OSError) as error:
            reason = str(error) if isinstance(error, OutputError) else \
                f"{folder}: cannot write: {error.strerror or error}"
            if solution is not None:  # the plan is shown, though it could not be saved
                for line in summary_lines(solution, margins):
                    typer.echo(line)
            raise _fail([reason, f"no files written: {folder} is as it was"], 2) from None

    for line in summary_lines(solution, margins):
        typer.echo(line)
    if certificate is not None:
        for line in certificate_lines(certificate):
            typer.echo(line)
        if not certificate.passed:
            typer.echo("status set to failed: the solver converged, but the certificate fails "
                       "(see the FAILS lines)")
    if document["status"] != solution.status:
        typer.echo(f"status set to {document['status']}: the solver returned non-finite values")
    for note in notes:
        typer.echo(note)
    typer.echo(f"wrote {', '.join(str(path) for path in written)}")
    if document["status"] != "solved":
        raise typer.Exit(code=3)
