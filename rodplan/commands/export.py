"""``rodplan export SOLUTION``: any number of agents' trajectories from a solution file.

Formats: ``csv`` (columns ``agent,s,t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz``),
``json`` (a list of agents, each with its arrays), ``npz`` (arrays ``s``,
``t``, ``position``, ``quaternion``, ``velocity``, ``body_rate``; no pickled
objects) and ``bernstein`` (one JSON file per agent in a folder: the exact
Bezier control points of its position in ``t / duration`` and the duration).

Every file is written atomically, and only the files named are replaced:
``--format bernstein`` writes its ``agent-<i>.json`` into the folder (made if
missing) one by one and leaves everything else there alone.  ``--out`` is
checked before the solution is read (an existing folder for a file format, an
existing file for ``bernstein``, a missing or read-only folder: exit 2).  The
solution is untrusted: it is re-certified (:func:`rodplan.trusted.load_plan`)
and refused (exit 3) when its certificate fails, unless ``--unverified``.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer

from compiler import bernstein as bz
from dsl.limits import MAX_SAMPLES
from rodplan.agents import agents_csv, agents_table, sample_count, sample_times
from rodplan.commands.record import check_agents, check_rate, check_samples
from rodplan.preflight import (
    bad_option,
    check_file_target,
    check_folder_target,
    check_names_in,
)
from rodplan.trusted import load_plan
from solvers.files import atomic_write_bytes, atomic_write_text
from solvers.solution import Solution

BERNSTEIN_FORMAT = "rodplan.bernstein/1"


class Format(str, Enum):
    csv = "csv"
    json = "json"
    npz = "npz"
    bernstein = "bernstein"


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


def bernstein_documents(solution: Solution, agents: int, which: slice | None = None
                        ) -> list[dict[str, Any]]:
    """Each agent's position as a Bezier curve in ``u = t / duration``, ``u`` in [0, 1].

    ``which`` (a slice of the ``agents`` agents, all by default) bounds the
    memory: the curves of only those agents are built.
    """
    positions = solution.agent_positions(agents)
    indices = np.arange(agents)[which if which is not None else slice(None)]
    weights = bz.basis(solution.degree[0], positions[indices] / solution.length)
    curves = np.einsum("ai,ijk->ajk", weights, solution.fields["r"])
    return [
        {
            "format": BERNSTEIN_FORMAT,
            "agent": int(i),
            "s": float(positions[i]),
            "duration": float(solution.horizon),
            "degree": int(solution.degree[1]),
            "parameter": "u = t / duration, in [0, 1]",
            "control_points": curve.tolist(),
        }
        for i, curve in zip(indices.tolist(), curves, strict=True)
    ]


BERNSTEIN_CHUNK = 10_000
"""Agents whose curves are built at a time for ``--format bernstein``."""


def bernstein_names(agents: int) -> list[str]:
    """The file of each agent: ``agent-<i>.json``, ``i`` zero-padded to one width."""
    width = len(str(agents - 1))
    return [f"agent-{i:0{width}d}.json" for i in range(agents)]


def _replace_text(path: Path, text: str, mode: int) -> None:
    """Write ``text`` to a temporary file beside ``path``, then rename it over ``path``.

    A reader (or Ctrl-C) sees the old file or the new one, never a part; the
    temporary file is removed on any exception.  Unlike
    :func:`solvers.files.atomic_write_text`, the file is not fsynced (a folder
    may take 10^5 of them; the folder is synced once at the end).  ``mode``: its
    permissions.
    """
    descriptor, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(descriptor, "w", encoding="utf-8") as handle:
            handle.write(text)
        os.chmod(name, mode)
        os.replace(name, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(name)
        raise


def _file_mode() -> int:
    """The permissions a plain ``open`` gives a new file: 0o666 less the umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def write_bernstein(folder: Path, solution: Solution, agents: int) -> list[str]:
    """Write each agent's ``agent-<i>.json`` into ``folder`` (made if missing), each replaced
    atomically; nothing else in the folder is touched.  Returns the names written."""
    names = bernstein_names(agents)
    folder.mkdir(exist_ok=True)
    mode = _file_mode()
    for start in range(0, agents, BERNSTEIN_CHUNK):
        which = slice(start, min(start + BERNSTEIN_CHUNK, agents))
        for document in bernstein_documents(solution, agents, which):
            _replace_text(folder / names[document["agent"]],
                          json.dumps(document, allow_nan=False) + "\n", mode)
    if os.name == "posix":  # make the renames durable
        descriptor = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(descriptor)
        finally:
            os.close(descriptor)
    return names


def _others(folder: Path, names: list[str]) -> int:
    """How many ``agent-*.json`` in ``folder`` are not among ``names`` (an earlier export's)."""
    written = set(names)
    return sum(1 for path in folder.glob("agent-*.json") if path.name not in written)


def _cannot_write(target: Path, error: OSError) -> typer.Exit:
    typer.echo(f"{target}: cannot write: {error.strerror or error}", err=True)
    return typer.Exit(code=2)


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
        "--out", help="Output file (a folder for --format bernstein, made if missing; only "
                      "its agent files are replaced); default next to SOLUTION.",
        metavar="FILE")] = None,
    unverified: Annotated[bool, typer.Option(
        "--unverified", help="Export the plan even when its recomputed certificate fails "
                             "(with a warning).")] = False,
) -> None:
    """Export agents' trajectories from a solution file.

    The solution is re-certified first. Exits with 0 on success, 2 for a bad
    file or option, 3 when the solution is not solved (it holds no plan to
    export) or its recomputed certificate fails (unless --unverified).
    """
    per_second = check_rate(rate)
    if rate is not None and times is not None:
        raise bad_option("--rate", "give --rate or --times, not both")
    check_agents(agents)
    fmt = output_format.value
    folder = Path(solution_file).parent
    if fmt == "bernstein":
        target = Path(out) if out else folder / f"bernstein-{agents}"
        check_folder_target(target)
    else:
        target = Path(out) if out else folder / f"agents-{agents}.{fmt}"
        check_file_target(target, source=solution_file)
    solution = load_plan(solution_file, unverified=unverified, require_solved=True,
                         use="export").solution
    if fmt == "bernstein":
        check_samples(agents, solution.degree[1] + 1, "--agents")
        names = bernstein_names(agents)
        check_names_in(target, names)
        try:
            write_bernstein(target, solution, agents)
        except OSError as error:
            raise _cannot_write(target, error) from None
        typer.echo(f"wrote {agents} files to {target}")
        others = _others(target, names)
        if others:
            typer.echo(f"{target}: note: {others} other agent-*.json files in the folder are "
                       "not of this export (left as they are)", err=True)
        return
    if times is not None:
        samples = parse_times(times, solution.horizon)
        check_samples(agents, len(samples), "--agents")
    else:  # counted before they are made: a long horizon at a high rate is many times
        check_samples(agents, sample_count(solution.horizon, per_second), "--agents")
        samples = sample_times(solution.horizon, per_second)
    try:
        if fmt == "csv":
            atomic_write_text(target, agents_csv(agents_table(solution, agents, samples)))
        elif fmt == "json":
            atomic_write_text(target, agents_json(solution, agents, samples))
        else:
            atomic_write_bytes(target, agents_npz(solution, agents, samples))
    except OSError as error:
        raise _cannot_write(target, error) from None
    typer.echo(f"wrote {target} ({agents} agents, {len(samples)} times)")
