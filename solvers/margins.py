"""How the motion itself meets each bound, sampled densely on the (s, t) grid.

This is a check, not a certificate: it evaluates the motion derived from r and
theta (not the auxiliary fields) on a grid and reports, per scenario key, the
extreme value, the bound, the relative margin and where it is smallest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler import rotations
from rodplan.dsl import geometry
from rodplan.solvers.solution import Solution


@dataclass(frozen=True)
class Margin:
    """One bound: ``value`` against ``bound`` (``kind`` 'max' or 'min'), and where.

    ``margin`` is relative: ``(bound - value) / bound`` for an upper bound,
    ``(value - bound) / bound`` for a lower one (for obstacles, the clearance
    minus the obstacle's margin, in metres).  Negative means violated.
    """

    key: str
    kind: str
    value: float
    bound: float
    margin: float
    s: float
    t: float


def body_rate_norm(theta: np.ndarray, derivative: np.ndarray) -> np.ndarray:
    """``norm(J(theta) d)`` at sample points: the body rate (or bending) of a derivative d."""
    rate = rotations.rate_entries(theta[..., 0], theta[..., 1])
    return np.linalg.norm(np.stack(rotations.apply(rate, [derivative[..., k] for k in range(3)]),
                                   axis=-1), axis=-1)


def motion_norms(solution: Solution, s_unit: np.ndarray,
                 t_unit: np.ndarray) -> dict[str, np.ndarray]:
    """The bounded quantities of the motion on the grid ``s_unit x t_unit`` (in [0, 1]).

    Each ``(len(s_unit), len(t_unit))``: ``speed`` norm(r_t), ``strain``
    norm(r_s), ``bending`` norm(J(theta) theta_s), ``angular_rate``
    norm(J(theta) theta_t), ``pitch`` abs(pitch) and ``acceleration`` norm(r_tt):
    one entry per bound of ``bounds`` (:data:`BOUND_QUANTITIES`).
    """
    def derivative(name: str, axis: int) -> np.ndarray:
        return bz.evaluate_surface(solution.derivative(name, axis), s_unit, t_unit)

    theta = bz.evaluate_surface(solution.fields["theta"], s_unit, t_unit)
    second = bz.derivative_surface(bz.derivative_surface(solution.fields["r"], 1), 1)
    return {
        "speed": np.linalg.norm(derivative("r", 1), axis=-1),
        "strain": np.linalg.norm(derivative("r", 0), axis=-1),
        "bending": body_rate_norm(theta, derivative("theta", 0)),
        "angular_rate": body_rate_norm(theta, derivative("theta", 1)),
        "pitch": np.abs(theta[..., 1]),
        "acceleration": np.linalg.norm(bz.evaluate_surface(second, s_unit, t_unit), axis=-1)
        / solution.horizon**2,
    }


BOUND_QUANTITIES = ("speed", "strain", "bending", "angular_rate", "pitch", "acceleration")
"""The key of :func:`motion_norms` for each field of ``bounds`` (the same names)."""


def motion_margins(solution: Solution, scenario, samples: int = 201) -> list[Margin]:
    """Every bound and obstacle of ``scenario`` checked on a ``samples x samples`` grid."""
    unit = np.linspace(0.0, 1.0, samples)
    s, t = unit * solution.length, unit * solution.horizon
    r = bz.evaluate_surface(solution.fields["r"], unit, unit)
    norms = motion_norms(solution, unit, unit)

    def upper(key: str, values: np.ndarray, bound: float) -> Margin:
        i, j = np.unravel_index(np.argmax(values), values.shape)
        value = float(values[i, j])
        return Margin(key, "max", value, bound, (bound - value) / bound, s[i], t[j])

    def lower(key: str, values: np.ndarray, bound: float, relative: bool = True) -> Margin:
        i, j = np.unravel_index(np.argmin(values), values.shape)
        value = float(values[i, j])
        margin = (value - bound) / bound if relative and bound else value - bound
        return Margin(key, "min", value, bound, margin, s[i], t[j])

    bounds = scenario.bounds
    out = [
        upper("bounds.speed", norms["speed"], bounds.speed),
        upper("bounds.strain", norms["strain"], bounds.strain[1]),
        lower("bounds.strain", norms["strain"], bounds.strain[0]),
        upper("bounds.bending", norms["bending"], bounds.bending),
        upper("bounds.angular_rate", norms["angular_rate"], bounds.angular_rate),
        upper("bounds.pitch", norms["pitch"], bounds.pitch),
    ]
    if bounds.acceleration is not None:
        out.append(upper("bounds.acceleration", norms["acceleration"], bounds.acceleration))
    for index, obstacle in enumerate(scenario.obstacles):
        seen = geometry.relative_points(obstacle.shape, r, t[None, :])  # it may move
        clearance = geometry.obstacle_distance(obstacle.shape,
                                               seen.reshape(-1, 3)).reshape(r.shape[:2])
        out.append(lower(f"obstacles[{index}]", clearance, scenario.obstacle_margin(obstacle),
                         relative=False))
    return out
