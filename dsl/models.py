"""Frozen pydantic models of the whole scenario language (see the language reference).

Every model forbids unknown keys.  Units are SI (m, s, rad).  Validation
normalizes: numbers are evaluated, directions made unit, ellipse axes
orthogonalized, bare-list shorthands expanded and defaults that depend on
other keys filled in (:class:`Scenario` does the last), so that
``Scenario.model_validate(scenario.model_dump(mode="json"))`` gives the same
dump back.  Optional keys left unset are omitted from dumps.
"""

from __future__ import annotations

import math
import sys
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    ValidationInfo,
    field_validator,
    model_serializer,
    model_validator,
)
from pydantic.json_schema import GetJsonSchemaHandler, JsonSchemaValue
from pydantic_core import CoreSchema, InitErrorDetails, PydanticCustomError, ValidationError

from rodplan.dsl import geometry
from rodplan.dsl.docstrings import field_docstring
from rodplan.dsl.errors import KeyPath
from rodplan.dsl.limits import (
    ADAPTIVE_PATCHES,
    MAX_AGENTS,
    MAX_BEZIER_POINTS,
    MAX_BOUNDED_POINTS,
    MAX_COORDINATE,
    MAX_DEGREE,
    MAX_ELEVATED_DEGREE,
    MAX_HORIZON,
    MAX_NAME_LENGTH,
    MAX_OBSTACLES,
    MAX_PATCHES,
    MAX_POLYTOPE_VERTICES,
    MAX_PROBLEM_POINTS,
    MAX_SPLIT,
    MIN_SIZE,
    SEPARATION_FAMILIES,
)
from rodplan.dsl.solver_options import (
    BACKENDS,
    OPTIONS,
    InvalidOptions,
    json_schema,
    validate_options,
)
from rodplan.dsl.types import (
    INTEGER_SCHEMA,
    NUMBER_SCHEMA,
    Fit,
    Flag,
    Formulation,
    Integer,
    NonNegativeNumber,
    Number,
    Pair,
    Parameterization,
    PositiveNumber,
    PositivePair,
    Text,
    Vector,
    choice_validator,
    closest,
    describe,
    point_list,
    rule,
    shaped,
    to_integer,
    to_number,
)
from rodplan.dsl.yaml_source import SourceMap, SourcePosition

ORTHOGONALITY_TOLERANCE = 1e-2
"""Largest |u1 . u2| (after normalization) accepted for ``ellipse.axes``."""
CONSISTENCY_TOLERANCE = 1e-3
"""Relative tolerance between redundant helix keys (pitch/slope, turns/length)."""

TwoOrMorePoints = point_list(2)
FourOrMorePoints = point_list(4)


def _at_least_min_size(value: float) -> float:
    if value < MIN_SIZE:
        raise rule(f"smaller than the limit of {MIN_SIZE:g} m", found=repr(value),
                   expected=f"at least {MIN_SIZE:g} m")
    return value


Size = Annotated[PositiveNumber, AfterValidator(_at_least_min_size)]
"""An obstacle's radius, semi-axis or edge (m): > 0 and at least
:data:`~dsl.limits.MIN_SIZE`."""
SizeTriple = Annotated[tuple[Size, Size, Size], shaped(3, what="numbers")]
Seconds = Annotated[PositiveNumber, Field(le=MAX_HORIZON)]
"""A time (s) > 0 and at most :data:`~dsl.limits.MAX_HORIZON`."""

UNION_TAGS = frozenset({"~name", "~euler", "~distance", "~ellipsoid"})
"""Tags of the tagged unions: pydantic puts them in error locations; they are not keys."""
MINIMUM_CURVE_LENGTH = 1e-9
"""Shortest curve accepted (m)."""

CURVE_KEYS = ("line", "arc", "ellipse", "helix", "bezier", "points")
SHAPE_KEYS = ("sphere", "ellipsoid", "box", "polytope", "halfspace")



def is_sheet(scenario: Any) -> bool:
    """Whether ``scenario`` is a ``dsl.sheet.SheetScenario``, without importing ``dsl.sheet``
    (until it is imported, no sheet exists)."""
    module = sys.modules.get("rodplan.dsl.sheet")
    return module is not None and isinstance(scenario, module.SheetScenario)


def is_sheet_data(data: Any) -> bool:
    """Whether plain scenario data describes a sheet (its ``formation`` has ``sheet``:
    ``dsl.sheet``'s models, which a rod's run does not import)."""
    return (isinstance(data, dict) and isinstance(data.get("formation"), dict)
            and "sheet" in data["formation"])


class Model(BaseModel):
    """Base of every model: frozen, unknown keys forbidden, unset optionals not dumped."""

    model_config = ConfigDict(frozen=True, extra="forbid", validate_default=False)
    """Each field's docstring (the string after it) is its description in the JSON Schema,
    which editors show on hover (``dsl.schema`` reads them through ``dsl.docstrings``);
    ``tests/dsl/test_dsl_schema.py`` requires one for every key."""

    @model_serializer(mode="wrap")
    def _omit_unset(self, handler: Any) -> Any:
        data = handler(self)
        if isinstance(data, dict):
            for name, info in type(self).model_fields.items():
                if info.default is None and data.get(name, 0) is None:
                    del data[name]
        return data

    def _set(self, name: str, value: Any) -> None:
        """Replace a field during validation (the model is frozen afterwards)."""
        object.__setattr__(self, name, value)


def _nonzero_unit(value: tuple[float, float, float]) -> tuple[float, float, float]:
    if float(np.linalg.norm(value)) <= 1e-12:
        raise rule("a direction must not be the zero vector", found=describe(list(value)))
    return geometry.unit(value)


# --------------------------------------------------------------------------- curves


class OneOf(Model):
    """A mapping that takes exactly one of the keys ``one_of`` (a curve, a shape)."""

    one_of: ClassVar[tuple[str, ...]] = ()
    one_of_message: ClassVar[str] = ""

    @model_validator(mode="after")
    def _exactly_one(self) -> OneOf:
        given = [key for key in self.one_of if getattr(self, key) is not None]
        if len(given) != 1:
            raise rule(
                self.one_of_message,
                found="none" if not given else ", ".join(f"'{key}'" for key in given),
                expected="one of " + ", ".join(f"'{key}'" for key in self.one_of),
            )
        return self

    @property
    def given_key(self) -> str:
        """The one key of :attr:`one_of` that is given."""
        return next(key for key in self.one_of if getattr(self, key) is not None)

    @property
    def given(self) -> Any:
        """The model under the one given key."""
        return getattr(self, self.given_key)


class Line(Model):
    """Straight segment from ``start`` to ``end``."""

    kind: ClassVar[str] = "line"
    start: Vector
    """The point at s = 0 (m)."""
    end: Vector
    """The point at s = s_f (m), different from `start`."""

    @field_validator("end")
    @classmethod
    def _distinct(cls, end: tuple[float, ...], info: ValidationInfo) -> tuple[float, ...]:
        if info.data.get("start") == end:
            raise rule("a line needs two different end points")
        return end


class Arc(Model):
    """Circular arc c + radius (cos a e1 + sin a e2), a from start_angle to end_angle."""

    kind: ClassVar[str] = "arc"
    center: Vector
    """The circle's centre c (m)."""
    radius: PositiveNumber
    """The circle's radius (m), > 0."""
    normal: Vector
    """The normal of the circle's plane (any non-zero vector; normalized on load);
    e2 = normal x e1."""
    start_angle: Number
    """The angle a at s = 0 (rad, e.g. `pi/2` or `90deg`), from e1 towards e2."""
    end_angle: Number
    """The angle a at s = s_f (rad, e.g. `-3*pi/4` or `-135deg`), different from
    `start_angle`; smaller than it, the arc turns clockwise about `normal`."""
    reference: Vector | None = None
    """The in-plane direction of angle 0: e1 is `reference` projected onto the plane and
    normalized (it must not be parallel to `normal`). Default: the world x axis, or the world
    y axis when the normal's x component exceeds 0.9 in magnitude."""

    _unit_normal = field_validator("normal")(classmethod(lambda cls, v: _nonzero_unit(v)))

    @field_validator("end_angle")
    @classmethod
    def _sweeps(cls, end: float, info: ValidationInfo) -> float:
        if info.data.get("start_angle") == end:
            raise rule("the arc must sweep a non-zero angle (start_angle == end_angle)")
        return end

    @field_validator("reference")
    @classmethod
    def _in_plane(cls, reference: Any, info: ValidationInfo) -> Any:
        return _check_reference(reference, info.data.get("normal"))


def _check_reference(reference: Any, normal: Any) -> Any:
    if reference is not None and normal is not None:
        n = np.asarray(normal, dtype=float)
        r = np.asarray(reference, dtype=float)
        if np.linalg.norm(r - np.dot(r, n) * n) <= 1e-9 * max(float(np.linalg.norm(r)), 1e-300):
            raise rule("the reference direction must not be parallel to the normal/axis")
    return reference


class Ellipse(Model):
    """Ellipse arc c + a cos(th) u1 + b sin(th) u2, th from theta0 to theta1."""

    kind: ClassVar[str] = "ellipse"
    center: Vector
    """The ellipse's centre c (m)."""
    semi_axes: PositivePair
    """[a, b]: the semi-axes along u1 and u2 (m), each > 0."""
    axes: Annotated[tuple[Vector, Vector], shaped(2, what="vectors")]
    """[u1, u2]: the directions of the semi-axes, normalized on load; they must be orthogonal
    within 1e-2 after normalization (u2 is then orthogonalized against u1, which `check`
    notes)."""
    angles: Pair
    """[theta0, theta1]: the angle th at s = 0 and at s = s_f (rad, e.g. `-pi/2`, `90deg`);
    they must differ."""
    _orthogonalized: float = PrivateAttr(default=0.0)

    @field_validator("axes")
    @classmethod
    def _orthogonal(cls, axes: tuple[Any, Any]) -> tuple[Any, Any]:
        u1, u2 = (np.asarray(axis, dtype=float) for axis in axes)
        n1, n2 = float(np.linalg.norm(u1)), float(np.linalg.norm(u2))
        if n1 <= 1e-12 or n2 <= 1e-12:
            raise rule("an axis must not be the zero vector")
        dot = abs(float(u1 @ u2)) / (n1 * n2)
        if dot > ORTHOGONALITY_TOLERANCE:
            raise rule(
                "the axes are not orthogonal",
                found=f"|u1 . u2| = {dot:.3g} after normalization",
                expected=f"at most {ORTHOGONALITY_TOLERANCE:g}",
            )
        return axes

    @field_validator("angles")
    @classmethod
    def _sweeps(cls, angles: tuple[float, float]) -> tuple[float, float]:
        if angles[0] == angles[1]:
            raise rule("the angles must differ")
        return angles

    @model_validator(mode="after")
    def _normalize(self) -> Ellipse:
        u1 = np.asarray(geometry.unit(self.axes[0]))
        u2 = np.asarray(geometry.unit(self.axes[1]))
        dot = float(u1 @ u2)
        if abs(dot) > 1e-12:
            u2 = np.asarray(geometry.unit(u2 - dot * u1))
            self._orthogonalized = dot
        self._set("axes", (_tuple(u1), _tuple(u2)))
        return self

    @property
    def orthogonalized(self) -> float:
        """|u1 . u2| of the given (normalized) axes when u2 was corrected, else 0."""
        return abs(self._orthogonalized)


def _tuple(array: Any) -> tuple[float, float, float]:
    return (float(array[0]), float(array[1]), float(array[2]))


class Helix(Model):
    """Right-handed helix about ``axis``; ``pitch`` is the rise per turn (m)."""

    kind: ClassVar[str] = "helix"
    center: Vector
    """A point on the axis at the start (m): the helix starts at
    center + radius (cos(phase) e1 + sin(phase) e2)."""
    axis: Vector
    """The direction of the axis (any non-zero vector; normalized on load): the helix rises
    along it, turning right-handed about it."""
    radius: PositiveNumber
    """The helix's radius (m), > 0."""
    pitch: PositiveNumber | None = None
    """The rise along the axis per turn (m), > 0. Give `pitch` or `slope` (both only if they
    agree within 1e-3); default: from `slope`."""
    slope: Annotated[Number, Field(gt=0, lt=math.pi / 2)] | None = None
    """The helix's angle to the plane normal to the axis (rad, in (0, pi/2), e.g. `10deg`):
    tan(slope) = pitch / (2 pi radius). Give `pitch` or `slope`; default: from `pitch`."""
    turns: PositiveNumber | None = None
    """How many turns the helix makes, > 0. Give `turns` or `length` (both only if they agree
    within 1e-3), or neither; default: from `length`."""
    length: PositiveNumber | None = None
    """The helix's arc length (m), > 0. Default: from `turns`, else s_f (`formation.length`,
    which an initial helix without `turns` then needs)."""
    phase: Number = 0.0
    """The angle at the start, from e1 towards e2 (rad, e.g. `pi/2` or `90deg`; default 0)."""
    reference: Vector | None = None
    """The direction of angle 0 about the axis: e1 is `reference` projected onto the plane
    normal to the axis and normalized (it must not be parallel to `axis`). Default: the world
    x axis, or the world y axis when the axis's x component exceeds 0.9 in magnitude."""

    _unit_axis = field_validator("axis")(classmethod(lambda cls, v: _nonzero_unit(v)))

    @field_validator("reference")
    @classmethod
    def _in_plane(cls, reference: Any, info: ValidationInfo) -> Any:
        return _check_reference(reference, info.data.get("axis"))

    @model_validator(mode="after")
    def _complete(self) -> Helix:
        circumference = 2.0 * math.pi * self.radius
        if self.pitch is None and self.slope is None:
            raise rule("a helix needs 'pitch' or 'slope'", expected="'pitch' (m) or 'slope' (rad)")
        if self.pitch is not None and self.slope is not None:
            implied = circumference * math.tan(self.slope)
            if abs(implied - self.pitch) > CONSISTENCY_TOLERANCE * self.pitch:
                raise rule(
                    "'pitch' and 'slope' disagree",
                    path=("slope",),
                    found=f"slope {self.slope:.6g} (a pitch of {implied:.6g} m)",
                    expected=f"atan(pitch / (2 pi radius)) = "
                    f"{math.atan(self.pitch / circumference):.6g}",
                )
        pitch = self.pitch if self.pitch is not None else circumference * math.tan(self.slope)
        self._set("pitch", pitch)
        self._set("slope", math.atan(pitch / circumference))
        per_turn = 2.0 * math.pi * geometry.helix_speed(self.radius, pitch)
        if self.turns is not None and self.length is not None:
            implied = self.turns * per_turn
            if abs(implied - self.length) > CONSISTENCY_TOLERANCE * self.length:
                raise rule(
                    "'turns' and 'length' disagree",
                    path=("turns",),
                    found=f"{self.turns:.6g} turns ({implied:.6g} m)",
                    expected=f"length / {per_turn:.6g} m per turn = {self.length / per_turn:.6g}",
                )
        if self.turns is not None and self.length is None:
            self._set("length", self.turns * per_turn)
        if self.length is not None:
            self._set("turns", self.length / per_turn)
        if self.reference is None:
            self._set("reference", _tuple(geometry.default_reference(self.axis)))
        return self

    def with_length(self, length: float) -> Helix:
        """A copy with ``length`` set (and ``turns`` to match)."""
        per_turn = 2.0 * math.pi * geometry.helix_speed(self.radius, float(self.pitch))
        return self.model_copy(update={"length": length, "turns": length / per_turn})


def _bare_points(data: Any) -> Any:
    return {"points": data} if isinstance(data, list) else data


def _list_or_model_schema(
    core_schema: CoreSchema, handler: GetJsonSchemaHandler
) -> JsonSchemaValue:
    schema = handler(core_schema)
    points = handler.resolve_ref_schema(schema)["properties"]["points"]
    return {"anyOf": [schema, {k: v for k, v in points.items() if k != "title"}]}


class PointList(Model):
    """A curve given by a list of points, for which a bare list is shorthand."""

    points: TwoOrMorePoints
    """The curve's points (m), at least 2."""

    _shorthand = model_validator(mode="before")(classmethod(lambda cls, d: _bare_points(d)))

    @classmethod
    def __get_pydantic_json_schema__(
        cls, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        return _list_or_model_schema(core_schema, handler)


class Bezier(PointList):
    """Bezier curve of its control points (degree = count - 1); a bare list is shorthand."""

    kind: ClassVar[str] = "bezier"
    points: TwoOrMorePoints
    """The control points (m): 2 to 100 of them, not all the same; the degree is their count
    minus 1. The curve starts at the first and ends at the last."""

    @field_validator("points")
    @classmethod
    def _not_a_point(cls, points: tuple[Any, ...]) -> tuple[Any, ...]:
        if len(points) > MAX_BEZIER_POINTS:
            raise rule(f"more control points than the limit of {MAX_BEZIER_POINTS}",
                       found=f"{len(points)} points",
                       expected=f"at most {MAX_BEZIER_POINTS} (a curve of degree "
                                f"{MAX_BEZIER_POINTS - 1}), or a 'points' polyline")
        if all(point == points[0] for point in points):
            raise rule("the control points must not all coincide")
        return points


class Points(PointList):
    """Agent positions along the formation; the curve is the polyline through them."""

    kind: ClassVar[str] = "points"
    points: TwoOrMorePoints
    """The agents' positions along the formation (m): at least 2, no two consecutive ones the
    same; the curve is the polyline through them."""

    @field_validator("points")
    @classmethod
    def _distinct_neighbours(cls, points: tuple[Any, ...]) -> tuple[Any, ...]:
        for index in range(1, len(points)):
            if points[index] == points[index - 1]:
                raise rule(
                    "two consecutive points coincide",
                    path=("points", index),
                    found=describe(list(points[index])),
                )
        return points


Curve = Line | Arc | Ellipse | Helix | Bezier | Points


# --------------------------------------------------------------------------- formations


class EulerAttitude(Model):
    """The same attitude for every agent: Z-Y-X ``[roll, pitch, yaw]`` (rad)."""

    euler: Vector
    """[roll, pitch, yaw]: Z-Y-X Euler angles (rad, e.g. `90deg`),
    R = Rz(yaw) Ry(pitch) Rx(roll), the same for every agent along the edge."""


def attitude_tag(value: Any) -> str | None:
    """The discriminator of an attitude: a name (``~name``) or ``{euler}`` (``~euler``)."""
    if isinstance(value, str):
        return "~name"
    if isinstance(value, dict | EulerAttitude):
        return "~euler"
    return None


def attitude_choice(names: tuple[str, ...]) -> tuple[Any, Any]:
    """An edge's ``attitude`` type, one of ``names`` or ``{euler: [roll, pitch, yaw]}``, and
    its before-validator (which names what is accepted when neither is given): rods take
    ``("free", "tangent")``, sheets ``("free", "surface")``."""
    expected = ", ".join(f"'{name}'" for name in names) + " or {euler: [roll, pitch, yaw]}"

    def before(value: Any) -> Any:
        if isinstance(value, str | dict | EulerAttitude):
            return value
        raise PydanticCustomError("choice", "not an accepted attitude",
                                  {"expected": expected, "found": describe(value)})

    named = Annotated[Literal[names], choice_validator(names)]  # type: ignore[valid-type]
    kind = Annotated[Annotated[named, Tag("~name")] | Annotated[EulerAttitude, Tag("~euler")],
                     Discriminator(attitude_tag)]
    return kind, before


Attitude, _attitude_before = attitude_choice(("free", "tangent"))


class Formation(OneOf):
    """One edge of the surface, r(s, 0) or r(s, t_f): one curve key plus options."""

    line: Line = None  # type: ignore[assignment]
    """Curve: a straight segment `{start, end}`. Give exactly one curve key."""
    arc: Arc = None  # type: ignore[assignment]
    """Curve: a circular arc `{center, radius, normal, start_angle, end_angle, reference}`.
    Give exactly one curve key."""
    ellipse: Ellipse = None  # type: ignore[assignment]
    """Curve: an ellipse arc c + a cos(th) u1 + b sin(th) u2,
    `{center, semi_axes, axes, angles}`. Give exactly one curve key."""
    helix: Helix = None  # type: ignore[assignment]
    """Curve: a right-handed circular helix `{center, axis, radius, pitch or slope, turns or
    length, phase, reference}`. Give exactly one curve key."""
    bezier: Bezier = None  # type: ignore[assignment]
    """Curve: a Bezier curve of its control points, `{points: [...]}` or a bare list of
    points. Give exactly one curve key."""
    points: Points = None  # type: ignore[assignment]
    """Curve: the polyline through the agents' positions, `{points: [...]}` or a bare list of
    points. Give exactly one curve key."""
    parameterization: Parameterization = "arc_length"
    """How s in [0, s_f] maps to the curve's own parameter: `arc_length` (default; the
    target's strain is then its length / s_f everywhere) or `uniform` (linearly)."""
    fit: Fit = "project"
    """How the formation is imposed on the edge: `project` (default; the edge's control points
    are the least-squares projection of the curve onto the degree-m Bernstein basis), `exact`
    (the curve must be exactly representable at degree m: a line, or a Bezier of degree <= m)
    or `soft` (a terminal penalty of weight `weight` instead of an equality)."""
    attitude: Attitude = "free"
    """The agents' orientation along the edge: `free` (default; not constrained), `tangent`
    (d3 follows the curve's tangent, d2 is the part of `up` orthogonal to it) or
    `{euler: [roll, pitch, yaw]}` (rad, the same for every agent)."""
    at_rest: Flag = False
    """Whether v = 0 and omega = 0 along the edge (default false)."""
    weight: PositiveNumber = 100.0
    """The penalty weight when `fit: soft` (> 0, default 100); ignored otherwise."""
    up: Vector = (0.0, 0.0, 1.0)
    """The reference direction for `attitude: tangent` (any non-zero vector; normalized on
    load; default [0, 0, 1]): d2 is its part orthogonal to the tangent; an error where it is
    parallel to the tangent."""

    _unit_up = field_validator("up")(classmethod(lambda cls, v: _nonzero_unit(v)))
    _attitude_kind = field_validator("attitude", mode="before")(
        classmethod(lambda cls, v: _attitude_before(v))
    )

    one_of: ClassVar[tuple[str, ...]] = CURVE_KEYS
    one_of_message: ClassVar[str] = "a formation needs exactly one curve"

    curve_key = OneOf.given_key
    """The name of the curve key given (``"line"``, ``"ellipse"``, ...)."""
    curve = OneOf.given
    """The formation's single curve model."""


class InitialFormation(Formation):
    """``formations.initial``: attitude defaults to ``{euler: [0, 0, 0]}``, at rest."""

    attitude: Attitude = EulerAttitude(euler=(0.0, 0.0, 0.0))
    """The agents' orientation along the edge: `free` (not constrained), `tangent` (d3
    follows the curve's tangent, d2 is the part of `up` orthogonal to it) or
    `{euler: [roll, pitch, yaw]}` (rad, the same for every agent; default
    `{euler: [0, 0, 0]}`)."""
    at_rest: Flag = True
    """Whether v = 0 and omega = 0 along the edge (default true: the rod starts at rest)."""


class FinalFormation(Formation):
    """``formations.final``: attitude defaults to ``free``, not at rest."""


class Formations(Model):
    """The initial and final formations."""

    initial: InitialFormation
    """r(s, 0), the formation at t = 0: one curve key plus options (by default at rest, with
    attitude `{euler: [0, 0, 0]}`)."""
    final: FinalFormation
    """r(s, t_f), the formation at the end: one curve key plus options (by default attitude
    `free`, not at rest)."""


class Separation(Model):
    """An ellipsoidal separation, for vehicles that need more room above and below one another
    than beside (a quadrotor's downwash): two agents keep
    (dx^2 + dy^2) / horizontal^2 + dz^2 / vertical^2 >= 1."""

    horizontal: Size
    """The smallest distance side by side (m), in x and y; at least 1e-6."""
    vertical: Size
    """The smallest distance one above the other (m), in z; at least 1e-6."""


def _separation_tag(value: Any) -> str:
    return "~ellipsoid" if isinstance(value, dict | Separation) else "~distance"


SeparationValue = Annotated[
    Annotated[PositiveNumber, Tag("~distance")] | Annotated[Separation, Tag("~ellipsoid")],
    Discriminator(_separation_tag),
]


class Rod(Model):
    """``formation``: the rod's reference length s_f and the agents extracted from it."""

    length: PositiveNumber | None = None
    """s_f, the reference length of the rod (m), > 0. Default: the arc length of the initial
    curve."""
    agents: Annotated[Integer, Field(ge=2, le=MAX_AGENTS)] = 10
    """How many agents are extracted, recorded and certified (2 to 1 000 000, default 10):
    agent i sits at s_i = i s_f / (agents - 1), so agents 0 and agents - 1 are the two
    leaders. It changes the optimization problem only through `separation`."""
    separation: SeparationValue | None = None
    """The smallest distance between any two agents at every t: a number D (m, centre to
    centre), or `{horizontal, vertical}` (m) for an ellipsoid. Default: none. The NLP keeps
    the agents apart (rows that do not grow with `agents`); the certificate proves it for
    every pair of the agents (one by one up to 5000 agents, by a continuum bound above)."""

    def separation_scales(self) -> np.ndarray | None:
        """The separation's semi-axes in x, y, z (m), or ``None`` without one."""
        if self.separation is None:
            return None
        if isinstance(self.separation, Separation):
            h, v = self.separation.horizontal, self.separation.vertical
            return np.array([h, h, v], dtype=float)
        return np.full(3, float(self.separation))

    def agent_positions(self) -> np.ndarray:
        """s_i = i s_f / (agents - 1), i = 0 .. agents - 1 (needs ``length``)."""
        if self.length is None:
            raise ValueError("the rod length is not set")
        return np.linspace(0.0, self.length, self.agents)


# --------------------------------------------------------------------------- obstacles


class Sphere(Model):
    """Ball of ``radius`` about ``center``."""

    kind: ClassVar[str] = "sphere"
    center: Vector
    """The ball's centre (m); at t = 0 when it moves."""
    radius: Size
    """The ball's radius (m), at least 1e-6."""
    velocity: Vector | None = None
    """A constant velocity of the centre (m/s): at time t of the plan (s, from the initial
    formation) the centre is `center + velocity t`. Default: at rest."""
    acceleration: Vector | None = None
    """A constant acceleration (m/s^2, e.g. gravity on a thrown ball): with it the centre is
    `center + velocity t + acceleration t^2 / 2` at time t. Needs `discretization.degree`
    n >= 2. Default: none."""


class Ellipsoid(Model):
    """Ellipsoid with ``semi_axes`` along the body axes of the rotation ``euler``."""

    kind: ClassVar[str] = "ellipsoid"
    center: Vector
    """The ellipsoid's centre (m)."""
    semi_axes: SizeTriple
    """[a, b, c]: the semi-axes along the body axes of `euler` (m), each at least 1e-6."""
    euler: Vector = (0.0, 0.0, 0.0)
    """The orientation of the body axes: Z-Y-X Euler angles [roll, pitch, yaw] (rad, e.g.
    `45deg`; default [0, 0, 0], along the world axes)."""
    velocity: Vector | None = None
    """A constant velocity of the centre (m/s; the axes do not turn): at time t of the plan
    the centre is `center + velocity t`. Default: at rest."""
    acceleration: Vector | None = None
    """A constant acceleration (m/s^2, e.g. gravity on a thrown ball): with it the centre is
    `center + velocity t + acceleration t^2 / 2` at time t. Needs `discretization.degree`
    n >= 2. Default: none."""


class Box(Model):
    """Rectangular box of edge lengths ``size`` along the body axes of ``euler``."""

    kind: ClassVar[str] = "box"
    center: Vector
    """The box's centre (m)."""
    size: SizeTriple
    """[x, y, z]: the full edge lengths along the body axes of `euler` (m, not half-lengths),
    each at least 1e-6."""
    euler: Vector = (0.0, 0.0, 0.0)
    """The orientation of the body axes: Z-Y-X Euler angles [roll, pitch, yaw] (rad, e.g.
    `45deg`; default [0, 0, 0], along the world axes)."""
    velocity: Vector | None = None
    """A constant velocity (m/s; the box translates, its axes do not turn): at time t of the
    plan its centre is `center + velocity t`. Default: at rest."""
    acceleration: Vector | None = None
    """A constant acceleration (m/s^2, e.g. gravity on a thrown ball): with it the centre is
    `center + velocity t + acceleration t^2 / 2` at time t. Needs `discretization.degree`
    n >= 2. Default: none."""


class Polytope(Model):
    """Convex hull of ``vertices`` (at least 4, not coplanar)."""

    kind: ClassVar[str] = "polytope"
    vertices: FourOrMorePoints
    """The points whose convex hull is the obstacle (m): 4 to 32 of them, not coplanar; at
    t = 0 when it moves."""
    velocity: Vector | None = None
    """A constant velocity (m/s; the hull translates): at time t of the plan each vertex is
    `vertex + velocity t`. Default: at rest."""
    acceleration: Vector | None = None
    """A constant acceleration (m/s^2, e.g. gravity on a thrown ball): with it the vertices are
    `vertex + velocity t + acceleration t^2 / 2` at time t. Needs `discretization.degree`
    n >= 2. Default: none."""

    @field_validator("vertices")
    @classmethod
    def _solid(cls, vertices: tuple[Any, ...]) -> tuple[Any, ...]:
        if len(vertices) > MAX_POLYTOPE_VERTICES:
            raise rule(f"more vertices than the limit of {MAX_POLYTOPE_VERTICES}",
                       found=f"{len(vertices)} vertices",
                       expected=f"at most {MAX_POLYTOPE_VERTICES} (or several polytopes)")
        if geometry.is_coplanar(vertices):
            raise rule("the vertices are coplanar", expected="a solid (not flat) hull")
        return vertices


class Halfspace(Model):
    """The forbidden side (x - point) . normal < 0, e.g. the ground with normal [0, 0, 1]."""

    kind: ClassVar[str] = "halfspace"
    normal: Vector
    """The normal of the boundary plane, towards the allowed side (any non-zero vector;
    normalized on load): the forbidden side is (x - point) . normal < 0, e.g. [0, 0, 1] for
    the ground."""
    point: Vector
    """A point on the boundary plane (m); at t = 0 when it moves."""
    velocity: Vector | None = None
    """A constant velocity of the plane (m/s): at time t of the plan it passes through
    `point + velocity t`. Default: at rest."""
    acceleration: Vector | None = None
    """A constant acceleration (m/s^2): with it the plane passes through `point + velocity t
    + acceleration t^2 / 2` at time t. Needs `discretization.degree` n >= 2. Default:
    none."""

    _unit_normal = field_validator("normal")(classmethod(lambda cls, v: _nonzero_unit(v)))


Shape = Sphere | Ellipsoid | Box | Polytope | Halfspace


class Obstacle(OneOf):
    """One convex obstacle: exactly one shape key, and an optional margin and name."""

    sphere: Sphere = None  # type: ignore[assignment]
    """Shape: a ball `{center, radius}`. Give exactly one shape key."""
    ellipsoid: Ellipsoid = None  # type: ignore[assignment]
    """Shape: an ellipsoid `{center, semi_axes, euler}`. Give exactly one shape key."""
    box: Box = None  # type: ignore[assignment]
    """Shape: a rectangular box `{center, size, euler}`. Give exactly one shape key."""
    polytope: Polytope = None  # type: ignore[assignment]
    """Shape: the convex hull of `{vertices}`. Give exactly one shape key."""
    halfspace: Halfspace = None  # type: ignore[assignment]
    """Shape: everything on one side of a plane, `{normal, point}`. Give exactly one shape
    key."""
    margin: NonNegativeNumber | None = None
    """This obstacle's safety margin (m, >= 0): every point of the rod stays at least this far
    from it. Default: the global `margin`."""
    name: Annotated[Text, Field(max_length=MAX_NAME_LENGTH)] | None = None
    """A name for the obstacle in messages and outputs (text, at most 100 characters); without
    one, they use its index in `obstacles`."""

    one_of: ClassVar[tuple[str, ...]] = SHAPE_KEYS
    one_of_message: ClassVar[str] = "an obstacle needs exactly one shape"

    shape_key = OneOf.given_key
    """The name of the shape key given (``"sphere"``, ``"box"``, ...)."""
    shape = OneOf.given
    """The obstacle's single shape model."""


# --------------------------------------------------------------------------- bounds, time, cost


class Bounds(Model):
    """Feasibility bounds (Eq. 3 of the paper) and the pitch limit."""

    strain: Annotated[
        tuple[NonNegativeNumber, PositiveNumber], shaped(2, what="numbers: [nu_min, nu_max]")
    ]
    """[nu_min, nu_max]: nu_min <= norm(l) <= nu_max, the stretch between neighbours
    (dimensionless; nu_min >= 0, nu_max > 0)."""
    bending: PositiveNumber
    """mu_max: norm(h) <= mu_max (rad/m), > 0."""
    speed: PositiveNumber
    """v_max: norm(v) <= v_max (m/s), > 0."""
    angular_rate: PositiveNumber
    """omega_max: norm(omega) <= omega_max (rad/s), > 0."""
    acceleration: PositiveNumber | None = None
    """a_max: norm(r_tt) <= a_max (m/s^2), > 0. Optional: left out, the acceleration is not
    bounded."""
    pitch: Annotated[Number, Field(gt=0, lt=math.pi / 2)] = math.radians(80.0)
    """The Z-Y-X pitch angle of the attitude stays within [-pitch, pitch] (rad, in (0, pi/2);
    default `80deg`): clear of gimbal lock; the certified rotational bounds use it."""


Horizon = Annotated[Literal["free"] | PositiveNumber, Field(union_mode="left_to_right")]


def _free_or_number(value: Any) -> Any:
    if value == "free":
        return value
    try:
        number = to_number(value)
    except PydanticCustomError:
        if isinstance(value, str) and value.strip().isidentifier():
            ctx: dict[str, Any] = {"expected": "'free' or a number > 0", "found": describe(value)}
            suggestion = closest(value.strip(), ["free"])
            if suggestion is not None:
                ctx["suggestion"] = suggestion
            raise PydanticCustomError("choice", "not an accepted horizon", ctx) from None
        raise
    if number <= 0:
        raise PydanticCustomError(
            "number_range", "the horizon must be positive", {"found": describe(value)}
        )
    if number > MAX_HORIZON:
        raise rule(f"the horizon is more than the limit of {MAX_HORIZON:g} s",
                   found=describe(value), expected=f"'free' or at most {MAX_HORIZON:g} s")
    return number


class Time(Model):
    """The time horizon t_f: fixed, or free within ``bounds``."""

    horizon: Horizon = "free"
    """t_f: a fixed time (s, in (0, 10^6]), or `free` (default): a decision variable."""
    bounds: Annotated[tuple[Seconds, Seconds], shaped(2, what="numbers")] = (0.01, 1000.0)
    """[t_min, t_max]: the bounds on a free t_f (s, each in (0, 10^6]; default
    [0.01, 1000])."""
    guess: Seconds | None = None
    """The initial guess for a free t_f (s, in (0, 10^6]). Default: 1.6 x (the largest
    distance a point of the rod must travel) / `bounds.speed`, within `time.bounds`."""

    _horizon = field_validator("horizon", mode="before")(
        classmethod(lambda cls, v: _free_or_number(v))
    )

    @property
    def is_free(self) -> bool:
        """Whether t_f is a decision variable."""
        return self.horizon == "free"


def _weight_shorthand(value: Any) -> Any:
    if isinstance(value, dict | BaseModel):
        return value
    if isinstance(value, int | float | str) and not isinstance(value, bool):
        return {"weight": value}
    raise PydanticCustomError(
        "cost_term",
        "expected a weight",
        {"expected": "a number or a mapping with 'weight'", "found": describe(value)},
    )


def _weight_or_model_schema(
    core_schema: CoreSchema, handler: GetJsonSchemaHandler
) -> JsonSchemaValue:
    return {"anyOf": [handler(core_schema), *NUMBER_SCHEMA["anyOf"]]}


class CostTerm(Model):
    """A cost term's weight; a bare number is shorthand for ``{weight: number}``."""

    weight: NonNegativeNumber = 1.0
    """The term's weight in the sum (>= 0, default 1)."""

    _shorthand = model_validator(mode="before")(classmethod(lambda cls, v: _weight_shorthand(v)))

    @classmethod
    def __get_pydantic_json_schema__(
        cls, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        return _weight_or_model_schema(core_schema, handler)


class LeaderTarget(Model):
    """Where a leader should be; unset parts default from the final formation."""

    position: Vector | None = None
    """The leader's target position (m). Default: the final formation's end point."""
    euler: Vector | None = None
    """The leader's target attitude, Z-Y-X Euler angles [roll, pitch, yaw] (rad). Default: the
    final formation's attitude at that end; with `attitude: free` the attitude is not
    tracked."""


class LeaderTargets(Model):
    """Targets of the two leaders: ``first`` (s = 0) and ``last`` (s = s_f)."""

    first: LeaderTarget = LeaderTarget()
    """The target of the leader at s = 0 (agent 0): `{position, euler}`."""
    last: LeaderTarget = LeaderTarget()
    """The target of the leader at s = s_f (the last agent): `{position, euler}`."""


class LeaderTracking(CostTerm):
    """The paper's cost: squared position and Euler-angle errors of the two leaders."""

    targets: LeaderTargets = LeaderTargets()
    """Where the two leaders should be: `{first: {position, euler}, last: {position, euler}}`;
    unset parts default from the final formation."""


class Cost(Model):
    """Weighted cost terms, summed; a term left out is not in the cost."""

    leader_tracking: LeaderTracking = None  # type: ignore[assignment]
    """The seed paper's cost: the integral over t of the squared position and Euler-angle
    errors of the two leaders (s = 0 and s = s_f) from their targets. A weight, or
    `{weight, targets}`."""
    time: CostTerm = None  # type: ignore[assignment]
    """The horizon t_f itself (s). A weight, or `{weight}`."""
    energy: CostTerm = None  # type: ignore[assignment]
    """The integral over s and t of norm(v)^2 + norm(omega)^2, divided by s_f. A weight, or
    `{weight}`."""
    acceleration: CostTerm = None  # type: ignore[assignment]
    """The integral over s and t of norm(r_tt)^2, divided by s_f. A weight, or `{weight}`."""

    def terms(self) -> dict[str, CostTerm]:
        """The terms given, by name."""
        return {
            name: getattr(self, name)
            for name in type(self).model_fields
            if getattr(self, name) is not None
        }


# --------------------------------------------------------------------------- discretization, solver


def _pair_shorthand(value: Any) -> Any:
    return [value, value] if isinstance(value, int | float | str) else value


SPLIT_EXPECTED = "'auto' or a list of 2 integers >= 1: [p, q]"


def _auto_or_pair(value: Any) -> Any:
    """``split``: ``auto``, or ``[p, q]`` integers >= 1, validated here in full so that
    a mistake gives one message (not one per member of the union)."""
    if value == "auto":
        return value
    ctx: dict[str, Any] = {"expected": SPLIT_EXPECTED, "found": describe(value)}
    if isinstance(value, str):
        suggestion = closest(value.strip(), ["auto"])
        if suggestion is not None:
            ctx["suggestion"] = suggestion
        raise PydanticCustomError("choice", "not an accepted split", ctx)
    if not isinstance(value, list | tuple) or len(value) != 2:
        message = "wrong number of items" if isinstance(value, list | tuple) else "not a list"
        raise PydanticCustomError("shape", message, ctx)
    pair = tuple(to_integer(item) for item in value)
    if min(pair) < 1:
        raise PydanticCustomError("shape", "each piece count must be >= 1", ctx)
    if max(pair) > MAX_SPLIT:
        raise rule(f"more pieces than the limit of {MAX_SPLIT}", found=str(list(pair)),
                   expected=f"each of p and q at most {MAX_SPLIT}")
    if pair[0] * pair[1] > MAX_PATCHES:
        raise rule(f"more patches than the limit of {MAX_PATCHES}",
                   found=f"{pair[0]} x {pair[1]} = {pair[0] * pair[1]} patches",
                   expected=f"p x q at most {MAX_PATCHES}")
    return pair


class Discretization(Model):
    """Bernstein orders [m, n] along s and t, elevation, splitting and formulation."""

    degree: Annotated[
        tuple[Annotated[Integer, Field(ge=1, le=MAX_DEGREE)],
              Annotated[Integer, Field(ge=1, le=MAX_DEGREE)]],
        shaped(2, what="integers: [m, n]"),
    ] = (6, 6)
    """[m, n]: the Bernstein orders of the surface along s and t (integers in [1, 24];
    default [6, 6])."""
    elevate: Annotated[
        tuple[Annotated[Integer, Field(ge=0, le=MAX_ELEVATED_DEGREE - 1)],
              Annotated[Integer, Field(ge=0, le=MAX_ELEVATED_DEGREE - 1)]],
        shaped(2, what="integers: [ks, kt]"),
    ] = (0, 0)
    """Degree elevation of each bounded polynomial before its control points are bounded
    (tighter convex hull, more constraints): an integer >= 0 for both directions, or
    [ks, kt]; m + ks and n + kt at most 48 (default 0)."""
    split: Annotated[
        Literal["auto"] | tuple[Annotated[Integer, Field(ge=1)], Annotated[Integer, Field(ge=1)]],
        Field(union_mode="left_to_right"),
    ] = "auto"
    """De Casteljau subdivision of each bounded polynomial into p x q patches before bounding:
    `auto` (default; adaptive refinement of the patches whose rows are violated or tight) or
    [p, q] (integers in [1, 32], p x q at most 256)."""
    formulation: Formulation = "certified"
    """`certified` (default): the bounds hold for the motion derived from r and theta at every
    (s, t); `paper`: the seed paper's bounds on the auxiliary strain and velocity fields,
    which hold only approximately for the motion."""

    _elevate_shorthand = field_validator("elevate", mode="before")(
        classmethod(lambda cls, v: _pair_shorthand(v) if not isinstance(v, bool) else v)
    )
    _split_choice = field_validator("split", mode="before")(
        classmethod(lambda cls, v: _auto_or_pair(v))
    )

    @model_validator(mode="after")
    def _within_limits(self) -> Discretization:
        for axis, (degree, elevation) in enumerate(zip(self.degree, self.elevate, strict=True)):
            if degree + elevation > MAX_ELEVATED_DEGREE:
                raise rule(
                    f"the elevated degree is more than the limit of {MAX_ELEVATED_DEGREE}",
                    path=("elevate", axis) if "elevate" in self.model_fields_set
                    else ("degree", axis),
                    found=f"degree {degree} + elevation {elevation} = {degree + elevation}",
                    expected=f"degree + elevation at most {MAX_ELEVATED_DEGREE}")
        points = self.bounded_points
        if points > MAX_BOUNDED_POINTS:
            raise rule(
                f"each bounded family would have {points} control points, more than the limit "
                f"of {MAX_BOUNDED_POINTS}",
                found=f"{self.patch_count} patches x {self.degree[0] + self.elevate[0] + 1} x "
                      f"{self.degree[1] + self.elevate[1] + 1} control points",
                expected="a lower degree, elevation or split")
        return self

    @property
    def patch_count(self) -> int:
        """The most patches a solve bounds: p x q, or for ``split: auto`` the most adaptive
        refinement makes (:data:`~dsl.limits.ADAPTIVE_PATCHES`)."""
        return ADAPTIVE_PATCHES if self.adaptive else self.split[0] * self.split[1]

    @property
    def bounded_points(self) -> int:
        """Control points each certified family bounds (at most): patches x (m + ks + 1) x
        (n + kt + 1)."""
        (m, n), (ks, kt) = self.degree, self.elevate
        return self.patch_count * (m + ks + 1) * (n + kt + 1)

    @property
    def adaptive(self) -> bool:
        """Whether the patches are refined adaptively (``split: auto``)."""
        return self.split == "auto"

    @property
    def grid(self) -> tuple[int, int]:
        """The uniform ``[p, q]`` of an explicit split; ``(1, 1)`` for ``auto`` (where
        refinement starts, before the compiler's own pre-solve choice along s)."""
        return (1, 1) if self.adaptive else tuple(self.split)

    @classmethod
    def __get_pydantic_json_schema__(
        cls, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        schema = handler(core_schema)
        target = handler.resolve_ref_schema(schema)
        elevate = target["properties"]["elevate"]
        default = elevate.pop("default", None)
        description = elevate.pop("description", None)
        target["properties"]["elevate"] = {
            "anyOf": [*INTEGER_SCHEMA["anyOf"], elevate],
            "default": default,
            "description": description,
        }
        return schema


SolverName = Annotated[Literal[BACKENDS], choice_validator(BACKENDS)]  # type: ignore[valid-type]
BACKEND_TITLES = {"ipopt": "IPOPT", "blocksqp": "blockSQP"}


def _options_schema(backend: str) -> JsonSchemaValue:
    """The JSON Schema of ``solver.options`` for ``backend``, each option described by its
    type (what the allow-list accepts)."""
    schema = json_schema(backend)
    title = BACKEND_TITLES.get(backend, backend)
    for name, option in schema["properties"].items():
        option["description"] = f"{title} option `{name}`: {OPTIONS[backend][name].expected()}"
    return schema


class Solver(Model):
    """The NLP backend and its options: an allow-list of numeric and algorithmic options
    per backend, each of its type; names are kept without the backend's prefix."""

    name: SolverName = "ipopt"
    """The NLP backend: `ipopt` (default) or `blocksqp` (a cross-check for small problems)."""
    max_iter: Annotated[Integer, Field(ge=1)] = 3000
    """The iteration limit (integer >= 1, default 3000)."""
    max_time: PositiveNumber | None = None
    """The wall-clock limit (s, > 0). Default: none."""
    tol: PositiveNumber = 1e-6
    """The convergence tolerance (> 0, default 1e-6)."""
    initial_guess: Annotated[Text, Field(min_length=1, max_length=4096)] = "interpolate"
    """`interpolate` (default: a blend of the initial and final formations), `static` (the
    seed paper's: the initial formation held still, infeasible) or the path of a solution
    file to warm-start from (relative to the scenario file, inside its folder)."""
    options: dict[str, Any] = Field(default_factory=dict)
    """Numeric and algorithmic options of the backend, an allow-list, each checked against its
    type (see the language reference); a name may carry the backend's prefix
    (`ipopt.print_level`)."""

    @model_validator(mode="after")
    def _allowed_options(self) -> Solver:
        try:
            self._set("options", validate_options(self.name, self.options))
        except InvalidOptions as error:
            raise ValidationError.from_exception_data("Solver", [
                InitErrorDetails(
                    type=PydanticCustomError("rule", "{message}", {
                        "message": item.message, "found": item.found, "expected": item.expected,
                        "suggestion": item.suggestion, "at_key": item.at_name,
                        "path": (name,)}),
                    loc=("options",), input=self.options.get(name))
                for name, item in error.errors.items()
            ]) from None
        return self

    @classmethod
    def __get_pydantic_json_schema__(
        cls, core_schema: CoreSchema, handler: GetJsonSchemaHandler
    ) -> JsonSchemaValue:
        schema = handler(core_schema)
        target = handler.resolve_ref_schema(schema)
        target["properties"]["options"] = {
            "description": field_docstring(cls, "options"),
            "default": {}, "type": "object"}
        target["allOf"] = [
            {"if": {"properties": {"name": {"const": name}}, "required": ["name"]},
             "then": {"properties": {"options": _options_schema(name)}}}
            for name in BACKENDS if name != "ipopt"
        ] + [{"if": {"anyOf": [{"not": {"required": ["name"]}},
                               {"properties": {"name": {"const": "ipopt"}}}]},
              "then": {"properties": {"options": _options_schema("ipopt")}}}]
        return schema

    @property
    def warm_start_path(self) -> str | None:
        """The solution file of a warm start (relative to the scenario), or ``None``."""
        return None if self.initial_guess in ("interpolate", "static") else self.initial_guess


# --------------------------------------------------------------------------- scenario

DEFAULT_COST = Cost(leader_tracking=LeaderTracking(weight=1.0))


class Document(Model):
    """What a rod's and a sheet's scenario share: the source map of the text they were
    loaded from (:attr:`source`, :meth:`position`) and the obstacles' margins.  A
    subclass has ``margin`` and ``obstacles``."""

    _source: SourceMap | None = PrivateAttr(default=None)

    def model_post_init(self, context: Any, /) -> None:
        if isinstance(context, dict) and isinstance(context.get("source"), SourceMap):
            self._source = context["source"]

    @property
    def source(self) -> SourceMap | None:
        """Where each key was written, when loaded from a file."""
        return self._source

    @property
    def source_file(self) -> str | None:
        """The file name as given to the loader, if any."""
        return self._source.file if self._source is not None else None

    def position(self, path: KeyPath, *, key: bool = False) -> SourcePosition | None:
        """``FILE:LINE:COLUMN`` of a key path such as ``("bounds", "speed")``.

        Falls back to the deepest ancestor written in the file; ``None`` when
        the scenario was not loaded from text.
        """
        return self._source.position(path, key=key) if self._source is not None else None

    @model_validator(mode="after")
    def _obstacles_within_reach(self) -> Document:
        """The rules of obstacles that move, for rods and sheets alike (their degree in t is
        the last of ``discretization.degree``): an accelerating one needs ``n >= 2``, and
        each stays within :data:`~dsl.limits.MAX_COORDINATE` up to the latest horizon
        (fixed, or the free one's upper bound), as every point must."""
        n = self.discretization.degree[-1]  # type: ignore[attr-defined]
        timing = self.time  # type: ignore[attr-defined]
        latest = float(timing.bounds[1] if timing.is_free else timing.horizon)
        for index, obstacle in enumerate(self.obstacles):  # type: ignore[attr-defined]
            shape = obstacle.shape
            if not geometry.is_moving(shape):
                continue
            accelerating = geometry.is_accelerating(shape)
            key = "acceleration" if accelerating else "velocity"
            path = ("obstacles", index, obstacle.shape_key, key)
            if accelerating and n < 2:
                raise rule("an accelerating obstacle needs the degree in t to be at least 2 "
                           "(its path is quadratic in t)", path=path,
                           found=f"discretization.degree n = {n}",
                           expected="n >= 2 in discretization.degree")
            times = geometry.extreme_times(shape, latest)
            reached = np.abs(geometry.obstacle_places(shape)[None]
                             + geometry.obstacle_offset(shape, times)[:, None])
            if reached.max() > MAX_COORDINATE:
                at = float(times[int(np.argmax(reached.max(axis=(1, 2))))])
                raise rule(
                    "the obstacle moves beyond the coordinate limit within the horizon",
                    path=path, found=f"{reached.max():.3g} m at t = {at:g} s",
                    expected=f"coordinates of at most {MAX_COORDINATE:g} m in magnitude up to "
                             f"the horizon (a smaller {key} or horizon)")
        return self

    def obstacle_margin(self, obstacle: Obstacle) -> float:
        """The margin of an obstacle: its own, else the global ``margin``."""
        return float(obstacle.margin) if obstacle.margin is not None else \
            float(self.margin)  # type: ignore[attr-defined]


class Scenario(Document):
    """One formation manoeuvre: the whole language.

    Loaded from a file, it keeps its :class:`~dsl.yaml_source.SourceMap`
    (:attr:`source`, :meth:`position`).  Validation fills in the defaults that
    depend on other keys: ``formation.length`` (the arc length of the initial
    curve), a helix ``length`` (s_f), the leaders' targets (the final
    formation's end points and attitude) and ``time.guess``.
    """

    name: Annotated[Text, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
                                max_length=MAX_NAME_LENGTH)] = "scenario"
    """A short identifier, used for output folders: letters, digits, `_`, `.` and `-`,
    starting with a letter or digit, at most 100 characters. Default: the file's stem."""
    description: Text = ""
    """Free text (default empty)."""
    formation: Rod = Rod()
    """The rod: its reference length s_f and how many agents are extracted from it."""
    formations: Formations
    """The `initial` and `final` formations, each one curve key plus options."""
    obstacles: Annotated[tuple[Obstacle, ...], Field(max_length=MAX_OBSTACLES)] = ()
    """Convex obstacles (at most 1000), each with exactly one shape key and optionally
    `margin` and `name`; every point of the rod, at every time, keeps its margin from each."""
    margin: NonNegativeNumber = 0.0
    """The safety margin epsilon added to every obstacle (m, >= 0, default 0); an obstacle's
    own `margin` overrides it."""
    bounds: Bounds
    """The feasibility bounds: strain, bending, speed, angular rate, optionally acceleration,
    and the pitch limit."""
    time: Time = Time()
    """The time horizon t_f: fixed, or free within bounds (default `{horizon: free}`)."""
    cost: Cost = DEFAULT_COST
    """Weighted cost terms, summed (default `{leader_tracking: 1}`); a term left out is not in
    the cost."""
    discretization: Discretization = Discretization()
    """Bernstein surface orders, degree elevation, splitting and formulation."""
    solver: Solver = Solver()
    """The NLP backend and its options (default `{name: ipopt}`)."""

    @model_validator(mode="after")
    def _within_limits(self) -> Scenario:
        families = self.bounded_families
        points = self.discretization.bounded_points * families
        if points > MAX_PROBLEM_POINTS:
            raise rule(
                f"the problem would bound {points} control points, more than the limit of "
                f"{MAX_PROBLEM_POINTS}",
                path=("discretization",),
                found=f"{families} bounded families (the bounds and the obstacles) x "
                      f"{self.discretization.bounded_points} control points each",
                expected="a lower degree, elevation or split, or fewer obstacles")
        return self

    @property
    def bounded_families(self) -> int:
        """How many families of rows bound control points: strain, bending, speed and
        angular rate, acceleration when given, one per obstacle, and the chords of a
        separation (counted at their most, :data:`~dsl.limits.SEPARATION_FAMILIES`)."""
        chords = SEPARATION_FAMILIES if self.formation.separation is not None else 0
        return 4 + (self.bounds.acceleration is not None) + len(self.obstacles) + chords

    @model_validator(mode="after")
    def _fill_defaults(self) -> Scenario:
        initial, final = self.formations.initial, self.formations.final
        for key, formation in (("initial", initial), ("final", final)):
            curve = formation.curve
            if isinstance(curve, Helix) and curve.length is None:
                continue
            with np.errstate(all="ignore"):
                size = geometry.curve_length(curve)
            if not MINIMUM_CURVE_LENGTH < size < math.inf:
                raise rule(
                    f"the curve's length is not usable ({size:.3g} m)",
                    path=("formations", key, formation.curve_key),
                    expected=f"a length between {MINIMUM_CURVE_LENGTH:g} m and a finite value",
                )
        length = self.formation.length
        if length is None:
            curve = initial.curve
            if isinstance(curve, Helix) and curve.length is None:
                raise rule(
                    "the initial helix needs 'length' or 'turns' when formation.length is not set",
                    path=("formations", "initial", "helix"),
                )
            length = geometry.curve_length(curve)
            self._set("formation", self.formation.model_copy(update={"length": length}))
        formations = {}
        for key, formation in (("initial", initial), ("final", final)):
            curve = formation.curve
            if isinstance(curve, Helix) and curve.length is None:
                formations[key] = formation.model_copy(update={"helix": curve.with_length(length)})
        if formations:
            self._set("formations", self.formations.model_copy(update=formations))
        if self.cost.leader_tracking is not None:
            tracking = self.cost.leader_tracking
            targets = _leader_targets(tracking.targets, self.formations.final, length)
            self._set(
                "cost",
                self.cost.model_copy(
                    update={"leader_tracking": tracking.model_copy(update={"targets": targets})}
                ),
            )
        if self.time.is_free and self.time.guess is None:
            self._set("time", self.time.model_copy(update={"guess": _time_guess(self)}))
        return self

    @property
    def length(self) -> float:
        """s_f, the reference length of the rod (m)."""
        return float(self.formation.length)  # type: ignore[arg-type]



def _leader_targets(targets: LeaderTargets, final: Formation, length: float) -> LeaderTargets:
    """Fill unset leader targets from the final formation's end points and attitude."""
    s = np.array([0.0, length])
    ends = geometry.formation_points(final, s, length)
    eulers: Any = None
    if isinstance(final.attitude, EulerAttitude):
        eulers = [final.attitude.euler, final.attitude.euler]
    elif final.attitude == "tangent":
        try:
            eulers = geometry.matrix_to_euler(geometry.formation_frames(final, s, length))
        except ValueError:
            eulers = None
    filled = {}
    for index, name in enumerate(("first", "last")):
        target: LeaderTarget = getattr(targets, name)
        update: dict[str, Any] = {}
        if target.position is None:
            update["position"] = _tuple(ends[index])
        if target.euler is None and eulers is not None:
            update["euler"] = tuple(float(value) for value in eulers[index])
        filled[name] = target.model_copy(update=update) if update else target
    return targets.model_copy(update=filled)


HORIZON_GUESS_FACTOR = 1.6
"""The default ``time.guess`` over (the largest distance a point must travel) / speed.

Chosen by measurement: IPOPT's iterations from the default start on the shipped
scenarios (Case 1, the 10x helix, the obstacle course, the points convoy) with
factors from 1.2 to 3.0, run with ``bench/solve.py`` when this was chosen (see the
git log of these lines, and the README, *What made it fast*); 1.6 took the fewest
iterations in all, and the fewest on three of the four.  A start well inside the
speed bound is interior, which an interior-point method prefers.
"""


def _time_guess(scenario: Scenario) -> float:
    """``HORIZON_GUESS_FACTOR`` x (the largest distance a point must travel) / speed,
    within time.bounds."""
    distance = travel_distance(scenario)[0]
    low, high = scenario.time.bounds
    guess = HORIZON_GUESS_FACTOR * distance / scenario.bounds.speed if distance > 0 else 1.0
    return float(min(max(guess, low), high)) if low <= high else float(guess)


def travel_distance(scenario: Scenario, samples: int = 1001) -> tuple[float, float]:
    """The largest straight-line distance from r(s, 0) to r(s, t_f), and the s where it is.

    Both formations are taken as their curves under their parameterizations.
    """
    s = np.linspace(0.0, scenario.length, samples)
    start = geometry.formation_points(scenario.formations.initial, s, scenario.length)
    end = geometry.formation_points(scenario.formations.final, s, scenario.length)
    distance = np.linalg.norm(end - start, axis=1)
    index = int(np.argmax(distance))
    return float(distance[index]), float(s[index])
