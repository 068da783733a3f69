"""Agents' trajectories as tables: the rows of ``agents.csv`` and of ``rodplan export``."""

from __future__ import annotations

import math

import numpy as np

from rodplan.dsl.limits import MAX_AGENTS, MAX_HORIZON, MAX_RATE, MAX_SAMPLES
from rodplan.solvers.solution import Solution

AGENT_COLUMNS = ("agent", "s", "t", "x", "y", "z", "qx", "qy", "qz", "qw",
                 "vx", "vy", "vz", "wx", "wy", "wz")
RATE = 20.0
"""Samples per second of ``agents.csv``."""


class TableTooLarge(ValueError):
    """A table (or recording) of more samples than :data:`dsl.limits.MAX_SAMPLES`."""


def check_table(agents: int, samples: int) -> None:
    """Refuse a table of ``agents`` x ``samples`` rows beyond the limits, before building it."""
    if not 2 <= agents <= MAX_AGENTS:
        raise TableTooLarge(f"{agents} agents: expected 2 to {MAX_AGENTS}")
    if agents * samples > MAX_SAMPLES:
        raise TableTooLarge(f"{agents} agents x {samples} times = {agents * samples} samples, "
                            f"more than the limit of {MAX_SAMPLES}: ask for fewer agents or a "
                            "lower rate")


def sample_count(horizon: float, rate: float) -> int:
    """How many times :func:`sample_times` gives, computed without building them."""
    if not (0.0 <= horizon <= MAX_HORIZON and 0.0 < rate <= MAX_RATE):
        raise TableTooLarge(f"horizon {horizon:g} s at {rate:g} samples per second: expected a "
                            f"horizon in [0, {MAX_HORIZON:g}] s and a rate in (0, {MAX_RATE:g}]")
    return max(1, math.ceil(horizon * rate - 1e-6)) + 1


def sample_times(horizon: float, rate: float) -> np.ndarray:
    """Times ``0, 1/rate, 2/rate, ...`` over ``[0, horizon]``, the last one exactly ``horizon``."""
    times = np.arange(sample_count(horizon, rate)) / rate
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
