"""The one table of constraint families and cost terms, by scenario key.

Each entry's function takes ``(scenario, context)`` and returns the rows (or
cost terms) of that part of the scenario, each tagged with its origin.  The
compiler walks these tables in order and nothing else; a test compares them
with the language reference, so a key without a term cannot go unnoticed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from rodplan.compiler.formations import EdgeTarget
from rodplan.compiler.hull import Patches, Refinement
from rodplan.compiler.layout import Layout
from rodplan.compiler.lifting import Lifting
from rodplan.compiler.rows import CostTerm, Origin, Rows
from rodplan.compiler.surfaces import Surfaces
from rodplan.compiler.terms import (
    bounds,
    costs,
    edges,
    far_pairs,
    kinematics,
    obstacles,
    separation,
)
from rodplan.dsl import geometry


@dataclass(frozen=True)
class Context:
    """What every term may use besides the scenario."""

    surfaces: Surfaces
    layout: Layout
    x: Any
    elevate: tuple[int, int]
    patches: Patches
    lifting: Lifting | None
    formulation: str
    initial: EdgeTarget
    final: EdgeTarget
    position: Callable[[tuple], str | None]
    parameter: Callable[[str, Any], Any]
    """``parameter(key, value)``: ``value`` as an entry of the NLP's parameter vector
    (``compiler.parameters``), recorded under the scenario key it came from."""

    def origin(self, path: tuple, label: str) -> Origin:
        return Origin(_key(path), label, self.position(path))

    def refinement(self, origin: Origin) -> Refinement:
        """``elevate`` and ``split``, lifting each stage into auxiliary variables."""
        if self.lifting is None:
            return Refinement(self.elevate, self.patches)
        stage = Origin(origin.key, f"{origin.label} (refined control points)", origin.position)
        return Refinement(self.elevate, self.patches,
                          lambda expr, linear=None: self.lifting.lift(expr, stage, linear))

    def directions(self, block: str):
        """A direction-field block of the decision vector (``bounds.direction_shape``)."""
        return self.layout.entries(self.x, block)


def _key(path: tuple) -> str:
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
    return text


# ------------------------------------------------------------- constraints


def kinematics_rows(scenario, ctx: Context) -> list[Rows]:
    """Collocated kinematics (paper); by substitution, without rows (certified)."""
    if "l" not in ctx.layout:
        return []
    return kinematics.kinematics(ctx.surfaces, ctx.position(("formation",)))


def _formulated(ctx: Context, name: str, auxiliary: list, lower: float | None, upper,
                certified_on: str, certified: Callable[[Refinement, Origin], list[Rows]]):
    """Rows of one bound: the seed's on an auxiliary field, or the certified ones.

    ``upper`` is the bound's parameter; ``lower`` (paper, strain) the ratio
    ``nu_min / nu_max`` as a number, which only sets the rows' lower limits.
    """
    path, label = ("bounds", name), name.replace("_", " ")
    if ctx.formulation == "paper":
        origin = ctx.origin(path, f"{label} (paper, on the auxiliary field)")
        return [bounds.squared_norm_bound(auxiliary, lower, upper, ctx.refinement(origin), origin)]
    origin = ctx.origin(path, f"{label} (certified, on {certified_on})")
    return certified(ctx.refinement(origin), origin)


def strain_rows(scenario, ctx: Context) -> list[Rows]:
    nu_min, nu_max = scenario.bounds.strain
    directions = ctx.directions(STRAIN_DIRECTIONS) if STRAIN_DIRECTIONS in ctx.layout else None
    low = ctx.parameter("bounds.strain[0]", nu_min) if directions is not None else None
    high = ctx.parameter("bounds.strain[1]", nu_max)
    return _formulated(ctx, "strain", ctx.surfaces.l, (nu_min / nu_max) or None, high, "r_s",
                       lambda refinement, origin: bounds.strain_certified(
                           ctx.surfaces, low, high, directions, refinement, origin))


def _pitch(scenario, ctx: Context):
    return ctx.parameter("bounds.pitch", scenario.bounds.pitch)


def bending_rows(scenario, ctx: Context) -> list[Rows]:
    mu_max = ctx.parameter("bounds.bending", scenario.bounds.bending)
    return _formulated(ctx, "bending", ctx.surfaces.h, None, mu_max, "theta_s",
                       lambda refinement, origin: [bounds.bending_certified(
                           ctx.surfaces, mu_max, _pitch(scenario, ctx), refinement, origin)])


def speed_rows(scenario, ctx: Context) -> list[Rows]:
    v_max = ctx.parameter("bounds.speed", scenario.bounds.speed)
    return _formulated(ctx, "speed", ctx.surfaces.v, None, v_max, "r_t",
                       lambda refinement, origin: [bounds.speed_certified(
                           ctx.surfaces, v_max, refinement, origin)])


def angular_rate_rows(scenario, ctx: Context) -> list[Rows]:
    w_max = ctx.parameter("bounds.angular_rate", scenario.bounds.angular_rate)
    return _formulated(ctx, "angular_rate", ctx.surfaces.w, None, w_max, "theta_t",
                       lambda refinement, origin: [bounds.angular_rate_certified(
                           ctx.surfaces, w_max, _pitch(scenario, ctx), refinement, origin)])


def acceleration_rows(scenario, ctx: Context) -> list[Rows]:
    if scenario.bounds.acceleration is None:
        return []
    a_max = ctx.parameter("bounds.acceleration", scenario.bounds.acceleration)
    origin = ctx.origin(("bounds", "acceleration"), "acceleration (certified, on r_tt)")
    return [bounds.acceleration_certified(ctx.surfaces, a_max, ctx.refinement(origin), origin)]


def pitch_rows(scenario, ctx: Context) -> list[Rows]:
    return [bounds.pitch(ctx.surfaces, _pitch(scenario, ctx),
                         ctx.origin(("bounds", "pitch"), "pitch (on theta control points)"))]


def obstacle_numbers(scenario, index: int) -> dict[str, Any]:
    """The parameters of obstacle ``index``'s rows, by key (what :func:`obstacle_rows`
    passes to ``ctx.parameter``): a replan that moves an obstacle changes only these."""
    obstacle = scenario.obstacles[index]
    shape, margin, key = obstacle.shape, scenario.obstacle_margin(obstacle), f"obstacles[{index}]"
    out = {f"{key}.velocity": geometry.obstacle_velocity(shape)} \
        if geometry.is_moving(shape) else {}
    if geometry.is_accelerating(shape):
        out[f"{key}.acceleration"] = geometry.obstacle_acceleration(shape)
    if needs_directions(shape):  # sphere, ellipsoid: ||M (r - c)|| >= 1
        center, matrix = obstacles.obstacle_frame(shape, margin)
        return {**out, f"{key}.center": center, f"{key} frame": matrix}
    if CLEARANCE_ROWS[shape.kind] == "halfspace":
        normal = np.asarray(shape.normal, dtype=float)
        normal = normal / np.linalg.norm(normal)
        return {**out, f"{key}.normal": normal,
                f"{key}.point": float(normal @ np.asarray(shape.point))}
    return {**out, f"{key} vertices": obstacle_vertices(shape)}


def obstacle_rows(scenario, ctx: Context) -> list[Rows]:
    out: list[Rows] = []
    for index, obstacle in enumerate(scenario.obstacles):
        shape = obstacle.shape
        margin = scenario.obstacle_margin(obstacle)
        origin = ctx.origin(("obstacles", index),
                            f"obstacle {obstacle_label(obstacle, index)} ({shape.kind})")
        refinement = ctx.refinement(origin)
        key = origin.key
        numbers = obstacle_numbers(scenario, index)
        surfaces = ctx.surfaces  # one that moves: the rows on r as seen from it, r - v t
        if geometry.is_moving(shape):
            acceleration = (ctx.parameter(f"{key}.acceleration",
                                          numbers[f"{key}.acceleration"])
                            if geometry.is_accelerating(shape) else None)
            surfaces = obstacles.drifted(
                surfaces, ctx.parameter(f"{key}.velocity", numbers[f"{key}.velocity"]),
                acceleration)
        if needs_directions(shape):
            out.extend(obstacles.ellipsoid_rows(
                surfaces, ctx.parameter(f"{key}.center", numbers[f"{key}.center"]),
                ctx.parameter(f"{key} frame", numbers[f"{key} frame"]),
                ctx.directions(direction_block(index)), refinement, origin))
        elif CLEARANCE_ROWS[shape.kind] == "halfspace":
            out.append(obstacles.halfspace(
                surfaces, ctx.parameter(f"{key}.normal", numbers[f"{key}.normal"]),
                ctx.parameter(f"{key}.point", numbers[f"{key}.point"]), margin,
                refinement, origin))
        else:
            planes = ctx.layout.entries(ctx.x, plane_block(index))
            out.extend(obstacles.separating_planes(
                surfaces, planes, ctx.parameter(f"{key} vertices", numbers[f"{key} vertices"]),
                margin, refinement, origin))
    return out


def edge_pins(ctx: Context) -> list[edges.Pin]:
    """The decision variables the formations fix (``compiler.terms.edges.Pin``)."""
    out = []
    for target in (ctx.initial, ctx.final):
        path = tuple(target.key.split("."))
        out.extend(edges.edge_pins(target, ctx.layout, ctx.position(path),
                                   on_pose="v" not in ctx.layout))
    return out


def edge_rows(scenario, ctx: Context) -> list[Rows]:
    """What the formations ask beyond their pins (:func:`edge_pins`)."""
    out = []
    for target in (ctx.initial, ctx.final):
        path = tuple(target.key.split("."))
        out.extend(edges.edge_conditions(ctx.surfaces, target, ctx.position(path), ctx.parameter,
                                         on_pose="v" not in ctx.layout, pinned=True))
    return out


def separation_rows(scenario, ctx: Context) -> list[Rows]:
    """``formation.separation``: the chords of the agents close along the rod
    (:mod:`compiler.terms.separation`)."""
    rod = scenario.formation
    scales = rod.separation_scales()
    if scales is None:
        return []
    value = ctx.parameter("formation.separation", scales)
    out: list[Rows] = []
    gaps = separation.layout_gaps(scenario, ctx.layout)
    for gap in gaps:
        apart = "neighbours" if gap == 1 else f"agents {gap} apart"
        origin = ctx.origin(("formation", "separation"), f"separation of {apart} (chord)")
        out.extend(separation.separation_certified(
            ctx.surfaces, value, rod.agents, gap, ctx.directions(separation.separation_block(gap)),
            ctx.refinement(origin), origin))
    if far_pairs.REACH_BLOCK in ctx.layout:
        apart = f"agents more than {len(gaps)} apart"
        origin = ctx.origin(("formation", "separation"), f"separation of {apart} (reach)")
        out.extend(far_pairs.reach_rows(ctx.surfaces, value, rod.agents, len(gaps),
                                        ctx.directions(far_pairs.REACH_BLOCK), ctx.patches,
                                        origin, ctx.refinement(origin).lift))
        if far_pairs.PLANE_BLOCK in ctx.layout:
            origin = ctx.origin(("formation", "separation"),
                                f"separation of {apart} (segment planes)")
            out.extend(far_pairs.plane_rows(ctx.surfaces, value,
                                            ctx.directions(far_pairs.PLANE_BLOCK), ctx.patches,
                                            origin, ctx.refinement(origin).lift))
    return out


CONSTRAINTS: tuple[tuple[str, Callable[[Any, Context], list[Rows]]], ...] = (
    ("formation", kinematics_rows),
    ("formation.separation", separation_rows),
    ("formations", edge_rows),
    ("bounds.strain", strain_rows),
    ("bounds.bending", bending_rows),
    ("bounds.speed", speed_rows),
    ("bounds.angular_rate", angular_rate_rows),
    ("bounds.acceleration", acceleration_rows),
    ("bounds.pitch", pitch_rows),
    ("obstacles", obstacle_rows),
)
"""Every constraint family, by the scenario key it implements, in row order."""


# ------------------------------------------------------------------- costs


def _weight(ctx: Context, name: str, value):
    """A cost term's weight, as a parameter."""
    number = float(value if isinstance(value, (int, float)) else value.weight)
    return ctx.parameter(f"cost.{name}.weight", number)


def leader_tracking_cost(scenario, ctx: Context, spec) -> CostTerm:
    targets = getattr(spec, "targets", None)
    final = ctx.final
    first_position, last_position = final.position[0], final.position[-1]
    first_euler = last_euler = None
    if final.attitude is not None:
        first_euler, last_euler = final.attitude[0], final.attitude[-1]
    if targets is not None:
        if targets.first is not None:
            first_position = _or(targets.first.position, first_position)
            first_euler = _or(targets.first.euler, first_euler)
        if targets.last is not None:
            last_position = _or(targets.last.position, last_position)
            last_euler = _or(targets.last.euler, last_euler)
    key = "cost.leader_tracking.targets"
    first_position = ctx.parameter(f"{key}.first.position", first_position)
    last_position = ctx.parameter(f"{key}.last.position", last_position)
    if first_euler is not None:
        first_euler = ctx.parameter(f"{key}.first.euler", first_euler)
    if last_euler is not None:
        last_euler = ctx.parameter(f"{key}.last.euler", last_euler)
    return costs.leader_tracking(ctx.surfaces, _weight(ctx, "leader_tracking", spec),
                                 first_position, first_euler, last_position, last_euler,
                                 ctx.origin(("cost", "leader_tracking"), "leader tracking"))


def _or(value, default):
    return default if value is None else np.asarray(value, dtype=float)


def time_cost(scenario, ctx: Context, spec) -> CostTerm:
    return costs.time(ctx.surfaces, _weight(ctx, "time", spec),
                      ctx.origin(("cost", "time"), "time"))


def energy_cost(scenario, ctx: Context, spec) -> CostTerm:
    return costs.energy(ctx.surfaces, _weight(ctx, "energy", spec),
                        ctx.origin(("cost", "energy"), "energy"))


def acceleration_cost(scenario, ctx: Context, spec) -> CostTerm:
    return costs.acceleration(ctx.surfaces, _weight(ctx, "acceleration", spec),
                              ctx.origin(("cost", "acceleration"), "acceleration"))


COSTS: dict[str, Callable[[Any, Context, Any], CostTerm]] = {
    "leader_tracking": leader_tracking_cost,
    "time": time_cost,
    "energy": energy_cost,
    "acceleration": acceleration_cost,
}
"""Every cost term of ``cost``, by its name in the language."""


def soft_edge_costs(ctx: Context) -> list[CostTerm]:
    """The terminal penalties of formations with ``fit: soft``."""
    return [
        costs.soft_edge(ctx.surfaces, target.column,
                        ctx.parameter(f"{target.key} position", target.position),
                        ctx.parameter(f"{target.key}.weight", target.weight),
                        ctx.origin(tuple(target.key.split(".")), f"{target.key} (soft fit)"))
        for target in (ctx.initial, ctx.final)
        if target.fit == "soft"
    ]


# ------------------------------------------------------------------ helpers


STRAIN_DIRECTIONS = "directions[bounds.strain]"
"""The layout block of the lower strain bound's direction fields (certified, nu_min > 0)."""


def direction_block(index: int) -> str:
    """The layout block of the direction fields of obstacle ``index`` (sphere, ellipsoid)."""
    return f"directions[obstacles[{index}]]"


CLEARANCE_ROWS: dict[str, str] = {
    "sphere": "directions",
    "ellipsoid": "directions",
    "box": "planes",
    "polytope": "planes",
    "halfspace": "halfspace",
}
"""How each obstacle shape's clearance rows are written, by its key: ``directions`` (a
unit direction field per patch, ``||M (r - c)|| >= 1`` for a ball or ellipsoid),
``planes`` (a separating plane per patch against the vertices of a box or polytope) or
``halfspace`` (the plane itself).  ``tests/test_coverage.py`` checks every shape has one."""


def needs_directions(shape) -> bool:
    return CLEARANCE_ROWS[shape.kind] == "directions"


def plane_block(index: int) -> str:
    """The layout block of the separating planes of obstacle ``index``."""
    return f"planes[{index}]"


def obstacle_label(obstacle, index: int) -> str:
    return obstacle.name if getattr(obstacle, "name", None) else str(index)


def obstacle_vertices(shape) -> np.ndarray:
    """The vertices of a box or polytope obstacle, ``(V, 3)``."""
    if shape.kind == "polytope":
        return np.asarray(shape.vertices, dtype=float)
    half = np.asarray(shape.size, dtype=float) / 2.0
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    rotation = geometry.euler_to_matrix(shape.euler)
    return np.asarray(shape.center, dtype=float) + (signs * half) @ rotation.T


def needs_planes(shape) -> bool:
    return CLEARANCE_ROWS[shape.kind] == "planes"
