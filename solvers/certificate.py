"""Certificates: every constraint of a scenario, proven on the continuum from control points.

:func:`certify` takes a :class:`~solvers.solution.Solution` (from the solver or
from a file) and its scenario and returns a :class:`Certificate`: one
:class:`Entry` per bounded quantity with a certified interval ``[lower,
upper]`` that contains its true extreme over the whole (s, t) square, the
bound, the margin, and where it is tightest.  Methods:

``bernstein``
    exact polynomial surfaces (squared norms by the product property) and
    :func:`compiler.bernstein.surface_range`: speed norm(r_t), strain norm(r_s)
    (both bounds), acceleration, pitch; the auxiliary fields norm(v), norm(l),
    norm(h), norm(w) (reported, not judged: the motion is what flies);
``taylor``
    the body rates of the motion, norm(J(theta) theta_s) and
    norm(J(theta) theta_t), by :func:`solvers.rates.rate_range`;
``gjk``
    the signed distance from the whole surface r(s, t) to each obstacle, by
    :func:`solvers.clearance.surface_clearance` (convex hulls of de Casteljau
    patches, GJK, end-point values);
``sampled``
    what is not a polynomial and has no bound to prove, measured densely: the
    achieved edges against the true target curves and attitudes (2001 samples;
    judged against the projection's own error), the residuals of the collocated
    kinematics (201 x 201; reported); and, exactly per agent pair as Bernstein
    curves in t, the smallest distance between neighbours and between any two
    of the N agents (reported, or judged against ``formation.separation`` when the
    scenario has one: ``separation_entries``).

An entry passes when its certified worst value is within the bound up to
``tol`` (relative for the bounds, metres for clearances and formations); the
certified intervals are themselves at most ``tol`` (relative) wide.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler import rotations
from rodplan.compiler.formations import edge_target
from rodplan.compiler.terms.kinematics import KEY as KINEMATICS_KEY
from rodplan.compiler.terms.obstacles import seen_from
from rodplan.compiler.terms.separation import chord_operator, chord_surface
from rodplan.dsl import Scenario, geometry
from rodplan.dsl.errors import parse_key_path
from rodplan.dsl.limits import MAX_SEPARATED_AGENTS
from rodplan.solvers.clearance import sphere_clearance, surface_clearance
from rodplan.solvers.findings import Finding
from rodplan.solvers.rates import rate_range
from rodplan.solvers.separation_bound import continuum_separation
from rodplan.solvers.solution import Solution, advice

TOL = 1e-6
"""Default tolerance of a certificate (relative for bounds; metres for distances)."""
EDGE_SAMPLES = 2001
"""Samples along s of the achieved edges and the target curves."""
KINEMATIC_SAMPLES = 201
"""Samples along s and t of the kinematic residuals."""
ALL_PAIRS_LIMIT = MAX_SEPARATED_AGENTS
"""Above this many agents only neighbours are compared (all pairs would be N^2 / 2 curves);
a separation's every pair is then proven by a continuum bound
(``solvers.separation_bound``)."""
PAIR_CHUNK = 50_000
"""Agent pairs per vectorized block (bounds the memory of the all-pairs check)."""


@dataclass(frozen=True)
class Entry:
    """One certified quantity.

    For the methods ``bernstein``, ``taylor`` and ``gjk``, the true extreme
    (the maximum for ``kind == "max"``, the minimum for ``"min"``) over the
    whole (s, t) square lies in ``[lower, upper]``.  For ``sampled`` entries
    (formations against non-polynomial target curves, kinematic residuals),
    ``lower == upper`` is the extreme of the samples: a measurement, not a
    bound.
    ``s`` and ``t`` (metres, seconds) are where the attained end of that
    interval is.  ``passed`` is ``None`` for a quantity only reported (the
    auxiliary fields keep their bound for comparison; ``bound`` is ``None``
    where the language has none).
    """

    key: str
    quantity: str
    kind: Literal["max", "min"]
    bound: float | None
    lower: float
    upper: float
    s: float | None
    t: float | None
    method: str
    passed: bool | None

    @property
    def worst(self) -> float:
        """The certified worst case: ``upper`` for a maximum, ``lower`` for a minimum."""
        return self.upper if self.kind == "max" else self.lower

    @property
    def margin(self) -> float | None:
        """``bound - upper`` (maximum) or ``lower - bound`` (minimum); negative: violated."""
        if self.bound is None:
            return None
        return self.bound - self.upper if self.kind == "max" else self.lower - self.bound

    def to_dict(self) -> dict[str, Any]:
        return {"key": self.key, "quantity": self.quantity, "kind": self.kind,
                "bound": self.bound, "lower": self.lower, "upper": self.upper,
                "margin": self.margin, "s": self.s, "t": self.t, "method": self.method,
                "passed": self.passed}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Entry:
        return cls(**{name: data.get(name) for name in (
            "key", "quantity", "kind", "bound", "lower", "upper", "s", "t", "method",
            "passed")})


@dataclass(frozen=True)
class Certificate:
    """Every entry of a solution's certificate, the tolerance and the agents it covers."""

    entries: tuple[Entry, ...]
    tol: float
    agents: int
    seconds: float

    @property
    def passed(self) -> bool:
        return all(entry.passed is not False for entry in self.entries)

    @property
    def failures(self) -> tuple[Entry, ...]:
        return tuple(entry for entry in self.entries if entry.passed is False)

    def to_dict(self) -> dict[str, Any]:
        return {"passed": self.passed, "tol": self.tol, "agents": self.agents,
                "seconds": self.seconds, "entries": [entry.to_dict() for entry in self.entries]}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Certificate:
        return cls(tuple(Entry.from_dict(item) for item in data["entries"]), float(data["tol"]),
                   int(data["agents"]), float(data.get("seconds", 0.0)))


# --------------------------------------------------------------------------- bounds


def _unit_point(solution: Solution, point: tuple[float, float]) -> tuple[float, float]:
    return float(point[0] * solution.length), float(point[1] * solution.horizon)


def _sqrt_range(squared: np.ndarray, scale: float, tol: float,
                side: str) -> tuple[float, float, tuple[float, float]]:
    """The maximum (``side="max"``) or minimum of a squared norm's surface, as an
    enclosure ``(low, high)`` of that extreme of the squares and the point where a value in
    it is attained, tight enough that the norm's interval is at most ``tol * scale`` wide.

    One branch and bound for the side asked (:func:`compiler.bernstein.surface_minimum`,
    of ``-squared`` for a maximum), not both extremes.  ``sqrt(b) - sqrt(a) <=
    (b - a) / (2 sqrt(a))``, so a first pass gives ``a`` and a second, if needed, the width
    on the squares that suffices.
    """
    width = tol * scale
    sign = -1.0 if side == "max" else 1.0
    gap = width * scale
    for _ in range(5):
        lower, upper, point, _ = bz.surface_minimum(sign * squared, gap)
        low, high = (-upper, -lower) if side == "max" else (lower, upper)
        if math.sqrt(max(high, 0.0)) - math.sqrt(max(low, 0.0)) <= width:
            break
        floor = math.sqrt(max(low, 0.0))
        gap = 2.0 * width * floor if floor > 0 else width**2
    return low, high, point


def _norm_range(solution: Solution, surface: np.ndarray, key: str, quantity: str,
                bound: float, lower_bound: float | None, tol: float,
                judged: bool) -> list[Entry]:
    """Entries for ``max norm`` (and ``min norm`` when ``lower_bound`` is given)."""
    squared = bz.squared_norm_surface(surface)
    low, high, point = _sqrt_range(squared, bound, tol, "max")
    upper = math.sqrt(max(high, 0.0))
    entries = [Entry(
        key, quantity, "max", bound, math.sqrt(max(low, 0.0)), upper,
        *_unit_point(solution, point), "bernstein",
        (upper <= bound * (1 + tol)) if judged else None)]
    if lower_bound is not None and lower_bound > 0:
        low, high, point = _sqrt_range(squared, lower_bound, tol, "min")
        least = math.sqrt(max(low, 0.0))
        entries.append(Entry(
            key, quantity, "min", lower_bound, least, math.sqrt(max(high, 0.0)),
            *_unit_point(solution, point), "bernstein",
            (least >= lower_bound * (1 - tol)) if judged else None))
    return entries


def _rate_entry(solution: Solution, axis: int, key: str, quantity: str, bound: float,
                tol: float) -> Entry:
    scale = solution.length if axis == 0 else solution.horizon
    width = tol * bound
    found = rate_range(solution.fields["theta"], axis, scale, tol=width * bound)
    if found.upper - found.lower > width:  # as in _sqrt_range: b - a <= width 2 sqrt(a)
        squared = 2.0 * width * found.lower if found.lower > 0 else width**2
        found = rate_range(solution.fields["theta"], axis, scale, tol=squared)
    return Entry(key, quantity, "max", bound, found.lower, found.upper,
                 *_unit_point(solution, (found.s_unit, found.t_unit)), "taylor",
                 found.upper <= bound * (1 + tol))


def _pitch_entry(solution: Solution, bound: float, tol: float) -> Entry:
    found = bz.surface_range(solution.fields["theta"][..., 1], tol=tol * bound)
    if found.max_upper >= -found.min_lower:
        lower, upper, point = abs(found.max_lower), found.max_upper, found.argmax
    else:
        lower, upper, point = abs(found.min_upper), -found.min_lower, found.argmin
    lower = min(lower, upper)
    return Entry("bounds.pitch", "abs(pitch) (rad)", "max", bound, lower, upper,
                 *_unit_point(solution, point), "bernstein", upper <= bound * (1 + tol))


def bound_entries(solution: Solution, scenario: Scenario, tol: float,
                  auxiliaries: bool = True) -> list[Entry]:
    """Speed, strain, bending, angular rate, pitch and acceleration, of the motion and
    (unless not ``auxiliaries``) of the auxiliary fields, which are reported, never
    judged."""
    bounds = scenario.bounds
    fields = solution.fields
    length, horizon = solution.length, solution.horizon
    r_t = bz.derivative_surface(fields["r"], 1) / horizon
    r_s = bz.derivative_surface(fields["r"], 0) / length
    nu_min, nu_max = bounds.strain

    def reported(surface: str, key: str, quantity: str, bound: float,
                 lower_bound: float | None = None) -> list[Entry]:
        if not auxiliaries:
            return []
        return _norm_range(solution, fields[surface], key, quantity, bound, lower_bound, tol,
                           False)

    entries = [
        *_norm_range(solution, r_t, "bounds.speed", "norm(r_t) (m/s)", bounds.speed, None,
                     tol, True),
        *reported("v", "bounds.speed", "norm(v), auxiliary", bounds.speed),
        *_norm_range(solution, r_s, "bounds.strain", "norm(r_s)", nu_max, nu_min, tol, True),
        *reported("l", "bounds.strain", "norm(l), auxiliary", nu_max, nu_min),
        _rate_entry(solution, 0, "bounds.bending", "norm(J(theta) theta_s) (rad/m)",
                    bounds.bending, tol),
        *reported("h", "bounds.bending", "norm(h), auxiliary", bounds.bending),
        _rate_entry(solution, 1, "bounds.angular_rate", "norm(J(theta) theta_t) (rad/s)",
                    bounds.angular_rate, tol),
        *reported("w", "bounds.angular_rate", "norm(w), auxiliary", bounds.angular_rate),
        _pitch_entry(solution, bounds.pitch, tol),
    ]
    if bounds.acceleration is not None:
        r_tt = bz.derivative_surface(bz.derivative_surface(fields["r"], 1), 1) / horizon**2
        entries += _norm_range(solution, r_tt, "bounds.acceleration", "norm(r_tt) (m/s^2)",
                               bounds.acceleration, None, tol, True)
    return entries


# --------------------------------------------------------------------------- obstacles


def relative_surface(solution: Solution, shape: Any) -> np.ndarray:
    """r as seen from an obstacle that moves, ``r(s, t) - (v t + a t^2 / 2)`` (control
    points: column j less its offset's coefficients, ``dsl.geometry.offset_coefficients``;
    ``compiler.terms.obstacles.seen_from``); r itself for one at rest.
    Its clearance from the obstacle at t = 0 is the clearance of r from the obstacle at
    every t."""
    return seen_from(solution.fields["r"], shape, solution.horizon)


def obstacle_entries(solution: Solution, scenario: Scenario, tol: float) -> list[Entry]:
    """The signed distance of the whole surface to each obstacle, against its margin (to a
    moving one, of :func:`relative_surface`: exact, as for one at rest)."""
    entries = []
    for index, obstacle in enumerate(scenario.obstacles):
        margin = scenario.obstacle_margin(obstacle)
        surface, shape = relative_surface(solution, obstacle.shape), obstacle.shape
        if shape.kind == "sphere":  # the exact polynomial ||r - c||^2, no GJK
            found, method = sphere_clearance(surface, shape.center, shape.radius, tol), "exact"
        else:
            found, method = surface_clearance(surface, obstacle, tol=tol), "gjk"
        entries.append(Entry(
            f"obstacles[{index}]", "clearance (m)", "min", margin, found.lower, found.upper,
            *_unit_point(solution, (found.s_unit, found.t_unit)), method,
            found.lower >= margin - tol))
    return entries


# --------------------------------------------------------------------------- formations


def _angles(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """Rotation angle between attitude matrices ``(N, 3, 3)``, radians."""
    cosine = (np.einsum("nij,nij->n", first, second) - 1.0) / 2.0
    return np.arccos(np.clip(cosine, -1.0, 1.0))


@functools.lru_cache(maxsize=32)
def _formation_samples(formation: Any, key: str, column: int, length: float, m: int):
    """A formation's edge target, its curve and frames at :data:`EDGE_SAMPLES` points: the
    same for every plan of a scenario (replans certify many), so computed once (the
    formation is a frozen model; the arrays are read-only)."""
    s = np.linspace(0.0, length, EDGE_SAMPLES)
    target = edge_target(formation, key, column, length, m)
    curve = geometry.formation_points(formation, s, length)
    frames = geometry.formation_frames(formation, s, length)
    for array in (curve, frames):
        if array is not None:
            array.setflags(write=False)
    return target, curve, frames


def formation_entries(solution: Solution, scenario: Scenario, tol: float) -> list[Entry]:
    """Achieved edges r(s, 0), r(s, T) against the true target curves (and attitudes).

    The bound is what the formation's fit allows: the distance between the
    imposed control points and the true curve (0 for an exact fit, the
    projection error for ``project``), plus ``tol``; a ``soft`` fit is reported.
    """
    length, m = solution.length, solution.degree[0]
    s = np.linspace(0.0, length, EDGE_SAMPLES)
    along = bz.basis(m, s / length)  # r(s, 0) and r(s, T) are curves of r's edge columns
    entries = []
    for name, column, t in (("initial", 0, 0.0), ("final", -1, solution.horizon)):
        formation = getattr(scenario.formations, name)
        key = f"formations.{name}"
        target, curve, frames = _formation_samples(formation, key, column, length, m)
        imposed = along @ target.position
        achieved = along @ solution.fields["r"][:, column]
        judged = formation.fit != "soft"
        allowed = float(np.linalg.norm(imposed - curve, axis=1).max()) + tol
        distance = np.linalg.norm(achieved - curve, axis=1)
        k = int(distance.argmax())
        worst = float(distance[k])
        entries.append(Entry(key, "distance to the target curve (m)", "max",
                             allowed if judged else None, worst, worst, float(s[k]), t,
                             "sampled", worst <= allowed if judged else None))
        if frames is None:
            continue
        theta = along @ solution.fields["theta"][:, column]
        angles = _angles(geometry.euler_to_matrix(theta), frames)
        imposed_theta = along @ target.attitude
        allowed = float(_angles(geometry.euler_to_matrix(imposed_theta), frames).max()) + tol
        k = int(angles.argmax())
        worst = float(angles[k])
        entries.append(Entry(key, "attitude error (rad)", "max", allowed if judged else None,
                             worst, worst, float(s[k]), t, "sampled",
                             worst <= allowed if judged else None))
    return entries


# --------------------------------------------------------------------------- kinematics


def kinematic_entries(solution: Solution) -> list[Entry]:
    """Largest residual of each kinematic equation between control points (sampled).

    The equations are collocated at control points only, so these measure the
    approximation, not a bound: r_s = R l, r_t = R v, h = J(theta) theta_s and
    w = J(theta) theta_t (the rotational equations R_s = R h^, R_t = R w^ in
    Euler-angle form).
    """
    unit = np.linspace(0.0, 1.0, KINEMATIC_SAMPLES)
    fields = solution.fields

    def grid(coefficients: np.ndarray) -> np.ndarray:
        return bz.evaluate_surface(coefficients, unit, unit)

    theta = grid(fields["theta"])
    angles = [theta[..., k] for k in range(3)]
    # R and J entry by entry (no (..., 3, 3) stacks: a 201 x 201 grid is 40 000 matrices)
    rotation = rotations.rotation_entries(*angles)
    rate = rotations.rate_entries(angles[0], angles[1])
    entries = []
    for name, field, axis, scale, matrix, derived in (
            ("r_s - R l", "l", 0, solution.length, rotation, "r"),
            ("r_t - R v", "v", 1, solution.horizon, rotation, "r"),
            ("h - J theta_s", "h", 0, solution.length, rate, "theta"),
            ("w - J theta_t", "w", 1, solution.horizon, rate, "theta")):
        derivative = grid(bz.derivative_surface(fields[derived], axis)) / scale
        values = grid(fields[field])
        if derived == "r":  # r_s = R l: the derivative against the rotated field
            moved = rotations.apply(matrix, [values[..., k] for k in range(3)])
            parts = [derivative[..., k] - moved[k] for k in range(3)]
        else:  # h = J theta_s: the field against the mapped derivative
            moved = rotations.apply(matrix, [derivative[..., k] for k in range(3)])
            parts = [values[..., k] - moved[k] for k in range(3)]
        entries.append(_sampled_residual(solution, unit, f"norm({name})", parts))
    return entries


def _sampled_residual(solution: Solution, unit: np.ndarray, quantity: str,
                      residual: list[np.ndarray]) -> Entry:
    """The largest norm of a residual given by its three component grids."""
    norm = np.sqrt(residual[0] ** 2 + residual[1] ** 2 + residual[2] ** 2)
    i, j = np.unravel_index(int(norm.argmax()), norm.shape)
    worst = float(norm[i, j])
    return Entry(KINEMATICS_KEY, quantity, "max", None, worst, worst,
                 float(unit[i] * solution.length), float(unit[j] * solution.horizon),
                 "sampled", None)


# --------------------------------------------------------------------------- agents


def _pair_minimum(curves: np.ndarray, first: np.ndarray, second: np.ndarray,
                  tol: float) -> tuple[float, float, int, float]:
    """Certified ``min over pairs k and t of norm(c_first[k](t) - c_second[k](t))``.

    Each difference is a Bernstein curve in t, its squared norm an exact curve
    of degree 2n (product property).  Per pair, the smallest control point is a
    lower bound and the values at the ends and at 2n+1 points an upper bound;
    the pairs that could still hold a smaller value are halved (de Casteljau),
    all at once, until the bounds meet within ``tol``.  Returns
    ``(lower, upper, pair index, t / T)``.
    """
    n = curves.shape[1] - 1
    grid = np.linspace(0.0, 1.0, 2 * n + 1)
    values_at = bz.basis(2 * n, grid)
    left, right = bz.halving_matrices(2 * n)

    combine = bz.product_matrices(n, n)[2]  # a_i . b_j -> the product's control points

    def squared_curves(start: int, stop: int) -> np.ndarray:
        difference = curves[first[start:stop]] - curves[second[start:stop]]  # (P, n+1, 3)
        dots = np.einsum("pic,pjc->pij", difference, difference)  # every d_i . d_j
        return dots.reshape(len(difference), -1) @ combine.T  # (P, 2n+1): ||d(t)||^2

    def squared_tol() -> float:  # the width on squares that is tol wide on distances
        return tol * max(math.sqrt(max(best, 0.0)), tol)

    best, best_pair, best_t = math.inf, 0, 0.0
    pruned = math.inf
    patches, owner = np.empty((0, 2 * n + 1)), np.empty(0, dtype=int)

    def prune(candidates: np.ndarray, owners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Keep the curves whose hull could hold a value below the best one yet."""
        nonlocal pruned
        lower = candidates.min(axis=1)
        keep = lower < best - squared_tol()
        if np.any(~keep):
            pruned = min(pruned, float(lower[~keep].min()))
        return candidates[keep], owners[keep]

    # one pass over chunks of pairs: sampled values (attained upper bounds) lower
    # the best, and the curves that can still beat it are kept; the best only
    # falls, so what is dropped against an earlier best stays dropped
    for start in range(0, first.size, PAIR_CHUNK):
        stop = min(start + PAIR_CHUNK, first.size)
        squared = squared_curves(start, stop)
        values = squared @ values_at.T
        k = np.unravel_index(int(values.argmin()), values.shape)
        if values[k] < best:
            best, best_pair, best_t = float(values[k]), start + int(k[0]), float(grid[k[1]])
            patches, owner = prune(patches, owner)  # memory stays at the candidates
        kept, kept_owner = prune(squared, np.arange(start, stop))
        patches, owner = np.concatenate([patches, kept]), np.concatenate([owner, kept_owner])
    low_t = np.zeros(owner.size)
    width = 1.0  # every patch is halved on every round, so all have the same width
    # branch and bound over the (pair, t-interval) patches left, all at once
    while owner.size:
        width /= 2.0
        patches = np.concatenate([patches @ left.T, patches @ right.T])
        owner = np.concatenate([owner, owner])
        low_t = np.concatenate([low_t, low_t + width])
        for column, offset in ((0, 0.0), (-1, 1.0)):
            k = int(patches[:, column].argmin())
            if patches[k, column] < best:
                best, best_pair = float(patches[k, column]), int(owner[k])
                best_t = float(low_t[k] + offset * width)
        lower = patches.min(axis=1)
        keep = lower < best - squared_tol()
        if np.any(~keep):
            pruned = min(pruned, float(lower[~keep].min()))
        patches, owner, low_t = patches[keep], owner[keep], low_t[keep]
    lower = math.sqrt(max(min(pruned, best), 0.0))
    return lower, math.sqrt(max(best, 0.0)), best_pair, best_t


ANY_TWO = "distance between any two agents (m)"
NEIGHBOURS = "distance between neighbouring agents (m)"


def agent_entries(solution: Solution, agents: int, tol: float) -> list[Entry]:
    """Smallest distance between neighbouring agents, and between any two, over [0, T],
    each to within ``tol`` metres.

    Any two only up to :data:`ALL_PAIRS_LIMIT` agents.
    """
    curves = solution.agent_curves(agents)
    s = solution.agent_positions(agents)
    entries = []
    neighbours = np.arange(agents - 1)
    checks = [(NEIGHBOURS, (neighbours, neighbours + 1))]
    if agents <= ALL_PAIRS_LIMIT:
        checks.append((ANY_TWO, np.triu_indices(agents, 1)))
    for quantity, (first, second) in checks:
        lower, upper, pair, t_unit = _pair_minimum(curves, np.asarray(first),
                                                   np.asarray(second), tol)
        entries.append(Entry("formation.agents", quantity, "min", None, lower, upper,
                             float(s[np.asarray(first)[pair]]), t_unit * solution.horizon,
                             "bernstein", None))
    return entries


# --------------------------------------------------------------------------- all


class CannotCertify(ValueError):
    """A plan the certificate cannot be computed for (non-finite control points, ...)."""


def separation_entries(solution: Solution, scenario: Scenario, tol: float,
                       searched: Entry | None = None) -> list[Entry]:
    """``formation.separation`` for the ``formation.agents`` agents, judged.

    Two entries: neighbours along the whole rod (the chord r(s + delta) - r(s)
    for every s, a continuum bound by :func:`compiler.bernstein.surface_range` of
    its squared, scaled norm: what the NLP holds, reported), and every pair of
    the agents, judged: exact per pair (:func:`_pair_minimum`) up to
    :data:`ALL_PAIRS_LIMIT` agents, above by the continuum bound of
    :func:`solvers.separation_bound.continuum_separation` (its upper end is the
    closest neighbours', an achieved distance).  Distances are
    divided by the separation's semi-axes, so 1 is the separation; an isotropic
    separation D is reported in metres (times D).  ``searched`` is
    :func:`agent_entries`' pair search of the same agents to within ``tol`` D
    metres, if done (of any two agents, or of the neighbours above
    :data:`ALL_PAIRS_LIMIT`): for an isotropic separation it is the same search,
    so it is not done twice.
    """
    rod = scenario.formation
    scales = rod.separation_scales()
    if scales is None:
        return []
    isotropic = bool(np.all(scales == scales[0]))
    unit, suffix = (float(scales[0]), "(m)") if isotropic else (1.0, "(1 = the separation)")
    key, agents = "formation.separation", rod.agents
    operator = chord_operator(solution.degree[0], agents, 1)
    chord = chord_surface(solution.fields["r"], operator) / scales
    low, high, point = _sqrt_range(bz.squared_norm_surface(chord), 1.0, tol, "min")
    low, high = math.sqrt(max(low, 0.0)), math.sqrt(max(high, 0.0))
    shrink = 1.0 - 1.0 / (agents - 1)
    s, t = _unit_point(solution, (point[0] * shrink, point[1]))
    quantity = "separation of neighbours along the whole rod" if isotropic else \
        "ellipsoidal separation of neighbours along the whole rod"
    entries = [Entry(key, f"{quantity} {suffix}", "min", unit, low * unit, high * unit, s, t,
                     "bernstein", None)]  # reported: what the NLP holds, beyond the agents
    quantity = "separation of any two agents" if isotropic else \
        "ellipsoidal separation of any two agents"
    if agents > ALL_PAIRS_LIMIT:  # every pair at once, by the continuum bound
        lower, _, _ = continuum_separation(solution.fields["r"], scales, agents, tol)
        if isotropic and searched is not None:  # the neighbours, searched already
            upper, s, t = searched.upper / unit, searched.s, searched.t
        else:
            curves = solution.agent_curves(agents) / scales
            neighbours = np.arange(agents - 1)
            _, upper, pair, t_unit = _pair_minimum(curves, neighbours, neighbours + 1, tol)
            s, t = float(solution.agent_positions(agents)[pair]), t_unit * solution.horizon
        upper = max(upper, lower)
        entries.append(Entry(key, f"{quantity} {suffix}", "min", unit, lower * unit,
                             upper * unit, s, t, "bernstein", lower >= 1.0 - tol))
        return entries
    if isotropic and searched is not None:
        lower, upper, s, t = (searched.lower / unit, searched.upper / unit, searched.s,
                              searched.t)
    else:
        curves = solution.agent_curves(agents) / scales
        first, second = np.triu_indices(agents, 1)
        lower, upper, pair, t_unit = _pair_minimum(curves, first, second, tol)
        s, t = float(solution.agent_positions(agents)[first[pair]]), t_unit * solution.horizon
    entries.append(Entry(key, f"{quantity} {suffix}", "min", unit, lower * unit, upper * unit,
                         s, t, "bernstein", lower >= 1.0 - tol))
    return entries


def certify(solution: Solution, scenario: Scenario, agents: int | None = None,
            tol: float = TOL, kinematics: bool = True) -> Certificate:
    """The certificate of ``solution`` for ``scenario`` (N = ``formation.agents`` by default).

    ``kinematics=False`` leaves out the collocated kinematics' residuals and the
    auxiliary fields' norms, which are reported, never judged (a replan in flight does not
    wait for them).

    Raises :class:`CannotCertify` for a plan it cannot be computed for and
    :class:`~compiler.bernstein.NotDecided` for a bound its searches could not
    decide to ``tol``.
    """
    if not tol > 0:
        raise CannotCertify(f"tol must be > 0, got {tol}")
    for name, value in (("length", solution.length), ("horizon", solution.horizon)):
        if not (math.isfinite(value) and value > 0):
            raise CannotCertify(f"{name} is {value}, not a positive number")
    for name, field in solution.fields.items():
        if not np.all(np.isfinite(field)):
            raise CannotCertify(f"fields.{name} holds non-finite control points")
    count = scenario.formation.agents if agents is None else int(agents)
    if count < 2:
        raise CannotCertify(f"at least 2 agents, got {count}")
    start = time.perf_counter()
    scales = scenario.formation.separation_scales()
    shared = scales is not None and count == scenario.formation.agents and \
        bool(np.all(scales == scales[0]))  # the separation's pair search is this one
    agents_found = agent_entries(solution, count, min(tol, tol * scales[0]) if shared else tol)
    found = {entry.quantity: entry for entry in agents_found}
    searched = found.get(ANY_TWO) or found[NEIGHBOURS]  # above ALL_PAIRS_LIMIT: neighbours
    entries = [
        *bound_entries(solution, scenario, tol, auxiliaries=kinematics),
        *obstacle_entries(solution, scenario, tol),
        *formation_entries(solution, scenario, tol),
        *(kinematic_entries(solution) if kinematics else ()),
        *agents_found,
        *separation_entries(solution, scenario, tol, searched if shared else None),
    ]
    return Certificate(tuple(entries), tol, count, time.perf_counter() - start)


def judge(solution: Solution, certificate: Certificate, scenario: Scenario) -> Solution:
    """``solution`` with ``status: solved`` only if the certificate passes.

    A converged solve whose certificate fails becomes ``failed`` (its
    ``return_status`` still says the solver converged) with a diagnosis of
    the failing entries: key, quantity, by how much, and where.
    """
    if solution.status != "solved" or certificate.passed:
        return solution
    diagnosis = []
    for entry in sorted(certificate.failures, key=lambda item: item.margin or 0.0):
        position = scenario.position(parse_key_path(entry.key))
        diagnosis.append(Finding(
            key=entry.key,
            constraint=f"certificate: {entry.quantity} {'<=' if entry.kind == 'max' else '>='}"
                       f" {entry.bound:.6g}",
            position=None if position is None else str(position),
            violation=float(-(entry.margin or 0.0)),
            s=entry.s,
            t=entry.t,
            advice=advice(entry.key, refinable=False),
        ))
    return replace(solution, status="failed", diagnosis=tuple(diagnosis))
