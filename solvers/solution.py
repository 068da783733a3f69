"""Solutions: the flat solver output mapped back to named Bernstein surfaces."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from compiler import bernstein as bz
from compiler.nlp import CompiledNLP
from solvers.backends import RawResult, SolveOptions, Status
from solvers.sampling import agent_positions, sample_agents


@dataclass(frozen=True)
class Solution:
    """A solved (or failed) plan: every field's control points and how it was obtained.

    ``fields[name][i, j]`` multiplies ``B_i^m(s/L) B_j^n(t/T)``.
    """

    fields: dict[str, np.ndarray]
    length: float
    horizon: float
    degree: tuple[int, int]
    status: Status
    return_status: str
    backend: str
    iterations: int
    objective: float
    build_seconds: float
    solve_seconds: float
    setup_seconds: float = 0.0
    diagnosis: tuple[dict[str, Any], ...] = field(default=())
    refinement: dict[str, Any] | None = None

    def sample(self, name: str, s: Any, t: Any) -> np.ndarray:
        """Values of a field on the grid ``s x t`` (metres and seconds): ``(len(s), len(t), 3)``."""
        s = np.atleast_1d(np.asarray(s, dtype=float)) / self.length
        t = np.atleast_1d(np.asarray(t, dtype=float)) / self.horizon
        return bz.evaluate_surface(self.fields[name], s, t)

    def derivative(self, name: str, axis: int) -> np.ndarray:
        """Control points of d/ds (axis 0, per metre) or d/dt (axis 1, per second)."""
        scale = self.length if axis == 0 else self.horizon
        return bz.derivative_surface(self.fields[name], axis) / scale

    def agent_positions(self, agents: int) -> np.ndarray:
        """The s of each agent: ``s_i = i L / (N - 1)``."""
        return agent_positions(self.length, agents)

    def agent_curves(self, agents: int) -> np.ndarray:
        """Each agent's exact trajectory: Bernstein control points in t/T, ``(N, n+1, 3)``."""
        weights = bz.basis(self.degree[0], self.agent_positions(agents) / self.length)
        return np.einsum("ai,ijk->ajk", weights, self.fields["r"])

    def agents(self, agents: int, times: Any, which: slice | None = None,
               out: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """Positions, attitudes and rates of ``agents`` agents at ``times`` (seconds).

        Returns arrays ``(n, len(times), ...)`` for the n agents of ``which``
        (all N by default): ``s``, ``position`` (world),
        ``quaternion`` ([x, y, z, w]), ``velocity`` (world, r_t) and
        ``body_rate`` (omega = J(theta) theta_t, from the attitude surface);
        see :func:`solvers.sampling.sample_agents` for ``which`` (a slice of
        the agents) and ``out`` (arrays to write into).
        """
        return sample_agents(self.fields, self.length, self.horizon, agents, times,
                             which, out)


def _violations(nlp: CompiledNLP, g: np.ndarray) -> np.ndarray:
    return np.maximum.reduce([nlp.lbg - g, g - nlp.ubg, np.zeros_like(g)])


def diagnose(nlp: CompiledNLP, x: np.ndarray, g: np.ndarray, horizon: float,
             worst: int = 5, tolerance: float = SolveOptions.tol) -> tuple[dict[str, Any], ...]:
    """The most violated constraint blocks: scenario key, amount, and (s, t) where.

    Rows are scaled to order one, so violations below ``tolerance`` (the
    solver's default) are left out as noise.
    """
    violation = _violations(nlp, g)
    found = []
    for block in nlp.blocks:
        part = violation[block.start:block.stop]
        if part.size == 0 or part.max() <= tolerance:
            continue
        k = int(part.argmax())
        s_unit, t_unit = block.points[k]
        found.append({
            "key": block.origin.key,
            "constraint": block.origin.label,
            "position": block.origin.position,
            "violation": float(part[k]),
            "s": None if np.isnan(s_unit) else float(s_unit * nlp.length),
            "t": None if np.isnan(t_unit) else float(t_unit * horizon),
        })
    found.sort(key=lambda item: -item["violation"])
    return tuple(found[:worst])


def invert(nlp: CompiledNLP, raw: RawResult, build_seconds: float = 0.0) -> Solution:
    """Map a backend's flat result back to named surfaces (the inverse of the layout)."""
    values = nlp.layout.unpack(raw.x)
    horizon = float(values["horizon"][0]) if "horizon" in values else float(nlp.horizon)
    g = nlp.g_at(raw.x)
    status = raw.status
    diagnosis = diagnose(nlp, raw.x, g, horizon) if status != "solved" else ()
    return Solution(
        fields=nlp.field_values(raw.x),
        length=nlp.length,
        horizon=horizon,
        degree=nlp.degree,
        status=status,
        return_status=raw.return_status,
        backend=raw.backend,
        iterations=raw.iterations,
        objective=raw.objective,
        build_seconds=build_seconds,
        solve_seconds=raw.solve_seconds,
        setup_seconds=raw.setup_seconds,
        diagnosis=diagnosis,
    )
