"""``rodplan export SOLUTION``: any number of agents' trajectories from a solution file.

Formats: ``csv`` (columns ``agent,s,t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz``),
``json`` (a list of agents, each with its arrays), ``npz`` (arrays ``s``,
``t``, ``position``, ``quaternion``, ``velocity``, ``body_rate``; no pickled
objects), ``parquet`` (the csv columns, zstd; streamed), ``curves`` (one
``.npz`` of every agent's exact Bezier control points), ``bernstein`` (one JSON
file per agent in a folder: the exact
Bezier control points of its position in ``t / duration`` and the duration)
and ``crazyswarm`` (one Crazyswarm polynomial table per agent and the start
positions, :mod:`rodplan.crazyswarm`).

Every file is written atomically, and only the files named are replaced:
``--format bernstein`` writes its ``agent-<i>.json`` into the folder (made if
missing) one by one and leaves everything else there alone.  ``--out`` is
checked before the solution is read (an existing folder for a file format, an
existing file for ``bernstein``, a missing or read-only folder: exit 2).  The
solution is untrusted: it is re-certified (:func:`rodplan.trusted.load_plan`)
and refused (exit 3) when its certificate fails, unless ``--unverified``.
"""

from __future__ import annotations

import math
from enum import Enum
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from rodplan.agents import sample_count, sample_times
from rodplan.crazyswarm import MAX_PIECES, ROW_NUMBERS, TooManyPieces
from rodplan.dsl.limits import MAX_SAMPLES
from rodplan.errors import CommandFailed, bad_option, cannot_write
from rodplan.exports import (
    CRAZYSWARM_POSITIONS,
    agents_curves,
    bernstein_names,
    crazyswarm_names,
    write_agents,
    write_bernstein,
    write_crazyswarm,
)
from rodplan.preflight import (
    check_agents,
    check_file_target,
    check_folder_target,
    check_names_in,
    check_rate,
    check_samples,
)
from rodplan.solvers.files import atomic_write_bytes
from rodplan.solvers.sheet_solution import SheetSolution
from rodplan.trusted import load_plan


class Format(str, Enum):
    csv = "csv"
    json = "json"
    npz = "npz"
    parquet = "parquet"
    curves = "curves"
    bernstein = "bernstein"
    crazyswarm = "crazyswarm"


def parse_times(text: str, horizon: float) -> np.ndarray:
    """``"T1,T2,..."`` as seconds within ``[0, horizon]``, at most ``MAX_SAMPLES`` of them
    (counted before any is parsed); else one line on stderr and exit 2."""
    if text.count(",") >= MAX_SAMPLES:
        raise bad_option("--times", f"more than {MAX_SAMPLES} times")
    try:
        times = np.array([float(part) for part in text.split(",") if part.strip()])
    except ValueError:
        raise bad_option("--times", f"expected numbers separated by commas, found "
                                    f"{_shown(text)}") from None
    if times.size == 0 or not np.all(np.isfinite(times)):
        raise bad_option("--times", f"expected finite numbers, found {_shown(text)}")
    outside = times[(times < 0.0) | (times > horizon)]
    if outside.size:
        raise bad_option("--times",
                         f"{outside[0]:g} s is outside the plan's horizon [0, {horizon:g}] s")
    return times


def _shown(text: str, limit: int = 60) -> str:
    """``text`` quoted for a message: control characters escaped, at most ``limit`` long."""
    shown = repr(text)
    return shown if len(shown) <= limit else shown[:limit - 4] + "...'"


def _others(folder: Path, names: list[str]) -> int:
    """How many ``agent-*.json`` in ``folder`` are not among ``names`` (an earlier export's)."""
    written = set(names)
    return sum(1 for path in folder.glob("agent-*.json") if path.name not in written)


def _crazyswarm(target: Path, solution, agents: int, tol: float, yaw_tol: float,
                max_pieces: int) -> None:
    check_samples(agents, MAX_PIECES * ROW_NUMBERS, "--agents")
    names = [*crazyswarm_names(agents), CRAZYSWARM_POSITIONS]
    check_names_in(target, names)
    try:
        pieces = write_crazyswarm(target, solution, agents, tol, yaw_tol, max_pieces)
    except TooManyPieces as error:
        raise CommandFailed(f"--format crazyswarm: {error}") from None
    except OSError as error:
        raise cannot_write(target, error) from None
    how = "exact" if pieces.exact else \
        f"within {pieces.position_error:.3g} m and {pieces.yaw_error:.3g} rad of the plan (proved)"
    typer.echo(f"wrote {agents} Crazyswarm trajectories ({pieces.count} piece"
               f"{'s' if pieces.count != 1 else ''} of {pieces.duration:.6g} s each, {how}) "
               f"and {CRAZYSWARM_POSITIONS} to {target}")


def _read(path: str, unverified: bool):
    """The re-certified plan of a rod's or a sheet's solution file (exit 2 or 3 if not)."""
    return load_plan(path, unverified=unverified, require_solved=True, use="export",
                     sheets=True).solution


def export_command(
    solution_file: Annotated[str, typer.Argument(help="A solution.json.", metavar="SOLUTION")],
    agents: Annotated[int | None, typer.Option(
        "--agents", min=2, help="Number of agents (required for a rod; a sheet exports its "
                                "own agents, formation.sheet.agents or places).")] = None,
    rate: Annotated[float | None, typer.Option(
        "--rate", help="Samples per second (default 20).",
        metavar="HZ")] = None,
    times: Annotated[str | None, typer.Option(
        "--times", help="Sample times in seconds, comma separated.", metavar="T1,T2,...")] = None,
    output_format: Annotated[Format, typer.Option("--format", help="Output format.")] = Format.csv,
    out: Annotated[str | None, typer.Option(
        "--out", help="Output file (a folder for --format bernstein and crazyswarm, made if "
                      "missing; only its agent files are replaced); default next to SOLUTION.",
        metavar="FILE")] = None,
    unverified: Annotated[bool, typer.Option(
        "--unverified", help="Export the plan even when its recomputed certificate fails "
                             "(with a warning).")] = False,
    tol: Annotated[float, typer.Option(
        "--tol", help="crazyswarm: the largest deviation of a degree-7 piece from the plan "
                      "(m), proved.", metavar="M")] = 1e-4,
    yaw_tol: Annotated[float, typer.Option(
        "--yaw-tol", help="crazyswarm: the largest deviation of the yaw (rad), proved.",
        metavar="RAD")] = 1e-3,
    max_pieces: Annotated[int, typer.Option(
        "--max-pieces", min=1, max=MAX_PIECES,
        help=f"crazyswarm: pieces per agent at most (the firmware holds {MAX_PIECES}).")
    ] = MAX_PIECES,
) -> None:
    """Export agents' trajectories from a solution file.

    The solution is re-certified first. Exits with 0 on success, 2 for a bad
    file or option, 3 when the solution is not solved (it holds no plan to
    export) or its recomputed certificate fails (unless --unverified).
    """
    per_second = check_rate(rate)
    if rate is not None and times is not None:
        raise bad_option("--rate", "give --rate or --times, not both")
    if agents is not None:
        check_agents(agents)
    fmt = output_format.value
    folder = Path(solution_file).parent
    if not (math.isfinite(tol) and tol > 0 and math.isfinite(yaw_tol) and yaw_tol > 0):
        raise bad_option("--tol" if not (math.isfinite(tol) and tol > 0) else "--yaw-tol",
                         "expected a tolerance > 0")
    solution = None
    if agents is None:  # a sheet's own agents: the target's name needs the count, read first
        solution = _read(solution_file, unverified)
        if not isinstance(solution, SheetSolution):
            raise bad_option("--agents", "required for a rod's solution (the number of "
                                         "agents to export)")
        agents = solution.agent_count
    if fmt in ("bernstein", "crazyswarm"):
        target = Path(out) if out else folder / f"{fmt}-{agents}"
        check_folder_target(target)
    else:
        name = f"curves-{agents}.npz" if fmt == "curves" else f"agents-{agents}.{fmt}"
        target = Path(out) if out else folder / name
        check_file_target(target, source=solution_file)
    if solution is None:
        solution = _read(solution_file, unverified)
    if isinstance(solution, SheetSolution) and agents != solution.agent_count:
        raise bad_option("--agents", f"a sheet exports its own agents: "
                                     f"{solution.agents_described()}, not {agents}")
    if fmt == "bernstein":
        check_samples(agents, solution.degree[-1] + 1, "--agents")
        names = bernstein_names(agents)
        check_names_in(target, names)
        try:
            write_bernstein(target, solution, agents)
        except OSError as error:
            raise cannot_write(target, error) from None
        typer.echo(f"wrote {agents} files to {target}")
        others = _others(target, names)
        if others:
            typer.echo(f"{target}: note: {others} other agent-*.json files in the folder are "
                       "not of this export (left as they are)", err=True)
        return
    if fmt == "crazyswarm":
        _crazyswarm(target, solution, agents, tol, yaw_tol, max_pieces)
        return
    if fmt == "curves":
        check_samples(agents, solution.degree[-1] + 1, "--agents")
        try:
            atomic_write_bytes(target, agents_curves(solution, agents))
        except OSError as error:
            raise cannot_write(target, error) from None
        typer.echo(f"wrote {target} ({agents} agents' exact curves, degree {solution.degree[-1]})")
        return
    if times is not None:
        samples = parse_times(times, solution.horizon)
        check_samples(agents, len(samples), "--agents")
    else:  # counted before they are made: a long horizon at a high rate is many times
        check_samples(agents, sample_count(solution.horizon, per_second), "--agents")
        samples = sample_times(solution.horizon, per_second)
    try:
        write_agents(target, solution, agents, samples, fmt)
    except OSError as error:
        raise cannot_write(target, error) from None
    typer.echo(f"wrote {target} ({agents} agents, {len(samples)} times)")
