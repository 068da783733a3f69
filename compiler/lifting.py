"""Auxiliary variables that keep the constraint Jacobian sparse.

Elevated and split control points are dense linear combinations of the
original ones: bounded directly, every row would touch every control point and
the KKT system would fill in.  Instead each stage of the refinement (and each
product surface) becomes a block of auxiliary variables ``z`` with linear (or
product) defining rows ``z - expr = 0``, so rows stay short and the rows of
elevation and splitting have constant Jacobians.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rodplan.compiler.rows import Linear, Origin, Rows, rows


@dataclass
class Lifting:
    """Collects the auxiliary variables of one compilation (a builder, local to it)."""

    symbols: list[ca.SX] = field(default_factory=list)
    definitions: list[ca.SX] = field(default_factory=list)
    origins: list[Origin] = field(default_factory=list)
    linear: list[tuple | None] = field(default_factory=list)

    def lift(self, expr: ca.SX, origin: Origin, linear: tuple | None = None) -> ca.SX:
        """New variables of the shape of ``expr``, defined equal to it.

        ``linear`` ``(surface, S, T)`` when ``expr`` is ``S surface T^T`` (numeric
        operators, either ``None``; the rows then say so: :class:`~compiler.rows.Linear`).
        """
        expr = ca.SX(expr)
        symbol = ca.SX.sym(f"aux{len(self.symbols)}", expr.size1(), expr.size2())
        self.symbols.append(symbol)
        self.definitions.append(expr)
        self.origins.append(origin)
        self.linear.append(linear)
        return symbol

    @property
    def size(self) -> int:
        return sum(symbol.numel() for symbol in self.symbols)

    def vector(self) -> ca.SX:
        return ca.vertcat(*[ca.vec(s) for s in self.symbols]) if self.symbols else ca.SX(0, 1)

    def rows(self) -> list[Rows]:
        """The defining rows ``z - expr = 0``, one block per lifted expression."""
        out = []
        for symbol, expr, origin, linear in zip(self.symbols, self.definitions, self.origins,
                                                self.linear, strict=True):
            count = symbol.numel()
            written = None if linear is None else Linear(symbol, *linear)
            out.append(rows(ca.vec(symbol - expr), 0.0, 0.0, origin, np.full((count, 2), np.nan),
                            written=written))
        return out

    def definitions_function(self, x: ca.SX, p: ca.SX) -> ca.Function:
        """``(x, z, p) -> `` the auxiliaries' definitions (what ``z`` must equal)."""
        return ca.Function("lifted", [x, self.vector(), p],
                           [ca.vertcat(*[ca.vec(d) for d in self.definitions])])

    def initial_values(self, x: ca.SX, x0: np.ndarray, p: ca.SX, p0: np.ndarray) -> np.ndarray:
        """Values of the auxiliary variables consistent with ``x0`` (parameters ``p0``)."""
        if not self.symbols:
            return np.zeros(0)
        return consistent_values(self.definitions_function(x, p), x0, np.zeros(self.size), p0,
                                 len(self.symbols))


def consistent_values(definitions: ca.Function, x0: np.ndarray, z0: np.ndarray,
                      p0: np.ndarray, depth: int) -> np.ndarray:
    """Auxiliary values ``z`` equal to their definitions at ``x0`` (``definitions`` from
    :meth:`Lifting.definitions_function`): definitions may use earlier auxiliaries, so a
    fix-point in definition order, at most ``depth`` rounds."""
    values = np.asarray(z0, dtype=float)
    for _ in range(max(depth, 1)):
        updated = np.array(definitions(x0, values, p0)).reshape(-1)
        if np.allclose(updated, values, rtol=0, atol=0):
            break
        values = updated
    return values
