"""Tightening a convex hull before bounding: degree elevation, then patches.

A bounded surface is elevated by ``discretization.elevate`` and restricted
(de Casteljau) to each rectangle of a :class:`Patches` partition of the unit
square: the uniform ``p x q`` grid of ``discretization.split``, or the locally
refined partition that adaptive refinement (``split: auto``) grows.  Both are
linear maps of the control points.  With a ``lift`` (see ``compiler.lifting``)
each stage becomes a block of auxiliary variables, so the bounded rows stay
short and the refinement rows have constant Jacobians.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz

Rectangle = tuple[float, float, float, float]
"""``(s0, s1, t0, t1)``: a patch of the unit square."""


@dataclass(frozen=True)
class Patches:
    """A partition of the unit square into rectangles, in a fixed order."""

    rectangles: tuple[Rectangle, ...] = ((0.0, 1.0, 0.0, 1.0),)

    @classmethod
    def grid(cls, p: int, q: int) -> Patches:
        """The ``p x q`` uniform grid, row-major (patch ``a q + b`` on ``[a/p, (a+1)/p]`` in s)."""
        if p < 1 or q < 1:
            raise ValueError(f"a grid needs p, q >= 1, got {p} x {q}")
        return cls(tuple((a / p, (a + 1) / p, b / q, (b + 1) / q)
                         for a in range(p) for b in range(q)))

    def __len__(self) -> int:
        return len(self.rectangles)

    @property
    def is_whole(self) -> bool:
        return self.rectangles == ((0.0, 1.0, 0.0, 1.0),)

    def centers(self) -> np.ndarray:
        """``(P, 2)``: the centre of each patch."""
        return np.array([((s0 + s1) / 2, (t0 + t1) / 2) for s0, s1, t0, t1 in self.rectangles])

    def split(self, index: int, axis: int | None = None) -> Patches:
        """Patch ``index`` halved along ``axis`` (0: s, 1: t; ``None``: both), in place."""
        s0, s1, t0, t1 = self.rectangles[index]
        sm, tm = (s0 + s1) / 2, (t0 + t1) / 2
        if axis == 0:
            parts = [(s0, sm, t0, t1), (sm, s1, t0, t1)]
        elif axis == 1:
            parts = [(s0, s1, t0, tm), (s0, s1, tm, t1)]
        else:
            parts = [(s0, sm, t0, tm), (s0, sm, tm, t1), (sm, s1, t0, tm), (sm, s1, tm, t1)]
        return Patches(self.rectangles[:index] + tuple(parts) + self.rectangles[index + 1:])

    def locate(self, s: float, t: float) -> int:
        """The index of a patch that holds the point ``(s, t)`` of the unit square."""
        for index, (s0, s1, t0, t1) in enumerate(self.rectangles):
            if s0 <= s <= s1 and t0 <= t <= t1:
                return index
        raise ValueError(f"({s}, {t}) lies outside the unit square")

    def as_list(self) -> list[list[float]]:
        return [list(rectangle) for rectangle in self.rectangles]


@dataclass(frozen=True)
class Refinement:
    """``discretization.elevate``, the patches, and how to lift stages."""

    elevate: tuple[int, int] = (0, 0)
    patches: Patches = Patches()
    lift: Callable[..., Any] | None = None
    """``lift(expr, linear=None)``: auxiliary variables for a stage ``expr``, told
    ``linear = (surface, S, T)`` when ``expr`` is ``S surface T^T``
    (:meth:`compiler.lifting.Lifting.lift`)."""

    @property
    def identity(self) -> bool:
        return self.elevate == (0, 0) and self.patches.is_whole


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


@dataclass(frozen=True)
class Piece:
    """The control points of one patch of a refined surface, and where each applies.

    ``points`` is ``(count, 2)``: the (s, t) Greville abscissae of the entries
    of ``casadi.vec(block)`` (column-major), on the unit square.
    """

    block: Any
    rectangle: Rectangle
    points: np.ndarray


def _vec_points(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    ss, tt = np.meshgrid(s, t, indexing="ij")
    return np.stack([ss.T.reshape(-1), tt.T.reshape(-1)], axis=1)


def refine(surface: Any, refinement: Refinement) -> list[Piece]:
    """Every patch's control points of a scalar surface after elevation.

    Works on numpy arrays and CasADi matrices.  Lifting (when given) makes each
    patch's control points, ``S C T^T`` at once, auxiliary variables: one stage per
    patch.  (Two stages, the t-restriction of each t-interval shared by its patches
    and then each patch's s-restriction, make every defining row shorter but leave more
    variables and, with MUMPS's AMD ordering, a KKT system that factorizes slower: one
    stage, then AMD, each measured side by side against the commit before, took split
    2 x 2 from 1.38 s to 1.06 s, the gate between boxes from 2.31 s to 1.41 s and the
    tight curl from 3.12 s to 2.35 s; README, *Speed*.)  A patch that only elevates
    (the whole square) is not lifted: its rows combine at most ``k + 1`` neighbours, and
    lifting them (counted on ``obstacle_course.yaml``, elevate 1, when this was chosen;
    see the git log of these lines) made thousands of auxiliary variables for rows that
    are short anyway.
    """
    m, n = surface.shape[0] - 1, surface.shape[1] - 1
    ks, kt = refinement.elevate
    lift = refinement.lift if refinement.lift is not None else (lambda expr, linear=None: expr)
    out = []
    for rectangle in refinement.patches.rectangles:
        s0, s1, t0, t1 = rectangle
        s_matrix = _restricted(m, ks, s0, s1)
        t_matrix = _restricted(n, kt, t0, t1)
        block = bz.transform_surface(surface, s_matrix, t_matrix)
        if rectangle != (0.0, 1.0, 0.0, 1.0):
            block = lift(block, linear=(surface, s_matrix, t_matrix))
        out.append(Piece(block, rectangle, _vec_points(greville(m + ks, s0, s1),
                                                       greville(n + kt, t0, t1))))
    return out


def patch_operator(n: int, k: int, start: float, stop: float) -> np.ndarray:
    """The operator taking degree-``n`` coefficients, elevated by ``k``, to their control
    points on ``[start, stop]``: ``(n+k+1, n+1)``, the cached restriction matrix itself
    without elevation (so that its CasADi copy is made once)."""
    restriction = bz.restriction_matrix(n + k, start, stop)
    return restriction if k == 0 else restriction @ bz.elevation_matrix(n, k)


def _restricted(n: int, k: int, start: float, stop: float) -> np.ndarray | None:
    """:func:`patch_operator`, ``None`` for the identity (nothing to apply)."""
    return None if (start, stop, k) == (0.0, 1.0, 0) else patch_operator(n, k, start, stop)


def refine_components(components: list[Any], refinement: Refinement) -> list[list[Piece]]:
    """:func:`refine` of each component of a vector surface."""
    return [refine(component, refinement) for component in components]


def stacked(pieces: list[Piece]) -> tuple[Any, np.ndarray, np.ndarray]:
    """All patches' control points as one column (CasADi), their points and patch indices."""
    return (ca.vertcat(*[ca.vec(piece.block) for piece in pieces]),
            np.concatenate([piece.points for piece in pieces]),
            np.concatenate([np.full(len(piece.points), k) for k, piece in enumerate(pieces)]))
