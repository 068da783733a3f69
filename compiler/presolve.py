"""Facts the transcription fixes before any solve: the edges' own bounded control points.

With ``fit: exact`` or ``project`` an edge of r is fixed, and so is every
control point of its s-derivative that the certified strain rows bound (after
``elevate`` and ``split`` along s: t-refinement keeps the edge columns).  When
those fixed control points leave [nu_min, nu_max] no solver can succeed; this
module says so before the solve, with the split along s that would suffice, or
that none does because the projection's own strain leaves the bounds (then only
a higher degree or ``fit: soft`` helps).  Findings are warnings: the solve
still runs and reports its own status.
"""

from __future__ import annotations

import numpy as np

from compiler import bernstein as bz
from compiler.formations import EdgeTarget, edge_target
from compiler.hull import refinement_matrix
from dsl import Diagnostic
from dsl.models import Scenario

MAX_SPLIT = 32
"""The largest split along s that is tried when suggesting one."""


def _edge_strain_hull(edge: EdgeTarget, length: float, elevate: int,
                      pieces: int) -> tuple[float, float]:
    """(min, max) over the certified rows of one fixed edge, in strain units."""
    m = edge.position.shape[0] - 1
    derivative = bz.derivative_curve(edge.position) / length
    matrix, _ = refinement_matrix(m - 1, elevate, pieces)
    upper = float(np.linalg.norm(matrix @ derivative, axis=1).max())
    squared = sum(bz.product_curve(derivative[:, k], derivative[:, k]) for k in range(3))
    matrix, _ = refinement_matrix(2 * m - 2, elevate, pieces)
    lower = float(np.sqrt(max(float((matrix @ squared).min()), 0.0)))
    return lower, upper


def _own_strain(edge: EdgeTarget, length: float) -> tuple[float, float]:
    derivative = bz.derivative_curve(edge.position) / length
    strain = np.linalg.norm(bz.evaluate_curve(derivative, np.linspace(0, 1, 2001)), axis=1)
    return float(strain.min()), float(strain.max())


def _fits(bounds: tuple[float, float], nu: tuple[float, float]) -> bool:
    return bounds[0] >= nu[0] * (1 - 1e-9) and bounds[1] <= nu[1] * (1 + 1e-9)


def edge_diagnostics(scenario: Scenario) -> list[Diagnostic]:
    """Warnings for fixed edges whose bounded control points leave the strain bounds."""
    if scenario.discretization.formulation != "certified":
        return []
    m = scenario.discretization.degree[0]
    elevate, pieces = scenario.discretization.elevate[0], scenario.discretization.split[0]
    nu = tuple(scenario.bounds.strain)
    length = scenario.length
    out = []
    for name, column in (("initial", 0), ("final", -1)):
        formation = getattr(scenario.formations, name)
        if formation.fit == "soft" or m < 1:
            continue
        try:
            edge = edge_target(formation, f"formations.{name}", column, length, m)
        except ValueError:  # not representable: dsl.check reports it
            continue
        hull = _edge_strain_hull(edge, length, elevate, pieces)
        if _fits(hull, nu):
            continue
        own = _own_strain(edge, length)
        if not _fits(own, nu):
            advice = (f"its own strain spans [{own[0]:.4g}, {own[1]:.4g}], so no split helps: "
                      f"raise discretization.degree[0] or use fit: soft")
        else:
            enough = next((p for p in range(pieces + 1, MAX_SPLIT + 1)
                           if _fits(_edge_strain_hull(edge, length, elevate, p), nu)), None)
            advice = (f"discretization.split[0] = {enough} would suffice" if enough else
                      f"no split up to {MAX_SPLIT} suffices: raise the degree or elevate")
        path = ("formations", name, formation.curve_key)
        where = scenario.position(path)
        out.append(Diagnostic(
            "warning",
            f"with fit: {formation.fit} at degree {m}, the edge's certified strain control "
            f"points (elevate {elevate}, split {pieces} along s) leave bounds.strain, so the "
            f"problem is infeasible; {advice}",
            path,
            file=where.file if where else scenario.source_file,
            line=where.line if where else None,
            column=where.column if where else None,
            found=f"strain control points in [{hull[0]:.4g}, {hull[1]:.4g}]",
            expected=f"[{nu[0]:g}, {nu[1]:g}]",
        ))
    return out
