"""``compile_scenario``: a scenario becomes the seed paper's Problem 2 as a CasADi NLP.

The decision vector holds the control points of r and theta (6 (m+1)(n+1)
numbers; the ``paper`` formulation adds l, h, v, w), T when the horizon is
free, and per patch the direction fields and separating planes of the
certified rows.  The number of agents appears nowhere.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler import guess
from rodplan.compiler.formations import EdgeTarget, NotRepresentable, edge_target
from rodplan.compiler.hull import Patches
from rodplan.compiler.layout import Layout
from rodplan.compiler.lifting import Lifting, consistent_values
from rodplan.compiler.nlp import CompiledNLP, assemble
from rodplan.compiler.parameters import Parameters
from rodplan.compiler.presolve import edge_pieces
from rodplan.compiler.rows import Origin, Rows, rows
from rodplan.compiler.surfaces import FIELDS, POSE_FIELDS, Surfaces
from rodplan.compiler.table import (
    CONSTRAINTS,
    COSTS,
    STRAIN_DIRECTIONS,
    Context,
    direction_block,
    edge_pins,
    needs_directions,
    needs_planes,
    obstacle_vertices,
    plane_block,
    soft_edge_costs,
)
from rodplan.compiler.terms import far_pairs, separation
from rodplan.compiler.terms.bounds import direction_guess, direction_shape, fit_directions
from rodplan.compiler.terms.edges import Pin
from rodplan.compiler.terms.kinematics import consistent_strains
from rodplan.compiler.terms.obstacles import (
    obstacle_frame,
    plane_guess,
    seen_from,
)
from rodplan.compiler.terms.start import Start, start_rows
from rodplan.dsl import geometry
from rodplan.dsl.errors import Diagnostic, ScenarioError
from rodplan.dsl.initial_guess import GuessError, locate, read_guess
from rodplan.dsl.models import Scenario


def _error(scenario: Scenario, path: tuple, message: str) -> ScenarioError:
    position = scenario.position(path)
    return ScenarioError([Diagnostic(
        "error", message, path,
        file=position.file if position else scenario.source_file,
        line=position.line if position else None,
        column=position.column if position else None,
    )])


def _targets(scenario: Scenario, m: int) -> tuple[EdgeTarget, EdgeTarget]:
    length = scenario.length
    out = []
    for name, column in (("initial", 0), ("final", -1)):
        formation = getattr(scenario.formations, name)
        try:
            out.append(edge_target(formation, f"formations.{name}", column, length, m))
        except NotRepresentable as error:
            raise _error(scenario, ("formations", name, "fit"), str(error)) from None
        except geometry.UndefinedAttitude as error:
            raise _error(scenario, ("formations", name, "attitude"), str(error)) from None
    return out[0], out[1]


def patches_of(scenario: Scenario, edges=None) -> Patches:
    """The patches a compilation starts from.

    ``split: [p, q]``: the uniform grid.  ``split: auto``: the fewest pieces
    along s that the fixed edges need (``compiler.presolve.edge_pieces``), one
    along t; adaptive refinement (``solvers.refine``) splits further where
    the solve needs it.  ``edges``: ``(name, formation, EdgeTarget)`` of both
    formations when the caller has them.
    """
    discretization = scenario.discretization
    if discretization.adaptive:
        return Patches.grid(edge_pieces(scenario, edges), 1)
    return Patches.grid(*discretization.grid)


def layout_of(scenario: Scenario, patches: Patches | None = None, pairs: str = "near") -> Layout:
    """The decision vector's blocks for a scenario (independent of the agents).

    ``certified``: r, theta, T when free, and per patch the direction fields
    of the lower strain bound and of each sphere or ellipsoid and the
    separating plane of each box or polytope; ``paper`` adds l, h, v, w.
    """
    m, n = scenario.discretization.degree
    patches = patches or patches_of(scenario)
    paper = scenario.discretization.formulation == "paper"
    variables = FIELDS if paper else POSE_FIELDS
    shapes: dict[str, tuple[int, ...]] = dict.fromkeys(variables, (m + 1, n + 1, 3))
    if scenario.time.is_free:
        shapes["horizon"] = (1,)
    if not paper and scenario.bounds.strain[0] > 0:
        shapes[STRAIN_DIRECTIONS] = direction_shape(len(patches))
    for index, obstacle in enumerate(scenario.obstacles):
        if needs_planes(obstacle.shape):
            shapes[plane_block(index)] = (len(patches), 4)
        elif needs_directions(obstacle.shape):
            shapes[direction_block(index)] = direction_shape(len(patches))
    for gap in separation.scenario_gaps(scenario, pairs):
        shapes[separation.separation_block(gap)] = direction_shape(len(patches))
    if separation.far_pairs_needed(scenario, pairs):
        shapes.update(far_pairs.shapes(patches, n))
    return Layout.of(shapes)


def _guess_fields(scenario: Scenario, initial: EdgeTarget, final: EdgeTarget,
                  horizon: float, base: Path | None) -> dict[str, np.ndarray]:
    m, n = scenario.discretization.degree
    length = scenario.length
    attitude = initial.attitude if initial.attitude is not None else np.zeros((m + 1, 3))
    choice = scenario.solver.initial_guess
    if choice == "interpolate":
        fields = guess.interpolate(initial.position, final.position, attitude, n, length, horizon)
        frames = [_moving_frame(obstacle, scenario, horizon, n)
                  for obstacle in scenario.obstacles if needs_directions(obstacle.shape)]
        fields["r"] = guess.route_around(fields["r"], frames)
        return fields
    if choice == "static":
        return guess.static(initial.position, attitude, n, length, horizon)
    return warm_start(resolve(choice, base), (m, n))


def resolve(path: str, base: Path | None) -> Path:
    """A path of the scenario, relative to the scenario file's folder ``base``, and
    (with a ``base``) inside it after symbolic links are resolved
    (:func:`dsl.initial_guess.locate`); ``base=None``: a scenario without a source
    file, not confined.

    Raises
    ------
    ScenarioError
        At ``solver.initial_guess``: a path that leads outside ``base``.
    """
    try:
        return locate(path, base)
    except GuessError as error:
        raise _guess_error(error, None) from None


def warm_start(path: Path, degree: tuple[int, int]) -> dict[str, np.ndarray]:
    """Fields (and horizon) of a solution file, resampled to ``degree`` if it differs.

    The file is read as untrusted and must be a solution document
    (:func:`dsl.initial_guess.read_guess`).  Resampling evaluates each field on a
    grid and projects it, by least squares, onto the new basis in s and then in t.

    Raises
    ------
    ScenarioError
        At ``solver.initial_guess``, naming the file: it cannot be read, is not
        JSON, or is not a solution document (missing keys, wrong shapes, values
        that are not finite numbers, an unusable horizon).
    """
    try:
        document = read_guess(Path(path))
    except GuessError as error:
        raise _guess_error(error, str(path)) from None
    m, n = degree
    grid_s = np.linspace(0.0, 1.0, 4 * (m + 1) + 1)
    grid_t = np.linspace(0.0, 1.0, 4 * (n + 1) + 1)
    out = {}
    for name in FIELDS:
        field = document.fields[name]
        if field.shape[:2] != (m + 1, n + 1):
            values = bz.evaluate_surface(field, grid_s, grid_t)
            rows = bz.project_curve(grid_s, values, m)
            field = np.moveaxis(bz.project_curve(grid_t, np.moveaxis(rows, 1, 0), n), 0, 1)
        out[name] = field
    out["horizon"] = np.array([document.horizon])
    return out


def _guess_error(error: GuessError, file: str | None) -> ScenarioError:
    return ScenarioError([Diagnostic("error", error.message, ("solver", "initial_guess"),
                                     file=file, found=error.found, expected=error.expected)])


def compile_scenario(scenario: Scenario, *, lift: bool = True,
                     patches: Patches | None = None, pairs: str = "near",
                     start: Start | None = None,
                     guess: dict[str, np.ndarray] | None = None) -> CompiledNLP:
    """Transcribe a scenario into a :class:`CompiledNLP` (the scenario is not changed).

    ``lift`` (default) makes the control points of split patches auxiliary
    variables, which keeps the Jacobian sparse; ``lift=False`` bounds them as
    direct expressions (the same feasible set).  ``patches``
    replaces the uniform grid of ``discretization.split`` (adaptive
    refinement passes the partition it grew).  ``pairs``: which pairs of a
    ``formation.separation`` get rows (``compiler.terms.separation``).  ``start``
    (replanning, ``rodplan.planner``): rows that make the plan leave the initial
    formation with the start's velocity and attitude (``compiler.terms.start``).
    ``guess``: fields (``r``, ``theta``, and ``horizon`` when free) to start from
    instead of the scenario's ``solver.initial_guess``.

    In the ``certified`` formulation only r, theta (and T) are fields of the
    decision vector: l, h, v, w follow from the pose (``consistent_strains``,
    for the cost and the outputs) and no kinematic rows are needed.  The
    scenario's numbers are parameters (``compiler.parameters``), and the
    control points the formations fix are variable bounds (``pins``).

    Raises
    ------
    ScenarioError
        Where the scenario asks for something no NLP can express (``fit: exact``
        for a curve that is not a polynomial of degree m in s).
    """
    m, n = scenario.discretization.degree
    length = scenario.length
    initial, final = _targets(scenario, m)
    patches = patches or patches_of(scenario, [
        ("initial", scenario.formations.initial, initial),
        ("final", scenario.formations.final, final)])
    layout = layout_of(scenario, patches, pairs)
    x = ca.SX.sym("x", layout.size)
    parameters = Parameters()
    free = scenario.time.is_free
    horizon = (layout.entries(x, "horizon") if free
               else parameters("time.horizon", float(scenario.time.horizon)))
    fields = {name: layout.components(x, name) for name in FIELDS if name in layout}
    if "l" not in fields:  # certified: l, h, v, w follow from the pose
        fields.update(consistent_strains(fields["r"], fields["theta"], length, horizon))
    surfaces = Surfaces(**fields, horizon=horizon, length=length, degree=(m, n))

    def position(path: tuple) -> str | None:
        found = scenario.position(path)
        return str(found) if found is not None else None

    discretization = scenario.discretization
    lifting = Lifting() if lift else None
    ctx = Context(surfaces=surfaces, layout=layout, x=x, elevate=tuple(discretization.elevate),
                  patches=patches, lifting=lifting,
                  formulation=discretization.formulation, initial=initial, final=final,
                  position=position, parameter=parameters)
    constraints = [part for _, family in CONSTRAINTS for part in family(scenario, ctx)]
    if start is not None:
        if start.position.shape != (m + 1, 3):
            raise ValueError(f"a start of degree {start.position.shape[0] - 1} for a problem of "
                             f"degree m = {m}")
        constraints.extend(start_rows(surfaces, parameters("replan.velocity", start.velocity),
                                      parameters("replan.theta", start.theta),
                                      position(("formations", "initial"))))
    cost_terms = [COSTS[name](scenario, ctx, spec) for name, spec in scenario.cost.terms().items()]
    cost_terms.extend(soft_edge_costs(ctx))

    pins, conflicts = _unique_pins(edge_pins(ctx), x)
    constraints.extend(conflicts)
    lbx, ubx = np.full(layout.size, -np.inf), np.full(layout.size, np.inf)
    horizon_guess = (float(scenario.time.guess) if free else float(scenario.time.horizon))
    if free:
        lbx[layout.block("horizon").slice], ubx[layout.block("horizon").slice] = (
            scenario.time.bounds)
    base = Path(scenario.source_file).parent if scenario.source_file else None
    values = (dict(guess) if guess is not None
              else _guess_fields(scenario, initial, final, horizon_guess, base))
    if free:
        values.setdefault("horizon", np.array([horizon_guess]))
        values["horizon"] = np.clip(values["horizon"], *scenario.time.bounds)
    # the fields as guessed, then pinned; the separations guessed from the pinned start
    x0 = layout.pack({name: values.get(name, 0.0) for name in layout.names})
    for pin in pins:
        lbx[pin.indices] = ubx[pin.indices] = x0[pin.indices] = pin.values
    pinned = layout.unpack(x0)
    guessed = float(pinned["horizon"][0]) if "horizon" in pinned else horizon_guess
    x0 = layout.pack({**pinned, **guess_separations(scenario, pinned["r"], patches, layout,
                                                    guessed)})
    p, p0 = parameters.vector(), parameters.numbers()
    auxiliaries, depth = None, 0
    if lifting is not None and lifting.size:
        constraints.extend(lifting.rows())
        auxiliaries, depth = lifting.definitions_function(x, p), len(lifting.symbols)
        aux_x0 = consistent_values(auxiliaries, x0, np.zeros(lifting.size), p0, depth)
        layout = Layout.of({**{b.name: b.shape for b in layout.blocks},
                            "auxiliary": (lifting.size,)})
        x, x0 = ca.vertcat(x, lifting.vector()), np.concatenate([x0, aux_x0])
        lbx = np.concatenate([lbx, np.full(lifting.size, -np.inf)])
        ubx = np.concatenate([ubx, np.full(lifting.size, np.inf)])
    field_values = ca.vertcat(*[ca.vec(ca.horzcat(*[ca.vec(c.T) for c in fields[name]]).T)
                                for name in FIELDS])
    return assemble(layout, constraints, cost_terms, x, lbx, ubx, x0, field_values,
                    p=p, p0=p0, parameters=tuple(parameters.entries), pins=tuple(pins),
                    degree=(m, n), length=length,
                    horizon=None if free else float(scenario.time.horizon),
                    formulation=discretization.formulation, auxiliaries=auxiliaries,
                    lifting_depth=depth)


def _unique_pins(pins: list[Pin], x: ca.SX) -> tuple[list[Pin], list[Rows]]:
    """Pins as given, except where a variable is pinned twice to different values
    (at rest beside an edge at degree n = 1, where the next column is the other edge):
    those stay equality rows, and the problem says it is infeasible."""
    seen: dict[int, float] = {}
    kept, rows_ = [], []
    for pin in pins:
        clash = np.array([index in seen and not np.isclose(seen[index], value)
                          for index, value in zip(pin.indices, pin.values, strict=True)])
        if clash.any():
            rows_.append(rows(x[pin.indices[clash].tolist()], pin.values[clash],
                              pin.values[clash],
                              Origin(pin.key, f"{pin.label} (pinned twice)", pin.position),
                              np.full((int(clash.sum()), 2), np.nan)))
        for index, value in zip(pin.indices[~clash], pin.values[~clash], strict=True):
            seen[int(index)] = float(value)
        if (~clash).any():
            kept.append(Pin(pin.key, pin.label, pin.position, pin.indices[~clash],
                            pin.values[~clash]))
    return kept, rows_


def _moving_frame(obstacle, scenario: Scenario, horizon: float,
                  n: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`obstacle_frame`, its centre per column of r when the obstacle moves
    (``(n+1, 3)``, at the guessed ``horizon``)."""
    center, matrix = obstacle_frame(obstacle.shape, scenario.obstacle_margin(obstacle))
    if geometry.is_moving(obstacle.shape):
        center = center + geometry.offset_coefficients(obstacle.shape, horizon, n)
    return center, matrix


def guess_separations(scenario: Scenario, r: np.ndarray, patches: Patches,
                      layout: Layout, horizon: float) -> dict[str, np.ndarray]:
    """Initial direction fields and separating planes for a guessed r (and T =
    ``horizon``), by block name: what a compilation starts them from (and a replan
    renumbered from a template, ``rodplan.planner``)."""
    out = {}
    elevate = tuple(scenario.discretization.elevate)
    if STRAIN_DIRECTIONS in layout:
        derivative = bz.derivative_surface(r, 0)
        bound = scenario.bounds.strain[0] * scenario.length
        out[STRAIN_DIRECTIONS] = fit_directions(derivative, patches, bound, elevate)
    for index, obstacle in enumerate(scenario.obstacles):
        if needs_planes(obstacle.shape):  # a moving obstacle's planes: against r - v t
            out[plane_block(index)] = plane_guess(seen_from(r, obstacle.shape, horizon),
                                                  obstacle_vertices(obstacle.shape), patches)
        elif needs_directions(obstacle.shape):
            center, matrix = _moving_frame(obstacle, scenario, horizon, r.shape[1] - 1)
            out[direction_block(index)] = fit_directions((r - center) @ matrix.T, patches, 1.0,
                                                         elevate)
    for gap in separation.layout_gaps(scenario, layout):
        operator = separation.chord_operator(r.shape[0] - 1, scenario.formation.agents, gap)
        chord = separation.chord_surface(r, operator) / scenario.formation.separation_scales()
        out[separation.separation_block(gap)] = direction_guess(chord, patches)
    if far_pairs.REACH_BLOCK in layout:
        out.update(far_pairs.guess(r, scenario.formation.separation_scales(), patches))
    return out
