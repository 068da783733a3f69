"""Solutions: the flat solver output mapped back to named Bernstein surfaces."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.nlp import CompiledNLP
from rodplan.solvers.backends import RawResult, SolveOptions, Status
from rodplan.solvers.findings import Finding
from rodplan.solvers.sampling import agent_positions, sample_agents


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
    diagnosis: tuple[Finding, ...] = field(default=())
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

    def agent_curves(self, agents: int, which: slice | None = None,
                     name: str = "r") -> np.ndarray:
        """Each agent's exact trajectory (of field ``name``, default the position): Bernstein
        control points in t/T, ``(N, n+1, 3)``; ``which`` a slice of the agents."""
        positions = self.agent_positions(agents)[slice(None) if which is None else which]
        weights = bz.basis(self.degree[0], positions / self.length)
        return np.einsum("ai,ijk->ajk", weights, self.fields[name])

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


ADVICE: tuple[tuple[str, str], ...] = (
    ("bounds.speed", "a longer time.horizon or a larger bounds.speed"),
    ("bounds.acceleration", "a longer time.horizon or a larger bounds.acceleration"),
    ("bounds.angular_rate", "a longer time.horizon, a larger bounds.angular_rate or a smaller "
                            "bounds.pitch"),
    ("bounds.bending", "a larger bounds.bending or a smaller bounds.pitch"),
    ("bounds.strain", "wider bounds.strain"),
    ("bounds.pitch", "a larger bounds.pitch"),
    ("obstacles", "a smaller margin, or the obstacle moved"),
    ("formations", "another target formation, fit: soft, or a higher degree"),
    ("formation.separation", "a smaller formation.separation or fewer agents (and for agents "
                             "far apart along the rod, formations that keep it from folding "
                             "back on itself)"),
)
"""What relaxes a constraint family, by the scenario key it starts with."""

HULL_ADVICE = ("its rows bound control points: more patches there (a larger "
               "discretization.split), a higher discretization.degree or discretization.elevate "
               "tighten the hull")


def advice(key: str, refinable: bool) -> str:
    """What would relax the family of ``key``; for rows on patches, the hull too."""
    relax = next((text for prefix, text in ADVICE if key.startswith(prefix)), "")
    parts = [HULL_ADVICE] if refinable else []
    if relax:
        parts.append(relax)
    return "; or ".join(parts)


def _entry(nlp: CompiledNLP, block, k: int, horizon: float, **extra: Any) -> Finding:
    s_unit, t_unit = block.points[k]
    return Finding(
        key=block.origin.key,
        constraint=block.origin.label,
        position=block.origin.position,
        s=None if np.isnan(s_unit) else float(s_unit * nlp.length),
        t=None if np.isnan(t_unit) else float(t_unit * horizon),
        advice=advice(block.origin.key, bool(block.patches[k] >= 0)),
        **extra,
    )


def diagnose(nlp: CompiledNLP, x: np.ndarray, g: np.ndarray, horizon: float,
             worst: int = 5, tolerance: float = SolveOptions.tol,
             lam_g: np.ndarray | None = None) -> tuple[Finding, ...]:
    """The most violated constraint blocks, then the tightest: key, amount, (s, t), advice.

    Rows are scaled to order one, so violations below ``tolerance`` (the
    solver's default) are left out as noise.  The violated rows of a failed
    solve are often the equalities the solver gave up (the formations), not
    the cause; the cause is where the multipliers ``lam_g`` are largest (the
    constraints that push back hardest), so up to three blocks of inequality
    rows at their bound with the largest multipliers follow (one per scenario
    key, three keys at most), as ``tight`` with their ``multiplier``.  Each
    entry says what would relax it.
    """
    violation = _violations(nlp, g)
    found = []
    for block in nlp.blocks:
        part = violation[block.start:block.stop]
        if part.size == 0 or part.max() <= tolerance:
            continue
        k = int(part.argmax())
        found.append(_entry(nlp, block, k, horizon, violation=float(part[k])))
    found.sort(key=lambda item: -item.violation)
    out = found[:worst]
    if lam_g is not None:
        tight = []
        for block in nlp.blocks:
            rows = slice(block.start, block.stop)
            inequality = nlp.lbg[rows] != nlp.ubg[rows]
            active = np.minimum(np.abs(g[rows] - nlp.lbg[rows]),
                                np.abs(g[rows] - nlp.ubg[rows])) <= 1e3 * tolerance
            weight = np.where(inequality & active, np.abs(lam_g[rows]), 0.0)
            if weight.size and weight.max() > tolerance:
                k = int(weight.argmax())
                tight.append(_entry(nlp, block, k, horizon, violation=float(violation[rows][k]),
                                    tight=True, multiplier=float(weight[k])))
        tight.sort(key=lambda item: -item.multiplier)
        keys: set[str] = set()
        for item in tight:  # the strongest block of each scenario key
            if item.key not in keys and len(keys) < 3:
                keys.add(item.key)
                out.append(item)
    return tuple(out)


def invert(nlp: CompiledNLP, raw: RawResult, build_seconds: float = 0.0,
           tol: float = SolveOptions.tol) -> Solution:
    """Map a backend's flat result back to named surfaces (the inverse of the layout).

    ``tol`` is the tolerance the solve ran with (``solver.tol``): the diagnosis
    of a failed solve leaves out violations below it.
    """
    values = nlp.layout.unpack(raw.x)
    horizon = float(values["horizon"][0]) if "horizon" in values else float(nlp.horizon)
    g = nlp.g_at(raw.x)
    status = raw.status
    diagnosis = (diagnose(nlp, raw.x, g, horizon, tolerance=tol, lam_g=raw.lam_g)
                 if status != "solved" else ())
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
