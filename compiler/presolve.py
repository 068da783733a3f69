"""Facts the transcription fixes before any solve: the edges' own bounded control points.

With ``fit: exact`` or ``project`` an edge of r is fixed, and so is every
control point of its s-derivative that the certified upper strain rows bound
(after ``elevate`` and ``split`` along s: t-refinement keeps the edge
columns); the lower rows need at least the edge's own strain at its ends.
When those fixed values leave [nu_min, nu_max] no solver can succeed; this
module says so before the solve, with the split along s that would suffice, or
that none does because the projection's own strain leaves the bounds (then only
a higher degree or ``fit: soft`` helps).  Each finding proves the problem
infeasible, so it is an error: ``rodplan check`` and ``rodplan solve`` exit 2
instead of running a solver that cannot succeed.
"""

from __future__ import annotations

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.formations import EdgeTarget, NotRepresentable, edge_target
from rodplan.compiler.hull import refinement_matrix
from rodplan.compiler.terms.bounds import rate_gain
from rodplan.dsl import Diagnostic, geometry
from rodplan.dsl.models import Scenario

MAX_SPLIT = 32
"""The largest split along s that is tried when suggesting one."""


def _edge_strain_hull(edge: EdgeTarget, length: float, elevate: int,
                      pieces: int) -> tuple[float, float]:
    """What the certified strain rows need of one fixed edge, in strain units.

    ``(lower, upper)``: the smaller end-point strain (the lower rows' corner
    control points are ``u . r_s`` there, at most the strain) and the largest
    refined control point of ``r_s`` (the upper rows' ball).
    """
    m = edge.position.shape[0] - 1
    derivative = bz.derivative_curve(edge.position) / length
    matrix, _ = refinement_matrix(m - 1, elevate, pieces)
    upper = float(np.linalg.norm(matrix @ derivative, axis=1).max())
    lower = float(np.linalg.norm(derivative[[0, -1]], axis=1).min())
    return lower, upper


def _own_strain(edge: EdgeTarget, length: float) -> tuple[float, float]:
    derivative = bz.derivative_curve(edge.position) / length
    strain = np.linalg.norm(bz.evaluate_curve(derivative, np.linspace(0, 1, 2001)), axis=1)
    return float(strain.min()), float(strain.max())


def _fits(bounds: tuple[float, float], nu: tuple[float, float]) -> bool:
    return bounds[0] >= nu[0] * (1 - 1e-9) and bounds[1] <= nu[1] * (1 + 1e-9)


def _edges(scenario: Scenario):
    """``(name, formation, edge)`` of each formation the compiler can represent."""
    m = scenario.discretization.degree[0]
    for name, column in (("initial", 0), ("final", -1)):
        formation = getattr(scenario.formations, name)
        try:
            edge = edge_target(formation, f"formations.{name}", column, scenario.length, m)
        except (NotRepresentable, geometry.UndefinedAttitude):  # dsl.check reports these
            continue
        yield name, formation, edge


def edge_pieces(scenario: Scenario, edges=None) -> int:
    """The pieces along s the first patches have (and the fixed edges are judged by).

    ``split: [p, q]``: p.  ``split: auto``: the fewest pieces (up to
    ``MAX_SPLIT``) with which every fixed edge fits the certified strain and
    bending rows, where adaptive refinement starts; 1 where none suffices
    (the diagnostics then say why).  ``edges``: ``_edges(scenario)`` when the
    caller has it.
    """
    if not scenario.discretization.adaptive:
        return scenario.discretization.grid[0]
    return _fitting_pieces(scenario, edges) or 1


def _judged_pieces(scenario: Scenario, edges) -> int:
    """The pieces the diagnostics judge by: the split's, or for ``split: auto`` the
    fewest that fit, else the most it tries (``MAX_SPLIT``)."""
    if not scenario.discretization.adaptive:
        return scenario.discretization.grid[0]
    return _fitting_pieces(scenario, edges) or MAX_SPLIT


def _fitting_pieces(scenario: Scenario, edges=None) -> int | None:
    """The fewest pieces along s (up to ``MAX_SPLIT``) with which every fixed edge fits."""
    discretization = scenario.discretization
    if discretization.formulation != "certified" or discretization.degree[0] < 1:
        return 1
    edges = list(_edges(scenario)) if edges is None else edges
    positions = [edge for _, formation, edge in edges if formation.fit != "soft"]
    attitudes = [edge for _, _, edge in edges if edge.attitude is not None]
    nu = tuple(scenario.bounds.strain)
    radius = scenario.bounds.bending / rate_gain(scenario.bounds.pitch)
    elevate = discretization.elevate[0]
    for pieces in range(1, MAX_SPLIT + 1):
        if all(_fits(_edge_strain_hull(edge, scenario.length, elevate, pieces), nu)
               for edge in positions) and all(
                _attitude_hull(edge, scenario.length, elevate, pieces) <= radius * (1 + 1e-9)
                for edge in attitudes):
            return pieces
    return None


def _attitude_hull(edge: EdgeTarget, length: float, elevate: int, pieces: int) -> float:
    """The largest norm of the fixed attitude edge's refined theta_s control points."""
    m = edge.attitude.shape[0] - 1
    derivative = bz.derivative_curve(edge.attitude) / length
    matrix, _ = refinement_matrix(m - 1, elevate, pieces)
    return float(np.linalg.norm(matrix @ derivative, axis=1).max())


def _error(scenario: Scenario, path: tuple, message: str, found: str,
           expected: str) -> Diagnostic:
    where = scenario.position(path)
    return Diagnostic("error", message, path,
                      file=where.file if where else scenario.source_file,
                      line=where.line if where else None,
                      column=where.column if where else None, found=found, expected=expected)


def attitude_diagnostics(scenario: Scenario, edges=None) -> list[Diagnostic]:
    """Errors for fixed attitude edges whose theta_s control points break the bending rows.

    The certified bending rows keep every refined control point of theta_s in
    the ball of radius ``mu_max / sqrt(1 + sin(pitch_max))``; an attitude edge
    (``tangent`` or ``euler``) fixes those on its edge.
    """
    if scenario.discretization.formulation != "certified":
        return []
    m = scenario.discretization.degree[0]
    edges = list(_edges(scenario)) if edges is None else edges
    elevate, pieces = scenario.discretization.elevate[0], _judged_pieces(scenario, edges)
    gain = rate_gain(scenario.bounds.pitch)
    radius = scenario.bounds.bending / gain
    out = []
    for name, _, edge in edges:
        if edge.attitude is None or m < 1:
            continue
        largest = _attitude_hull(edge, scenario.length, elevate, pieces)
        if largest <= radius * (1 + 1e-9):
            continue
        if largest <= scenario.bounds.bending:
            advice = (f"the rows allow {radius:.4g} = bending / sqrt(1 + sin(bounds.pitch)) = "
                      f"{scenario.bounds.bending:g} / {gain:.4g}; a smaller bounds.pitch or a "
                      f"larger bounds.bending makes room")
        else:
            advice = "raise bounds.bending, split along s, or leave the attitude free"
        out.append(_error(
            scenario, ("formations", name, "attitude"),
            f"the {name} attitude fixes theta_s control points beyond what the certified bending "
            f"rows allow, so the problem is infeasible; {advice}",
            found=f"norm(theta_s) up to {largest:.4g} rad/m",
            expected=f"<= {radius:.4g} rad/m",
        ))
    return out


def edge_diagnostics(scenario: Scenario) -> list[Diagnostic]:
    """Errors for fixed edges whose bounded control points leave the bounds.

    The strain of position edges (here) and the bending of attitude edges
    (:func:`attitude_diagnostics`).
    """
    if scenario.discretization.formulation != "certified":
        return []
    m = scenario.discretization.degree[0]
    edges = list(_edges(scenario))
    elevate, pieces = scenario.discretization.elevate[0], _judged_pieces(scenario, edges)
    nu = tuple(scenario.bounds.strain)
    length = scenario.length
    out = []
    for name, formation, edge in edges:
        if formation.fit == "soft" or m < 1:
            continue
        hull = _edge_strain_hull(edge, length, elevate, pieces)
        if _fits(hull, nu):
            continue
        own = _own_strain(edge, length)
        if not _fits(own, nu):
            advice = (f"its own strain spans [{own[0]:.4g}, {own[1]:.4g}], so no split helps: "
                      f"raise discretization.degree[0] or use fit: soft")
        else:
            # split: auto already starts from the fewest pieces that fit, if any do
            tried = MAX_SPLIT + 1 if scenario.discretization.adaptive else pieces + 1
            enough = next((p for p in range(tried, MAX_SPLIT + 1)
                           if _fits(_edge_strain_hull(edge, length, elevate, p), nu)), None)
            advice = (f"discretization.split[0] = {enough} would suffice" if enough else
                      f"no split up to {MAX_SPLIT} suffices: raise the degree or elevate")
        out.append(_error(
            scenario, ("formations", name, formation.curve_key),
            f"with fit: {formation.fit} at degree {m}, the edge's certified strain control "
            f"points (elevate {elevate}, split {pieces} along s"
            f"{', the most split: auto tries' if scenario.discretization.adaptive else ''}) "
            f"leave bounds.strain, so the "
            f"problem is infeasible; {advice}",
            found=f"end-point strain {hull[0]:.4g}, strain control points up to {hull[1]:.4g}",
            expected=f"[{nu[0]:g}, {nu[1]:g}]",
        ))
    return out + attitude_diagnostics(scenario, edges)
