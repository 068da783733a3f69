"""Every agent's pose and rates at given times, evaluated block by block.

The N agents sit at ``s_i = i L / (N - 1)`` on the rod, so sampling them at T
times is the tensor-product evaluation of four surfaces (r, r_t, theta,
theta_t) on an N x T grid followed by trigonometry at each of the N T points.
This module does that in blocks of :data:`BLOCK` agent-samples, written
straight into the result arrays, so that every temporary stays in the
processor's cache (larger blocks ran slower, measured when :data:`BLOCK` was
chosen; see the git log of these lines).  The cost is linear in N T: three
tangents per sample (:func:`compiler.rotations.cos_sin`), about seventy
element-wise operations, and writing 13 numbers; ``bench/extract.py`` measures
it (``bench/results/extract.json``; README, *Why it scales*).  Threads did not
help: with blocks this small numpy's dispatch holds the GIL for a good part of
the time.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator
from typing import Any

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler import rotations

BLOCK = 16_384
"""Agent-samples per block: about 128 kB per temporary array."""

SAMPLE_WIDTHS = {"position": 3, "quaternion": 4, "velocity": 3, "body_rate": 3}
"""The arrays of :func:`sample_agents` besides ``s``: name and length of the last axis."""

SAMPLE_FIELDS = tuple(SAMPLE_WIDTHS)


def sample_agents(fields: dict[str, np.ndarray], length: float, horizon: float,
                  agents: int, times: Any, which: slice | None = None,
                  out: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Positions, attitudes and rates of ``agents`` evenly spaced agents at ``times``.

    Parameters
    ----------
    fields
        Control points of the surfaces ``r`` and ``theta``, ``(m+1, n+1, 3)``,
        over ``s/L`` and ``t/T``.
    length, horizon
        L (metres) and T (seconds).
    agents
        N >= 2; agent i is the point ``s_i = i L / (N - 1)``.
    times
        Sample times in seconds, in ``[0, T]``.
    which
        The agents to sample, a slice of ``range(N)`` (default: all of them).
    out
        Arrays to write the four results into, shaped as returned (views
        allowed): with ``which``, a large formation streams in batches of
        agents through the same buffers, and memory stays at one batch.

    Returns
    -------
    dict
        ``s`` ``(n,)`` of the n agents sampled, and ``(n, len(times), k)``
        arrays: ``position`` (world),
        ``quaternion`` ([x, y, z, w], w >= 0), ``velocity`` (world, r_t) and
        ``body_rate`` (omega = J(theta) theta_t).
    """
    if which is not None and not isinstance(which, slice):
        raise TypeError(f"which: expected a slice of the agents, found {which!r}")
    if fields["r"].shape != fields["theta"].shape:
        raise ValueError(f"r and theta must have the same degrees, found control points "
                         f"{fields['r'].shape} and {fields['theta'].shape}")
    s = agent_positions(length, agents)[slice(None) if which is None else which]
    times = np.atleast_1d(np.asarray(times, dtype=float))
    tau = times / horizon
    # The six components of r and theta, and of their t-derivatives, each
    # stacked component first, (6, m+1, n+1) and (6, m+1, n): one product
    # W_s C W_t per stack gives every component's values contiguous.
    values = np.concatenate([fields["r"], fields["theta"]], axis=-1)
    rates = bz.derivative_surface(values, 1) / horizon
    stacks = [(np.moveaxis(c, -1, 0), bz.basis(c.shape[1] - 1, tau).T) for c in (values, rates)]
    weights = bz.basis(fields["r"].shape[0] - 1, s / length)
    result = _outputs(s.size, times.size, out)

    def block(rows: slice) -> None:
        (r, theta), (r_t, theta_t) = (np.split(weights[rows] @ surface @ in_t, 2)
                                      for surface, in_t in stacks)
        quaternion, body_rate = rotations.quaternion_and_body_rate(*theta, *theta_t)
        for name, components in (("position", r), ("velocity", r_t),
                                 ("quaternion", quaternion), ("body_rate", body_rate)):
            target = result[name][rows]
            for k, component in enumerate(components):
                target[..., k] = component

    for rows in _blocks(s.size, max(1, BLOCK // max(times.size, 1))):
        block(rows)
    return {"s": s, **result}


def agent_positions(length: float, agents: int) -> np.ndarray:
    """The s of each of N >= 2 evenly spaced agents: ``s_i = i L / (N - 1)``."""
    if agents < 2:
        raise ValueError(f"at least 2 agents, got {agents}")
    return np.linspace(0.0, length, agents)


def _outputs(agents: int, samples: int, out: dict[str, np.ndarray] | None
             ) -> dict[str, np.ndarray]:
    shapes = {name: (agents, samples, width) for name, width in SAMPLE_WIDTHS.items()}
    if out is None:
        return {name: np.empty(shape) for name, shape in shapes.items()}
    for name, shape in shapes.items():
        array = out.get(name)
        if array is None or array.shape != shape or array.dtype != np.float64:
            found = "nothing" if array is None else f"{array.dtype} {array.shape}"
            raise ValueError(f"out[{name!r}]: expected float64 {shape}, found {found}")
    for first, second in itertools.combinations(SAMPLE_FIELDS, 2):
        if np.shares_memory(out[first], out[second]):
            raise ValueError(f"out[{first!r}] and out[{second!r}] share memory")
    return {name: out[name] for name in SAMPLE_FIELDS}


def _blocks(count: int, size: int) -> Iterator[slice]:
    for start in range(0, count, size):
        yield slice(start, min(start + size, count))
