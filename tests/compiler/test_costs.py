"""Cost terms are integrated exactly: each against Gauss-Legendre quadrature of its integrand."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from rodplan.compiler import bernstein as bz
from rodplan.compiler.compile import compile_scenario
from rodplan.compiler.rows import Origin
from rodplan.compiler.surfaces import Surfaces
from rodplan.compiler.terms import costs
from rodplan.dsl.models import CostTerm

NODES, WEIGHTS = np.polynomial.legendre.leggauss(16)
X, W = 0.5 * (NODES + 1.0), 0.5 * WEIGHTS
ORIGIN = Origin("cost", "test")


@pytest.fixture
def surfaces():
    """Random numeric fields wrapped as constant CasADi surfaces, L = 0.3, T = 1.7."""
    rng = np.random.default_rng(5)
    m, n = 4, 3
    fields = {name: rng.normal(size=(m + 1, n + 1, 3)) for name in
              ("r", "theta", "l", "h", "v", "w")}
    wrapped = {name: [ca.SX(ca.DM(value[..., k])) for k in range(3)]
               for name, value in fields.items()}
    return fields, Surfaces(**wrapped, horizon=ca.SX(1.7), length=0.3, degree=(m, n))


def value(term) -> float:
    return float(ca.evalf(term.expr))


def test_leader_tracking_is_the_time_integral_of_both_leaders_errors(surfaces):
    fields, s = surfaces
    targets = [np.array([0.1, 0.2, 0.3]), np.array([0.0, 0.1, 0.2]),
               np.array([-0.1, 0.4, 0.0]), np.array([0.3, 0.0, 0.1])]
    term = costs.leader_tracking(s, 2.0, targets[0], targets[1], targets[2], targets[3], ORIGIN)
    expected = 0.0
    for row, position, euler in ((0, targets[0], targets[1]), (-1, targets[2], targets[3])):
        r = bz.evaluate_curve(fields["r"][row], X)
        theta = bz.evaluate_curve(fields["theta"][row], X)
        integrand = ((r - position) ** 2).sum(axis=1) + ((theta - euler) ** 2).sum(axis=1)
        expected += 1.7 * W @ integrand
    assert np.isclose(value(term), 2.0 * expected, rtol=1e-12)


def test_energy_and_acceleration(surfaces):
    fields, s = surfaces
    grid = W[:, None] * W[None, :]
    speed = (bz.evaluate_surface(fields["v"], X, X) ** 2).sum(-1)
    rate = (bz.evaluate_surface(fields["w"], X, X) ** 2).sum(-1)
    # (1/L) int_0^L int_0^T ... ds dt = T * mean over the unit square
    expected = 0.5 * 1.7 * (grid * (speed + rate)).sum()
    assert np.isclose(value(costs.energy(s, 0.5, ORIGIN)), expected, rtol=1e-12)
    second = bz.derivative_surface(bz.derivative_surface(fields["r"], 1), 1) / 1.7**2
    accel = (bz.evaluate_surface(second, X, X) ** 2).sum(-1)
    assert np.isclose(value(costs.acceleration(s, 1.0, ORIGIN)), 1.7 * (grid * accel).sum(),
                      rtol=1e-12)
    assert np.isclose(value(costs.time(s, 3.0, ORIGIN)), 5.1)


def test_a_soft_fit_is_the_weighted_squared_distance_to_the_target(surfaces):
    fields, s = surfaces
    target = np.zeros((5, 3))
    term = costs.soft_edge(s, -1, target, 10.0, ORIGIN)
    edge = bz.evaluate_curve(fields["r"][:, -1], X)
    assert np.isclose(value(term), 10.0 * W @ (edge**2).sum(axis=1), rtol=1e-12)


def test_every_cost_term_of_the_language_compiles(load_case):
    scenario = load_case("paper_case1_ellipse")
    cost = scenario.cost.model_copy(update={
        "time": CostTerm(weight=0.1),
        "energy": CostTerm(weight=0.01),
        "acceleration": CostTerm(weight=0.001),
    })
    nlp = compile_scenario(scenario.model_copy(update={"cost": cost}))
    assert [term.origin.key for term in nlp.costs] == ["cost.leader_tracking", "cost.time",
                                                         "cost.energy", "cost.acceleration"]
