"""Shared helpers of the benchmarks: repeated timing, machine facts, results files.

Benchmarks are scripts, never tests: run them with ``python bench/NAME.py``.
Nothing in the product imports this folder.
"""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from rodplan.solvers.sampling import SAMPLE_WIDTHS

RESULTS = Path(__file__).resolve().parent / "results"

INSTALL = 'pip install ".[bench]"'
"""What installs the benchmarks' own packages (the ``bench`` extra), from the clone."""


def require(*packages: str) -> None:
    """Stop with one line naming the install command when a package of the ``bench`` extra
    is missing (instead of a traceback from deep inside a benchmark)."""
    missing = [name for name in packages if importlib.util.find_spec(name) is None]
    if missing:
        script = Path(sys.argv[0]).name or "this benchmark"
        raise SystemExit(f"{script} needs {', '.join(missing)}, of the bench extra: {INSTALL}")


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo, or the platform's processor string."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict[str, Any]:
    """Cores, CPU model, Python and the versions of the packages that matter."""
    versions = {}
    for package in ("rodplan", "casadi", "numpy", "pydantic", "rerun-sdk"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return {
        "cores": os.cpu_count(),
        "cpu": cpu_model(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "versions": versions,
    }


def timed(function: Callable[[], Any], repeat: int = 5, warmup: int = 1) -> dict[str, float]:
    """Median, min and max wall-clock seconds of ``repeat`` calls (after ``warmup``)."""
    for _ in range(warmup):
        function()
    seconds = []
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        seconds.append(time.perf_counter() - start)
    return {
        "median": statistics.median(seconds),
        "min": min(seconds),
        "max": max(seconds),
        "repeat": repeat,
    }


def write_results(name: str, payload: dict[str, Any]) -> Path:
    """Write ``bench/results/NAME.json`` atomically and return its path."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    path = RESULTS / f"{name}.json"
    temporary = path.with_suffix(".json.tmp")
    temporary.write_text(json.dumps({"machine": machine(), **payload}, indent=2) + "\n")
    os.replace(temporary, path)
    return path


STREAM_SAMPLES = 1_000_000
"""Agent-samples per batch when streaming a formation (about 100 MB of buffers)."""


def stream_agents(solution: Any, agents: int, times: Any,
                  batch_samples: int = STREAM_SAMPLES) -> int:
    """All ``agents`` at ``times``, in batches of agents written into one set of buffers.

    What a tool writing a large formation to disk would do: each batch is
    ``Solution.agents(..., which=, out=)`` into the same arrays, so memory
    stays bounded and is allocated once. Returns the agent-samples made.
    """
    count = len(times)
    batch = max(1, min(agents, batch_samples // max(count, 1)))
    buffers = {name: np.empty((batch, count, width))
               for name, width in SAMPLE_WIDTHS.items()}
    for start in range(0, agents, batch):
        size = min(batch, agents - start)
        solution.agents(agents, times, which=slice(start, start + size),
                        out={name: buffer[:size] for name, buffer in buffers.items()})
    return agents * count


def stream_positions(solution: Any, agents: int, times: Any,
                     batch_samples: int = STREAM_SAMPLES) -> int:
    """Positions alone, ``Solution.sample("r", s, times)`` on the same batches of agents."""
    s = solution.agent_positions(agents)
    batch = max(1, min(agents, batch_samples // max(len(times), 1)))
    for start in range(0, agents, batch):
        solution.sample("r", s[start:start + batch], times)
    return agents * len(times)
