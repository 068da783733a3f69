"""Agents' trajectories from a plan, in the formats ``rodplan export`` and the API write.

``csv`` (columns ``agent,s,t,x,y,z,qx,qy,qz,qw,vx,vy,vz,wx,wy,wz``), ``json``
(a list of agents, each with its arrays), ``npz`` (arrays ``s``, ``t``,
``position``, ``quaternion``, ``velocity``, ``body_rate``; no pickled objects),
``parquet`` (the csv columns, zstd), ``curves`` (one ``.npz`` of every agent's
exact Bezier control points), ``bernstein`` (one JSON file per agent in a
folder: the exact Bezier control points of its position in ``t / duration``
and the duration) and
``crazyswarm`` (a folder of Crazyswarm tables, :mod:`rodplan.crazyswarm`).
Every file is written atomically, and only the files named are replaced.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from rodplan.agents import write_csv, write_parquet
from rodplan.solvers.files import atomic_write_bytes, atomic_write_text
from rodplan.solvers.solution import Solution

FORMATS = ("csv", "json", "npz", "parquet", "curves", "bernstein", "crazyswarm")
"""The export formats (``bernstein`` and ``crazyswarm`` write a folder, the others one
file)."""

BERNSTEIN_FORMAT = "rodplan.bernstein/1"


def write_agents(target: Path, solution: Solution, agents: int, times: np.ndarray,
                 fmt: str) -> None:
    """``agents`` agents at ``times`` (seconds) into the file ``target`` as ``fmt`` (``csv``,
    ``json`` or ``npz``), atomically."""
    if fmt == "csv":
        write_csv(target, solution, agents, times)
    elif fmt == "parquet":
        write_parquet(target, solution, agents, times)
    elif fmt == "json":
        atomic_write_text(target, agents_json(solution, agents, times))
    elif fmt == "npz":
        atomic_write_bytes(target, agents_npz(solution, agents, times))
    else:
        raise ValueError(f"not a sampled format: {fmt!r} (one of csv, json, npz, parquet)")


def agents_curves(solution: Solution, agents: int) -> bytes:
    """Every agent's exact position curve in one ``.npz`` (no pickled objects): ``s`` (N,),
    ``control_points`` (N, n+1, 3), the Bezier control points in ``u = t / duration``,
    ``duration`` and ``degree`` (scalars): what ``bernstein`` writes as N files."""
    buffer = io.BytesIO()
    np.savez(buffer, s=solution.agent_positions(agents),
             control_points=solution.agent_curves(agents),
             duration=np.float64(solution.horizon), degree=np.int64(solution.degree[-1]))
    return buffer.getvalue()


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
    curves = solution.agent_curves(agents, which)
    return [
        {
            "format": BERNSTEIN_FORMAT,
            "agent": int(i),
            "s": float(positions[i]),
            "duration": float(solution.horizon),
            "degree": int(solution.degree[-1]),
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
    _sync(folder)
    return names


CRAZYSWARM_POSITIONS = "initial_positions.yaml"
"""The start positions beside the tables of ``--format crazyswarm``."""


def crazyswarm_names(agents: int) -> list[str]:
    """The table of each agent, ``agent-<i>.csv`` (``i`` zero-padded to one width)."""
    return [name.removesuffix(".json") + ".csv" for name in bernstein_names(agents)]


def write_crazyswarm(folder: Path, solution: Solution, agents: int, tol: float,
                     yaw_tol: float, max_pieces: int):
    """Write each agent's Crazyswarm table ``agent-<i>.csv`` and :data:`CRAZYSWARM_POSITIONS`
    into ``folder`` (made if missing), each replaced atomically; nothing else there is
    touched.  Returns the :class:`~rodplan.crazyswarm.Pieces` written (their proved error);
    raises :class:`~rodplan.crazyswarm.TooManyPieces` before writing anything."""
    from rodplan.crazyswarm import fit_pieces, initial_positions, table

    pieces = fit_pieces(solution, agents, tol=tol, yaw_tol=yaw_tol, max_pieces=max_pieces)
    names = crazyswarm_names(agents)
    folder.mkdir(exist_ok=True)
    mode = _file_mode()
    for agent, name in enumerate(names):
        _replace_text(folder / name, table(pieces, agent), mode)
    robots = [name.removesuffix(".csv") for name in names]
    _replace_text(folder / CRAZYSWARM_POSITIONS, initial_positions(solution, agents, robots),
                  mode)
    _sync(folder)
    return pieces


def _sync(folder: Path) -> None:
    """Make the renames into ``folder`` durable."""
    if os.name == "posix":
        descriptor = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(descriptor)
        finally:
            os.close(descriptor)
