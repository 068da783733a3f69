"""``rodplan record SOLUTION``: a rerun recording (``.rrd``) of a saved solution, no solve.

What the recording holds is described in :mod:`rodplan.recording`.  The file
is written atomically (default ``recording.rrd`` next to SOLUTION).  The
solution is untrusted: it is re-certified first (:func:`rodplan.trusted.load_plan`)
and refused (exit 3) when its certificate fails, unless ``--unverified``; the
recording marks the recomputed certificate, never the one stored in the file.
"""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer

from rodplan.agents import sample_count
from rodplan.errors import cannot_write
from rodplan.preflight import check_agents, check_file_target, check_rate, check_samples
from rodplan.solvers.certificate import Certificate
from rodplan.solvers.solution import Solution
from rodplan.solvers.solution_file import write_solution
from rodplan.trusted import SavedPlan, load_plan

RECORDING_NAME = "recording.rrd"
"""The recording's file name next to ``solution.json``."""


class Colour(str, Enum):
    speed = "speed"
    time = "time"


def write_recording(solution: Solution, scenario: Any, target: Path, agents: int | None,
                    rate: float, colour: str = "speed",
                    certificate: Certificate | None = None) -> Path:
    """:func:`rodplan.recording.record` (a plan that cannot be drawn is a
    ``RecordingError``, exit 3), a file that cannot be written one line and exit 2."""
    from rodplan.recording import record

    try:
        return record(solution, scenario, target, agents=agents, rate=rate, colour=colour,
                      certificate=certificate)
    except OSError as error:
        raise cannot_write(target, error) from None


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
    unverified: Annotated[bool, typer.Option(
        "--unverified", help="Record the plan even when its recomputed certificate fails "
                             "(with a warning).")] = False,
) -> None:
    """Record a saved solution as a rerun recording (.rrd), without solving.

    The solution is re-certified first. Exits with 0 on success, 2 for a bad
    file or option, 3 when its certificate fails (unless --unverified) or the
    solution cannot be drawn (no finite horizon).
    """
    samples = check_rate(rate)
    check_agents(agents)
    target = Path(out) if out else Path(solution_file).parent / RECORDING_NAME
    check_file_target(target, "--out", source=solution_file)
    plan = load_plan(solution_file, unverified=unverified, use="record")
    solution, scenario = plan.solution, plan.scenario
    count = agents if agents is not None else scenario.formation.agents
    if math.isfinite(solution.horizon):  # else write_recording says it cannot be drawn
        check_samples(count, sample_count(solution.horizon, samples),
                      "--agents" if agents is not None else f"{solution_file}: formation.agents")
    if _in_its_set(Path(solution_file), target):
        written = _record_into_set(plan, Path(solution_file).parent, agents, samples,
                                   colour.value)
    else:
        written = write_recording(solution, scenario, target, agents, samples, colour.value,
                                  plan.certificate)
    typer.echo(f"wrote {written} ({count} agents, {samples:g} Hz)")


def _in_its_set(solution_file: Path, target: Path) -> bool:
    """Whether ``target`` is the recording of the output set ``solution_file`` heads
    (``rodplan solve``'s folder: ``solution.json`` names its files)."""
    return (solution_file.name == "solution.json" and target.name == RECORDING_NAME
            and target.parent.absolute() == solution_file.parent.absolute())


def _record_into_set(plan: SavedPlan, folder: Path, agents: int | None, rate: float,
                     colour: str) -> Path:
    """Replace the set's recording as one unit with ``solution.json``'s ``files`` entry,
    so the set stays consistent (:mod:`rodplan.outputs`); ``agents.csv`` is kept."""
    from rodplan.outputs import Outputs, file_entry

    try:
        with Outputs.open(folder) as outputs:
            write_recording(plan.solution, plan.scenario, outputs.path(RECORDING_NAME), agents,
                            rate, colour, plan.certificate)
            files = {name: entry for name, entry in (plan.document.get("files") or {}).items()
                     if name == "agents.csv" and (folder / name).is_file()
                     and isinstance(entry, dict) and file_entry(folder / name) == entry}
            files[RECORDING_NAME] = file_entry(outputs.path(RECORDING_NAME))
            write_solution(outputs.path("solution.json"), {**plan.document, "files": files})
            outputs.commit(keep=("agents.csv",))  # never removed: at worst not named
    except OSError as error:  # an OutputError is the boundary's (rodplan.errors)
        raise cannot_write(folder / RECORDING_NAME, error) from None
    return folder / RECORDING_NAME
