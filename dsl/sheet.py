"""The sheet language: a two-dimensional formation as a Cosserat shell (issue 18).

A scenario whose ``formation`` holds a ``sheet`` key is a :class:`SheetScenario`
(``dsl.loader`` picks the model; every other scenario is a rod's
:class:`~dsl.models.Scenario`, unchanged).  The formation is a surface
r(s1, s2, t) over the reference rectangle [0, L1] x [0, L2]; agents sit on an
``N1 x N2`` grid of it.  Its edges r(., ., 0) and r(., ., T) are surfaces:

* ``plane``: ``center + (s1 - L1/2) e1 + (s2 - L2/2) e2``;
* ``cap``: a spherical cap, the rectangle wrapped onto a sphere by the
  exponential map at its pole (distances from the sheet's centre kept);
* ``cylinder``: the rectangle rolled around an axis (an isometry: s1 runs
  around, s2 along the axis);
* ``patch``: a tensor Bezier patch of a grid of control points;
* ``grid``: the agents' positions, ``N1`` rows of ``N2`` points; the surface
  is their bilinear interpolation.

Obstacles, ``margin``, ``time`` and ``solver`` are those of rods.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import (
    Field,
    field_validator,
    model_serializer,
    model_validator,
)
from pydantic_core import InitErrorDetails, ValidationError

from rodplan.dsl import geometry
from rodplan.dsl.limits import (
    MAX_BEZIER_POINTS,
    MAX_NAME_LENGTH,
    MAX_OBSTACLES,
    MAX_PROBLEM_POINTS,
)
from rodplan.dsl.models import (
    ORTHOGONALITY_TOLERANCE,
    Document,
    EulerAttitude,
    Model,
    Obstacle,
    OneOf,
    Solver,
    Time,
    _nonzero_unit,
    attitude_choice,
    is_sheet_data,
)
from rodplan.dsl.types import (
    Flag,
    Integer,
    NonNegativeNumber,
    Number,
    Pair,
    PositiveNumber,
    PositivePair,
    Text,
    Vector,
    describe,
    rule,
    shaped,
)

SURFACE_KEYS = ("plane", "cap", "cylinder", "patch", "grid")
"""The surface keys of a sheet's formations, in the order of the reference."""

MAX_SHEET_AGENTS = 1_000_000
"""Most agents of a sheet, N1 x N2 (as for rods, extraction is what grows)."""

MAX_SHEET_PLACES = 10_000
"""Most agents given one by one (``formation.sheet.places``): each is a YAML pair, read and
checked before any work (a grid of up to :data:`MAX_SHEET_AGENTS` costs two numbers)."""

MAX_SHEET_DEGREE = 8
"""Largest degree of each axis of a sheet's volume: the NLP grows like the product of the
three, so (8, 8, 8) is already 2187 control points per component."""


def _frame(axes: tuple[Any, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Two given directions made an orthonormal pair (the second against the first)."""
    u1, u2 = (np.asarray(axis, dtype=float) for axis in axes)
    n1, n2 = float(np.linalg.norm(u1)), float(np.linalg.norm(u2))
    if n1 <= 1e-12 or n2 <= 1e-12:
        raise rule("an axis must not be the zero vector")
    u1, u2 = u1 / n1, u2 / n2
    dot = float(u1 @ u2)
    if abs(dot) > ORTHOGONALITY_TOLERANCE:
        raise rule("the axes are not orthogonal", found=f"|e1 . e2| = {abs(dot):.3g}",
                   expected=f"at most {ORTHOGONALITY_TOLERANCE:g}")
    u2 = u2 - dot * u1
    return u1, u2 / np.linalg.norm(u2)


Axes = Annotated[tuple[Vector, Vector], shaped(2, what="vectors")]


class Plane(Model):
    """A flat rectangle ``center + (s1 - L1/2) e1 + (s2 - L2/2) e2``."""

    kind: ClassVar[str] = "plane"
    center: Vector
    """The centre of the rectangle (m)."""
    axes: Axes = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    """[e1, e2]: the directions of s1 and s2 (normalized; orthogonal within 1e-2, e2 then
    orthogonalized). Default [[1, 0, 0], [0, 1, 0]]: a level sheet."""

    @field_validator("axes")
    @classmethod
    def _orthonormal(cls, axes: Any) -> Any:
        e1, e2 = _frame(axes)
        return (tuple(map(float, e1)), tuple(map(float, e2)))

    def point(self, x: np.ndarray, y: np.ndarray, size: tuple[float, float]) -> np.ndarray:
        """Points at the reference coordinates ``x in [0, L1]``, ``y in [0, L2]``."""
        e1, e2 = (np.asarray(a) for a in self.axes)
        return (np.asarray(self.center) + (x - size[0] / 2)[..., None] * e1
                + (y - size[1] / 2)[..., None] * e2)


class _AroundAxis(Model):
    """A surface about an ``axis`` with a ``reference`` direction orthogonal to it (a cap's
    pole and a cylinder's axis): the frame ``(axis, e1, e2)`` they are drawn in."""

    @model_validator(mode="after")
    def _reference_not_axis(self) -> _AroundAxis:
        if np.linalg.norm(self._in_plane()) <= 1e-9:
            raise rule("the reference direction must not be parallel to the axis",
                       path=("reference",))
        return self

    def _in_plane(self) -> np.ndarray:
        axis = np.asarray(self.axis)  # type: ignore[attr-defined]
        reference = np.asarray(self.reference)  # type: ignore[attr-defined]
        return reference - float(reference @ axis) * axis

    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(axis, e1, e2)``: e1 the reference's unit part orthogonal to the axis,
        e2 = axis x e1."""
        axis = np.asarray(self.axis)  # type: ignore[attr-defined]
        e1 = self._in_plane()
        e1 = e1 / np.linalg.norm(e1)
        return axis, e1, np.cross(axis, e1)


class Cap(_AroundAxis):
    """A spherical cap: the sheet wrapped onto the sphere of ``center`` and ``radius`` by the
    exponential map at the pole ``center + radius axis`` (the distance of every point of the
    sheet from its centre is kept along the sphere, so the cap stretches by at most 1)."""

    kind: ClassVar[str] = "cap"
    center: Vector
    """The sphere's centre (m)."""
    radius: PositiveNumber
    """The sphere's radius (m); the sheet's half diagonal must be below pi times it."""
    axis: Vector = (0.0, 0.0, 1.0)
    """The direction from the centre to the pole, where the sheet's centre sits (normalized;
    default up)."""
    reference: Vector = (1.0, 0.0, 0.0)
    """The direction s1 runs in at the pole (its part orthogonal to `axis`, normalized;
    default the world x axis)."""

    _unit_axis = field_validator("axis")(classmethod(lambda cls, v: _nonzero_unit(v)))

    def point(self, x: np.ndarray, y: np.ndarray, size: tuple[float, float]) -> np.ndarray:
        a, e1, e2 = self.frame()
        u, v = x - size[0] / 2, y - size[1] / 2
        rho = np.hypot(u, v)
        angle = rho / self.radius
        # sin(rho / R) / rho, smooth at the pole
        ratio = np.where(rho > 1e-12, np.sin(angle) / np.where(rho > 1e-12, rho, 1.0),
                         1.0 / self.radius)
        return (np.asarray(self.center) + self.radius * (
            (ratio * u)[..., None] * e1 + (ratio * v)[..., None] * e2
            + np.cos(angle)[..., None] * a))


class Cylinder(_AroundAxis):
    """The sheet rolled onto a cylinder: s1 runs around the axis (an arc of length L1), s2
    along it; the sheet's centre sits at ``center + radius reference``."""

    kind: ClassVar[str] = "cylinder"
    center: Vector
    """A point of the axis, level with the sheet's centre (m)."""
    radius: PositiveNumber
    """The cylinder's radius (m)."""
    axis: Vector = (0.0, 1.0, 0.0)
    """The cylinder's axis, along which s2 runs (normalized; default the world y axis)."""
    reference: Vector = (0.0, 0.0, 1.0)
    """From the axis to the sheet's centre (its part orthogonal to `axis`; default up)."""

    _unit_axis = field_validator("axis")(classmethod(lambda cls, v: _nonzero_unit(v)))

    def point(self, x: np.ndarray, y: np.ndarray, size: tuple[float, float]) -> np.ndarray:
        a, e1, e2 = self.frame()
        angle = (x - size[0] / 2) / self.radius
        return (np.asarray(self.center) + self.radius * (np.cos(angle)[..., None] * e1
                                                          + np.sin(angle)[..., None] * e2)
                + (y - size[1] / 2)[..., None] * a)


def _grid_of_points(value: Any, what: str) -> Any:
    """A list of rows of 3-vectors, all rows as long, at least 2 x 2."""
    if not isinstance(value, list | tuple) or len(value) < 2:
        raise rule(f"{what} needs at least 2 rows", found=describe(value),
                   expected="a list of rows, each a list of [x, y, z]")
    lengths = {len(row) if isinstance(row, list | tuple) else -1 for row in value}
    if len(lengths) != 1 or min(lengths) < 2:
        raise rule(f"every row of {what} needs the same number (>= 2) of points",
                   found="rows of " + ", ".join(str(n) for n in sorted(lengths)) + " points",
                   expected="rows of equal length")
    return value


PointGrid = tuple[tuple[Vector, ...], ...]


class _Points(Model):
    """A surface given by rows of points: a bare grid is shorthand for ``{points: ...}``."""

    @model_validator(mode="before")
    @classmethod
    def _bare(cls, value: Any) -> Any:
        return {"points": value} if isinstance(value, list | tuple) else value


class Patch(_Points):
    """A tensor-product Bezier patch: ``points[i][j]`` is the control point i along s1 and j
    along s2 (a bare grid is shorthand for `{points: ...}`)."""

    kind: ClassVar[str] = "patch"
    points: PointGrid
    """Rows of control points (m): at least 2 x 2, every row as long, at most 100 in all."""

    @field_validator("points", mode="before")
    @classmethod
    def _shape(cls, value: Any) -> Any:
        value = _grid_of_points(value, "a patch")
        if len(value) * len(value[0]) > MAX_BEZIER_POINTS:
            raise rule(f"a patch takes at most {MAX_BEZIER_POINTS} control points",
                       found=f"{len(value)} x {len(value[0])}")
        return value

    def point(self, x: np.ndarray, y: np.ndarray, size: tuple[float, float]) -> np.ndarray:
        grid = np.asarray(self.points, dtype=float)
        b1 = geometry.bernstein_basis(grid.shape[0] - 1, np.ravel(x / size[0]))
        b2 = geometry.bernstein_basis(grid.shape[1] - 1, np.ravel(y / size[1]))
        values = np.einsum("pi,pj,ijc->pc", b1, b2, grid)
        return values.reshape(*np.shape(x), 3)


class Grid(_Points):
    """The agents' positions: `agents[0]` rows of `agents[1]` points (a bare grid is shorthand
    for `{points: ...}`); the surface between them is bilinear."""

    kind: ClassVar[str] = "grid"
    points: PointGrid
    """Rows of points (m), one row per s1 place and one point per s2 place."""

    @field_validator("points", mode="before")
    @classmethod
    def _shape(cls, value: Any) -> Any:
        return _grid_of_points(value, "a grid")

    def point(self, x: np.ndarray, y: np.ndarray, size: tuple[float, float]) -> np.ndarray:
        grid = np.asarray(self.points, dtype=float)
        rows, cols = grid.shape[:2]
        u = np.clip(np.asarray(x) / size[0] * (rows - 1), 0, rows - 1)
        v = np.clip(np.asarray(y) / size[1] * (cols - 1), 0, cols - 1)
        i = np.minimum(np.floor(u).astype(int), rows - 2)
        j = np.minimum(np.floor(v).astype(int), cols - 2)
        a, b = (u - i)[..., None], (v - j)[..., None]
        return ((1 - a) * (1 - b) * grid[i, j] + a * (1 - b) * grid[i + 1, j]
                + (1 - a) * b * grid[i, j + 1] + a * b * grid[i + 1, j + 1])


SheetAttitude, _sheet_attitude_before = attitude_choice(("free", "surface"))


class SheetEdge(OneOf):
    """One edge of the volume, r(., ., 0) or r(., ., t_f): one surface key plus options."""

    plane: Plane = None  # type: ignore[assignment]
    """Surface: a flat rectangle `{center, axes}`. Give exactly one surface key."""
    cap: Cap = None  # type: ignore[assignment]
    """Surface: a spherical cap `{center, radius, axis, reference}`. Give exactly one surface
    key."""
    cylinder: Cylinder = None  # type: ignore[assignment]
    """Surface: the sheet rolled around an axis `{center, radius, axis, reference}`. Give
    exactly one surface key."""
    patch: Patch = None  # type: ignore[assignment]
    """Surface: a Bezier patch of a grid of control points. Give exactly one surface key."""
    grid: Grid = None  # type: ignore[assignment]
    """Surface: the agents' positions as rows of points. Give exactly one surface key."""
    attitude: SheetAttitude = "free"
    """The agents' orientation along the edge: `free` (default; not constrained), `surface`
    (the surface's own frame: d1 along r_s1, d3 its unit normal r_s1 x r_s2 normalized,
    d2 = d3 x d1) or `{euler: [roll, pitch, yaw]}` (rad, the same for every agent)."""
    at_rest: Flag = False
    """Whether the sheet is at rest along the edge: r_t = 0 and theta_t = 0 (default
    false)."""

    _attitude_kind = field_validator("attitude", mode="before")(
        classmethod(lambda cls, v: _sheet_attitude_before(v)))

    one_of: ClassVar[tuple[str, ...]] = SURFACE_KEYS
    one_of_message: ClassVar[str] = "a sheet's formation needs exactly one surface"

    surface_key = OneOf.given_key
    """The name of the surface key given."""
    surface = OneOf.given
    """The edge's surface model."""

    def points(self, x: np.ndarray, y: np.ndarray, size: tuple[float, float]) -> np.ndarray:
        """The surface at reference coordinates (arrays of one shape): ``(..., 3)``."""
        return self.surface.point(np.asarray(x, float), np.asarray(y, float), size)


class InitialSheetEdge(SheetEdge):
    """``formations.initial`` of a sheet: at rest by default, in the surface's frame."""

    attitude: SheetAttitude = "surface"
    """The agents' orientation along the edge: `free`, `surface` (default; the surface's
    own frame: d1 along r_s1, d3 its unit normal, d2 = d3 x d1) or
    `{euler: [roll, pitch, yaw]}` (rad, the same for every agent)."""
    at_rest: Flag = True
    """Whether the sheet is at rest along the edge: r_t = 0 and theta_t = 0 (default
    true)."""


class SheetFormations(Model):
    """The sheet's initial and final surfaces."""

    initial: InitialSheetEdge
    """r(s1, s2, 0): one surface key plus options (by default at rest)."""
    final: SheetEdge
    """r(s1, s2, t_f): one surface key plus options."""


AgentGrid = Annotated[tuple[Integer, Integer], shaped(2, what="integers")]


class SheetSize(Model):
    """``formation.sheet``: the reference rectangle and the agents on it."""

    size: PositivePair
    """[L1, L2]: the sheet's reference side lengths (m), along s1 and s2."""
    agents: AgentGrid = (5, 5)
    """[N1, N2]: agents on a grid, agent (i, j) at s = (i L1 / (N1 - 1), j L2 / (N2 - 1));
    each at least 2, at most 1 000 000 in all (default [5, 5]). It never changes the
    optimization problem."""
    places: Annotated[tuple[Pair, ...], Field(max_length=MAX_SHEET_PLACES,
                                              json_schema_extra={"minItems": 2})] | None = None
    """The agents one by one instead of a grid: [[s1, s2], ...] (m), each within
    [0, L1] x [0, L2], 2 to 10 000; agent k is the k-th. Not with `agents`."""

    @field_validator("agents")
    @classmethod
    def _count(cls, agents: tuple[int, int]) -> tuple[int, int]:
        if min(agents) < 2:
            raise rule("a sheet needs at least 2 agents along each side",
                       found=describe(list(agents)), expected="[N1, N2] with each >= 2")
        if agents[0] * agents[1] > MAX_SHEET_AGENTS:
            raise rule(f"a sheet takes at most {MAX_SHEET_AGENTS} agents",
                       found=f"{agents[0]} x {agents[1]} = {agents[0] * agents[1]}")
        return agents

    @model_validator(mode="after")
    def _places_on_the_sheet(self) -> SheetSize:
        if self.places is None:
            return self
        if "agents" in self.model_fields_set:
            raise rule("give the agents as a grid or as places, not both", path=("places",),
                       found="formation.sheet.agents and formation.sheet.places",
                       expected="one of them")
        if len(self.places) < 2:  # here, not a length rule: a bad item says it alone
            raise rule("a sheet needs at least 2 agents", path=("places",),
                       found=f"{len(self.places)} place{'s' if len(self.places) != 1 else ''}",
                       expected="at least 2 places")
        l1, l2 = self.size
        for index, (s1, s2) in enumerate(self.places):
            if not (0.0 <= s1 <= l1 and 0.0 <= s2 <= l2):
                raise rule("a place is off the sheet", path=("places", index),
                           found=f"[{s1:g}, {s2:g}]",
                           expected=f"within [0, {l1:g}] x [0, {l2:g}] (formation.sheet.size)")
        return self

    @model_serializer(mode="wrap")
    def _one_of_them(self, handler):
        """A dump holds the key that was meant: ``places`` without the default grid (so
        that it validates again, as a solution file's scenario must)."""
        data = handler(self)
        if self.places is not None:
            data.pop("agents", None)
        else:
            data.pop("places", None)
        return data

    @property
    def is_grid(self) -> bool:
        """Whether the agents sit on the ``agents`` grid (not given as ``places``)."""
        return self.places is None

    @property
    def count(self) -> int:
        """How many agents: N1 N2, or the number of places."""
        return self.agents[0] * self.agents[1] if self.is_grid else len(self.places)

    def describe_agents(self) -> str:
        """``"10 x 10 agents"``, or ``"7 agents (places)"``."""
        if self.is_grid:
            return f"{self.agents[0]} x {self.agents[1]} agents"
        return f"{self.count} agent{'s' if self.count != 1 else ''} (places)"


class SheetFormation(Model):
    """``formation`` of a sheet: the single key `sheet`."""

    sheet: SheetSize
    """A two-dimensional formation: `{size: [L1, L2], agents: [N1, N2]}` (or `places`
    instead of `agents`)."""

    def agent_places(self) -> np.ndarray:
        """Every agent's reference coordinates (s1, s2) in metres, ``(N, 2)``: the grid's in
        the order k = i N2 + j, or the given places in their order."""
        return sheet_places(self.sheet.size, self.sheet.agents, self.sheet.places)


def sheet_places(size, agents, places=None) -> np.ndarray:
    """The (s1, s2) of every agent, ``(N, 2)``: ``places`` when given, else the ``agents``
    grid [N1, N2] over ``size`` in the order k = i N2 + j."""
    if places is not None:
        return np.asarray(places, dtype=float).reshape(-1, 2)
    s1 = np.linspace(0.0, size[0], agents[0])
    s2 = np.linspace(0.0, size[1], agents[1])
    return np.stack(np.meshgrid(s1, s2, indexing="ij"), axis=-1).reshape(-1, 2)


class SheetBounds(Model):
    """The sheet's feasibility bounds, each certified on the whole continuum.

    The stretch of material direction i is ``|r_si|`` (1 at the reference size), the shear
    ``|r_s1 . r_s2|`` (the cosine of the angle between the material lines, times their
    stretches), the bending of material direction i the curvature of its lines, bounded by
    ``|r_sisi| / stretch_min^2``.  The agents' attitude R(theta) is a field of its own
    (Z-Y-X Euler angles theta, a Bernstein volume like r); its angular velocity is
    ``omega = J(theta) theta_t``."""

    stretch: PositivePair
    """[lo, hi]: |r_s1| and |r_s2| within these at every point and time (0 < lo <= hi): lo
    keeps neighbours apart along both material directions."""
    shear: NonNegativeNumber | None = None
    """The largest |r_s1 . r_s2| (default: none)."""
    bending: PositiveNumber
    """The largest curvature of the material lines along s1 and along s2 (1/m)."""
    speed: PositiveNumber
    """The largest speed |r_t| of every point (m/s)."""
    angular_rate: PositiveNumber | None = None
    """The largest angular rate |omega| of every agent's attitude (rad/s, default: none)."""
    pitch: Annotated[Number, Field(gt=0, lt=math.pi / 2)] = math.radians(80.0)
    """The Z-Y-X pitch of every agent stays within [-pitch, pitch] (rad, default 80deg; below
    90deg: it keeps the Euler angles clear of gimbal lock, and the certified angular rate
    uses it)."""

    @model_validator(mode="after")
    def _consistent(self) -> SheetBounds:
        lo, hi = self.stretch
        if lo > hi:
            raise rule("the stretch bounds are reversed", path=("stretch",),
                       found=f"[{lo:g}, {hi:g}]", expected="[lo, hi] with lo <= hi")
        return self


class SheetCostTerm(Model):
    """A weighted cost term."""

    weight: NonNegativeNumber = 1.0
    """The term's weight (>= 0, default 1)."""

    @model_validator(mode="before")
    @classmethod
    def _shorthand(cls, value: Any) -> Any:
        return {"weight": value} if isinstance(value, int | float | str) else value


class SheetCost(Model):
    """The sheet's cost terms, summed (default `{time: 1, energy: 0.01, rotation: 0.01}`)."""

    time: SheetCostTerm | None = None
    """The horizon t_f (s). A weight, or `{weight}`."""
    energy: SheetCostTerm | None = None
    """The motion's energy: the integral over the sheet and time of |r_t|^2, divided by
    L1 L2, bounded above by the mean of the squared control points of r_t (what the NLP
    minimizes). A weight, or `{weight}`."""
    rotation: SheetCostTerm | None = None
    """The attitude's motion: the integral over the sheet and time of |theta_t|^2 (the Euler
    angles' rates), divided by L1 L2, bounded above as for `energy`. A weight, or
    `{weight}`."""


SheetDegree = Annotated[tuple[Integer, Integer, Integer], shaped(3, what="integers")]


class SheetDiscretization(Model):
    """The volume's degrees and the cells its certified rows are written on."""

    degree: SheetDegree = (4, 4, 4)
    """[m1, m2, n]: the degree along s1, s2 and t (each 2 to 8, default [4, 4, 4])."""
    cells: SheetDegree = (1, 1, 1)
    """[p1, p2, q]: the obstacle rows' cells along s1, s2 and t, each with its own separating
    field (each 1 to 4, default [1, 1, 1])."""

    @field_validator("degree")
    @classmethod
    def _degree(cls, value: tuple[int, int, int]) -> tuple[int, int, int]:
        if not all(2 <= d <= MAX_SHEET_DEGREE for d in value):
            raise rule("every degree of a sheet must be between 2 and "
                       f"{MAX_SHEET_DEGREE}", found=describe(list(value)))
        return value

    @field_validator("cells")
    @classmethod
    def _cells(cls, value: tuple[int, int, int]) -> tuple[int, int, int]:
        if not all(1 <= c <= 4 for c in value):
            raise rule("every count of cells must be between 1 and 4",
                       found=describe(list(value)))
        return value


class SheetScenario(Document):
    """A sheet's manoeuvre: the language of rods with a surface for a curve."""

    name: Annotated[Text, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
                                max_length=MAX_NAME_LENGTH)] = "scenario"
    """A short identifier, used for output folders (as for rods). Default: the file's
    stem."""
    description: Text = ""
    """Free text (default empty)."""
    formation: SheetFormation
    """`{sheet: {size: [L1, L2], agents: [N1, N2]}}`."""
    formations: SheetFormations
    """The `initial` and `final` surfaces, each one surface key plus options."""
    obstacles: Annotated[tuple[Obstacle, ...], Field(max_length=MAX_OBSTACLES)] = ()
    """Convex obstacles, as for rods; every point of the sheet, at every time, keeps its
    margin from each."""
    margin: NonNegativeNumber = 0.0
    """The safety margin added to every obstacle (m, default 0)."""
    bounds: SheetBounds
    """The sheet's bounds: stretch, shear, bending, speed, angular rate."""
    time: Time = Time()
    """The time horizon t_f: fixed, or free within bounds (default `{horizon: free}`)."""
    cost: SheetCost = SheetCost(time=SheetCostTerm(weight=1.0),
                                energy=SheetCostTerm(weight=0.01),
                                rotation=SheetCostTerm(weight=0.01))
    """Weighted cost terms (default `{time: 1, energy: 0.01, rotation: 0.01}`)."""
    discretization: SheetDiscretization = SheetDiscretization()
    """The volume's degrees and cells."""
    solver: Solver = Solver()
    """The NLP backend and its options (default `{name: ipopt}`)."""

    kind: ClassVar[str] = "sheet"

    @model_validator(mode="after")
    def _usable_edges(self) -> SheetScenario:
        """Every edge fits the sheet: a cap's sphere takes its half diagonal, a grid holds
        one point per agent (each problem reported, not only the first)."""
        (l1, l2), agents = self.formation.sheet.size, self.formation.sheet.agents
        problems = []
        for key in ("initial", "final"):
            surface = getattr(self.formations, key).surface
            if isinstance(surface, Cap) and math.hypot(l1, l2) / 2 >= math.pi * surface.radius:
                problems.append(rule(
                    "the sheet does not fit on the cap's sphere",
                    path=("formations", key, "cap", "radius"),
                    found=f"a half diagonal of {math.hypot(l1, l2) / 2:g} m",
                    expected=f"a radius above {math.hypot(l1, l2) / (2 * math.pi):.4g} m"))
            if isinstance(surface, Grid) and not self.formation.sheet.is_grid:
                problems.append(rule(
                    "a grid surface needs the agents as a grid",
                    path=("formations", key, "grid"), found="formation.sheet.places",
                    expected="formation.sheet.agents: [N1, N2] (or another surface)"))
            elif isinstance(surface, Grid):
                rows, cols = len(surface.points), len(surface.points[0])
                if (rows, cols) != tuple(agents):
                    problems.append(rule(
                        "a grid must hold one point per agent",
                        path=("formations", key, "grid"), found=f"{rows} x {cols} points",
                        expected=f"{agents[0]} x {agents[1]} (formation.sheet.agents)"))
        if problems:
            raise ValidationError.from_exception_data("SheetScenario", [
                InitErrorDetails(type=problem, loc=(), input=None) for problem in problems])
        return self

    @model_validator(mode="after")
    def _room_to_move(self) -> SheetScenario:
        """Each edge at rest pins two layers of control points along t: with both at rest
        the degree in t must leave them apart (n >= 3)."""
        n = self.discretization.degree[2]
        if self.formations.initial.at_rest and self.formations.final.at_rest and n < 3:
            raise rule("with both formations at rest the degree in t must be at least 3",
                       path=("discretization", "degree"), found=f"n = {n}",
                       expected="[m1, m2, n] with n >= 3 (or one edge not at rest)")
        return self

    @model_validator(mode="after")
    def _within_limits(self) -> SheetScenario:
        """The rows stay within :data:`~dsl.limits.MAX_PROBLEM_POINTS` bounded control
        points (checked before anything is built)."""
        points = self.bounded_points
        if points > MAX_PROBLEM_POINTS:
            raise rule(
                f"the problem would bound {points} control points, more than the limit of "
                f"{MAX_PROBLEM_POINTS}", path=("discretization",),
                found=f"degree {list(self.discretization.degree)}, cells "
                      f"{list(self.discretization.cells)}, {len(self.obstacles)} obstacles",
                expected="a lower degree, fewer cells or fewer obstacles")
        return self

    @property
    def bounded_points(self) -> int:
        """Control points the rows bound, at most: the product volumes of degrees one above
        the volume's, for the ten families of bounds and each obstacle in each cell, and
        the shear's product."""
        m1, m2, n = self.discretization.degree
        p1, p2, q = self.discretization.cells
        product = (m1 + 2) * (m2 + 2) * (n + 2)
        shear = (2 * m1) * (2 * m2) * (2 * n + 1) if self.bounds.shear is not None else 0
        return product * (10 + p1 * p2 * q * len(self.obstacles)) + shear

    @property
    def size(self) -> tuple[float, float]:
        """(L1, L2)."""
        return tuple(map(float, self.formation.sheet.size))  # type: ignore[return-value]


def sheet_edge_points(scenario: SheetScenario, key: str, x: np.ndarray,
                      y: np.ndarray) -> np.ndarray:
    """The surface of ``formations.<key>`` at reference coordinates (m)."""
    return getattr(scenario.formations, key).points(x, y, scenario.size)


__all__ = [
    "SURFACE_KEYS",
    "Cap",
    "Cylinder",
    "Grid",
    "Patch",
    "Plane",
    "SheetBounds",
    "SheetEdge",
    "SheetScenario",
    "is_sheet_data",
    "sheet_edge_points",
]


EDGE_SAMPLES = 41
"""Samples along each side where ``check_sheet`` judges an edge surface."""


def check_sheet(scenario: SheetScenario) -> list:
    """The pre-solve checks of a sheet, as ``dsl.check`` for rods: an edge surface whose own
    stretch is outside ``bounds.stretch``, or that an obstacle (with its margin, where it
    is at t = 0, or at T for a fixed horizon) reaches, makes the problem infeasible: an
    error; so is a ``solver.initial_guess`` (a rod's warm-start file).  Returns
    :class:`~dsl.errors.Diagnostic` items placed in the file."""
    from rodplan.dsl.check import _Reporter
    from rodplan.dsl.errors import sort_diagnostics

    diagnostics: list = []
    report = _Reporter(scenario, diagnostics)  # type: ignore[arg-type]
    l1, l2 = scenario.size
    lo, hi = scenario.bounds.stretch
    if scenario.solver.initial_guess != "interpolate":
        report("error", ("solver", "initial_guess"),
               "a sheet starts from its edges blended in time; it takes no other start",
               found=repr(scenario.solver.initial_guess), expected="'interpolate' (the default)")
    x, y = np.meshgrid(np.linspace(0, l1, EDGE_SAMPLES), np.linspace(0, l2, EDGE_SAMPLES),
                       indexing="ij")
    h1, h2 = l1 / (EDGE_SAMPLES - 1), l2 / (EDGE_SAMPLES - 1)
    for key in ("initial", "final"):
        edge = getattr(scenario.formations, key)
        points = edge.points(x, y, scenario.size)
        stretches = [np.linalg.norm(np.diff(points, axis=0), axis=-1) / h1,
                     np.linalg.norm(np.diff(points, axis=1), axis=-1) / h2]
        least = min(float(s.min()) for s in stretches)
        most = max(float(s.max()) for s in stretches)
        if least < lo * (1 - 1e-3) or most > hi * (1 + 1e-3):
            report("error", ("formations", key, edge.surface_key),
                   "the surface's own stretch is outside bounds.stretch, so the problem is "
                   "infeasible", found=f"stretch from {least:.4g} to {most:.4g}",
                   expected=f"within [{lo:g}, {hi:g}] (another size, or wider bounds)")
        _check_attitude(report, scenario, key, points)
        at = 0.0 if key == "initial" else (None if scenario.time.is_free
                                           else float(scenario.time.horizon))
        if at is None:
            continue
        for index, obstacle in enumerate(scenario.obstacles):
            shape = obstacle.shape
            seen = geometry.relative_points(shape, points.reshape(-1, 3),
                                            np.full(points.size // 3, at))
            clearance = float(geometry.obstacle_distance(shape, seen).min())
            margin = scenario.obstacle_margin(obstacle)
            if clearance < margin:
                report("error", ("obstacles", index),
                       f"the obstacle reaches the {key} surface (t = {at:g} s), so the "
                       "problem is infeasible", found=f"clearance {clearance:.4g} m",
                       expected=f"at least the margin {margin:g} m")
    return sort_diagnostics(diagnostics)


def _check_attitude(report, scenario: SheetScenario, key: str, points: np.ndarray) -> None:
    """An edge's attitude must be one the plan can hold: ``{euler}`` within
    ``bounds.pitch``; ``surface`` needs a normal at every sample and its frame's pitch
    (``-asin`` of d1's vertical part, d1 along s1) within ``bounds.pitch``."""
    edge = getattr(scenario.formations, key)
    limit = float(scenario.bounds.pitch)
    path = ("formations", key, "attitude")
    if isinstance(edge.attitude, EulerAttitude):
        pitch = abs(float(edge.attitude.euler[1]))
        if pitch >= limit:
            report("error", path, "the attitude's pitch is outside bounds.pitch, so the "
                   "problem is infeasible", found=f"{math.degrees(pitch):.4g} deg",
                   expected=f"below {math.degrees(limit):.4g} deg")
        return
    if edge.attitude != "surface":
        return
    a = np.diff(points, axis=0)[:, :-1]
    b = np.diff(points, axis=1)[:-1]
    normal = np.cross(a, b)
    length, area = np.linalg.norm(a, axis=-1), np.linalg.norm(normal, axis=-1)
    if length.min() <= 1e-12 or area.min() <= 1e-9 * length.max() ** 2:
        report("error", path, "the surface has no normal somewhere, so attitude: surface has "
               "no frame there",
               found="material lines that vanish or are parallel",
               expected="a surface with a normal everywhere, or attitude: free or {euler}")
        return
    pitch = float(np.abs(np.arcsin(np.clip(a[..., 2] / length, -1.0, 1.0))).max())
    if pitch >= limit:
        report("error", path, "the surface's frame (d1 along s1) pitches beyond bounds.pitch, "
               "so the problem is infeasible", found=f"{math.degrees(pitch):.4g} deg",
               expected=f"below {math.degrees(limit):.4g} deg (a level s1, a larger "
                        "bounds.pitch, or attitude: free or {euler})")
