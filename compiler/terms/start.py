"""A plan that starts from a given state (replanning): position, velocity and attitude of
the rod at t = 0 given as control points along s.

The position is the initial formation (a Bezier curve of degree m with the state's
control points, ``parameterization: uniform``, ``fit: exact``: pinned like any
formation).  The velocity and the attitude are rows on parameters, so that a new
state changes numbers only and the solver built for the first replan serves the
next ones (``solvers.backends.SolverCache``):

* velocity: ``D_t r(s, 0) = (n / T) (r[:, 1] - r[:, 0])`` equals the state's
  velocity control points, written ``r[:, 1] - r[:, 0] - (T / n) v = 0`` (T the
  horizon, a variable when free);
* attitude: ``theta[:, 0]`` equals the state's Euler control points.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rodplan.compiler.rows import Origin, Rows, rows
from rodplan.compiler.surfaces import Surfaces

KEY = "formations.initial"
"""The scenario key of the start rows (the state replaces the initial formation)."""


@dataclass(frozen=True)
class Start:
    """The state a plan starts from: ``(m+1, 3)`` control points along s each."""

    position: np.ndarray
    velocity: np.ndarray
    theta: np.ndarray

    def __post_init__(self) -> None:
        shapes = {self.position.shape, self.velocity.shape, self.theta.shape}
        if len(shapes) != 1 or self.position.ndim != 2 or self.position.shape[1] != 3:
            raise ValueError(f"a start needs three (m+1, 3) arrays, got {sorted(shapes)}")
        for name in ("position", "velocity", "theta"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"a start's {name} holds a number that is not finite")


def start_rows(surfaces: Surfaces, velocity, theta, position: str | None) -> list[Rows]:
    """The velocity and attitude rows of a :class:`Start` (``velocity`` and ``theta``:
    ``(m+1, 3)`` parameters or numbers)."""
    m1, n1 = surfaces.r[0].shape
    n = n1 - 1
    s = np.linspace(0.0, 1.0, m1)
    points = np.stack([np.tile(s, 3), np.zeros(3 * m1)], axis=1)
    step = surfaces.horizon / n
    moved = ca.vertcat(*[surfaces.r[c][:, 1] - surfaces.r[c][:, 0] - step * velocity[:, c]
                         for c in range(3)])
    turned = ca.vertcat(*[surfaces.theta[c][:, 0] - theta[:, c] for c in range(3)])
    return [
        rows(moved, 0.0, 0.0, Origin(KEY, "start velocity (replanning)", position), points),
        rows(turned, 0.0, 0.0, Origin(KEY, "start attitude (replanning)", position), points),
    ]
