"""The baselines of ``bench/scaling.py``: the per-agent method and SLSQP on a compiled NLP."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

# bench/ is a folder of scripts, not an installed package: import its baselines the way
# the scripts do, with bench/ on the path
BENCH = Path(__file__).resolve().parents[2] / "bench"
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))

from baselines.per_agent import (  # noqa: E402
    boundary_points,
    per_agent_nlp,
    plan_of,
    sampled_check,
)

from rodplan.compiler import bernstein as bz  # noqa: E402
from rodplan.solvers.backends import SolveOptions, solve  # noqa: E402

SEPARATION = 0.05  # below the 0.12 m between the three vehicles' start and end points


def solve_slsqp(*args, **kwargs):
    """``baselines.slsqp.solve_slsqp``; scipy comes with the ``bench`` extra."""
    pytest.importorskip("scipy", reason="the SLSQP baseline needs scipy: pip install '.[bench]'")
    from baselines.slsqp import solve_slsqp as solve_with_slsqp

    return solve_with_slsqp(*args, **kwargs)


@pytest.fixture
def case1(load_case):
    return load_case("paper_case1_ellipse")


@pytest.fixture
def three(case1):
    return per_agent_nlp(case1, 3, SEPARATION, degree=4)


def test_sizes_follow_the_boundary_control_points(three):
    # n = 4, start at rest: p[0], p[1] and p[4] fixed, 2 free control points x 3 x 3 + T;
    # rows 1..6 of the speed product (degree 6), rows 2..7 of the others (degree 8)
    assert three.variables == 3 * 3 * 2 + 1
    assert three.rows_by_family() == {"bounds.speed": 3 * 6, "obstacles[0]": 3 * 6,
                                      "formation.agents": 3 * 6}
    assert three.constraints == 54


def test_pair_rows_are_the_product_control_points(three, case1):
    x = np.random.default_rng(7).normal(scale=0.1, size=three.variables)
    x[-1] = 1.3
    g = three.g_at(x)
    curves = three.curves(x)
    difference = curves[0] - curves[1]
    squared = bz.product_curve(difference, difference).sum(axis=1)  # degree 8, numpy
    name, start, _ = three.families[2]
    assert name == "formation.agents"
    np.testing.assert_allclose(g[start:start + 6], squared[2:8] / SEPARATION**2, rtol=1e-12)
    start_points, end_points = boundary_points(case1, 3)
    np.testing.assert_allclose(curves[:, 0], start_points)
    np.testing.assert_allclose(curves[:, 1], start_points)  # at rest
    np.testing.assert_allclose(curves[:, -1], end_points)


def test_three_vehicles_solve_and_hold_between_control_points(three, case1):
    raw = solve(three, "ipopt", SolveOptions(max_time=60))
    assert raw.status == "solved"
    plan = plan_of(three, raw)
    assert plan.violation <= 1e-8
    check = sampled_check(plan, case1, samples=4001)
    assert check["speed_max"] <= case1.bounds.speed * (1 + 1e-6)
    assert check["obstacles[0]_clearance_min"] >= -1e-8
    assert check["separation_min"] >= SEPARATION * (1 - 1e-6)
    assert check["start_error"] < 1e-12
    assert check["end_error"] < 1e-12
    assert 0.01 <= plan.horizon <= 1000.0


def test_boundary_points_closer_than_the_separation_are_refused(case1):
    with pytest.raises(ValueError, match=r"formation\.agents: the boundary points alone"):
        per_agent_nlp(case1, 3, 0.2, degree=4)


def test_slsqp_solves_a_small_constrained_problem():
    x = ca.SX.sym("x", 2)
    # min (x-1)^2 + (y-2)^2  s.t.  x + y <= 1,  x - y = -0.5,  x >= 0:  (0.25, 0.75)
    nlp = SimpleNamespace(x=x, f=(x[0] - 1) ** 2 + (x[1] - 2) ** 2,
                          g=ca.vertcat(x[0] + x[1], x[0] - x[1]),
                          lbg=np.array([-np.inf, -0.5]), ubg=np.array([1.0, -0.5]),
                          lbx=np.array([0.0, -np.inf]), ubx=np.array([np.inf, np.inf]),
                          x0=np.array([2.0, 0.0]))
    result = solve_slsqp(nlp, max_time=10)
    assert result.status == "solved"
    np.testing.assert_allclose(result.x, [0.25, 0.75], atol=1e-5)
    assert result.violation <= 1e-8
    assert result.objective == pytest.approx(0.75**2 + 1.25**2, abs=1e-6)
    assert result.evaluations["g"] > 0


def test_slsqp_stops_at_its_time_limit(three):
    result = solve_slsqp(three, max_time=0.0)
    assert result.status == "not_converged"
    assert result.time_limited
    assert result.iterations == 1


def test_slsqp_finds_ipopts_optimum_on_the_per_agent_problem(three):
    ipopt = solve(three, "ipopt", SolveOptions(max_time=60))
    result = solve_slsqp(three, max_time=60)
    assert result.status == "solved"
    assert result.violation <= 1e-6
    assert result.objective == pytest.approx(ipopt.objective, rel=1e-3)
