"""The conventional per-agent Bernstein method: the baseline of ``bench/scaling.py``.

The method of Cichella et al. (IEEE TAC 2020) and Kielas-Jensen et al.
(Sensors 2022), as the seed authors' BeBOT toolkit writes it: each of N
vehicles is its own Bernstein polynomial p_i of degree n in tau = t / T over
one shared horizon T, and every condition is put on control points (product,
convex hull, end-point values):

    minimize    w T sum_{i in {0, N-1}} int_0^1 ||p_i(tau) - q_i||^2 dtau
                  + sum_i int_0^T ||dp_i/dt||^2 dt
    subject to  p_i(0) = a_i,  p_i(1) = b_i          (dp_i/dt = 0 at an end at rest),
                ||D p_i||^2 / v_max^2 - T^2 <= 0      (speed),
                ||p_i - c||^2 / (rho + eps)^2 >= 1    (each sphere),
                ||p_i - p_j||^2 / d_min^2 >= 1        (every pair i < j),
                T in time.bounds (or fixed),

each inequality on every control point of the product curve (degree 2n, or
2n - 2 for the speed), refined in t by the scenario's ``discretization``
(``elevate[1]``, ``split[1]``; none by default, as in rodplan).  ``a_i`` and
``b_i`` are the initial and final formations' curve points at
``s_i = i L / (N - 1)`` (the true curves, where rodplan's edge is their degree-m
projection), ``q_0``, ``q_{N-1}`` and ``w`` the scenario's
``cost.leader_tracking`` (positions only: a point vehicle has no attitude) and
D the derivative in tau, so that ``||dp/dt|| <= v_max`` at every t.

Sizes.  The boundary control points (``p_i[0]``, ``p_i[n]``, and ``p_i[1]``
or ``p_i[n-1]`` at an end at rest) are constants, not variables, so there are
``3 N (n + 1 - fixed) + 1`` variables.  A product control point whose factors
are all boundary control points does not depend on them either: it is checked
once, when the problem is built (a :class:`ValueError` if the boundary
conditions themselves violate a bound), and left out of ``g``.  For Case 1
(n = 6, start at rest) that is 12 N + 1 variables and
``10 N + 10 N + 10 N (N - 1) / 2`` rows (speed, sphere, pairs).

Rodplan's certified speed bound puts every control point of r_t in the ball,
which implies this product form; the baseline's is the less conservative of
the two, as the per-agent literature writes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.hull import refinement_matrix
from rodplan.compiler.nlp import NLP, families_of
from rodplan.dsl import geometry
from rodplan.dsl.models import Scenario
from rodplan.solvers.backends import RawResult

__all__ = ["PerAgentNLP", "PerAgentPlan", "boundary_points", "per_agent_nlp", "plan_of",
           "sampled_check"]


@dataclass(frozen=True)
class PerAgentNLP(NLP):
    """The per-agent problem as an :class:`compiler.nlp.NLP`, and how to read its ``x``.

    ``x`` holds the interior control points of every vehicle, then T when the
    horizon is free.  ``control_points`` gives all of them, boundary ones
    included, as a ``(n+1, 3 N)`` function of ``x`` (column ``3 i + k`` is
    component k of vehicle i); ``families`` names the rows of ``g``
    (``(name, start, stop)``).  ``solvers.backends.solve`` takes it as it takes
    a compiled scenario.
    """

    agents: int
    degree: int
    separation: float
    horizon: float | None
    control_points: ca.SX
    families: tuple[tuple[str, int, int], ...]

    def family_rows(self) -> dict[str, np.ndarray]:
        """Its rows by family, so the backend derives them family by family, as rodplan's
        (``solvers.derivatives``)."""
        return families_of(self.families)

    def curves(self, x: np.ndarray) -> np.ndarray:
        """Every vehicle's control points at a numeric ``x``: ``(N, n+1, 3)``."""
        flat = np.array(ca.Function("curves", [self.x], [self.control_points])(x))
        return flat.reshape(self.degree + 1, self.agents, 3).transpose(1, 0, 2)

    def horizon_of(self, x: np.ndarray) -> float:
        return float(x[-1]) if self.horizon is None else float(self.horizon)


@dataclass(frozen=True)
class PerAgentPlan:
    """A solved (or failed) per-agent plan: ``curves[i, j]`` multiplies ``B_j^n(t / T)``."""

    curves: np.ndarray
    horizon: float
    status: str
    return_status: str
    iterations: int
    objective: float
    setup_seconds: float
    solve_seconds: float
    violation: float


def boundary_points(scenario: Scenario, agents: int) -> tuple[np.ndarray, np.ndarray]:
    """The vehicles' start and end points ``(N, 3)``: the formations' curves at ``s_i``."""
    if agents < 2:
        raise ValueError(f"at least 2 agents, got {agents}")
    length = scenario.length
    s = np.linspace(0.0, length, agents)
    return (geometry.formation_points(scenario.formations.initial, s, length),
            geometry.formation_points(scenario.formations.final, s, length))


def _sum_components(curves: int) -> ca.DM:
    """``(3 J, J)``: adds the three component columns ``3 j + k`` of each curve j."""
    rows = np.arange(3 * curves)
    return ca.DM.triplet(rows.tolist(), (rows // 3).tolist(), [1.0] * rows.size,
                         3 * curves, curves)


def _squared_norms(curves: ca.SX) -> ca.SX:
    """Control points ``(2n+1, J)`` of ``||c_j||^2`` for J curves given as columns ``3 j + k``.

    The product property, each distinct pair of control points once
    (``compiler.bernstein.self_product_operators`` of a degree-(0, n) surface).
    """
    n = curves.size1() - 1
    first, second, rows, weights = bz.self_product_operators(0, n)
    combine = ca.DM.triplet(rows.tolist(), list(range(first.size)), weights.tolist(),
                            2 * n + 1, first.size)
    products = curves[first.tolist(), :] * curves[second.tolist(), :]
    return ca.mtimes(ca.mtimes(combine, products), _sum_components(curves.size2() // 3))


def _free_products(free: np.ndarray) -> np.ndarray:
    """Which control points of a curve's self-product touch one of its free control points."""
    n = free.size - 1
    lift_a, lift_b, combine = bz.product_matrices(n, n)
    touched = (lift_a @ free + lift_b @ free) > 0
    return (np.abs(combine) @ touched) > 0


def _refined(values: ca.SX, free: np.ndarray, refinement: np.ndarray | None):
    """Refined control points (rows) and which of them depend on the decision variables."""
    if refinement is None:
        return values, free
    return ca.mtimes(ca.DM(refinement), values), (np.abs(refinement) @ free) > 0


def _constant_rows(values: ca.SX, rows: np.ndarray, x: ca.SX, x0: np.ndarray) -> np.ndarray:
    """The value of rows that do not depend on ``x`` (evaluated once)."""
    if not rows.size:
        return np.zeros((0, values.size2()))
    return np.array(ca.Function("constant", [x], [values[rows.tolist(), :]])(x0))


def per_agent_nlp(scenario: Scenario, agents: int, separation: float,
                  degree: int | None = None, energy_weight: float = 1.0, *,
                  boundary: tuple[np.ndarray, np.ndarray] | None = None,
                  horizon_start: float | None = None,
                  time_weight: float = 0.0) -> PerAgentNLP:
    """The per-agent problem of ``scenario`` for ``agents`` vehicles (see the module docstring).

    ``degree`` defaults to the scenario's n (its degree in t); ``separation``
    is d_min (metres) between every two vehicles; ``energy_weight`` multiplies
    the sum of the velocity integrals (1: the sum itself, as the scaling
    benchmark defines the baseline; 1 / N would make it a mean).  For a
    scenario that is not a rod's (a sheet's, ``bench/sheet.py``): ``boundary``
    gives the vehicles' start and end points ``(N, 3)``, ``horizon_start`` the
    start's T (default ``time.guess``), ``time_weight`` a cost on T; a scenario
    without ``elevate``/``split`` or leader tracking has neither.

    Raises
    ------
    ValueError
        For obstacles other than spheres, or when the fixed boundary control
        points alone violate the separation or an obstacle.
    """
    n = int(scenario.discretization.degree[1] if degree is None else degree)
    if not separation > 0:
        raise ValueError(f"separation must be > 0, got {separation}")
    for index, obstacle in enumerate(scenario.obstacles):
        if obstacle.shape.kind != "sphere":
            raise ValueError(f"obstacles[{index}]: the per-agent baseline takes spheres only, "
                             f"got {obstacle.shape.kind}")
    start, end = boundary_points(scenario, agents) if boundary is None else boundary
    fixed_first = 2 if scenario.formations.initial.at_rest else 1
    fixed_last = 2 if scenario.formations.final.at_rest else 1
    interior = n + 1 - fixed_first - fixed_last
    if interior < 1:
        raise ValueError(f"degree {n} leaves no free control point between the boundary ones")
    free = np.zeros(n + 1)
    free[fixed_first:fixed_first + interior] = 1.0

    # decision variables: interior control points (interior, 3N), then T
    z = ca.SX.sym("p", interior, 3 * agents)
    free_horizon = scenario.time.is_free
    horizon = ca.SX.sym("T") if free_horizon else ca.SX(float(scenario.time.horizon))
    x = ca.vertcat(ca.vec(z), horizon) if free_horizon else ca.vec(z)
    first_row = ca.DM(start.reshape(1, -1))
    last_row = ca.DM(end.reshape(1, -1))
    points = ca.vertcat(*([first_row] * fixed_first), z, *([last_row] * fixed_last))

    # initial guess: straight lines between the boundary points, T = time.guess
    along = np.clip((np.arange(n + 1) - (fixed_first - 1)) / (interior + 1), 0.0, 1.0)
    guess = start.reshape(1, -1) + along[:, None] * (end - start).reshape(1, -1)
    x0 = guess[fixed_first:fixed_first + interior].reshape(-1, order="F")
    lbx, ubx = np.full(x0.size, -np.inf), np.full(x0.size, np.inf)
    if free_horizon:
        low, high = scenario.time.bounds
        guessed = scenario.time.guess if horizon_start is None else horizon_start
        x0 = np.append(x0, float(np.clip(guessed, low, high)))
        lbx, ubx = np.append(lbx, low), np.append(ubx, high)

    rod_like = hasattr(scenario.discretization, "elevate")
    elevate, split = (scenario.discretization.elevate[1], scenario.discretization.grid[1]) \
        if rod_like else (0, 1)

    def refinement(count: int) -> np.ndarray | None:
        if (elevate, split) == (0, 1):
            return None
        return refinement_matrix(count - 1, elevate, split)[0]

    blocks: list[tuple[str, ca.SX, float, float]] = []

    # speed: ||D p_i||^2 / v_max^2 - T^2 <= 0 (D in tau)
    velocity = bz.derivative_curve(points)
    velocity_free = (np.abs(bz.derivative_matrix(n)) @ free) > 0
    speed_squared = _squared_norms(velocity)
    values, variable = _refined(speed_squared, _free_products(velocity_free),
                                refinement(speed_squared.size1()))
    constant = _constant_rows(values, np.flatnonzero(~variable), x, x0)
    keep = variable.copy()
    keep[~variable] = np.any(constant > 0.0, axis=1)  # a constant nonzero speed still bounds T
    v_max = float(scenario.bounds.speed)
    blocks.append(("bounds.speed", values[np.flatnonzero(keep).tolist(), :] / v_max**2
                   - horizon**2, -np.inf, 0.0))

    def lower_bounded(name: str, squared: ca.SX, bound: float, what: str) -> None:
        values, variable = _refined(squared, _free_products(free), refinement(squared.size1()))
        constant = _constant_rows(values, np.flatnonzero(~variable), x, x0)
        if constant.size and constant.min() < bound**2 * (1.0 - 1e-12):
            raise ValueError(f"{name}: the boundary points alone are {np.sqrt(constant.min()):.6g}"
                             f" m apart, below the {what} {bound:.6g} m")
        blocks.append((name, values[np.flatnonzero(variable).tolist(), :] / bound**2,
                       1.0, np.inf))

    for index, obstacle in enumerate(scenario.obstacles):
        center = np.tile(np.asarray(obstacle.shape.center, dtype=float), agents)
        offset = points - ca.repmat(ca.DM(center.reshape(1, -1)), n + 1, 1)
        radius = float(obstacle.shape.radius) + scenario.obstacle_margin(obstacle)
        lower_bounded(f"obstacles[{index}]", _squared_norms(offset), radius, "clearance")

    # every pair i < j: ||p_i - p_j||^2 / d_min^2 >= 1
    first, second = np.triu_indices(agents, 1)
    pairs = first.size
    if pairs:
        component = np.tile(np.arange(3), pairs)
        columns = np.arange(3 * pairs)
        difference = ca.DM.triplet(
            np.concatenate([3 * np.repeat(first, 3) + component,
                            3 * np.repeat(second, 3) + component]).tolist(),
            np.concatenate([columns, columns]).tolist(),
            [1.0] * columns.size + [-1.0] * columns.size, 3 * agents, 3 * pairs)
        lower_bounded("formation.agents", _squared_norms(ca.mtimes(points, difference)),
                      float(separation), "separation")

    # cost: leader tracking (positions) and the velocity integrals
    cost = ca.SX(0.0)
    tracking = getattr(scenario.cost, "leader_tracking", None)
    if tracking is not None:
        total = ca.SX(0.0)
        for vehicle, target in ((0, tracking.targets.first), (agents - 1, tracking.targets.last)):
            offset = points[:, 3 * vehicle:3 * vehicle + 3] - ca.repmat(
                ca.DM(np.asarray(target.position, dtype=float).reshape(1, 3)), n + 1, 1)
            total = total + ca.sum2(bz.integral_curve(bz.product_curve(offset, offset)))
        cost = cost + float(tracking.weight) * horizon * total
    cost = cost + energy_weight * ca.sum2(bz.integral_curve(speed_squared)) / horizon
    if time_weight and free_horizon:
        cost = cost + time_weight * horizon

    families, g_parts, lbg, ubg, row = [], [], [], [], 0
    for name, expr, lower, upper in blocks:
        flat = ca.vec(expr)
        families.append((name, row, row + flat.numel()))
        row += flat.numel()
        g_parts.append(flat)
        lbg.append(np.full(flat.numel(), lower))
        ubg.append(np.full(flat.numel(), upper))
    return PerAgentNLP(
        x=x, f=ca.SX(cost), g=ca.vertcat(*g_parts), lbx=lbx, ubx=ubx,
        lbg=np.concatenate(lbg), ubg=np.concatenate(ubg), x0=np.asarray(x0, dtype=float),
        p=ca.SX(0, 1), p0=np.zeros(0), agents=agents, degree=n, separation=float(separation),
        horizon=None if free_horizon else float(scenario.time.horizon),
        control_points=points, families=tuple(families))


def plan_of(nlp: PerAgentNLP, raw: RawResult) -> PerAgentPlan:
    """The vehicles' curves from a backend's result, with the largest row violation."""
    g = nlp.g_at(raw.x)
    violation = float(np.max(np.concatenate([nlp.lbg - g, g - nlp.ubg, [0.0]])))
    return PerAgentPlan(
        curves=nlp.curves(raw.x), horizon=nlp.horizon_of(raw.x), status=raw.status,
        return_status=raw.return_status, iterations=raw.iterations, objective=raw.objective,
        setup_seconds=raw.setup_seconds, solve_seconds=raw.solve_seconds, violation=violation)


def sampled_check(plan: PerAgentPlan, scenario: Scenario, samples: int = 1001) -> dict[str, float]:
    """The plan's extremes on ``samples`` times: a check of the control-point conditions.

    Largest speed (m/s), smallest clearance to each sphere's grown surface
    (m, ``rho + eps`` subtracted), smallest distance between any two vehicles
    (m), and the largest start and end errors (m).
    """
    curves, n = plan.curves, plan.curves.shape[1] - 1
    tau = np.linspace(0.0, 1.0, samples)
    positions = np.einsum("tj,ajk->atk", bz.basis(n, tau), curves)
    velocity = np.einsum("tj,ajk->atk", bz.basis(n - 1, tau),
                         np.diff(curves, axis=1) * n) / plan.horizon
    start, end = boundary_points(scenario, curves.shape[0])
    out = {
        "speed_max": float(np.linalg.norm(velocity, axis=-1).max()),
        "start_error": float(np.linalg.norm(positions[:, 0] - start, axis=-1).max()),
        "end_error": float(np.linalg.norm(positions[:, -1] - end, axis=-1).max()),
    }
    for index, obstacle in enumerate(scenario.obstacles):
        distance = np.linalg.norm(positions - np.asarray(obstacle.shape.center), axis=-1)
        radius = float(obstacle.shape.radius) + scenario.obstacle_margin(obstacle)
        out[f"obstacles[{index}]_clearance_min"] = float(distance.min() - radius)
    closest = np.inf
    for i in range(curves.shape[0] - 1):
        gaps = np.linalg.norm(positions[i + 1:] - positions[i], axis=-1)
        closest = min(closest, float(gaps.min()))
    out["separation_min"] = closest
    return out
