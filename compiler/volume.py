"""Bernstein volumes (trivariate) as pure functions on control-point arrays.

The sheet formation (``compiler.sheet``) writes every field as a volume over
(s1, s2, t).  This module extends :mod:`compiler.bernstein` to three
variables with the same habits: every operation is the univariate operator
matrix of :mod:`compiler.bernstein` applied along one axis.

Shape convention
----------------
* A **volume** of degrees ``(m1, m2, n)`` is a numpy array of shape
  ``(m1+1, m2+1, n+1, ...)``: axes 0, 1 and 2 run along ``s1``, ``s2`` and
  ``t``, trailing axes are components.
  ``V(s1, s2, t) = sum V[i, j, k] B_i^m1(s1) B_j^m2(s2) B_k^n(t)``.
* A CasADi value is two-dimensional, so a CasADi volume is a scalar matrix
  ``((m1+1)(m2+1), n+1)``: row ``i (m2+1) + j`` holds ``V[i, j, :]`` (the
  material axes flattened in C order, :func:`flat`).  An operator along the
  material axes is then the Kronecker product of the two univariate ones,
  applied from the left; one along ``t`` is applied from the right, as in
  :func:`compiler.bernstein.transform_surface`.  The caller passes the degrees
  with a CasADi volume (its shape alone does not say ``m1`` and ``m2``).
* The domain is the unit cube; scaling to ``[0, L1] x [0, L2] x [0, T]`` is the
  caller's, as for surfaces.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from rodplan.compiler.bernstein import (
    NotDecided,
    _as_casadi_constant,
    _is_casadi,
    basis,
    derivative_matrix,
    elevation_matrix,
    halving_matrices,
    product_matrices,
    restriction_matrix,
)

Degrees = tuple[int, int, int]

__all__ = [
    "NotDecided",
    "VolumeBound",
    "derivative_volume",
    "elevate_volume",
    "evaluate_volume",
    "flat",
    "product_volume",
    "restrict_volume",
    "subdivide_volume",
    "transform_volume",
    "unflat",
    "volume_minimum",
    "volume_range",
]


def degrees_of(volume: np.ndarray) -> Degrees:
    """The degrees ``(m1, m2, n)`` of a numpy volume."""
    if volume.ndim < 3:
        raise ValueError(f"a volume has at least 3 axes, got shape {volume.shape}")
    return volume.shape[0] - 1, volume.shape[1] - 1, volume.shape[2] - 1


def _degrees(volume: Any, degrees: Degrees | None) -> Degrees:
    if degrees is not None:
        return degrees
    if _is_casadi(volume):
        raise ValueError("a CasADi volume needs its degrees")
    return degrees_of(np.asarray(volume))


def flat(volume: np.ndarray) -> np.ndarray:
    """A numpy scalar volume ``(m1+1, m2+1, n+1)`` in the CasADi layout ``((m1+1)(m2+1), n+1)``."""
    volume = np.asarray(volume)
    return volume.reshape(volume.shape[0] * volume.shape[1], volume.shape[2])


def unflat(matrix: Any, degrees: Degrees) -> np.ndarray:
    """The inverse of :func:`flat` (a numeric CasADi or numpy matrix)."""
    m1, m2, n = degrees
    return np.asarray(matrix, dtype=float).reshape(m1 + 1, m2 + 1, n + 1)


def _identity(size: int) -> np.ndarray:
    return np.eye(size)


def transform_volume(volume: Any, a1: np.ndarray | None, a2: np.ndarray | None,
                     at: np.ndarray | None, degrees: Degrees | None = None) -> Any:
    """Apply ``a1`` along s1, ``a2`` along s2 and ``at`` along t (``None``: identity).

    Every volume operation of this module is one such call.  ``degrees`` is
    required for a CasADi volume.
    """
    if _is_casadi(volume):
        if degrees is None:
            raise ValueError("a CasADi volume needs its degrees")
        m1, m2, _ = degrees
        out = volume
        if a1 is not None or a2 is not None:
            left = np.kron(_identity(m1 + 1) if a1 is None else np.asarray(a1),
                           _identity(m2 + 1) if a2 is None else np.asarray(a2))
            out = ca.mtimes(_as_casadi_constant(left), out)
        if at is not None:
            out = ca.mtimes(out, _as_casadi_constant(np.asarray(at).T))
        return out
    out = np.asarray(volume)
    for axis, operator in enumerate((a1, a2, at)):
        if operator is not None:
            out = np.moveaxis(np.tensordot(operator, out, axes=(1, axis)), 0, axis)
    return out


def evaluate_volume(volume: Any, s1: Any, s2: Any, t: Any, degrees: Degrees | None = None):
    """Values on the grid ``s1 x s2 x t``: shape ``(len(s1), len(s2), len(t), ...)`` for
    numpy, ``(len(s1) len(s2), len(t))`` for CasADi."""
    m1, m2, n = _degrees(volume, degrees)
    return transform_volume(volume, basis(m1, np.atleast_1d(s1)), basis(m2, np.atleast_1d(s2)),
                            basis(n, np.atleast_1d(t)), degrees)


def derivative_volume(volume: Any, axis: int, degrees: Degrees | None = None) -> Any:
    """Control points of the partial derivative along ``axis`` (0: s1, 1: s2, 2: t), of one
    degree less along that axis.  On a scaled box divide by that side's length."""
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0 (s1), 1 (s2) or 2 (t), got {axis}")
    found = _degrees(volume, degrees)
    operators: list[np.ndarray | None] = [None, None, None]
    operators[axis] = derivative_matrix(found[axis])
    return transform_volume(volume, *operators, degrees)


def derived_degrees(degrees: Degrees, axis: int) -> Degrees:
    """The degrees of :func:`derivative_volume` along ``axis``."""
    out = list(degrees)
    out[axis] = max(out[axis] - 1, 0)
    return out[0], out[1], out[2]


def elevate_volume(volume: Any, k1: int, k2: int, kt: int, degrees: Degrees | None = None):
    """The same volume written at degrees ``(m1 + k1, m2 + k2, n + kt)``."""
    m1, m2, n = _degrees(volume, degrees)
    return transform_volume(volume, elevation_matrix(m1, k1), elevation_matrix(m2, k2),
                            elevation_matrix(n, kt), degrees)


Box = tuple[tuple[float, float], tuple[float, float], tuple[float, float]]


def restrict_volume(volume: Any, box: Box, degrees: Degrees | None = None) -> Any:
    """Control points of the volume on ``box`` (three ``(start, stop)`` in [0, 1]),
    reparameterized to the unit cube (de Casteljau, axis by axis)."""
    found = _degrees(volume, degrees)
    operators = [restriction_matrix(found[a], float(box[a][0]), float(box[a][1]))
                 for a in range(3)]
    return transform_volume(volume, *operators, degrees)


def cells(pieces: tuple[int, int, int]) -> list[Box]:
    """The boxes of a uniform ``p1 x p2 x q`` subdivision of the unit cube, C order."""
    edges = [np.linspace(0.0, 1.0, count + 1) for count in pieces]
    return [((edges[0][a], edges[0][a + 1]), (edges[1][b], edges[1][b + 1]),
             (edges[2][c], edges[2][c + 1]))
            for a in range(pieces[0]) for b in range(pieces[1]) for c in range(pieces[2])]


def subdivide_volume(volume: Any, pieces: tuple[int, int, int],
                     degrees: Degrees | None = None) -> list[Any]:
    """The control points of every cell of :func:`cells`, in that order."""
    return [restrict_volume(volume, box, degrees) for box in cells(pieces)]


def product_volume(a: Any, b: Any, da: Degrees | None = None, db: Degrees | None = None):
    """Control points of the product of two volumes: degrees ``da + db``.

    As :func:`compiler.bernstein.pairwise_products`: copy operators along each axis form
    every pairwise product of the control points in one element-wise product, and the
    univariate combine operators, axis by axis, sum them.  Numpy: trailing component
    axes multiply element-wise (broadcast).  CasADi (``da`` and ``db`` required): two
    scalar volumes.
    """
    da, db = _degrees(a, da), _degrees(b, db)
    ops = [product_matrices(da[axis], db[axis]) for axis in range(3)]
    sizes = tuple(len(op[0]) - 1 for op in ops)
    if not (_is_casadi(a) or _is_casadi(b)):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    pairs = (transform_volume(a, *(op[0] for op in ops), da)
             * transform_volume(b, *(op[1] for op in ops), db))
    return transform_volume(pairs, *(op[2] for op in ops), sizes)  # type: ignore[arg-type]


def product_degrees(da: Degrees, db: Degrees) -> Degrees:
    """The degrees of :func:`product_volume`."""
    return da[0] + db[0], da[1] + db[1], da[2] + db[2]


# --------------------------------------------------------------------------
# Range (what certifies a sheet)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class VolumeBound:
    """A proven enclosure of a scalar volume's minimum on the unit cube.

    ``lower <= min V <= upper``; ``where`` is the (s1, s2, t) of the value
    ``upper`` (a value of V, from a cell's corner); ``cells`` counts the cells
    visited.
    """

    lower: float
    upper: float
    where: tuple[float, float, float]
    cells: int


def volume_minimum(volume: np.ndarray, tol: float = 1e-9, max_cells: int = 200_000,
                   stop_above: float | None = None, strict: bool = True) -> VolumeBound:
    """Branch and bound for the minimum of a scalar volume on the unit cube.

    The convex hull (a cell's minimum is at least its smallest control point)
    and the end-point values (its eight corner control points are values of
    V) bound every cell; the cell of the lowest lower bound is halved along the
    axis where its control points vary most, until no cell may hold a value
    below the best known one by more than ``tol``.  With ``stop_above``, it
    stops as soon as every lower bound is at least that (a proof that
    ``V >= stop_above``, all a certificate needs).  Never returns an
    unproven bound: past ``max_cells`` it raises :class:`~compiler.bernstein.NotDecided`,
    or, unless ``strict``, returns the bounds proven so far (``lower`` the least lower
    bound of the cells left, valid but wider than ``tol``).
    """
    volume = np.asarray(volume, dtype=float)
    if volume.ndim != 3:
        raise ValueError(f"volume_minimum takes a scalar volume, got shape {volume.shape}")
    if not np.all(np.isfinite(volume)):
        raise ValueError("volume_minimum needs finite control points")
    halves = [halving_matrices(d - 1) for d in volume.shape]
    best, where = np.inf, (0.0, 0.0, 0.0)
    pruned = np.inf
    counter = 0
    heap: list[tuple[float, int, np.ndarray, tuple[float, ...]]] = []

    def visit(cell: np.ndarray, box: tuple[float, ...]) -> None:
        nonlocal best, where, counter, pruned
        for i in (0, -1):
            for j in (0, -1):
                for k in (0, -1):
                    value = cell[i, j, k]
                    if value < best:
                        best = float(value)
                        where = (box[1] if i else box[0], box[3] if j else box[2],
                                 box[5] if k else box[4])
        lower = float(cell.min())
        if lower >= best - tol or (stop_above is not None and lower >= stop_above):
            pruned = min(pruned, lower)
            return
        counter += 1
        heapq.heappush(heap, (lower, counter, cell, box))

    visit(volume, (0.0, 1.0, 0.0, 1.0, 0.0, 1.0))
    visited = 1
    while heap:
        lower, _, cell, box = heapq.heappop(heap)
        if lower >= best - tol or (stop_above is not None and lower >= stop_above):
            pruned = min(pruned, lower)
            continue
        if stop_above is not None and best < stop_above:
            # a value below the threshold is found: the proof is impossible, report it
            pruned = min(pruned, lower)
            break
        if visited >= max_cells:
            if not strict:  # the cells left, this one too, hold the lower bound
                pruned = min(pruned, lower)
                break
            raise NotDecided(f"volume_minimum did not reach tol={tol:g} within {max_cells} "
                             f"cells (gap {best - lower:.3g})")
        spreads = [np.abs(np.diff(cell, axis=a)).max() if cell.shape[a] > 1 else 0.0
                   for a in range(3)]
        axis = int(np.argmax(spreads))
        lo, hi = box[2 * axis], box[2 * axis + 1]
        mid = 0.5 * (lo + hi)
        for half, (start, stop) in zip(halves[axis], ((lo, mid), (mid, hi)), strict=True):
            piece = np.moveaxis(np.tensordot(half, cell, axes=(1, axis)), 0, axis)
            child = list(box)
            child[2 * axis], child[2 * axis + 1] = start, stop
            visit(piece, tuple(child))
        visited += 2
    remaining = min((entry[0] for entry in heap), default=np.inf)
    return VolumeBound(lower=min(pruned, best, remaining), upper=best, where=where,
                       cells=visited)


def volume_range(volume: np.ndarray, tol: float = 1e-9,
                 max_cells: int = 200_000) -> tuple[VolumeBound, VolumeBound]:
    """Proven enclosures of the minimum and of the maximum (the latter as a bound on
    ``min -V``: ``-upper <= max V <= -lower``)."""
    volume = np.asarray(volume, dtype=float)
    return volume_minimum(volume, tol, max_cells), volume_minimum(-volume, tol, max_cells)
