"""Agents' trajectories as tables: the rows of ``agents.csv`` and of ``rodplan export``.

A table is written in batches of :data:`BATCH_AGENTS` agents, so its memory
does not grow with the number of agents: as CSV text, or as Parquet
(:func:`write_parquet`, zstd-compressed columns, one row group per batch), which
``rodplan solve`` writes instead of CSV above :data:`PARQUET_ROWS` rows.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from rodplan.dsl.limits import MAX_AGENTS, MAX_HORIZON, MAX_RATE, MAX_SAMPLES
from rodplan.solvers.solution import Solution

AGENT_COLUMNS = ("agent", "s", "t", "x", "y", "z", "qx", "qy", "qz", "qw",
                 "vx", "vy", "vz", "wx", "wy", "wz")
BATCH_AGENTS = 4096
"""Agents sampled and written at a time."""
PARQUET_ROWS = 200_000
"""Above this many rows (agents x times), ``rodplan solve`` writes ``agents.parquet``:
formatting CSV text is what takes the time of a large table."""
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
    """One row per agent and time, columns :data:`AGENT_COLUMNS`: ``(N * len(times), 16)``
    (:func:`table_batches` in one batch)."""
    return next(table_batches(solution, agents, times, batch=agents))


def table_batches(solution: Solution, agents: int, times: np.ndarray,
                  batch: int = BATCH_AGENTS) -> Iterator[np.ndarray]:
    """The rows of the ``agents`` agents' table (columns :data:`AGENT_COLUMNS`), ``batch``
    agents at a time, in order."""
    for start in range(0, agents, batch):
        which = slice(start, min(start + batch, agents))
        data = solution.agents(agents, times, which)
        count, samples = len(data["s"]), len(times)
        yield np.hstack([
            np.repeat(np.arange(start, start + count, dtype=float), samples)[:, None],
            np.repeat(data["s"], samples)[:, None],
            np.tile(times, count)[:, None],
            *(data[name].reshape(count * samples, -1)
              for name in ("position", "quaternion", "velocity", "body_rate")),
        ])


def write_csv(path: str | os.PathLike[str], solution: Solution, agents: int,
              times: np.ndarray) -> Path:
    """The table as ``agents.csv`` text at ``path``, written atomically in batches."""
    from rodplan.solvers.files import atomic_path

    with atomic_path(path) as temporary, temporary.open("w", encoding="utf-8") as handle:
        handle.write(",".join(AGENT_COLUMNS) + "\n")
        for rows in table_batches(solution, agents, times):
            handle.write(agents_csv(rows, header=False))
    return Path(path)


def write_parquet(path: str | os.PathLike[str], solution: Solution, agents: int,
                  times: np.ndarray) -> Path:
    """The table as Parquet at ``path`` (the columns of :data:`AGENT_COLUMNS`: ``agent`` an
    int64, the rest float64; zstd; one row group per batch), written atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from rodplan.solvers.files import atomic_path

    schema = pa.schema([("agent", pa.int64()),
                        *((name, pa.float64()) for name in AGENT_COLUMNS[1:])])
    def columns_of(rows: np.ndarray) -> pa.Table:
        columns = np.ascontiguousarray(rows.T)
        arrays = [pa.array(columns[0].astype(np.int64)),
                  *(pa.array(columns[k]) for k in range(1, len(AGENT_COLUMNS)))]
        return pa.Table.from_arrays(arrays, schema=schema)

    batches = (columns_of(rows) for rows in table_batches(solution, agents, times))
    # no dictionary encoding: it is what takes the time, and samples of motion seldom repeat;
    # the next batch is sampled while this one is compressed (both release the GIL)
    with atomic_path(path) as temporary, \
            pq.ParquetWriter(temporary, schema, compression="zstd", compression_level=1,
                             use_dictionary=False) as out, \
            ThreadPoolExecutor(max_workers=1) as ahead:
        upcoming = ahead.submit(next, batches, None)
        while (table := upcoming.result()) is not None:
            upcoming = ahead.submit(next, batches, None)
            out.write_table(table)
    return Path(path)


def agents_csv(table: np.ndarray, header: bool = True) -> str:
    """The table as CSV text (with a header): agent index as an integer, numbers as %.10g."""
    lines = [",".join(AGENT_COLUMNS)] if header else []
    template = "%d," + ",".join(["%.10g"] * (len(AGENT_COLUMNS) - 1))
    lines.extend(template % tuple(row) for row in table.tolist())
    return "\n".join(lines) + "\n"
