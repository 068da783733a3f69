"""Target formations as edge control points of the surfaces.

``r(s, 0)`` is column ``j = 0`` of the control points of r and ``r(s, T)``
column ``j = n`` (end-point values).  A target that is a line, or a Bezier of
degree <= m under its own parameter, is imposed exactly; any other curve is
sampled and projected onto the degree-m basis by least squares, and the
distance between that projection and the true curve is kept to be reported.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.dsl import geometry


@dataclass(frozen=True)
class EdgeTarget:
    """One formation (initial or final) as numbers the terms can impose.

    ``position`` and ``attitude`` are ``(m+1, 3)`` control points of the edge
    (``attitude`` is ``None`` for ``attitude: free``); ``error`` is the largest
    distance between the edge they define and the true curve, at equal s.
    """

    key: str
    column: int
    position: np.ndarray
    attitude: np.ndarray | None
    fit: str
    weight: float
    at_rest: bool
    error: float


class NotRepresentable(ValueError):
    """``fit: exact`` for a curve that no degree-m polynomial in s is."""


def exact_control_points(curve: Any, parameterization: str, m: int) -> np.ndarray | None:
    """Control points of a curve that is exactly a degree-``m`` polynomial in s, else None.

    A line is linear in s under either parameterization; a Bezier is
    polynomial in s under ``uniform`` (its own parameter), and under
    ``arc_length`` only when its control points are equally spaced on a line.
    """
    if curve.kind == "line":
        start, end = np.asarray(curve.start, dtype=float), np.asarray(curve.end, dtype=float)
        return start + (end - start) * np.linspace(0.0, 1.0, m + 1)[:, None]
    if curve.kind == "bezier":
        points = np.asarray(curve.points, dtype=float)
        degree = len(points) - 1
        if degree > m:
            return None
        if parameterization == "uniform":
            return bz.elevate_curve(points, m - degree)
        steps = np.diff(points, axis=0)
        if np.allclose(steps, steps[0], atol=1e-12 * max(1.0, np.abs(points).max())):
            return bz.elevate_curve(points[[0, -1]], m - 1)
    return None


def _attitude_control_points(formation: Any, s: np.ndarray, length: float,
                             m: int) -> np.ndarray | None:
    frames = geometry.formation_frames(formation, s, length)
    if frames is None:
        return None
    euler = geometry.matrix_to_euler(frames)
    euler[:, 0] = np.unwrap(euler[:, 0])
    euler[:, 2] = np.unwrap(euler[:, 2])
    if np.allclose(euler, euler[0]):
        return np.repeat(euler[:1], m + 1, axis=0)
    return bz.project_curve(s / length, euler, m)


PROJECTION_SAMPLES = 401
"""Samples of a target curve for its least-squares projection (and its reported error)."""


def project_formation(formation: Any, length: float, degree: int,
                      samples: int = PROJECTION_SAMPLES) -> tuple[np.ndarray, np.ndarray,
                                                                   np.ndarray]:
    """Least-squares Bernstein coefficients of degree ``degree`` for a formation's curve.

    The curve is sampled at ``samples`` equally spaced s in [0, length] under
    its parameterization.  Returns ``(coefficients (degree+1, 3), s, points)``:
    what ``fit: project`` imposes on the edge, and the samples it was fitted to.
    """
    s = np.linspace(0.0, float(length), samples)
    points = geometry.formation_points(formation, s, length)
    return bz.project_curve(s / length, points, degree), s, points


def edge_target(formation: Any, key: str, column: int, length: float, m: int) -> EdgeTarget:
    """The edge control points that impose ``formation`` at degree ``m``.

    Raises
    ------
    NotRepresentable
        For ``fit: exact`` when the curve is not a degree-m polynomial in s.
    """
    projection, s, curve_points = project_formation(formation, length, m)
    exact = exact_control_points(formation.curve, formation.parameterization, m)
    if formation.fit == "exact" and exact is None:
        raise NotRepresentable(
            f"a {formation.curve.kind} under {formation.parameterization} parameterization is "
            f"not a polynomial of degree {m} in s; use fit: project"
        )
    position = exact if exact is not None else projection
    achieved = bz.evaluate_curve(position, s / length)
    error = float(np.linalg.norm(achieved - curve_points, axis=1).max())
    return EdgeTarget(
        key=key,
        column=column,
        position=position,
        attitude=_attitude_control_points(formation, s, length, m),
        fit=formation.fit,
        weight=float(formation.weight),
        at_rest=bool(formation.at_rest),
        error=error,
    )
