"""A dense check of a sheet's plan, by direct evaluation only (no certificate code)."""

from __future__ import annotations

import numpy as np

from rodplan.dsl import geometry
from rodplan.solvers.sheet_solution import SheetSolution


def dense_values(solution: SheetSolution, scenario, count: int = 21) -> dict[str, float]:
    """The largest (or, for ``*_min`` and clearances, smallest) value of every bounded
    quantity over a ``count^3`` grid of (s1, s2, t)."""
    s1 = np.linspace(0.0, solution.size[0], count)
    s2 = np.linspace(0.0, solution.size[1], count)
    t = np.linspace(0.0, solution.horizon, count)
    out: dict[str, float] = {}
    speed = np.linalg.norm(solution.sample(s1, s2, t, (0, 0, 1)), axis=-1)
    out["speed"] = float(speed.max())
    firsts = []
    for axis in (0, 1):
        order = [0, 0, 0]
        order[axis] = 1
        first = solution.sample(s1, s2, t, tuple(order))
        order[axis] = 2
        second = solution.sample(s1, s2, t, tuple(order))
        stretch = np.linalg.norm(first, axis=-1)
        curvature = np.linalg.norm(np.cross(first, second), axis=-1) / stretch**3
        out[f"stretch_max_{axis}"] = float(stretch.max())
        out[f"stretch_min_{axis}"] = float(stretch.min())
        out[f"bending_{axis}"] = float(curvature.max())
        firsts.append(first)
    out["shear"] = float(np.abs(np.sum(firsts[0] * firsts[1], axis=-1)).max())
    out["pitch"] = float(np.abs(solution.sample(s1, s2, t, name="theta")[..., 1]).max())
    out["angular_rate"] = float(np.linalg.norm(body_rates(solution, s1, s2, t), axis=-1).max())
    points = solution.sample(s1, s2, t)
    times = np.broadcast_to(t, points.shape[:3])
    for index, obstacle in enumerate(scenario.obstacles):
        seen = geometry.relative_points(obstacle.shape, points.reshape(-1, 3), times.reshape(-1))
        out[f"clearance_{index}"] = float(geometry.obstacle_distance(obstacle.shape, seen).min())
    return out


def body_rates(solution: SheetSolution, s1, s2, t, step: float = 1e-6) -> np.ndarray:
    """The attitude's body rate by finite differences of the rotation matrices themselves:
    ``R^T dR/dt`` is the skew matrix of omega.  ``(len s1, len s2, len t, 3)``."""
    before = np.clip(t - step, 0.0, solution.horizon)
    after = np.clip(t + step, 0.0, solution.horizon)

    def rotations(times):
        return geometry.euler_to_matrix(solution.sample(s1, s2, times, name="theta"))

    now, ahead, behind = rotations(t), rotations(after), rotations(before)
    skew = np.einsum("...ji,...jk->...ik", now, ahead - behind) / (after - before)[
        None, None, :, None, None]
    return np.stack([skew[..., 2, 1], skew[..., 0, 2], skew[..., 1, 0]], axis=-1)
