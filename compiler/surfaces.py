"""The symbolic surfaces of one NLP and the derived surfaces the terms bound.

Each vector field is a list of three CasADi ``(m+1, n+1)`` matrices (its
components' control points, see ``compiler.bernstein``).  ``horizon`` is the
symbol ``T`` when the horizon is free, else a constant.  Derivatives are on the
unit square; the terms divide by ``length`` and ``horizon`` where needed.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from rodplan.compiler import bernstein as bz

FIELDS = ("r", "theta", "l", "h", "v", "w")
"""The surface fields of the rod, in the order of the decision vector."""

POSE_FIELDS = ("r", "theta")
"""The fields that are decision variables in every formulation."""


@dataclass(frozen=True)
class Surfaces:
    """Control points of the rod's fields as CasADi matrices."""

    r: list[ca.SX]
    theta: list[ca.SX]
    l: list[ca.SX]  # noqa: E741 - the spec's name for the translational strain
    h: list[ca.SX]
    v: list[ca.SX]
    w: list[ca.SX]
    horizon: ca.SX
    length: float
    degree: tuple[int, int]

    def field(self, name: str) -> list[ca.SX]:
        return getattr(self, name)

    @staticmethod
    def d_s(components: list[ca.SX], elevated: bool = False) -> list[ca.SX]:
        """Unit-square ``d/ds`` of each component (divide by L for metres)."""
        return [bz.derivative_surface(c, 0, elevated) for c in components]

    @staticmethod
    def d_t(components: list[ca.SX], elevated: bool = False) -> list[ca.SX]:
        """Unit-square ``d/dt`` of each component (divide by T for seconds)."""
        return [bz.derivative_surface(c, 1, elevated) for c in components]
