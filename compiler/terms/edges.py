"""Initial and final formations on the edges t = 0 and t = T (end-point values).

``at_rest`` sets the edge control points of v and omega to zero (or, where
they are not variables, those of ``D_t r`` and ``D_t theta``).  The first
(or last) column of the square t-derivative is exactly the derivative's edge,
so with the collocated kinematics (R and J invertible) this makes
``r_t(s, edge) = 0`` and ``theta_t(s, edge) = 0`` for every s, not just at
control points.  (Imposing those derivative edges directly, a linear row, is
equivalent but cost Case 1 at (8, 8) more IPOPT iterations, measured when this
was chosen; see the git log of these lines.)
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rodplan.compiler.formations import EdgeTarget
from rodplan.compiler.hull import greville
from rodplan.compiler.layout import Layout
from rodplan.compiler.rows import Origin, Rows, rows
from rodplan.compiler.surfaces import Surfaces


def _edge(components: list[ca.SX], column: int) -> ca.SX:
    """The edge control points ``(m+1) x 3`` flattened column-major (component-wise)."""
    return ca.vertcat(*[c[:, column] for c in components])


def _points(surfaces: Surfaces, column: int) -> np.ndarray:
    m = surfaces.degree[0]
    t = 0.0 if column == 0 else 1.0
    along = greville(m)
    return np.tile(np.stack([along, np.full_like(along, t)], axis=1), (3, 1))


@dataclass(frozen=True)
class Pin:
    """Decision variables a formation fixes: ``x[indices] = values`` as variable bounds.

    An edge held exactly (``fit: exact`` or ``project``), a fixed attitude, and
    ``at_rest`` next to a fixed edge (``D_t r = 0`` on the edge column is
    ``r[:, 1] = r[:, 0]``) fix control points outright.  As bounds ``lbx = ubx``
    IPOPT takes them out of the problem (``fixed_variable_treatment``), where
    equality rows would keep them in the KKT system and IPOPT was slower
    (measured on Case 1 when this was chosen; see the git log of these lines,
    and the README, *What made it fast*).
    """

    key: str
    label: str
    position: str | None
    indices: np.ndarray
    values: np.ndarray


def _column_indices(layout: Layout, name: str, column: int) -> np.ndarray:
    """Layout indices of a surface block's column ``column`` (C order: i, then k)."""
    block = layout.block(name)
    index = np.arange(block.size).reshape(block.shape) + block.start
    return index[:, column % block.shape[1], :].reshape(-1)


def edge_pins(target: EdgeTarget, layout: Layout, position: str | None,
              on_pose: bool) -> list[Pin]:
    """What a formation fixes outright (see :class:`Pin`); the rest stays rows."""
    column = target.column
    inner = 1 if column == 0 else -2
    out = []

    def pin(label: str, name: str, at: int, values: np.ndarray) -> None:
        out.append(Pin(target.key, f"{target.key} {label}", position,
                       _column_indices(layout, name, at), np.asarray(values, float).reshape(-1)))

    if target.fit != "soft":
        pin(f"position ({target.fit})", "r", column, target.position)
    if target.attitude is not None:
        pin("attitude", "theta", column, target.attitude)
    if target.at_rest:
        if not on_pose:
            zeros = np.zeros_like(target.position)
            pin("at rest", "v", column, zeros)
            pin("at rest", "w", column, zeros)
        else:
            if target.fit != "soft":
                pin("at rest", "r", inner, target.position)
            if target.attitude is not None:
                pin("at rest", "theta", inner, target.attitude)
    return out


def edge_conditions(surfaces: Surfaces, target: EdgeTarget, position: str | None,
                    parameter=None, on_pose: bool = False, pinned: bool = False) -> list[Rows]:
    """Equality rows of one formation: position (unless soft), attitude, rest.

    ``on_pose`` (the certified formulation, where v and omega are not
    variables) puts ``at_rest`` on the edge columns of ``D_t r`` and
    ``D_t theta`` themselves: linear rows, ``r_t = theta_t = 0`` along the edge.
    ``parameter`` (``Context.parameter``) makes the target's control points
    parameters; without it they are constants.  ``pinned``: only the rows
    that :func:`edge_pins` does not fix (at rest beside a soft or free edge).
    """
    def value(label: str, array: np.ndarray):
        flat = array.T.reshape(-1)
        return parameter(f"{target.key} {label}", flat) if parameter else ca.DM(flat)

    column = target.column
    points = _points(surfaces, column)
    out = []
    if pinned:
        if target.at_rest and on_pose:
            parts = [(_edge(Surfaces.d_t(field), column), "at rest")
                     for field, free in ((surfaces.r, target.fit == "soft"),
                                         (surfaces.theta, target.attitude is None)) if free]
            out.extend(rows(expr, 0.0, 0.0, Origin(target.key, f"{target.key} {label}", position),
                            points) for expr, label in parts)
        return out
    if target.fit != "soft":
        out.append(rows(_edge(surfaces.r, column) - value("position", target.position), 0.0, 0.0,
                        Origin(target.key, f"{target.key} position ({target.fit})", position),
                        points))
    if target.attitude is not None:
        out.append(rows(_edge(surfaces.theta, column) - value("attitude", target.attitude),
                        0.0, 0.0, Origin(target.key, f"{target.key} attitude", position), points))
    if target.at_rest:
        if on_pose:
            rest = ca.vertcat(_edge(Surfaces.d_t(surfaces.r), column),
                              _edge(Surfaces.d_t(surfaces.theta), column))
        else:
            rest = ca.vertcat(_edge(surfaces.v, column), _edge(surfaces.w, column))
        out.append(rows(rest, 0.0, 0.0, Origin(target.key, f"{target.key} at rest", position),
                        np.tile(points, (2, 1))))
    return out
