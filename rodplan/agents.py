"""Agents' trajectories as tables: the rows of ``agents.csv`` and of ``rodplan export``."""

from __future__ import annotations

import math

import numpy as np

from solvers.solution import Solution

AGENT_COLUMNS = ("agent", "s", "t", "x", "y", "z", "qx", "qy", "qz", "qw",
                 "vx", "vy", "vz", "wx", "wy", "wz")
RATE = 20.0
"""Samples per second of ``agents.csv``."""


def sample_times(horizon: float, rate: float) -> np.ndarray:
    """Times ``0, 1/rate, 2/rate, ...`` over ``[0, horizon]``, the last one exactly ``horizon``."""
    count = max(1, math.ceil(horizon * rate - 1e-6))
    times = np.arange(count + 1) / rate
    times[-1] = horizon
    return times


def agents_table(solution: Solution, agents: int, times: np.ndarray) -> np.ndarray:
    """One row per agent and time, columns :data:`AGENT_COLUMNS`: ``(N * len(times), 16)``."""
    data = solution.agents(agents, times)
    count, samples = len(data["s"]), len(times)
    columns = [
        np.repeat(np.arange(count, dtype=float), samples)[:, None],
        np.repeat(data["s"], samples)[:, None],
        np.tile(times, count)[:, None],
        *(data[name].reshape(count * samples, -1)
          for name in ("position", "quaternion", "velocity", "body_rate")),
    ]
    return np.hstack(columns)


def agents_csv(table: np.ndarray) -> str:
    """The table as CSV text with a header: agent index as an integer, numbers as %.10g."""
    lines = [",".join(AGENT_COLUMNS)]
    template = "%d," + ",".join(["%.10g"] * (len(AGENT_COLUMNS) - 1))
    lines.extend(template % tuple(row) for row in table.tolist())
    return "\n".join(lines) + "\n"
