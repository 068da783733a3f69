"""A sheet scenario transcribed into an NLP on the control points of one Bernstein volume.

The formation is r(s1, s2, t) on [0, L1] x [0, L2] x [0, T], a volume of degrees
(m1, m2, n) (``compiler.volume``; the unit cube's coordinates u1 = s1 / L1,
u2 = s2 / L2, tau = t / T).  The variables are its control points, the
horizon T when free, and the auxiliary fields that certify the non-convex
bounds; none of them depends on the number of agents.  Every row bounds
control points, so by the convex hull property the bound holds for every
(s1, s2, t), not only at the agents:

* **speed**: ``|c|^2 <= (v_max T)^2`` for every control point c of r_tau;
* **stretch** (upper): ``|c|^2 <= (hi L_i)^2`` for the control points of r_ui;
  (lower) a direction field ``e_i`` of degree (1, 1, 1) with ``|e_i| <= 1`` at its
  control points and ``e_i . r_ui >= lo L_i`` at the control points of the
  product: then ``|r_si| >= e_i . r_si >= lo`` everywhere;
* **shear**: ``-shear L1 L2 <= c <= shear L1 L2`` for the control points c of
  ``r_u1 . r_u2``;
* **bending**: the curvature of a material line is
  ``|r_s x r_ss| / |r_s|^3 <= |r_ss| / lo^2``, so ``|c|^2 <= (kappa lo^2 L_i^2)^2`` for
  the control points of r_uiui;
* **attitude**: the agents' attitude R(theta) is its own volume of r's degrees, Z-Y-X
  Euler angles theta (as a rod's); the formations pin its edges (``attitude``: the
  surface's frame, Euler angles, or free) and, at rest, the layer beside them (a free
  attitude at rest: linear rows hold that layer equal to the edge's).  The
  attitude is not coupled to the surface between the edges (as in the rods' certified
  formulation: no bound rests on the strains of R^T r_s);
* **pitch**: ``|c| <= pitch_max`` for the control points of theta's pitch;
* **angular rate**: ``omega = J(theta) theta_t`` with ``||J|| <= K = sqrt(1 + sin
  pitch_max)`` while the pitch is bounded, so ``|c|^2 <= (omega_max T / K)^2`` for the
  control points of theta_tau;
* **cost**: ``time`` is T, ``energy`` the mean of the squared control points of r_t
  (:func:`energy`, an upper bound of the integral of |r_t|^2 over the sheet and time,
  divided by L1 L2), ``rotation`` the same of theta_t;
* **obstacles** (per cell of ``discretization.cells``): a sphere or ellipsoid
  ``||M (r - c)|| >= 1`` by a unit direction field of degree (1, 1, 1) (rows on
  the product's control points); a box or polytope by a separating plane field
  (normal and offset of degree (1, 1, 1), the normal at most unit, every
  vertex on the far side, the sheet at least the margin on the near one); a
  halfspace by its linear rows.  Each obstacle's size enters through one parameter, its
  growth about its centre (``p``; 1 as given, what ``p0`` holds), so a plan may grow
  the obstacles from small to full size in one solver (``rodplan.sheets.plan_sheet``'s
  continuation).  An obstacle that moves (``velocity``, ``acceleration``) is
  cleared by ``r - (v t + a t^2 / 2)``, again a volume of r's degrees.

The result is an :class:`SheetNLP` (an ``NLP`` every backend solves) with the
layout of its variables and the scenario key of every row block.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler import volume as vol
from rodplan.compiler.nlp import NLP, families_of
from rodplan.compiler.table import obstacle_vertices
from rodplan.compiler.terms.bounds import rate_gain
from rodplan.compiler.terms.obstacles import drifted_components, ellipsoid_scale, seen_from
from rodplan.dsl import geometry
from rodplan.dsl.models import EulerAttitude
from rodplan.dsl.sheet import SheetScenario

FIELD_DEGREE = (1, 1, 1)
"""Degrees of the direction, normal and plane fields (each 8 control points)."""

FIT_SAMPLES = 4
"""Samples per control point along each side when an edge surface is projected."""

BACKOFF = 1e-5
"""How much stricter than a bound the rows are (relative): the solver meets its rows only
to its tolerance, and the certificate judges the plan against the bound itself, so a plan
the solver calls solved is one the certificate passes."""

PLANE_BACKOFF = 1e-4
"""The same for a separating plane's or a halfspace's clearance (m): the certificate
proves a box's clearance from cells' control-point hulls (GJK), which close on the true
distance only as the cells shrink, so the rows keep a margin that the certificate's
cells can see (measured on ``scenarios/sheet_gap.yaml``: with 1e-5 m one run of three
failed its certificate by 1.1e-5 m)."""

TIGHT = 1.0 - BACKOFF
"""The factor an upper bound is multiplied by (a lower one divided by) in the rows."""

BOX_MARGIN_FLOOR = 1e-4
"""The least clearance a separating plane asks (m): with none, a zero normal would
"separate" anything."""


@dataclass(frozen=True)
class SheetBlock:
    """Rows ``start:stop`` of ``g``: the scenario key, the family, and where each row
    applies as (u1, u2, tau) in the unit cube (a control point's Greville abscissae)."""

    key: str
    label: str
    start: int
    stop: int
    points: np.ndarray = field(repr=False)
    position: str | None = None

    @property
    def count(self) -> int:
        return self.stop - self.start


@dataclass(frozen=True)
class SheetNLP(NLP):
    """One transcribed sheet scenario.

    ``slices`` names each block of ``x`` (``r`` and ``theta``: control points, C order of
    ``(m1+1, m2+1, n+1, 3)``; :meth:`r_values`, :meth:`theta_values`); ``horizon`` is T when
    fixed, ``None`` when T is ``x[slices['horizon']]``.
    """

    degree: vol.Degrees = (4, 4, 4)
    size: tuple[float, float] = (1.0, 1.0)
    horizon: float | None = None
    slices: dict[str, slice] = field(default_factory=dict)
    blocks: tuple[SheetBlock, ...] = ()

    def r_values(self, x: np.ndarray) -> np.ndarray:
        """r's control points ``(m1+1, m2+1, n+1, 3)`` at a numeric ``x``."""
        return self._block("r", x)

    def theta_values(self, x: np.ndarray) -> np.ndarray:
        """theta's control points ``(m1+1, m2+1, n+1, 3)`` (roll, pitch, yaw) at ``x``."""
        return self._block("theta", x)

    def _block(self, name: str, x: np.ndarray) -> np.ndarray:
        m1, m2, n = self.degree
        return np.asarray(x, dtype=float)[self.slices[name]].reshape(m1 + 1, m2 + 1, n + 1, 3)

    def horizon_of(self, x: np.ndarray) -> float:
        """T at a numeric ``x``."""
        if self.horizon is not None:
            return float(self.horizon)
        return float(np.asarray(x)[self.slices["horizon"]][0])

    def rows_by_key(self) -> dict[str, int]:
        """Number of rows per scenario key, in order of appearance."""
        counts: dict[str, int] = {}
        for block in self.blocks:
            counts[block.key] = counts.get(block.key, 0) + block.count
        return counts

    def family_rows(self) -> dict[str, np.ndarray]:
        """The rows of ``g`` by block label (see :meth:`NLP.family_rows`)."""
        return families_of((block.label, block.start, block.stop) for block in self.blocks)

    def block_of(self, row: int) -> SheetBlock:
        """The block holding constraint row ``row``."""
        return next(block for block in self.blocks if block.start <= row < block.stop)

    def most_violated(self, x: np.ndarray, count: int = 3) -> list[dict]:
        """The ``count`` row blocks violated most at ``x`` (by more than 1e-6), each with
        its scenario key, family, source position, violation and where (s1, s2, t) in
        metres and seconds, worst first."""
        g = self.g_at(x)
        violation = np.maximum(self.lbg - g, g - self.ubg)
        horizon = self.horizon_of(x)
        found = []
        for block in self.blocks:
            part = violation[block.start:block.stop]
            if part.size and part.max() > 1e-6:
                worst = int(np.argmax(part))
                u1, u2, tau = block.points[worst]
                found.append({"key": block.key, "label": block.label,
                              "position": block.position, "violation": float(part[worst]),
                              "where": [float(u1 * self.size[0]), float(u2 * self.size[1]),
                                        float(tau * horizon)]})
        return sorted(found, key=lambda item: -item["violation"])[:count]


def greville(degrees: vol.Degrees) -> np.ndarray:
    """The (u1, u2, tau) of every control point of a volume, C order: ``(count, 3)``."""
    axes = [np.arange(d + 1) / max(d, 1) for d in degrees]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.reshape(-1) for g in grid], axis=1)


def fit_edge(scenario: SheetScenario, key: str, m1: int, m2: int) -> np.ndarray:
    """Least-squares control points ``(m1+1, m2+1, 3)`` of the edge surface ``key``."""
    l1, l2 = scenario.size
    u1 = np.linspace(0.0, 1.0, FIT_SAMPLES * (m1 + 1))
    u2 = np.linspace(0.0, 1.0, FIT_SAMPLES * (m2 + 1))
    xx, yy = np.meshgrid(u1 * l1, u2 * l2, indexing="ij")
    points = getattr(scenario.formations, key).points(xx, yy, scenario.size)
    b1, b2 = geometry.bernstein_basis(m1, u1), geometry.bernstein_basis(m2, u2)
    design = np.kron(b1, b2)
    solution, *_ = np.linalg.lstsq(design, points.reshape(-1, 3), rcond=None)
    return solution.reshape(m1 + 1, m2 + 1, 3)


class _Builder:
    """Collects variables and rows (private; :func:`compile_sheet` is the interface)."""

    def __init__(self) -> None:
        self.parts: list[ca.SX] = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.start: list[np.ndarray] = []
        self.slices: dict[str, slice] = {}
        self.size = 0
        self.g: list[ca.SX] = []
        self.lbg: list[np.ndarray] = []
        self.ubg: list[np.ndarray] = []
        self.blocks: list[SheetBlock] = []
        self.rows = 0

    def variable(self, name: str, count: int, start: np.ndarray, lower=-np.inf,
                 upper=np.inf) -> ca.SX:
        symbol = ca.SX.sym(name, count)
        self.parts.append(symbol)
        self.start.append(np.asarray(start, dtype=float).reshape(count))
        self.lower.append(np.broadcast_to(np.asarray(lower, float), (count,)).copy())
        self.upper.append(np.broadcast_to(np.asarray(upper, float), (count,)).copy())
        self.slices[name] = slice(self.size, self.size + count)
        self.size += count
        return symbol

    def add(self, expr, lower, upper, key: str, label: str, points: np.ndarray,
            position: str | None) -> None:
        expr = _rows_in_order(ca.SX(expr))
        count = expr.numel()
        self.g.append(expr)
        self.lbg.append(np.broadcast_to(np.asarray(lower, float), (count,)).copy())
        self.ubg.append(np.broadcast_to(np.asarray(upper, float), (count,)).copy())
        points = np.asarray(points, dtype=float).reshape(count, 3)
        self.blocks.append(SheetBlock(key, label, self.rows, self.rows + count, points,
                                      position))
        self.rows += count


def _rows_in_order(expr: ca.SX) -> ca.SX:
    """A CasADi volume ``((m1+1)(m2+1), n+1)`` (entry ``[i (m2+1) + j, k]``) as one column in
    the C order of ``(i, j, k)``, the order of :func:`greville`'s points (``casadi.vec``
    alone would run down the columns, k slowest)."""
    return ca.vec(expr.T) if expr.size2() > 1 else expr


def _flat_components(r: ca.SX, degrees: vol.Degrees) -> list[ca.SX]:
    """The three scalar CasADi volumes of r's flat control points (C order, component last)."""
    m1, m2, n = degrees
    out = []
    for k in range(3):
        column = r[k::3]
        out.append(ca.reshape(column, n + 1, (m1 + 1) * (m2 + 1)).T)
    return out


def _squared(components: list[ca.SX]) -> ca.SX:
    return sum(c * c for c in components)


def _field_guess(values: np.ndarray, shrink: float = 0.99) -> np.ndarray:
    """Unit vectors (scaled by ``shrink``) of ``values (..., 3)``; up where a value is 0."""
    norms = np.linalg.norm(values, axis=-1, keepdims=True)
    safe = np.where(norms > 1e-12, values / np.where(norms > 1e-12, norms, 1.0),
                    np.array([0.0, 0.0, 1.0]))
    return shrink * safe


def _corners(r: np.ndarray) -> np.ndarray:
    """A vector volume at the 8 corners of the unit cube (the Greville points of a degree-1
    field), C order: ``(8, 3)``."""
    ends = np.array([0.0, 1.0])
    return vol.evaluate_volume(r, ends, ends, ends).reshape(8, 3)


def pinned_layers(scenario: SheetScenario, degrees: vol.Degrees) -> dict[int, np.ndarray]:
    """The layers of control points along t the formations fix, ``k -> (m1+1, m2+1, 3)``:
    the first and last are the edges' fits, and the one next to an edge at rest equals it
    (r_t is then zero along that edge)."""
    m1, m2, n = degrees
    first, last = fit_edge(scenario, "initial", m1, m2), fit_edge(scenario, "final", m1, m2)
    pins = {0: first, n: last}
    if scenario.formations.initial.at_rest:
        pins[1] = first
    if scenario.formations.final.at_rest:
        pins[n - 1] = last
    return pins


def surface_frames(layer: np.ndarray, u1: np.ndarray, u2: np.ndarray) -> np.ndarray:
    """The frames ``[d1 d2 d3]`` (columns) of a surface ``(m1+1, m2+1, 3)`` on the grid
    u1 x u2 of the unit square: d1 along r_s1, d3 the unit normal, d2 = d3 x d1;
    ``(len u1, len u2, 3, 3)``.  Raises ``ValueError`` where the normal is undefined."""
    a = bz.evaluate_surface(bz.derivative_surface(layer, 0), u1, u2)
    b = bz.evaluate_surface(bz.derivative_surface(layer, 1), u1, u2)
    normal = np.cross(a, b)
    length, area = np.linalg.norm(a, axis=-1), np.linalg.norm(normal, axis=-1)
    if length.min() <= 1e-12 or area.min() <= 1e-12 * max(length.max(), 1.0) ** 2:
        raise ValueError("the surface has no normal somewhere (its material lines vanish "
                         "or are parallel)")
    d1 = a / length[..., None]
    d3 = normal / area[..., None]
    return np.stack([d1, np.cross(d3, d1), d3], axis=-1)


def edge_attitude(scenario: SheetScenario, key: str, layer: np.ndarray) -> np.ndarray | None:
    """theta's control points ``(m1+1, m2+1, 3)`` on the edge ``key`` (``"initial"`` or
    ``"final"``) whose r is ``layer``: ``None`` for ``attitude: free``, the same Euler
    angles everywhere for ``{euler}``, and for ``surface`` the least-squares fit of the
    Euler angles of the fitted surface's own frames (:func:`surface_frames`; roll and yaw
    unwrapped along both sides, so the fit does not jump by 2 pi)."""
    attitude = getattr(scenario.formations, key).attitude
    m1, m2 = layer.shape[0] - 1, layer.shape[1] - 1
    if attitude == "free":
        return None
    if isinstance(attitude, EulerAttitude):
        return np.broadcast_to(np.asarray(attitude.euler, dtype=float), (m1 + 1, m2 + 1, 3)).copy()
    u1 = np.linspace(0.0, 1.0, FIT_SAMPLES * (m1 + 1))
    u2 = np.linspace(0.0, 1.0, FIT_SAMPLES * (m2 + 1))
    frames = surface_frames(layer, u1, u2)
    euler = geometry.matrix_to_euler(frames.reshape(-1, 3, 3)).reshape(len(u1), len(u2), 3)
    for k in (0, 2):
        euler[..., k] = np.unwrap(np.unwrap(euler[..., k], axis=1), axis=0)
    design = np.kron(geometry.bernstein_basis(m1, u1), geometry.bernstein_basis(m2, u2))
    solution, *_ = np.linalg.lstsq(design, euler.reshape(-1, 3), rcond=None)
    return solution.reshape(m1 + 1, m2 + 1, 3)


def pinned_attitudes(scenario: SheetScenario, degrees: vol.Degrees,
                     pins: dict[int, np.ndarray] | None = None) -> dict[int, np.ndarray]:
    """The layers of theta's control points the formations fix, as :func:`pinned_layers`
    for r: an edge's attitude unless ``free``, and beside an edge at rest the same layer
    (theta_t = 0 there).  ``pins``: r's pinned layers, computed unless given."""
    n = degrees[2]
    pins = pinned_layers(scenario, degrees) if pins is None else pins
    layers = {edge: edge_attitude(scenario, key, pins[edge])
              for key, edge in (("initial", 0), ("final", n))}
    _same_turn(scenario, layers, n)
    out = {}
    for key, edge, inner in (("initial", 0, 1), ("final", n, n - 1)):
        layer = layers[edge]
        if layer is not None:
            out[edge] = layer
            if getattr(scenario.formations, key).at_rest:
                out[inner] = layer
    return out


def _same_turn(scenario: SheetScenario, layers: dict[int, np.ndarray | None], n: int) -> None:
    """Roll and yaw of a ``surface`` edge are only known up to 2 pi (``edge_attitude``
    unwraps within the edge): shift them by whole turns towards the other edge, so that
    the plan turns the short way (a given ``{euler}`` is kept as written)."""
    first, last = layers[0], layers[n]
    if first is None or last is None:
        return
    kinds = [scenario.formations.initial.attitude, scenario.formations.final.attitude]
    moved, other = (n, 0) if kinds[1] == "surface" else (0, n)
    if kinds[0] != "surface" and kinds[1] != "surface":
        return
    for k in (0, 2):
        turns = np.round((layers[other][..., k].mean() - layers[moved][..., k].mean())
                         / (2 * np.pi))
        layers[moved][..., k] += 2 * np.pi * turns


def edge_diagnostics(scenario: SheetScenario) -> list:
    """What only the fitted edges show (``rodplan check`` and every solve run it after
    ``dsl.sheet.check_sheet``): a ``surface`` attitude of a fitted surface without a normal
    somewhere, and an edge attitude whose control points (which the certified pitch rows
    bound, and which the edge pins) pitch beyond ``bounds.pitch``: both make the problem
    infeasible (errors).  Returns :class:`~dsl.errors.Diagnostic` items."""
    from rodplan.dsl.check import _Reporter

    degrees: vol.Degrees = tuple(scenario.discretization.degree)  # type: ignore[assignment]
    found: list = []
    report = _Reporter(scenario, found)  # type: ignore[arg-type]
    pins = pinned_layers(scenario, degrees)
    limit = TIGHT * float(scenario.bounds.pitch)
    for key, edge in (("initial", 0), ("final", degrees[2])):
        path = ("formations", key, "attitude")
        try:
            layer = edge_attitude(scenario, key, pins[edge])
        except ValueError:
            report("error", path, "the fitted surface has no normal somewhere, so attitude: "
                   "surface has no frame there", found="material lines that vanish or are "
                   "parallel", expected="a surface with a normal everywhere, or attitude: "
                   "free or {euler}")
            continue
        if layer is None:
            continue
        steepest = float(np.abs(layer[..., 1]).max())
        if steepest > limit:
            report("error", path, "the edge's attitude pitches beyond bounds.pitch at a "
                   "control point (the certified rows bound them), so the problem is "
                   "infeasible", found=f"{np.degrees(steepest):.4g} deg",
                   expected=f"below {np.degrees(limit):.6g} deg (a larger bounds.pitch, a "
                            "higher degree, which fits the surface closer, or another "
                            "attitude)")
    return found


def initial_attitude(degrees: vol.Degrees, pins: dict[int, np.ndarray]) -> np.ndarray:
    """theta's start: the pinned edge attitudes blended linearly in t (a free edge takes
    the other's; zero when both are free), with the pinned layers as they are pinned."""
    m1, m2, n = degrees
    zero = np.zeros((m1 + 1, m2 + 1, 3))
    first, last = pins.get(0), pins.get(n)
    first = first if first is not None else (last if last is not None else zero)
    last = last if last is not None else first
    weights = np.arange(n + 1) / n
    volume = first[:, :, None, :] * (1 - weights)[None, None, :, None] + \
        last[:, :, None, :] * weights[None, None, :, None]
    for k, layer in pins.items():
        volume[:, :, k] = layer
    return volume


def initial_volume(scenario: SheetScenario, degrees: vol.Degrees,
                   pins: dict[int, np.ndarray] | None = None) -> np.ndarray:
    """The start: the edges' fits blended linearly in t, with the pinned layers
    (:func:`pinned_layers`, computed unless given) as they are pinned."""
    n = degrees[2]
    pins = pinned_layers(scenario, degrees) if pins is None else pins
    weights = np.arange(n + 1) / n
    volume = pins[0][:, :, None, :] * (1 - weights)[None, None, :, None] + \
        pins[n][:, :, None, :] * weights[None, None, :, None]
    for k, layer in pins.items():
        volume[:, :, k] = layer
    return volume


def horizon_guess(scenario: SheetScenario, r: np.ndarray) -> float:
    """T of the start: the time guess, or the longest control-point travel at a third of the
    speed bound, within the horizon bounds."""
    if scenario.time.guess is not None:
        return float(scenario.time.guess)
    travel = float(np.linalg.norm(r[:, :, -1] - r[:, :, 0], axis=-1).max())
    low, high = scenario.time.bounds
    return float(np.clip(3.0 * travel / scenario.bounds.speed, low, high))


def compile_sheet(scenario: SheetScenario) -> SheetNLP:
    """Transcribe a sheet scenario (module docstring).  Nothing of it depends on the number
    of agents."""
    degrees: vol.Degrees = tuple(scenario.discretization.degree)  # type: ignore[assignment]
    m1, m2, n = degrees
    l1, l2 = scenario.size
    bounds = scenario.bounds
    b = _Builder()

    def where(*path) -> str | None:
        position = scenario.position(path)
        return str(position) if position is not None else None

    pinned = pinned_layers(scenario, degrees)
    guess = initial_volume(scenario, degrees, pinned)
    count = (m1 + 1) * (m2 + 1) * (n + 1)
    lower = np.full((m1 + 1, m2 + 1, n + 1, 3), -np.inf)
    upper = np.full((m1 + 1, m2 + 1, n + 1, 3), np.inf)
    for k, values in pinned.items():
        lower[:, :, k] = upper[:, :, k] = values
    r = b.variable("r", count * 3, guess, lower.reshape(-1), upper.reshape(-1))
    attitudes = pinned_attitudes(scenario, degrees, pinned)
    lower, upper = np.full_like(lower, -np.inf), np.full_like(upper, np.inf)
    for k, values in attitudes.items():
        lower[:, :, k] = upper[:, :, k] = values
    theta = b.variable("theta", count * 3, initial_attitude(degrees, attitudes),
                       lower.reshape(-1), upper.reshape(-1))

    fixed = not scenario.time.is_free
    horizon_start = float(scenario.time.horizon) if fixed else horizon_guess(scenario, guess)
    if fixed:
        T = ca.SX(horizon_start)
    else:
        T = b.variable("horizon", 1, [horizon_start], *scenario.time.bounds)[0]

    comps = _flat_components(r, degrees)
    d_tau = [vol.derivative_volume(c, 2, degrees) for c in comps]
    deg_tau = vol.derived_degrees(degrees, 2)
    b.add(_squared(d_tau) - (TIGHT * bounds.speed * T) ** 2, -np.inf, 0.0, "bounds.speed",
          "speed (hull of r_t)", greville(deg_tau), where("bounds", "speed"))

    lo, hi = bounds.stretch
    derived = {}
    for axis, length in ((0, l1), (1, l2)):
        name = f"s{axis + 1}"
        d = [vol.derivative_volume(c, axis, degrees) for c in comps]
        deg_d = vol.derived_degrees(degrees, axis)
        derived[axis] = (d, deg_d)
        b.add(_squared(d), -np.inf, (TIGHT * hi * length) ** 2, "bounds.stretch",
              f"stretch along {name} at most hi (hull of r_{name})", greville(deg_d),
              where("bounds", "stretch"))
        # lower stretch: a direction field e with |e| <= 1 and e . r_u >= lo L
        numeric = vol.derivative_volume(guess, axis)
        corners = _corners(numeric)
        e = b.variable(f"direction_{name}", 8 * 3, _field_guess(corners))
        e_comps = [ca.reshape(e[k::3], 2, 4).T for k in range(3)]
        b.add(_squared(e_comps), -np.inf, 1.0, "bounds.stretch",
              f"stretch direction along {name} at most unit", greville(FIELD_DEGREE),
              where("bounds", "stretch"))
        directed = sum(vol.product_volume(e_comps[k], d[k], FIELD_DEGREE, deg_d)
                       for k in range(3))
        b.add(directed, lo * length / TIGHT, np.inf, "bounds.stretch",
              f"stretch along {name} at least lo (direction field)",
              greville(vol.product_degrees(FIELD_DEGREE, deg_d)), where("bounds", "stretch"))
        # bending: |r_uu| <= kappa lo^2 L^2
        dd = [vol.derivative_volume(c, axis, deg_d) for c in d]
        deg_dd = vol.derived_degrees(deg_d, axis)
        b.add(_squared(dd), -np.inf, (TIGHT * bounds.bending * lo**2 * length**2) ** 2,
              "bounds.bending", f"bending along {name} (hull of r_{name}{name} / lo^2)",
              greville(deg_dd), where("bounds", "bending"))

    if bounds.shear is not None:
        (d1, deg1), (d2, deg2) = derived[0], derived[1]
        g12 = sum(vol.product_volume(d1[k], d2[k], deg1, deg2) for k in range(3))
        limit = TIGHT * bounds.shear * l1 * l2
        b.add(g12, -limit, limit, "bounds.shear", "shear |r_s1 . r_s2| (product)",
              greville(vol.product_degrees(deg1, deg2)), where("bounds", "shear"))

    angles = _flat_components(theta, degrees)
    for key, edge, inner in (("initial", 0, 1), ("final", n, n - 1)):
        formation = getattr(scenario.formations, key)
        if formation.at_rest and edge not in attitudes:  # free there, yet theta_t = 0
            b.add(ca.vertcat(*[c[:, inner] - c[:, edge] for c in angles]), 0.0, 0.0,
                  f"formations.{key}.at_rest", f"at rest at the {key} attitude (theta_t)",
                  np.tile(greville(degrees).reshape(m1 + 1, m2 + 1, n + 1, 3)[:, :, edge]
                          .reshape(-1, 3), (3, 1)), where("formations", key, "at_rest"))
    pitch_max = float(bounds.pitch)
    b.add(angles[1], -TIGHT * pitch_max, TIGHT * pitch_max, "bounds.pitch",
          "pitch (theta's control points)", greville(degrees), where("bounds", "pitch"))
    gain = rate_gain(pitch_max)
    theta_tau = [vol.derivative_volume(c, 2, degrees) for c in angles]
    if bounds.angular_rate is not None:
        rate = TIGHT * bounds.angular_rate / gain
        b.add(_squared(theta_tau) - (rate * T) ** 2, -np.inf, 0.0, "bounds.angular_rate",
              f"angular rate (hull of theta_t, gain {gain:.3g})", greville(deg_tau),
              where("bounds", "angular_rate"))

    pieces = tuple(scenario.discretization.cells)
    boxes = vol.cells(pieces)  # type: ignore[arg-type]
    growth = ca.SX.sym("growth", len(scenario.obstacles))
    for index, obstacle in enumerate(scenario.obstacles):
        _obstacle_rows(b, scenario, index, obstacle, comps, degrees, guess, T, horizon_start,
                       boxes, where, growth[index])

    x = ca.vertcat(*b.parts)
    f = ca.SX(0.0)
    cost = scenario.cost
    if cost.time is not None and not fixed:
        f = f + cost.time.weight * T
    if cost.energy is not None:
        f = f + cost.energy.weight * energy(d_tau, deg_tau) / T
    if cost.rotation is not None:
        f = f + cost.rotation.weight * energy(theta_tau, deg_tau) / T
    g = ca.vertcat(*b.g)
    return SheetNLP(
        x=x, f=f, g=g,
        lbx=np.concatenate(b.lower), ubx=np.concatenate(b.upper),
        lbg=np.concatenate(b.lbg), ubg=np.concatenate(b.ubg),
        x0=np.concatenate(b.start),
        p=growth, p0=np.ones(len(scenario.obstacles)),
        degree=degrees, size=(l1, l2), horizon=horizon_start if fixed else None,
        slices=dict(b.slices), blocks=tuple(b.blocks),
    )


def energy(components: list[ca.SX], degrees: vol.Degrees) -> ca.SX:
    """The mean over the control points of ``sum_k components[k]^2``: an upper bound of the
    integral over the unit cube of the squared norm (Jensen: ``(sum c_i B_i)^2 <=
    sum c_i^2 B_i``, and every basis function integrates to one over the count), whose
    Hessian is diagonal where the integral's Gram form is dense."""
    m1, m2, n = degrees
    count = (m1 + 1) * (m2 + 1) * (n + 1)
    return sum(ca.sumsqr(c) for c in components) / count


def _obstacle_rows(b: _Builder, scenario: SheetScenario, index: int, obstacle, comps,
                   degrees: vol.Degrees, guess: np.ndarray, T, horizon: float, boxes,
                   where, growth) -> None:
    """The clearance rows of one obstacle on every cell (module docstring), its size scaled
    about its centre by the parameter ``growth`` (1: as given)."""
    shape, key = obstacle.shape, f"obstacles[{index}]"
    margin = scenario.obstacle_margin(obstacle)
    position = where("obstacles", index)
    m1, m2, n = degrees
    if geometry.is_moving(shape):  # seen from the obstacle: less v t + a t^2 / 2
        acceleration = (geometry.obstacle_acceleration(shape).tolist()  # floats, not numpy's
                        if geometry.is_accelerating(shape) else None)
        comps = drifted_components(comps, geometry.obstacle_velocity(shape).tolist(),
                                   acceleration, T)
        guess = seen_from(guess, shape, horizon)
    points = greville(vol.product_degrees(FIELD_DEGREE, degrees))
    for cell_index, box in enumerate(boxes):
        cell = [vol.restrict_volume(c, box, degrees) for c in comps]
        cell_guess = vol.restrict_volume(guess, box)
        lows = np.array([lo for lo, _ in box])
        spans = np.array([hi - lo for lo, hi in box])
        located = lows + points * spans
        label = f"{shape.kind} clearance, cell {cell_index}"
        if shape.kind in ("sphere", "ellipsoid"):
            center = np.asarray(shape.center, float)
            if shape.kind == "sphere":
                frame = np.eye(3) / (shape.radius + margin)
                scales = [1.0 / (growth * shape.radius + margin)] * 3
                rotation = np.eye(3)
            else:
                rotation = geometry.euler_to_matrix(shape.euler)
                frame = np.diag(1.0 / ellipsoid_scale(shape.semi_axes, margin)) @ rotation.T
                axes = np.asarray(shape.semi_axes, float)
                scales = [1.0 / (growth * a + margin * a / axes.min()) for a in axes]
            offset = [cell[a] - float(center[a]) for a in range(3)]
            local = [scales[k] * sum(float(rotation[a, k]) * offset[a] for a in range(3))
                     for k in range(3)]
            corners = (_corners(cell_guess) - center) @ frame.T
            u = b.variable(f"normal_{index}_{cell_index}", 24, _field_guess(corners))
            u_comps = [ca.reshape(u[k::3], 2, 4).T for k in range(3)]
            b.add(_squared(u_comps), -np.inf, 1.0, key, label + ": unit field",
                  lows + greville(FIELD_DEGREE) * spans, position)
            product = sum(vol.product_volume(u_comps[k], local[k], FIELD_DEGREE, degrees)
                          for k in range(3))
            b.add(product, 1.0 / TIGHT, np.inf, key, label, located, position)
        elif shape.kind in ("box", "polytope"):
            vertices = np.asarray(obstacle_vertices(shape), dtype=float)
            centroid = vertices.mean(axis=0)
            grown = [centroid + growth * (q - centroid) for q in vertices]
            corners = _corners(cell_guess) - centroid
            normals = _field_guess(corners)
            offsets = (normals @ vertices.T).max(axis=1)
            plane = b.variable(f"plane_{index}_{cell_index}", 32,
                               np.column_stack([normals, offsets]))
            a = [ca.reshape(plane[k::4], 2, 4).T for k in range(3)]
            offset = ca.reshape(plane[3::4], 2, 4).T
            b.add(_squared(a), -np.inf, 1.0, key, label + ": normal at most unit",
                  lows + greville(FIELD_DEGREE) * spans, position)
            far = ca.vertcat(*[_rows_in_order(sum(q[k] * a[k] for k in range(3)) - offset)
                               for q in grown])
            b.add(far, -np.inf, 0.0, key, label + ": obstacle beyond the plane",
                  np.tile(lows + greville(FIELD_DEGREE) * spans, (len(vertices), 1)),
                  position)
            side = sum(vol.product_volume(a[k], cell[k], FIELD_DEGREE, degrees)
                       for k in range(3))
            lifted = vol.elevate_volume(offset, m1, m2, n, FIELD_DEGREE)
            b.add(side - lifted, max(margin, BOX_MARGIN_FLOOR) + PLANE_BACKOFF, np.inf, key,
                  label + ": sheet before the plane", located, position)
        else:  # halfspace
            normal = np.asarray(shape.normal, float)
            height = sum(float(normal[k]) * cell[k] for k in range(3)) - float(
                normal @ np.asarray(shape.point, float))
            b.add(height, margin + PLANE_BACKOFF, np.inf, key, label,
                  lows + greville(degrees) * spans, position)
