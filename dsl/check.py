"""Pre-solve checks: facts that prove a scenario infeasible before any solve.

:func:`check` returns diagnostics (errors, warnings, notes) placed at the key
they concern.  Errors:

* the initial formation meets an obstacle (with its margin);
* a target (final) formation lies partly inside an obstacle (with its margin);
* a formation's own strain (under its parameterization) leaves
  [nu_min, nu_max] (a warning for ``fit: soft``), and, for ``attitude:
  tangent``, its own bending rate exceeds ``bounds.bending`` or its pitch
  leaves [-pitch, pitch]; an ``euler`` attitude beyond the pitch bound;
* ``attitude: tangent`` where ``up`` is parallel to the tangent;
* ``fit: exact`` for a curve not representable at degree m;
* ``time.bounds`` inverted, ``time.guess`` outside them;
* a fixed horizon (or ``time.bounds``' t_max) shorter than the largest distance
  a point must travel divided by ``bounds.speed``;
* nu_min > nu_max;
* a backend that is not known, an option it is not allowed (for the backend named
  now: ``rodplan solve --solver`` may change it);
* a warm-start file outside the scenario's folder, or that is not a readable
  solution file (:mod:`dsl.initial_guess`);

Warnings: an ``agents.csv`` that ``rodplan solve`` will not write, beyond
:data:`~dsl.limits.MAX_SAMPLES` samples (``formation.agents`` x the horizon at
:data:`TABLE_RATE` per second, for a fixed horizon or the shortest free one).

Notes: ellipse axes that were orthogonalized; an empty cost.  Formations are
sampled at :data:`SAMPLES` points of s (obstacle distances are exact at those
points).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from rodplan.dsl import geometry
from rodplan.dsl.errors import Diagnostic, KeyPath, ScenarioError, Severity
from rodplan.dsl.initial_guess import GuessError, folder_of, locate, read_guess
from rodplan.dsl.limits import MAX_SAMPLES, MAX_SEPARATED_AGENTS, MAX_SEPARATION_CHORDS
from rodplan.dsl.models import (
    Ellipse,
    EulerAttitude,
    Formation,
    Scenario,
    is_sheet,
    travel_distance,
)
from rodplan.dsl.solver_options import BACKENDS, InvalidOptions, validate_options
from rodplan.dsl.types import closest

SAMPLES = 2001
"""Samples along s used by the checks."""
KNOWN_SOLVERS = BACKENDS
"""Backends the solvers package provides (``solvers.backends.BACKENDS``); a scenario
naming another is refused (``rodplan solve --solver`` can set any name)."""
TABLE_RATE = 20.0
"""Samples per second of ``agents.csv`` by default (``rodplan.agents.RATE``)."""


def check(scenario: Scenario) -> list[Diagnostic]:
    """Every pre-solve diagnostic of a scenario, errors first by file position.

    Parameters
    ----------
    scenario
        A validated scenario (loaded or built in Python).

    Returns
    -------
    list of Diagnostic
        Errors, warnings and notes; the scenario is infeasible when any is an error.
        A sheet's scenario gets :func:`dsl.sheet.check_sheet`'s.
    """
    if is_sheet(scenario):
        from rodplan.dsl.sheet import check_sheet

        return check_sheet(scenario)
    found: list[Diagnostic] = []
    report = _Reporter(scenario, found)
    s = np.linspace(0.0, scenario.length, SAMPLES)
    _check_bounds(scenario, report)
    _check_time(scenario, report)
    for key in ("initial", "final"):
        formation: Formation = getattr(scenario.formations, key)
        _check_formation(scenario, key, formation, s, report)
    _check_obstacles(scenario, s, report)
    _check_separation(scenario, report)
    _check_solver(scenario, report)
    _check_outputs(scenario, report)
    if not scenario.cost.terms():
        report("note", ("cost",), "no cost term: the problem is a feasibility problem")
    order = {"error": 0, "warning": 1, "note": 2}
    return sorted(found, key=lambda d: (order[d.severity], d.line or 0, d.column or 0))


def check_or_raise(scenario: Scenario) -> list[Diagnostic]:
    """Run :func:`check`; raise :class:`ScenarioError` if any error, else return the rest."""
    diagnostics = check(scenario)
    errors = [d for d in diagnostics if d.is_error]
    if errors:
        raise ScenarioError(errors)
    return diagnostics


class _Reporter:
    """Appends diagnostics placed at the scenario's source positions."""

    def __init__(self, scenario: Scenario, sink: list[Diagnostic]) -> None:
        self.scenario = scenario
        self.sink = sink

    def __call__(
        self, severity: Severity, path: KeyPath, message: str, **details: str | None
    ) -> None:
        position = self.scenario.position(path)
        self.sink.append(
            Diagnostic(
                severity,
                message,
                path,
                position.file if position else None,
                position.line if position else None,
                position.column if position else None,
                details.get("found"),
                details.get("expected"),
                details.get("suggestion"),
            )
        )


def _g(value: float) -> str:
    return f"{value:.4g}"


def _interval(s: np.ndarray, mask: np.ndarray) -> str:
    """'s in [a, b] m' for the first run of True in mask."""
    indices = np.flatnonzero(mask)
    start = int(indices[0])
    stop = start
    while stop + 1 < len(mask) and mask[stop + 1]:
        stop += 1
    if start == stop:
        return f"at s = {_g(s[start])} m"
    return f"for s in [{_g(s[start])}, {_g(s[stop])}] m"


# --------------------------------------------------------------------------- bounds and time


def _check_bounds(scenario: Scenario, report: _Reporter) -> None:
    nu_min, nu_max = scenario.bounds.strain
    if nu_min > nu_max:
        report(
            "error",
            ("bounds", "strain"),
            "nu_min is greater than nu_max",
            found=f"[{_g(nu_min)}, {_g(nu_max)}]",
            expected="nu_min <= nu_max",
        )


def _check_time(scenario: Scenario, report: _Reporter) -> None:
    time = scenario.time
    low, high = time.bounds
    if low > high:
        report(
            "error",
            ("time", "bounds"),
            "t_min is greater than t_max",
            found=f"[{_g(low)}, {_g(high)}]",
            expected="t_min <= t_max",
        )
    if time.is_free and time.guess is not None and low <= high and not low <= time.guess <= high:
        report(
            "error",
            ("time", "guess"),
            "the guess is outside time.bounds",
            found=_g(time.guess),
            expected=f"a value in [{_g(low)}, {_g(high)}]",
        )
    if not time.is_free and "guess" in time.model_fields_set:
        report("warning", ("time", "guess"), "ignored: the horizon is fixed")
    distance, where = travel_distance(scenario, SAMPLES)
    shortest = distance / scenario.bounds.speed
    soft = scenario.formations.final.fit == "soft"
    severity: Severity = "warning" if soft else "error"
    reason = (
        f"the point at s = {_g(where)} m must travel {_g(distance)} m, "
        f"which takes at least {_g(shortest)} s at bounds.speed = {_g(scenario.bounds.speed)} m/s"
    )
    if not time.is_free and float(time.horizon) < shortest:
        report(
            severity,
            ("time", "horizon"),
            f"the horizon is too short: {reason}",
            found=f"{_g(float(time.horizon))} s",
            expected=f"at least {_g(shortest)} s",
        )
    if time.is_free and low <= high and high < shortest:
        report(
            severity,
            ("time", "bounds"),
            f"t_max is too short: {reason}",
            found=f"{_g(high)} s",
            expected=f"at least {_g(shortest)} s",
        )


# --------------------------------------------------------------------------- formations


def _check_formation(
    scenario: Scenario, key: str, formation: Formation, s: np.ndarray, report: _Reporter
) -> None:
    curve = formation.curve
    here: KeyPath = ("formations", key)
    curve_path: KeyPath = (*here, formation.curve_key)
    length = scenario.length
    soft = formation.fit == "soft"
    bound_severity: Severity = "warning" if soft else "error"
    if isinstance(curve, Ellipse) and curve.orthogonalized > 0:
        report(
            "note",
            (*curve_path, "axes"),
            "the axes were normalized and u2 orthogonalized against u1",
            found=f"|u1 . u2| = {curve.orthogonalized:.3g} after normalization",
        )
    strain = geometry.curve_strain(curve, s, length, formation.parameterization)
    nu_min, nu_max = scenario.bounds.strain
    checks = (
        ()
        if nu_min > nu_max
        else (
            (strain < nu_min * (1 - 1e-9), "below nu_min", nu_min),
            (strain > nu_max * (1 + 1e-9), "above nu_max", nu_max),
        )
    )
    for mask, word, bound in checks:
        if np.any(mask):
            extreme = float(np.min(strain) if word.startswith("below") else np.max(strain))
            report(
                bound_severity,
                curve_path,
                f"the {key} formation's own strain is {word} = {_g(bound)} "
                f"{_interval(s, mask)} (parameterization {formation.parameterization}, "
                f"s_f = {_g(length)} m)",
                found=f"strain {_g(extreme)}",
                expected=f"strain in [{_g(nu_min)}, {_g(nu_max)}] (bounds.strain)",
            )
    _check_attitude(scenario, key, formation, s, report, bound_severity)
    if formation.fit == "exact":
        _check_exact(scenario, key, formation, report)


def _check_attitude(
    scenario: Scenario,
    key: str,
    formation: Formation,
    s: np.ndarray,
    report: _Reporter,
    severity: Severity,
) -> None:
    here: KeyPath = ("formations", key, "attitude")
    pitch_bound = scenario.bounds.pitch
    attitude = formation.attitude
    if isinstance(attitude, EulerAttitude):
        pitch = attitude.euler[1]
        if abs(pitch) > pitch_bound:
            report(
                "error",
                (*here, "euler", 1),
                "the pitch is beyond bounds.pitch",
                found=_g(pitch),
                expected=f"|pitch| <= {_g(pitch_bound)} rad",
            )
        return
    if attitude != "tangent":
        return
    tangents = geometry.curve_tangents(
        formation.curve, s, scenario.length, formation.parameterization
    )
    frames, clearance = geometry.tangent_frames(tangents, formation.up)
    parallel = clearance < 1e-6
    if np.any(parallel):
        report(
            "error",
            here,
            f"'up' is parallel to the tangent {_interval(s, parallel)}",
            found=f"up = {list(formation.up)}",
            expected="an 'up' direction that is never along the curve",
        )
        return
    pitch = geometry.matrix_to_euler(frames)[:, 1]
    beyond = np.abs(pitch) > pitch_bound
    if np.any(beyond):
        report(
            severity,
            here,
            f"the tangent attitude's pitch is beyond bounds.pitch {_interval(s, beyond)}",
            found=f"|pitch| up to {_g(float(np.max(np.abs(pitch))))} rad",
            expected=f"at most {_g(pitch_bound)} rad",
        )
    rates = geometry.frame_rates(frames, s)
    bending = scenario.bounds.bending
    fast = rates > bending * (1 + 1e-6)
    if np.any(fast):
        report(
            severity,
            here,
            f"the tangent attitude bends faster than bounds.bending {_interval(s[:-1], fast)}",
            found=f"norm(h) up to {_g(float(np.max(rates)))} rad/m",
            expected=f"at most {_g(bending)} rad/m",
        )


def _check_exact(scenario: Scenario, key: str, formation: Formation, report: _Reporter) -> None:
    curve = formation.curve
    degree = scenario.discretization.degree[0]
    path: KeyPath = ("formations", key, "fit")
    kind = curve.kind
    if kind == "line":
        return
    if kind == "points":
        vertices = np.asarray(curve.points)
        if len(vertices) == 2 or _collinear(vertices):
            return
        reason = "a polyline with a corner is not a polynomial"
    elif kind == "bezier":
        order = len(curve.points) - 1
        if order > degree:
            reason = f"a Bezier curve of degree {order} needs degree m >= {order}"
        elif formation.parameterization == "arc_length" and not _constant_speed(curve):
            reason = "a Bezier curve is exact in its own parameter: use parameterization: uniform"
        else:
            return
    else:
        article = "an" if kind[0] in "aeiou" else "a"
        reason = f"{article} {kind} is not a polynomial curve"
    report(
        "error",
        path,
        f"the {key} formation cannot be imposed exactly at degree m = {degree}: {reason}",
        found="fit: exact",
        expected="fit: project or soft",
    )


def _collinear(vertices: np.ndarray) -> bool:
    direction = vertices[-1] - vertices[0]
    size = np.linalg.norm(direction)
    if size == 0:
        return False
    offsets = np.cross(vertices - vertices[0], direction / size)
    along = (vertices - vertices[0]) @ (direction / size)
    return bool(
        np.all(np.linalg.norm(offsets, axis=1) <= 1e-9 * size) and np.all(np.diff(along) > 0)
    )


def _constant_speed(curve: Any) -> bool:
    speeds = np.linalg.norm(geometry.evaluate_curve(curve, np.linspace(0, 1, 101))[1], axis=1)
    return bool(np.ptp(speeds) <= 1e-9 * max(float(np.max(speeds)), 1e-300))


# --------------------------------------------------------------------------- obstacles


def _check_obstacles(scenario: Scenario, s: np.ndarray, report: _Reporter) -> None:
    length = scenario.length
    initial = geometry.formation_points(scenario.formations.initial, s, length)
    final_formation = scenario.formations.final
    final = geometry.formation_points(final_formation, s, length)
    for index, obstacle in enumerate(scenario.obstacles):
        margin = scenario.obstacle_margin(obstacle)
        label = f"'{obstacle.name}'" if obstacle.name else f"obstacles[{index}]"
        with np.errstate(all="ignore"):
            for key, points in (("initial", initial), ("final", final)):
                if key == "final" and geometry.is_moving(obstacle.shape):
                    if scenario.time.is_free:  # where it is at the end depends on T
                        continue
                    points = geometry.relative_points(obstacle.shape, points,
                                                      float(scenario.time.horizon))
                distance = geometry.obstacle_distance(obstacle.shape, points)
                hit = distance < margin
                if not np.any(hit):
                    continue
                closest = int(np.argmin(distance))
                severity: Severity = (
                    "warning" if key == "final" and final_formation.fit == "soft" else "error"
                )
                what = "meets" if key == "initial" else "lies partly inside"
                report(
                    severity,
                    ("obstacles", index),
                    f"the {key} formation {what} {obstacle.shape_key} {label} "
                    f"(margin {_g(margin)} m) {_interval(s, hit)}",
                        found=(
                        f"clearance {_g(float(distance[closest]))} m "
                        f"at s = {_g(float(s[closest]))} m"
                    ),
                    expected=f"clearance >= {_g(margin)} m",
                )


def _check_separation(scenario: Scenario, report: _Reporter) -> None:
    """``formation.separation``: possible at all under the strain bound, and kept by both
    formations' own agents (every pair up to ``MAX_SEPARATED_AGENTS`` agents, the pairs up
    to ``MAX_SEPARATION_CHORDS`` places apart above)."""
    scales = scenario.formation.separation_scales()
    if scales is None:
        return
    path: KeyPath = ("formation", "separation")
    agents = scenario.formation.agents
    nu_max = scenario.bounds.strain[1]
    spacing = nu_max * scenario.length / (agents - 1)  # neighbours are at most this far apart
    if spacing < scales.min() * (1 - 1e-9):
        report("error", path,
               f"neighbouring agents are at most nu_max s_f / (agents - 1) = {_g(spacing)} m "
               f"apart (nu_max {_g(nu_max)}, s_f {_g(scenario.length)} m, {agents} agents), "
               f"less than the separation", found=f"separation {_g(float(scales.min()))} m",
               expected=f"at most {_g(spacing)} m, or fewer agents, a longer rod or a "
                        "larger bounds.strain[1]")
    for key in ("initial", "final"):
        formation: Formation = getattr(scenario.formations, key)
        points = geometry.formation_points(formation, scenario.formation.agent_positions(),
                                           scenario.length) / scales
        gap, i, j = (_closest_pair(points) if agents <= MAX_SEPARATED_AGENTS
                     else _closest_near_pair(points, MAX_SEPARATION_CHORDS))
        if gap < 1 - 1e-9:
            distance = float(np.linalg.norm((points[i] - points[j]) * scales))
            report("error", path,
                   f"agents {i} and {j} of the {key} formation are {_g(distance)} m apart, "
                   f"closer than the separation",
                   found=f"{_g(gap)} of the separation",
                   expected="every pair at least the separation apart (fewer agents, another "
                            f"formations.{key})")


PAIR_ROWS = 256
"""Agents whose distances to all the others are measured at a time (bounds the memory)."""


def _closest_near_pair(points: np.ndarray, gaps: int) -> tuple[float, int, int]:
    """:func:`_closest_pair` among the pairs at most ``gaps`` places apart (above
    ``MAX_SEPARATED_AGENTS`` agents: the certificate proves the others, the formations
    being the plan's edges)."""
    best, pair = np.inf, (0, 1)
    for gap in range(1, min(gaps, len(points) - 1) + 1):
        distance = np.linalg.norm(points[gap:] - points[:-gap], axis=1)
        k = int(np.argmin(distance))
        if distance[k] < best:
            best, pair = float(distance[k]), (k, k + gap)
    return best, *pair


def _closest_pair(points: np.ndarray) -> tuple[float, int, int]:
    """The smallest distance between two of ``points`` ``(N, 3)`` and the pair ``i < j``,
    ``PAIR_ROWS`` rows at a time."""
    best, pair = np.inf, (0, 1)
    for start in range(0, len(points) - 1, PAIR_ROWS):
        rows = points[start:start + PAIR_ROWS]
        distances = np.linalg.norm(rows[:, None, :] - points[None, :, :], axis=-1)
        below = np.arange(start, start + len(rows))[:, None] >= np.arange(len(points))[None, :]
        distances[below] = np.inf  # each pair once, i < j
        k = np.unravel_index(int(np.argmin(distances)), distances.shape)
        if distances[k] < best:
            best, pair = float(distances[k]), (start + int(k[0]), int(k[1]))
    return best, *pair


def _check_solver(scenario: Scenario, report: _Reporter) -> None:
    """The backend, its options (for the name as it is now: the command line may have
    changed it) and a warm-start file: where it is and what it holds."""
    solver = scenario.solver
    if solver.name not in KNOWN_SOLVERS:
        report(
            "error",
            ("solver", "name"),
            "not a known backend",
            found=repr(solver.name),
            expected=", ".join(f"'{n}'" for n in KNOWN_SOLVERS),
            suggestion=closest(str(solver.name), KNOWN_SOLVERS),
        )
    else:
        try:
            validate_options(solver.name, solver.options)
        except InvalidOptions as error:
            for name, item in error.errors.items():
                report("error", ("solver", "options", name), item.message, found=item.found,
                       expected=item.expected, suggestion=item.suggestion)
    warm = solver.warm_start_path
    if warm is not None:
        try:
            read_guess(locate(warm, folder_of(scenario.source_file)), shown=warm)
        except GuessError as error:
            report("error", ("solver", "initial_guess"), error.message, found=error.found,
                   expected=error.expected)


def _check_outputs(scenario: Scenario, report: _Reporter) -> None:
    """A warning where ``rodplan solve`` will not write ``agents.csv``: ``formation.agents``
    x the samples of the horizon at :data:`TABLE_RATE` beyond
    :data:`~dsl.limits.MAX_SAMPLES` (certain for a fixed horizon, or when even
    ``time.bounds``' t_min gives too many).  The plan is still solved and written."""
    time = scenario.time
    horizon = float(time.horizon) if not time.is_free else float(time.bounds[0])
    agents = scenario.formation.agents
    samples = max(1, math.ceil(horizon * TABLE_RATE - 1e-6)) + 1
    if agents * samples > MAX_SAMPLES:
        which = "the horizon" if not time.is_free else "the shortest horizon (time.bounds)"
        report(
            "warning",
            ("formation", "agents"),
            f"rodplan solve will not write agents.csv: {agents} agents x {samples} times = "
            f"{agents * samples} samples ({which} at {TABLE_RATE:g} per second), more than "
            f"the limit of {MAX_SAMPLES}",
            found=str(agents),
            expected=f"at most {max(2, MAX_SAMPLES // samples)} agents for agents.csv "
                     "(rodplan export gives any number from the solution)",
        )


__all__ = ["KNOWN_SOLVERS", "SAMPLES", "TABLE_RATE", "check", "check_or_raise"]
