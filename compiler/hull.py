"""Tightening a convex hull before bounding: degree elevation, then de Casteljau splits.

Both are linear maps of the control points.  With a ``lift`` (see
``compiler.lifting``) each stage becomes a block of auxiliary variables, so
the bounded rows stay short and the refinement rows have constant Jacobians.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from compiler import bernstein as bz


@dataclass(frozen=True)
class Refinement:
    """``discretization.elevate`` and ``discretization.split``, and how to lift stages."""

    elevate: tuple[int, int] = (0, 0)
    split: tuple[int, int] = (1, 1)
    lift: Callable[[Any], Any] | None = None

    @property
    def identity(self) -> bool:
        return self.elevate == (0, 0) and self.split == (1, 1)


def greville(n: int, start: float = 0.0, stop: float = 1.0) -> np.ndarray:
    """Greville abscissae ``i/n`` of a degree-``n`` piece on [start, stop]."""
    if n == 0:
        return np.array([0.5 * (start + stop)])
    return start + (stop - start) * np.arange(n + 1) / n


def refinement_matrix(n: int, elevate: int, pieces: int) -> tuple[np.ndarray, np.ndarray]:
    """The matrix taking degree-``n`` coefficients to the refined control points.

    Elevation by ``elevate`` then ``pieces`` equal splits: shape
    ``(pieces (n + elevate + 1), n+1)``, and the abscissa of each output row.
    """
    raised = n + elevate
    matrix = bz.subdivision_matrix(raised, pieces) @ bz.elevation_matrix(n, elevate)
    where = np.concatenate([greville(raised, k / pieces, (k + 1) / pieces)
                            for k in range(pieces)])
    return matrix, where


def refine(surface: Any, refinement: Refinement):
    """All control points of a scalar surface after elevation and splitting.

    Returns ``(points, s, t)``: a matrix of every refined control point (patches
    as blocks) and the (s, t) abscissae of its rows and columns on the unit
    square.  Works on numpy arrays and CasADi matrices.
    """
    m, n = surface.shape[0] - 1, surface.shape[1] - 1
    s_matrix, s = refinement_matrix(m, refinement.elevate[0], refinement.split[0])
    t_matrix, t = refinement_matrix(n, refinement.elevate[1], refinement.split[1])
    lift = refinement.lift
    out = surface
    if (refinement.elevate[1], refinement.split[1]) != (0, 1):
        out = bz.transform_surface(out, None, t_matrix)
        out = lift(out) if lift is not None else out
    if (refinement.elevate[0], refinement.split[0]) != (0, 1):
        out = bz.transform_surface(out, s_matrix, None)
        out = lift(out) if lift is not None else out
    return out, s, t
