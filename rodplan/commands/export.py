"""``rodplan export SOLUTION``: any number of agents' trajectories from a solution file.

Formats: ``csv`` (columns ``agent,s,t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz``),
``json`` (a list of agents, each with its arrays), ``npz`` (arrays ``s``,
``t``, ``position``, ``quaternion``, ``velocity``, ``body_rate``; no pickled
objects) and ``bernstein`` (one JSON file per agent in a folder: the exact
Bezier control points of its position in ``t / duration`` and the duration).
Every file is written atomically.
"""

from __future__ import annotations

import io
import json
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from rodplan.agents import agents_csv, agents_table, sample_times
from rodplan.commands.record import check_rate
from solvers.files import atomic_write_bytes, atomic_write_folder, atomic_write_text
from solvers.solution import Solution
from solvers.solution_file import SolutionFileError, read_solution

BERNSTEIN_FORMAT = "rodplan.bernstein/1"


class Format(str, Enum):
    csv = "csv"
    json = "json"
    npz = "npz"
    bernstein = "bernstein"


def parse_times(text: str, horizon: float) -> np.ndarray:
    """``"T1,T2,..."`` as seconds within ``[0, horizon]``."""
    try:
        times = np.array([float(part) for part in text.split(",") if part.strip()])
    except ValueError:
        raise typer.BadParameter(f"expected numbers separated by commas, found {text!r}",
                                 param_hint="--times") from None
    if times.size == 0 or not np.all(np.isfinite(times)):
        raise typer.BadParameter(f"expected finite numbers, found {text!r}", param_hint="--times")
    outside = times[(times < 0.0) | (times > horizon)]
    if outside.size:
        raise typer.BadParameter(
            f"{outside[0]:g} s is outside the plan's horizon [0, {horizon:g}] s",
            param_hint="--times")
    return times


def agents_json(solution: Solution, agents: int, times: np.ndarray) -> str:
    """A list of agents: ``agent``, ``s``, ``t`` and the four arrays of each."""
    data = solution.agents(agents, times)
    t = times.tolist()
    names = ("position", "quaternion", "velocity", "body_rate")
    arrays = {name: data[name].tolist() for name in names}
    items = [
        {"agent": i, "s": float(s), "t": t, **{name: arrays[name][i] for name in names}}
        for i, s in enumerate(data["s"].tolist())
    ]
    return json.dumps(items, allow_nan=False) + "\n"


def agents_npz(solution: Solution, agents: int, times: np.ndarray) -> bytes:
    """The arrays ``s, t, position, quaternion, velocity, body_rate`` as .npz bytes."""
    data = solution.agents(agents, times)
    buffer = io.BytesIO()
    np.savez(buffer, s=data["s"], t=np.asarray(times, dtype=float),
             **{name: np.asarray(data[name], dtype=float)
                for name in ("position", "quaternion", "velocity", "body_rate")})
    return buffer.getvalue()


def bernstein_documents(solution: Solution, agents: int) -> list[dict[str, Any]]:
    """Each agent's position as a Bezier curve in ``u = t / duration``, ``u`` in [0, 1]."""
    curves = solution.agent_curves(agents)
    positions = solution.agent_positions(agents)
    return [
        {
            "format": BERNSTEIN_FORMAT,
            "agent": i,
            "s": float(positions[i]),
            "duration": float(solution.horizon),
            "degree": int(solution.degree[1]),
            "parameter": "u = t / duration, in [0, 1]",
            "control_points": curve.tolist(),
        }
        for i, curve in enumerate(curves)
    ]


def _write_bernstein(folder: Path, documents: list[dict[str, Any]]) -> None:
    width = len(str(len(documents) - 1))
    for document in documents:
        text = json.dumps(document, allow_nan=False) + "\n"
        (folder / f"agent-{document['agent']:0{width}d}.json").write_text(text, encoding="utf-8")


def export_command(
    solution_file: Annotated[str, typer.Argument(help="A solution.json.", metavar="SOLUTION")],
    agents: Annotated[int, typer.Option("--agents", min=2, help="Number of agents.")],
    rate: Annotated[float | None, typer.Option(
        "--rate", help="Samples per second (default 20).",
        metavar="HZ")] = None,
    times: Annotated[str | None, typer.Option(
        "--times", help="Sample times in seconds, comma separated.", metavar="T1,T2,...")] = None,
    output_format: Annotated[Format, typer.Option("--format", help="Output format.")] = Format.csv,
    out: Annotated[str | None, typer.Option(
        "--out", help="Output file (a folder for --format bernstein); default next to SOLUTION.",
        metavar="FILE")] = None,
) -> None:
    """Export agents' trajectories from a solution file.

    Exits with 0 on success, 2 for a bad file or option, 3 when the solution
    is not solved (it holds no plan to export).
    """
    per_second = check_rate(rate)
    if rate is not None and times is not None:
        raise typer.BadParameter("give --rate or --times, not both", param_hint="--rate")
    try:
        solution, _ = read_solution(solution_file)
    except SolutionFileError as error:
        typer.echo(str(error), err=True)
        raise typer.Exit(code=2) from None
    if solution.status != "solved":
        typer.echo(f"{solution_file}: status is {solution.status}, not solved: "
                   "no plan to export", err=True)
        raise typer.Exit(code=3)
    fmt = output_format.value
    folder = Path(solution_file).parent
    if fmt == "bernstein":
        target = Path(out) if out else folder / f"bernstein-{agents}"
        atomic_write_folder(target, lambda temporary: _write_bernstein(
            temporary, bernstein_documents(solution, agents)))
        typer.echo(f"wrote {agents} files to {target}")
        return
    samples = (parse_times(times, solution.horizon) if times is not None
               else sample_times(solution.horizon, per_second))
    target = Path(out) if out else folder / f"agents-{agents}.{fmt}"
    if fmt == "csv":
        atomic_write_text(target, agents_csv(agents_table(solution, agents, samples)))
    elif fmt == "json":
        atomic_write_text(target, agents_json(solution, agents, samples))
    else:
        atomic_write_bytes(target, agents_npz(solution, agents, samples))
    typer.echo(f"wrote {target} ({agents} agents, {len(samples)} times)")
