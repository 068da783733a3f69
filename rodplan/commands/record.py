"""``rodplan record SOLUTION``: a rerun recording (``.rrd``) of a saved solution, no solve.

What the recording holds is described in :mod:`rodplan.recording`.  The file
is written atomically (default ``recording.rrd`` next to SOLUTION).
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer
from pydantic import ValidationError

from rodplan.agents import RATE
from solvers.certificate import Certificate
from solvers.solution import Solution
from solvers.solution_file import SolutionFileError, load_document, read_certificate, solution_from

RECORDING_NAME = "recording.rrd"
"""The recording's file name next to ``solution.json``."""


class Colour(str, Enum):
    speed = "speed"
    time = "time"


def check_rate(rate: float | None) -> float:
    """``--rate`` as samples per second (default :data:`rodplan.agents.RATE`)."""
    if rate is None:
        return RATE
    if not rate > 0:
        raise typer.BadParameter(f"expected samples per second > 0, found {rate:g}",
                                 param_hint="--rate")
    return rate


def load(solution_file: str) -> tuple[Solution, Any, Certificate | None]:
    """The solution, its scenario model and its stored certificate, from one reading of
    the file; a bad file exits 2 with a one-line message."""
    from rodplan.recording import as_scenario

    try:
        document = load_document(solution_file)
        solution = solution_from(document, solution_file)
        certificate = read_certificate(document, solution_file)
    except SolutionFileError as error:
        typer.echo(str(error), err=True)
        raise typer.Exit(code=2) from None
    try:
        return solution, as_scenario(document.get("scenario", {})), certificate
    except ValidationError as error:
        typer.echo(f"{solution_file}: scenario: not a valid scenario "
                   f"({error.error_count()} errors, first: {error.errors()[0]['msg']})", err=True)
        raise typer.Exit(code=2) from None


def write_recording(solution: Solution, scenario: Any, target: Path, agents: int | None,
                    rate: float, colour: str = "speed",
                    certificate: Certificate | None = None) -> Path:
    """:func:`rodplan.recording.record`; exits 3 for a solution that cannot be drawn, 2 when
    the file cannot be written."""
    from rodplan.recording import RecordingError, record

    try:
        return record(solution, scenario, target, agents=agents, rate=rate, colour=colour,
                      certificate=certificate)
    except RecordingError as error:
        typer.echo(f"{target}: {error}", err=True)
        raise typer.Exit(code=3) from None
    except OSError as error:
        typer.echo(f"{target}: cannot write: {error.strerror}", err=True)
        raise typer.Exit(code=2) from None


def record_command(
    solution_file: Annotated[str, typer.Argument(help="A solution.json.", metavar="SOLUTION")],
    agents: Annotated[int | None, typer.Option(
        "--agents", min=2, help="Agents drawn (default formation.agents).")] = None,
    rate: Annotated[float | None, typer.Option(
        "--rate", help="Samples per second (default 20).", metavar="HZ")] = None,
    colour: Annotated[Colour, typer.Option(
        "--colour", help="What colours the swept surface: the speed ratio or the time.")
    ] = Colour.speed,
    out: Annotated[str | None, typer.Option(
        "-o", "--out", help="Output file (default recording.rrd next to SOLUTION).",
        metavar="FILE")] = None,
) -> None:
    """Record a saved solution as a rerun recording (.rrd), without solving.

    Exits with 0 on success, 2 for a bad file or option, 3 when the solution
    cannot be drawn (no finite horizon).
    """
    samples = check_rate(rate)
    solution, scenario, certificate = load(solution_file)
    target = Path(out) if out else Path(solution_file).parent / RECORDING_NAME
    written = write_recording(solution, scenario, target, agents, samples, colour.value,
                              certificate)
    count = agents if agents is not None else scenario.formation.agents
    typer.echo(f"wrote {written} ({count} agents, {samples:g} Hz)")
