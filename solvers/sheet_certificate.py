"""The certificate of a sheet's plan: every bound proven on the continuum (s1, s2, t).

Each bound is proven on the solved volume's own polynomials, not on the NLP's
rows (which are stricter):

* speed, stretch and shear: the extremes of the polynomial volumes ``|r_t|^2``,
  ``|r_si|^2`` and ``r_s1 . r_s2`` by branch and bound
  (:func:`compiler.volume.volume_minimum`);
* bending: the curvature is at most ``|r_ss| / |r_s|^2``, evaluated on cells, halved
  where it does not yet prove the bound, from the control-point hulls of the product
  volumes ``|r_s|^2`` and ``|r_ss|^2`` restricted to the cell;
* pitch and angular rate: the extremes of theta's pitch and of ``|theta_t|^2`` by branch
  and bound, and ``|omega| <= sqrt(1 + sin |pitch|) |theta_t|`` with the proven pitch;
* a sphere or ellipsoid: the minimum of ``||M (r - v t - c)||^2 - 1`` (exact);
  a box or polytope: GJK between each cell's control-point hull and the shape, which
  must prove a clearance of at least the margin, or :data:`CLEAR` at margin 0;
  a halfspace: the minimum of the linear height;
* the edges: the plan's first and last control points of r and theta are the formations'
  fits and attitudes, held still at an edge at rest.

Every search has a budget (cells), past which the bounds proven so far are used: they
are valid, only wider, so a plan near a bound may fail, and no file makes it hang.

A plan is certified when every finding holds within ``tol`` (relative, like the
rods' certificate).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from rodplan.compiler import volume as vol
from rodplan.compiler.terms.obstacles import ellipsoid_scale, seen_from
from rodplan.dsl import geometry
from rodplan.dsl.sheet import SheetScenario
from rodplan.solvers import gjk

TOLERANCE = 1e-4
"""Relative slack of every finding (the NLP is solved to 1e-6; rows are stricter)."""

MAX_DEPTH = 6
"""Halvings of a cell before a bound on cells stops refining it."""

MAX_CELLS = 4096
"""Cells a bound on cells evaluates at most (its worst cells refined first)."""

RANGE_TOLERANCE = 1e-7
"""The width of a polynomial's proven extreme, relative to the bound it is judged by."""

RANGE_CELLS = 20_000
"""Cells a polynomial's extreme may take; past them its proven (wider) bounds are used."""

TOTAL_CELLS = 50_000
"""Cells one certificate may take in all (:class:`Budget`): a GJK query costs about
0.2 ms per cell, so about 10 s at most."""

EDGE_TOLERANCE = 1e-9
"""How far (m) the plan's edge control points may be from the formations' fits."""

CLEAR = 1e-9
"""The clearance (m) a box or polytope must be proven to have at margin 0: a hull's GJK
distance is never below 0, so touching or crossing would otherwise pass."""


@dataclass(frozen=True)
class SheetFinding:
    """One proven quantity: ``value`` against ``limit`` (``kind`` ``"max"`` or ``"min"``),
    at ``where`` = (s1, s2, t) in metres and seconds."""

    key: str
    label: str
    kind: str
    value: float
    limit: float
    where: tuple[float, float, float]

    @property
    def holds(self) -> bool:
        slack = TOLERANCE * max(abs(self.limit), 1e-9)
        if self.kind == "max":
            return bool(self.value <= self.limit + slack)
        return bool(self.value >= self.limit - slack)

    @property
    def ratio(self) -> float:
        """value / limit for a maximum, limit / value for a minimum: at most 1 holds."""
        if self.kind == "max":
            return self.value / self.limit if self.limit > 0 else math.inf
        return self.limit / self.value if self.value > 0 else math.inf


@dataclass(frozen=True)
class SheetCertificate:
    """Every finding of one plan; :attr:`certified` when all hold."""

    findings: tuple[SheetFinding, ...]

    @property
    def certified(self) -> bool:
        """Whether every finding holds."""
        return all(finding.holds for finding in self.findings)

    def worst(self) -> SheetFinding | None:
        """The finding of the highest ratio."""
        return max(self.findings, key=lambda f: f.ratio, default=None)

    def table(self) -> list[dict]:
        """Plain rows for a summary or a solution file."""
        def number(value: float) -> float | None:  # JSON has no infinity
            return float(value) if math.isfinite(value) else None

        return [{"key": f.key, "label": f.label, "kind": f.kind, "value": number(f.value),
                 "limit": float(f.limit), "ratio": number(f.ratio), "holds": bool(f.holds),
                 "where": [float(x) for x in f.where]} for f in self.findings]


def squared_norm(v: np.ndarray) -> np.ndarray:
    """Control points of ``|v|^2`` of a vector volume ``(..., 3)``."""
    return sum(vol.product_volume(v[..., k], v[..., k]) for k in range(3))


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Control points of ``a . b``."""
    return sum(vol.product_volume(a[..., k], b[..., k]) for k in range(3))


def _scaled(where: tuple[float, float, float], size, horizon) -> tuple[float, float, float]:
    return (where[0] * size[0], where[1] * size[1], where[2] * horizon)


class Budget:
    """The cells one certificate may still visit (:data:`TOTAL_CELLS`), shared by its
    searches: once spent, each search stops at the bounds it has proven (valid, wider)."""

    def __init__(self, cells: int) -> None:
        self.cells = cells

    def take(self, wanted: int) -> int:
        """At most ``wanted`` cells, at least one (the whole cube's hull)."""
        return max(1, min(wanted, self.cells))

    def spend(self, used: int) -> None:
        self.cells = max(0, self.cells - used)


def _minimum(volume: np.ndarray, scale: float, budget: Budget) -> vol.VolumeBound:
    """A proven enclosure of the minimum, to :data:`RANGE_TOLERANCE` of ``scale`` (the
    bound it is judged against) and within :data:`RANGE_CELLS` cells and the ``budget``:
    past them, the bounds proven so far (valid, only wider), so no file makes it hang."""
    found = vol.volume_minimum(volume, tol=RANGE_TOLERANCE * max(abs(scale), 1e-12),
                               max_cells=budget.take(RANGE_CELLS), strict=False)
    budget.spend(found.cells)
    return found


def _maximum(volume: np.ndarray, scale: float, budget: Budget) -> vol.VolumeBound:
    """A proven bound of the maximum: the returned ``lower`` is ``-(max upper bound)``."""
    return _minimum(-volume, scale, budget)


def _cell_bound(volumes: list[np.ndarray], bound, limit: float,
                budget: Budget) -> tuple[float, tuple]:
    """The largest of ``bound(cells)`` over cells: ``(value, centre of its cell)``.

    A cell whose bound exceeds ``limit`` is halved along every axis, the worst first,
    up to :data:`MAX_DEPTH` halvings and :data:`MAX_CELLS` cells in all (a plan that
    truly breaks the bound everywhere costs no more); every value returned is an upper
    bound of the quantity on its cell, so the largest is one of it everywhere."""
    whole = ((0.0, 1.0), (0.0, 1.0), (0.0, 1.0))
    first = bound(volumes)
    heap = [(-first, 0, 0, whole, volumes)]
    done: list[tuple[float, tuple]] = []
    visited, counter = 1, 0
    while heap:
        negative, _, depth, box, parts = heapq.heappop(heap)
        value = -negative
        centre = tuple(0.5 * (lo + hi) for lo, hi in box)
        if value <= limit or depth >= MAX_DEPTH or visited + 8 > budget.take(MAX_CELLS):
            done.append((value, centre))
            continue
        for child in vol.cells((2, 2, 2)):
            inner = tuple((lo + (hi - lo) * a, lo + (hi - lo) * b)
                          for (lo, hi), (a, b) in zip(box, child, strict=True))
            pieces = [vol.restrict_volume(v, child) for v in parts]
            counter += 1
            heapq.heappush(heap, (-bound(pieces), counter, depth + 1, inner, pieces))
        visited += 8
    budget.spend(visited)
    return max(done, key=lambda item: item[0])


def certify_sheet(scenario: SheetScenario, r: np.ndarray, theta: np.ndarray,
                  horizon: float) -> SheetCertificate:
    """Prove every bound and clearance of ``scenario`` for the volumes ``r`` and ``theta``
    (the attitude's Euler angles) over [0, T], and that their edges are the formations'
    (the fitted surfaces and attitudes, held still where at rest)."""
    l1, l2 = scenario.size
    size = (l1, l2)
    T = float(horizon)
    bounds = scenario.bounds
    findings: list[SheetFinding] = []
    lo, hi = bounds.stretch
    budget = Budget(TOTAL_CELLS)

    findings.extend(_edges(scenario, r, theta, T))
    speed_sq = squared_norm(vol.derivative_volume(r, 2))
    top = _maximum(speed_sq, (bounds.speed * T) ** 2, budget)
    findings.append(SheetFinding("bounds.speed", "speed", "max",
                                 math.sqrt(max(-top.lower, 0.0)) / T, bounds.speed,
                                 _scaled(top.where, size, T)))
    firsts = {}
    for axis, length in ((0, l1), (1, l2)):
        d = vol.derivative_volume(r, axis)
        firsts[axis] = d
        sq = squared_norm(d)
        top = _maximum(sq, (hi * length) ** 2, budget)
        bottom = _minimum(sq, (lo * length) ** 2, budget)
        name = f"s{axis + 1}"
        findings.append(SheetFinding("bounds.stretch", f"stretch along {name} (max)", "max",
                                     math.sqrt(max(-top.lower, 0.0)) / length, hi,
                                     _scaled(top.where, size, T)))
        findings.append(SheetFinding("bounds.stretch", f"stretch along {name} (min)", "min",
                                     math.sqrt(max(bottom.lower, 0.0)) / length, lo,
                                     _scaled(bottom.where, size, T)))
        dd = vol.derivative_volume(d, axis)

        def bending(parts):
            first, second = parts  # |r_u|^2 and |r_uu|^2 on a cell: kappa <= |r_ss| / |r_s|^2
            low = first.min()
            if low <= 0:
                return math.inf
            return math.sqrt(max(second.max(), 0.0)) / low

        value, where = _cell_bound([sq, squared_norm(dd)], bending, bounds.bending, budget)
        findings.append(SheetFinding("bounds.bending", f"bending along {name}", "max", value,
                                     bounds.bending, _scaled(where, size, T)))
    if bounds.shear is not None:
        g12 = dot(firsts[0], firsts[1]) / (l1 * l2)
        top, bottom = _maximum(g12, bounds.shear, budget), _minimum(g12, bounds.shear, budget)
        worst = max(-top.lower, -bottom.lower)
        where = top.where if -top.lower >= -bottom.lower else bottom.where
        findings.append(SheetFinding("bounds.shear", "shear |r_s1 . r_s2|", "max", worst,
                                     bounds.shear, _scaled(where, size, T)))
    up, down = (_maximum(sign * theta[..., 1], bounds.pitch, budget) for sign in (1.0, -1.0))
    steepest = up if -up.lower >= -down.lower else down
    proven_pitch = max(-steepest.lower, 0.0)
    findings.append(SheetFinding("bounds.pitch", "pitch |theta_2|", "max", proven_pitch,
                                 float(bounds.pitch), _scaled(steepest.where, size, T)))
    if bounds.angular_rate is not None:
        # |omega| = |J(theta) theta_t| <= sqrt(1 + sin |pitch|) |theta_t| (J^T J has the
        # eigenvalues 1 and 1 +- sin(pitch)), with both factors proven maxima
        rates = squared_norm(vol.derivative_volume(theta, 2))
        top = _maximum(rates, (bounds.angular_rate * T) ** 2, budget)
        gain = math.sqrt(1.0 + math.sin(min(proven_pitch, math.pi / 2)))
        findings.append(SheetFinding("bounds.angular_rate", "angular rate |J(theta) theta_t|",
                                     "max", gain * math.sqrt(max(-top.lower, 0.0)) / T,
                                     bounds.angular_rate, _scaled(top.where, size, T)))
    for index, obstacle in enumerate(scenario.obstacles):
        findings.append(_clearance(scenario, index, obstacle, r, T, budget))
    return SheetCertificate(tuple(findings))


def _edges(scenario: SheetScenario, r: np.ndarray, theta: np.ndarray,
           T: float) -> list[SheetFinding]:
    """The plan starts and ends as the formations say: every layer of control points the
    NLP pins (``compiler.sheet.pinned_layers`` and ``pinned_attitudes``: the edges' fits
    and attitudes, and the layer next to an edge at rest) is the layer it pins, so
    r(., ., 0) and r(., ., T) are the fitted surfaces, theta there the attitudes, and r_t
    and theta_t are zero along an edge at rest (for a free attitude too)."""
    from rodplan.compiler.sheet import pinned_attitudes, pinned_layers

    n = r.shape[2] - 1
    degrees = vol.degrees_of(r)
    pins = pinned_layers(scenario, degrees)
    found = []
    try:
        attitudes = pinned_attitudes(scenario, degrees, pins)
    except ValueError:  # a file's scenario whose surface edge has no frame: nothing to match
        attitudes = {}
        found.append(SheetFinding("formations", "an edge attitude (the fitted surface has no "
                                  "normal somewhere)", "max", math.inf, EDGE_TOLERANCE,
                                  (0.0, 0.0, 0.0)))
    for name, volume, layers, unit in (("surface", r, pins, "m"),
                                       ("attitude", theta, attitudes, "rad")):
        for k, layer in sorted(layers.items()):
            key = "initial" if k < n / 2 else "final"
            place = (0.5 * scenario.size[0], 0.5 * scenario.size[1], 0.0 if k < n / 2 else T)
            gap = float(np.abs(volume[:, :, k] - layer).max())
            if k in (0, n):
                found.append(SheetFinding(f"formations.{key}", f"the {key} {name} ({unit})",
                                          "max", gap, EDGE_TOLERANCE, place))
            else:  # beside an edge, held at it: the t-derivative's control point is n gap / T
                found.append(SheetFinding(f"formations.{key}.at_rest", f"at rest at the {key} "
                                          f"{name} ({unit}/s)", "max", gap * n / T,
                                          EDGE_TOLERANCE, place))
    for key, edge, inner in (("initial", 0, 1), ("final", n, n - 1)):
        if getattr(scenario.formations, key).at_rest and getattr(
                scenario.formations, key).attitude == "free":
            gap = float(np.abs(theta[:, :, inner] - theta[:, :, edge]).max())
            found.append(SheetFinding(f"formations.{key}.at_rest",
                                      f"at rest at the {key} attitude (rad/s)", "max",
                                      gap * n / T, EDGE_TOLERANCE,
                                      (0.5 * scenario.size[0], 0.5 * scenario.size[1],
                                       0.0 if edge == 0 else T)))
    return found


def _clearance(scenario: SheetScenario, index: int, obstacle, r: np.ndarray, T: float,
               budget: Budget) -> SheetFinding:
    shape, key = obstacle.shape, f"obstacles[{index}]"
    margin = scenario.obstacle_margin(obstacle)
    size = scenario.size
    seen = seen_from(r, shape, T)
    label = f"clearance of {obstacle.name or shape.kind}"
    if shape.kind in ("sphere", "ellipsoid"):
        center = np.asarray(shape.center, dtype=float)
        if shape.kind == "sphere":
            frame = np.eye(3) / (shape.radius + margin)
        else:
            frame = (np.diag(1.0 / ellipsoid_scale(shape.semi_axes, margin))
                     @ geometry.euler_to_matrix(shape.euler).T)
        local = (seen - center) @ frame.T
        bound = _minimum(squared_norm(local) - 1.0, 1.0, budget)
        # ||M (x - c)|| >= q = sqrt(1 + min) everywhere: every point is outside the obstacle
        # grown to q s times its semi-axes (s = 1 + margin / a_min), at least a_min (q s - 1)
        # from it; for q s < 1, no deeper than a_max (1 - q s) inside it
        q = math.sqrt(max(1.0 + bound.lower, 0.0))
        axes = np.full(3, shape.radius) if shape.kind == "sphere" \
            else np.asarray(shape.semi_axes, dtype=float)
        grown = q * (1.0 + margin / axes.min())
        value = axes.min() * (grown - 1.0) if grown >= 1.0 else -axes.max() * (1.0 - grown)
        return SheetFinding(key, label, "min", value, margin, _scaled(bound.where, size, T))
    if shape.kind == "halfspace":
        normal = np.asarray(shape.normal, dtype=float)
        height = seen @ normal - float(normal @ np.asarray(shape.point, dtype=float))
        bound = _minimum(height, max(margin, 1e-3), budget)
        return SheetFinding(key, label, "min", bound.lower, margin, _scaled(bound.where, size, T))
    support = gjk.shape_support(shape)

    def negative_distance(parts):
        (cell,) = parts
        points = cell.reshape(-1, 3)
        return -gjk.distance(gjk.points_support(points), support).lower

    limit = max(margin, CLEAR)  # a distance of 0 proves nothing: the hull may cross it
    value, where = _cell_bound([seen], negative_distance, -limit, budget)
    clearance = -value
    if clearance <= 0.0:  # a hull meets the obstacle: no point is deeper than its inradius
        clearance = -inradius_bound(shape)
    return SheetFinding(key, label, "min", clearance, limit, _scaled(where, size, T))


def inradius_bound(shape) -> float:
    """An upper bound of a box's or polytope's inradius: no point inside is farther than it
    from the boundary, so minus it bounds the signed distance from below.  A box: half its
    smallest side; a polytope: half its least width across a facet."""
    if shape.kind == "box":
        return 0.5 * float(min(shape.size))
    vertices = np.asarray(geometry.obstacle_places(shape), dtype=float)
    normals, offsets, _ = geometry.polytope_facets(vertices)
    widths = offsets[:, None] - normals @ vertices.T
    return 0.5 * float(widths.max(axis=1).min())
