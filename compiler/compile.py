"""``compile_scenario``: a scenario becomes the seed paper's Problem 2 as a CasADi NLP.

The decision vector holds the control points of r, theta, l, h, v, w (18
(m+1)(n+1) numbers), T when the horizon is free, and one separating plane per
patch for each box or polytope obstacle.  The number of agents appears nowhere.
"""

from __future__ import annotations

import json
from pathlib import Path

import casadi as ca
import numpy as np

from compiler import bernstein as bz
from compiler import guess
from compiler.formations import EdgeTarget, NotRepresentable, edge_target
from compiler.layout import Layout
from compiler.lifting import Lifting
from compiler.nlp import CompiledNLP, assemble
from compiler.surfaces import FIELDS, POSE_FIELDS, Surfaces
from compiler.table import (
    CONSTRAINTS,
    COSTS,
    Context,
    needs_planes,
    obstacle_vertices,
    plane_block,
    soft_edge_costs,
)
from compiler.terms.kinematics import consistent_strains
from compiler.terms.obstacles import plane_guess
from dsl.errors import Diagnostic, ScenarioError
from dsl.models import Scenario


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
        except ValueError as error:  # 'up' parallel to the tangent
            raise _error(scenario, ("formations", name, "attitude"), str(error)) from None
    return out[0], out[1]


def layout_of(scenario: Scenario, eliminate: bool = False) -> Layout:
    """The decision vector's blocks for a scenario (independent of the agents)."""
    m, n = scenario.discretization.degree
    paper = scenario.discretization.formulation == "paper"
    variables = POSE_FIELDS if eliminate and not paper else FIELDS
    shapes: dict[str, tuple[int, ...]] = dict.fromkeys(variables, (m + 1, n + 1, 3))
    if scenario.time.is_free:
        shapes["horizon"] = (1,)
    p, q = scenario.discretization.split
    for index, obstacle in enumerate(scenario.obstacles):
        if needs_planes(obstacle.shape):
            shapes[plane_block(index)] = (p * q, 4)
    return Layout.of(shapes)


def _guess_fields(scenario: Scenario, initial: EdgeTarget, final: EdgeTarget,
                  horizon: float, base: Path | None) -> dict[str, np.ndarray]:
    m, n = scenario.discretization.degree
    length = scenario.length
    attitude = initial.attitude if initial.attitude is not None else np.zeros((m + 1, 3))
    choice = scenario.solver.initial_guess
    if choice == "interpolate":
        return guess.interpolate(initial.position, final.position, attitude, n, length, horizon)
    if choice == "static":
        return guess.static(initial.position, attitude, n, length, horizon)
    return warm_start(resolve(choice, base), (m, n))


def resolve(path: str, base: Path | None) -> Path:
    """A path of the scenario, relative to the scenario file's folder."""
    candidate = Path(path)
    if not candidate.is_absolute() and base is not None:
        candidate = base / candidate
    return candidate


def warm_start(path: Path, degree: tuple[int, int]) -> dict[str, np.ndarray]:
    """Fields (and horizon) of a solution file, resampled to ``degree`` if it differs.

    Resampling evaluates each field on a grid and projects it, by least
    squares, onto the new basis in s and then in t.
    """
    document = json.loads(path.read_text(encoding="utf-8"))
    m, n = degree
    grid_s = np.linspace(0.0, 1.0, 4 * (m + 1) + 1)
    grid_t = np.linspace(0.0, 1.0, 4 * (n + 1) + 1)
    out = {}
    for name in FIELDS:
        field = np.asarray(document["fields"][name], dtype=float)
        if field.shape[:2] != (m + 1, n + 1):
            values = bz.evaluate_surface(field, grid_s, grid_t)
            rows = bz.project_curve(grid_s, values, m)
            field = np.moveaxis(bz.project_curve(grid_t, np.moveaxis(rows, 1, 0), n), 0, 1)
        out[name] = field
    out["horizon"] = np.array([float(document["horizon"])])
    return out


def compile_scenario(scenario: Scenario, *, lift: bool = True,
                     eliminate: bool = False) -> CompiledNLP:
    """Transcribe a scenario into a :class:`CompiledNLP` (the scenario is not changed).

    ``lift`` (default) makes the elevated and split control points and the
    product surfaces auxiliary variables, which keeps the Jacobian sparse;
    ``lift=False`` bounds them as direct expressions (the same feasible set).

    ``eliminate`` (certified formulation only) leaves l, h, v, w out of the
    decision vector: they follow from the pose (``consistent_strains``) and
    the kinematic rows vanish.  The optimum is the same, but IPOPT needs 2-3
    times more iterations without the lifted fields (Case 1: 172 against 75
    at (4, 4), 175 against 66 at (6, 6)), so the default keeps them.

    Raises
    ------
    ScenarioError
        Where the scenario asks for something no NLP can express (``fit: exact``
        for a curve that is not a polynomial of degree m in s).
    """
    m, n = scenario.discretization.degree
    length = scenario.length
    initial, final = _targets(scenario, m)
    layout = layout_of(scenario, eliminate)
    x = ca.SX.sym("x", layout.size)
    free = scenario.time.is_free
    horizon = layout.entries(x, "horizon") if free else ca.SX(float(scenario.time.horizon))
    fields = {name: layout.components(x, name) for name in FIELDS if name in layout}
    if "l" not in fields:  # eliminated (certified only): l, h, v, w follow from the pose
        fields.update(consistent_strains(fields["r"], fields["theta"], length, horizon))
    surfaces = Surfaces(**fields, horizon=horizon, length=length, degree=(m, n))

    def position(path: tuple) -> str | None:
        found = scenario.position(path)
        return str(found) if found is not None else None

    discretization = scenario.discretization
    lifting = Lifting() if lift else None
    ctx = Context(surfaces=surfaces, layout=layout, x=x, elevate=tuple(discretization.elevate),
                  split=tuple(discretization.split), lifting=lifting,
                  formulation=discretization.formulation, initial=initial, final=final,
                  position=position)
    constraints = [part for _, family in CONSTRAINTS for part in family(scenario, ctx)]
    cost_terms = [COSTS[name](scenario, ctx, spec) for name, spec in scenario.cost.terms().items()]
    cost_terms.extend(soft_edge_costs(ctx))

    lbx, ubx = np.full(layout.size, -np.inf), np.full(layout.size, np.inf)
    horizon_guess = (float(scenario.time.guess) if free else float(scenario.time.horizon))
    if free:
        lbx[layout.block("horizon").slice], ubx[layout.block("horizon").slice] = (
            scenario.time.bounds)
    base = Path(scenario.source_file).parent if scenario.source_file else None
    values = _guess_fields(scenario, initial, final, horizon_guess, base)
    if free:
        values.setdefault("horizon", np.array([horizon_guess]))
        values["horizon"] = np.clip(values["horizon"], *scenario.time.bounds)
    for index, obstacle in enumerate(scenario.obstacles):
        if needs_planes(obstacle.shape):
            values[plane_block(index)] = plane_guess(values["r"], obstacle_vertices(obstacle.shape),
                                                     discretization.split)
    x0 = layout.pack({name: values[name] for name in layout.names})
    if lifting is not None and lifting.size:
        constraints.extend(lifting.rows())
        aux_x0 = lifting.initial_values(x, x0)
        layout = Layout.of({**{b.name: b.shape for b in layout.blocks},
                            "auxiliary": (lifting.size,)})
        x, x0 = ca.vertcat(x, lifting.vector()), np.concatenate([x0, aux_x0])
        lbx = np.concatenate([lbx, np.full(lifting.size, -np.inf)])
        ubx = np.concatenate([ubx, np.full(lifting.size, np.inf)])
    field_values = ca.vertcat(*[ca.vec(ca.horzcat(*[ca.vec(c.T) for c in fields[name]]).T)
                                for name in FIELDS])
    return assemble(layout, constraints, cost_terms, x, lbx, ubx, x0, field_values,
                    degree=(m, n), length=length,
                    horizon=None if free else float(scenario.time.horizon),
                    formulation=discretization.formulation)
