"""Constraint rows and cost terms, each tagged with the scenario key it came from."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz


@dataclass(frozen=True)
class Origin:
    """Where a block of rows comes from: a scenario key path and its source position.

    ``key`` is a key path of the scenario language (``bounds.speed``,
    ``obstacles[1]``, ``formations.final``); ``label`` says which family
    produced the rows (``speed (certified)``, ``kinematics r_s = R l``);
    ``position`` is ``FILE:LINE:COLUMN`` of the key, when the scenario came
    from a file.
    """

    key: str
    label: str
    position: str | None = None


@dataclass(frozen=True)
class Products:
    """How a block of rows is written, when it is a sum of Bernstein products.

    Rows ``vertcat_k vec(sum_c product_surface(first[k][c], second[k][c])) / divisor``:
    for each patch ``k`` in order, the column-major control points of a sum over
    components ``c`` of products of two scalar CasADi surfaces, each affine in the
    variables (the directed lower bounds: a direction field's components and the
    bounded surface's, ``compiler.terms.bounds.directed_lower_bound``); ``divisor`` a
    number or an expression of the parameters.  The rows' expression is made from this
    (:meth:`expr`), and a backend may derive them from
    :func:`~compiler.bernstein.product_terms` instead of symbolically
    (``solvers.derivatives``).
    """

    first: tuple[tuple[ca.SX, ...], ...]
    second: tuple[tuple[ca.SX, ...], ...]
    divisor: Any = 1.0

    def shapes(self) -> list[tuple[int, int]]:
        """The shape of each patch's product: its control points along s and t."""
        return [(a[0].size1() + b[0].size1() - 1, a[0].size2() + b[0].size2() - 1)
                for a, b in zip(self.first, self.second, strict=True)]

    @property
    def count(self) -> int:
        """The number of rows: the control points of every patch's product."""
        return sum(rows * cols for rows, cols in self.shapes())

    def expr(self) -> ca.SX:
        """The rows themselves."""
        return ca.vertcat(*[ca.vec(sum(bz.product_surface(a, b)
                                       for a, b in zip(first, second, strict=True)))
                            for first, second in zip(self.first, self.second, strict=True)]
                          ) / self.divisor


@dataclass(frozen=True)
class Linear:
    """How a block of rows was written, when it defines auxiliary variables linearly.

    Rows ``vec(symbol - S surface T^T)``: the auxiliary variables ``symbol`` defined as a
    linear map of a CasADi surface affine in the variables (a stage of de Casteljau
    refinement, ``compiler.hull.refine``); ``S`` and ``T`` numeric operators along s and
    t (``None``: the identity).  Their Jacobian is ``I - (T kron S) d vec(surface)/dx``
    and their Hessian zero, which a backend may use instead of deriving them
    (``solvers.derivatives``).
    """

    symbol: ca.SX
    surface: ca.SX
    s_operator: np.ndarray | None = None
    t_operator: np.ndarray | None = None

    @property
    def count(self) -> int:
        return self.symbol.numel()

    def operator(self) -> np.ndarray:
        """``T kron S``: the map of ``vec(surface)`` to ``vec(S surface T^T)``."""
        rows, cols = self.surface.shape
        s = np.eye(rows) if self.s_operator is None else np.asarray(self.s_operator)
        t = np.eye(cols) if self.t_operator is None else np.asarray(self.t_operator)
        return np.kron(t, s)


@dataclass(frozen=True)
class Rows:
    """``lower <= expr <= upper``, one row per entry, with where each row applies.

    ``points[k]`` is the (s/L, t/T) location a row constrains (the Greville
    abscissae of its control point), used to say where a violation is;
    ``patches[k]`` the index of the patch (``compiler.hull.Patches``) whose
    control points it bounds, or -1 for a row of no patch (an edge, the
    pitch), used to refine where a family is tight.
    """

    expr: ca.SX
    lower: np.ndarray
    upper: np.ndarray
    origin: Origin
    points: np.ndarray = field(repr=False)
    patches: np.ndarray = field(repr=False, default=None)
    written: Products | Linear | None = field(repr=False, default=None)
    """How the rows were written, when a backend can derive them from that
    (:class:`Products`, :class:`Linear`)."""

    def __post_init__(self) -> None:
        count = self.expr.numel()
        if self.lower.shape != (count,) or self.upper.shape != (count,):
            raise ValueError(f"{self.origin.key}: bounds do not match {count} rows")
        if self.points.shape != (count, 2):
            raise ValueError(f"{self.origin.key}: points do not match {count} rows")
        if self.patches is None:
            object.__setattr__(self, "patches", np.full(count, -1, dtype=int))
        if self.patches.shape != (count,):
            raise ValueError(f"{self.origin.key}: patches do not match {count} rows")

    @property
    def count(self) -> int:
        return self.expr.numel()


@dataclass(frozen=True)
class CostTerm:
    """One weighted term of the objective (already multiplied by its weight)."""

    expr: ca.SX
    origin: Origin


def rows(expr, lower, upper, origin: Origin, points, patches=-1,
         written: Products | Linear | None = None) -> Rows:
    """A :class:`Rows` from an expression and scalar or per-row bounds (and patches, and
    how the rows were written: :class:`Products`, :class:`Linear`)."""
    expr = ca.vec(ca.SX(expr)) if not isinstance(expr, ca.SX) else ca.vec(expr)
    count = expr.numel()
    lower = np.broadcast_to(np.asarray(lower, dtype=float), (count,)).copy()
    upper = np.broadcast_to(np.asarray(upper, dtype=float), (count,)).copy()
    points = np.asarray(points, dtype=float).reshape(count, 2)
    patches = np.broadcast_to(np.asarray(patches, dtype=int), (count,)).copy()
    return Rows(expr, lower, upper, origin, points, patches, written)


def grid_points(s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Row locations of a vectorized (column-major, as ``casadi.vec``) grid."""
    ss, tt = np.meshgrid(s, t, indexing="ij")
    return np.stack([ss.T.reshape(-1), tt.T.reshape(-1)], axis=1)
