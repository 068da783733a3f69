"""Replanning in flight (``rodplan.planner``): a new certified plan from mid-course, with
position and velocity continuous; a replan that fails leaves the current plan."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rodplan.compiler import bernstein as bz
from rodplan.compiler.compile import compile_scenario
from rodplan.compiler.terms.start import Start
from rodplan.dsl.loader import load_scenario
from rodplan.planner import Planner, State, replanned_scenario
from rodplan.solvers.backends import SolveOptions, SolverCache
from rodplan.solvers.backends import backend as backend_named

SCENARIO = Path(__file__).resolve().parents[2] / "scenarios" / "crossing_ball.yaml"


@pytest.fixture(scope="module")
def planner():
    return Planner(load_scenario(SCENARIO))


def test_a_replan_starts_where_and_as_fast_as_the_plan_was_and_is_certified(planner):
    old = planner.current
    at = 0.4
    state = planner.state(at)
    replan = planner.replan(at)
    assert replan.accepted
    assert replan.certificate.passed
    new = replan.solution
    assert planner.current is new
    assert planner.started == at
    s = np.linspace(0.0, new.length, 11)
    before = old.sample("r", s, [at])[:, 0]
    after = new.sample("r", s, [0.0])[:, 0]
    np.testing.assert_allclose(after, before, atol=1e-9)
    rate = bz.derivative_surface(new.fields["r"], 1) / new.horizon
    old_rate = bz.derivative_surface(old.fields["r"], 1) / old.horizon
    weights = bz.basis(old.degree[1] - 1, np.array([at / old.horizon]))[0]
    np.testing.assert_allclose(rate[:, 0], np.einsum("j,ijc->ic", weights, old_rate),
                               atol=1e-7)
    np.testing.assert_allclose(new.fields["theta"][:, 0], state.theta, atol=1e-9)
    assert replan.iterations > 0
    assert replan.seconds > 0
    # the moving ball is where the mission clock says: the replan clears it at its t
    shape = planner.scenario.obstacles[0].shape
    times = np.linspace(0.0, new.horizon, 201)
    r = new.sample("r", np.linspace(0, new.length, 51), times)
    centre = np.asarray(shape.center) + np.outer(at + times, shape.velocity)
    assert (np.linalg.norm(r - centre[None], axis=-1) - shape.radius).min() >= -1e-6


def test_the_replan_equals_a_cold_solve_of_the_same_problem(planner):
    at = planner.started + 0.1
    state = planner.state(at)
    remaining = planner.current.horizon - (at - planner.started)
    replan = planner.replan(at)
    assert replan.accepted
    scenario = replanned_scenario(planner.scenario, state, at, remaining)
    cold_nlp = compile_scenario(scenario, patches=planner.patches,
                                start=Start(state.position, state.velocity, state.theta))
    cold = backend_named("ipopt").solve(cold_nlp, SolveOptions(), cache=SolverCache())
    assert cold.status == "solved"
    assert replan.solution.objective == pytest.approx(cold.objective, rel=1e-4, abs=1e-8)
    fields = cold_nlp.field_values(cold.x)
    np.testing.assert_allclose(replan.solution.fields["r"], fields["r"], atol=1e-4)


def test_a_second_replan_reuses_the_solver_and_the_primal_dual_point(planner):
    first = planner.replan(planner.started + 0.05)
    second = planner.replan(planner.started + 0.05)
    assert first.accepted
    assert second.accepted
    assert second.setup_seconds < 0.05  # the cached solver: no derivative setup
    assert len(planner.history) >= 4
    # the renumbered start's auxiliary variables agree with its fields
    nlp, _ = planner._warm
    if "auxiliary" in nlp.layout:
        size = nlp.layout.block("auxiliary").size
        assert np.abs(nlp.g_at(nlp.consistent_start(nlp.x0))[-size:]).max() < 1e-9


def test_the_planner_compiles_and_builds_its_solvers_once_before_any_replan():
    """``Planner(...)`` compiles the replans' NLP and builds its cold, fast warm and polish
    solvers: in flight, no replan compiles or derives (the cache only hits)."""
    planner = Planner(load_scenario(SCENARIO))
    built = planner.cache.misses
    assert built == 3  # cold, fast warm, polish
    replans = [planner.replan(planner.started + 0.05) for _ in range(3)]
    assert all(replan.accepted for replan in replans)
    assert planner.cache.misses == built
    assert all(replan.setup_seconds < 0.05 for replan in replans)
    assert [replan.attempts for replan in replans] == [1, 1, 1]


def test_a_planner_whose_replans_cannot_be_compiled_ahead_compiles_each(monkeypatch):
    """When the replans' NLP cannot be compiled when the planner is made (the replanned
    scenario refused), the planner is still made, and a replan compiles its own."""
    import rodplan.planner as planner_module
    from rodplan.dsl.errors import Diagnostic, ScenarioError

    def refused(*args, **kwargs):
        raise ScenarioError([Diagnostic("error", "no time left", ("time",))])

    scenario = load_scenario(SCENARIO)
    with monkeypatch.context() as patch:
        patch.setattr(planner_module, "replanned_scenario", refused)
        planner = Planner(scenario)
    assert planner._template is None
    assert planner.cache.misses == 0
    replan = planner.replan(0.3)
    assert replan.accepted
    assert replan.certificate.passed
    assert replan.setup_seconds > 0  # its solver was built then
    again = planner.replan(0.35)  # and the next one is warm, from it
    assert again.accepted
    assert again.setup_seconds > 0  # the fast warm solver, built now
    third = planner.replan(0.4)
    assert third.accepted
    assert third.setup_seconds < 0.05
    assert third.attempts == 1


def test_a_fast_attempt_that_does_not_solve_is_solved_again_cold(planner, monkeypatch):
    """The fast warm attempt stopped after one iteration: the replan is solved again from
    the same start, cold, with the scenario's own options, and certified.  (It need not
    be the plan the fast attempt finds when it may run on: a cold start can end in
    another local optimum.)"""
    import rodplan.planner as planner_module

    assert planner.replan(planner.started + 0.05).accepted  # so the next one is warm
    at = planner.started + 0.05
    state = planner.state(at)
    warm, previous = planner._warm, (planner.current, planner.started)
    monkeypatch.setattr(planner_module, "FAST_ITERATIONS", 1)
    given = []
    solve = planner_module.solve

    def spy(nlp, name, options, cache=None):
        given.append((nlp, options))
        return solve(nlp, name, options, cache=cache)

    monkeypatch.setattr(planner_module, "solve", spy)
    again = planner.replan(at, state=state)
    (nlp, fast), (same, cold) = given
    assert same is nlp
    assert fast.warm is not None
    assert fast.max_iter == 1
    assert {k: fast.options[k] for k in planner_module.REPLAN_FAST} == planner_module.REPLAN_FAST
    # the second solve is the scenario's own, cold: no multipliers, its own options
    assert cold.warm is None
    assert cold.options == planner.options.options
    assert cold.max_iter == planner.options.max_iter
    assert again.accepted
    assert again.certificate.passed
    assert again.attempts == 2
    assert again.iterations > 1
    # and it is that solve: the same start, cold, as a solver of its own finds it
    alone = backend_named("ipopt").solve(nlp, planner.options, cache=SolverCache())
    assert alone.status == "solved"
    assert again.solution.objective == pytest.approx(alone.objective, rel=1e-9)
    np.testing.assert_allclose(again.solution.fields["r"], nlp.field_values(alone.x)["r"],
                               atol=1e-9)
    monkeypatch.setattr(planner_module, "FAST_ITERATIONS", 25)
    planner._warm, (planner.current, planner.started) = warm, previous
    quick = planner.replan(at, state=state)
    assert quick.attempts == 1
    assert quick.certificate.passed


def _refusing_once(planner_module, monkeypatch, by: float) -> list:
    """Make the next certificate fail its first bounded maximum by ``by`` (relative), as a
    converged solve a hair outside a bound would; later ones are the true ones.  Returns the
    list of the options of every solve that follows."""
    from dataclasses import replace

    certify, solve, given = planner_module.certify, planner_module.solve, []

    def refusing(solution, scenario, **kwargs):
        found = certify(solution, scenario, **kwargs)
        if len(given) == 1:  # the fast attempt's
            k, entry = next((k, e) for k, e in enumerate(found.entries)
                            if e.kind == "max" and e.bound and e.passed)
            worse = replace(entry, upper=entry.bound * (1 + by), passed=False)
            found = replace(found, entries=(*found.entries[:k], worse, *found.entries[k + 1:]))
        return found

    def spy(nlp, name, options, cache=None):
        raw = solve(nlp, name, options, cache=cache)
        given.append((nlp, options, raw))
        return raw

    monkeypatch.setattr(planner_module, "certify", refusing)
    monkeypatch.setattr(planner_module, "solve", spy)
    return given


def test_a_fast_attempt_refused_by_a_hair_is_polished_not_solved_cold(planner, monkeypatch):
    """The certificate refuses the fast attempt's plan by 2e-6 of a bound: the replan is
    solved on from that attempt's own primal-dual point with the polish's tighter constraint
    tolerance, few iterations, certified, and no cold solve follows."""
    import rodplan.planner as planner_module

    assert planner.replan(planner.started + 0.05).accepted  # so the next one is warm
    given = _refusing_once(planner_module, monkeypatch, by=2e-6)
    outcome = planner.replan(planner.started + 0.05)
    assert outcome.accepted
    assert outcome.certificate.passed
    assert outcome.attempts == 2
    assert outcome.polished
    (_, fast, first), (nlp, polish, _) = given
    assert {k: polish.options[k] for k in planner_module.POLISH} == planner_module.POLISH
    assert polish.max_iter == planner_module.POLISH_ITERATIONS
    assert polish.warm is not None
    np.testing.assert_array_equal(polish.warm.lam_g, first.lam_g)
    np.testing.assert_array_equal(nlp.x0, first.x)
    assert {k: v for k, v in polish.options.items() if k not in planner_module.POLISH} == {
        k: v for k, v in fast.options.items() if k not in planner_module.POLISH}
    assert planner.current is outcome.solution


def test_a_polish_gets_only_the_time_left(planner, monkeypatch):
    from dataclasses import replace

    import rodplan.planner as planner_module

    assert planner.replan(planner.started + 0.05).accepted
    monkeypatch.setattr(planner, "options", replace(planner.options, max_time=50.0))
    given = _refusing_once(planner_module, monkeypatch, by=2e-6)
    assert planner.replan(planner.started + 0.05).polished
    (_, fast, _), (_, polish, _) = given
    assert fast.max_time == 50.0
    assert 0.0 < polish.max_time < 50.0


def test_with_no_time_left_there_is_no_further_solve(planner, monkeypatch):
    import time
    from dataclasses import replace

    monkeypatch.setattr(planner, "options", replace(planner.options, max_time=1e-9))
    assert planner._within_time_left(planner.options, time.perf_counter()) is None
    monkeypatch.setattr(planner, "options", replace(planner.options, max_time=None))
    assert planner._within_time_left(planner.options, 0.0) is planner.options


def test_a_fast_attempt_refused_by_more_than_a_hair_is_solved_cold(planner, monkeypatch):
    import rodplan.planner as planner_module

    assert planner.replan(planner.started + 0.05).accepted
    given = _refusing_once(planner_module, monkeypatch, by=10 * planner_module.HAIRLINE)
    outcome = planner.replan(planner.started + 0.05)
    assert outcome.accepted
    assert outcome.attempts == 2
    assert not outcome.polished
    (_, fast, _), (_, cold, _) = given
    assert fast.warm is not None
    assert cold.warm is None
    assert cold.options == planner.options.options


def test_the_polish_overrides_the_tolerance_in_either_spelling():
    from rodplan.planner import POLISH, POLISH_ITERATIONS, _polish_options

    fast = SolveOptions(max_iter=25, options={"ipopt.constr_viol_tol": 1e-3, "mu_max": 1e-7})
    polish = _polish_options("ipopt", fast)
    assert polish.options == {"mu_max": 1e-7, **POLISH}
    assert polish.max_iter == POLISH_ITERATIONS


def test_when_both_solves_fail_the_replan_says_what_each_found(planner, monkeypatch):
    """Two iterations for each solve: the replan fails, the plan stays, and its diagnosis
    holds the cold solve's findings, then the fast attempt's."""
    from dataclasses import replace

    assert planner.replan(planner.started + 0.05).accepted  # so the next one is warm
    current = planner.current
    monkeypatch.setattr(planner, "options", replace(planner.options, max_iter=2))
    outcome = planner.replan(planner.started + 0.05)
    assert not outcome.accepted
    assert outcome.attempts == 2
    assert planner.current is current
    fast = [finding.constraint.startswith("(fast warm attempt) ")
            for finding in outcome.solution.diagnosis]
    assert any(fast)
    assert fast == sorted(fast)  # the cold solve's findings first


def test_obstacles_of_another_kind_and_back_compile_once(planner, monkeypatch):
    """A box instead of the ball compiles (another structure); the ball again renumbers
    the planner's template, cold, and builds nothing."""
    import rodplan.planner as planner_module

    compiled = []
    compile_scenario = planner_module.compile_scenario

    def counting(*args, **kwargs):
        compiled.append(args)
        return compile_scenario(*args, **kwargs)

    monkeypatch.setattr(planner_module, "compile_scenario", counting)
    ball = planner.scenario.model_dump(mode="json")["obstacles"]
    box = [{"box": {"center": [0.5, 0.5, 0.5], "size": [0.05, 0.05, 0.05]}}]
    assert planner.replan(planner.started + 0.02, obstacles=box).accepted
    assert len(compiled) == 1
    built = planner.cache.misses
    again = planner.replan(planner.started + 0.02, obstacles=ball)
    assert again.accepted
    assert again.certificate.passed
    assert len(compiled) == 1
    assert planner.cache.misses == built
    assert again.attempts == 1


def test_the_fast_attempt_keeps_the_scenarios_own_options():
    from rodplan.planner import REPLAN_FAST, _fast_options

    given = SolveOptions(max_iter=10, options={"ipopt.mu_max": 1e-3, "tol": 1e-7})
    fast = _fast_options("ipopt", given)
    assert fast.max_iter == 10  # the scenario's, when below FAST_ITERATIONS
    assert "mu_max" not in fast.options
    assert fast.options["ipopt.mu_max"] == 1e-3
    assert {k: fast.options[k] for k in REPLAN_FAST if k != "mu_max"} == {
        k: v for k, v in REPLAN_FAST.items() if k != "mu_max"}
    assert _fast_options("blocksqp", given) is None
    assert _fast_options("ipopt", SolveOptions(max_iter=3000)).max_iter == 25


def test_a_state_of_another_degree_is_a_refused_replan(planner):
    current = planner.current
    line = np.outer(np.linspace(0, 1, 3), [0.0, 0.0, 0.24])
    wrong = State(line, np.zeros((3, 3)), np.zeros((3, 3)))
    outcome = planner.replan(planner.started + 0.01, state=wrong)
    assert outcome.status == "failed"
    assert not outcome.accepted
    assert "degree" in outcome.solution.diagnosis[0].constraint
    assert planner.current is current


def test_a_replan_that_cannot_solve_is_a_status_and_the_plan_stays(planner):
    current, started = planner.current, planner.started
    at = started + 0.05
    position = planner.state(at).position
    ball = {"sphere": {"center": position[3].tolist(), "radius": 0.05}}  # on the rod now
    outcome = planner.replan(at, obstacles=[ball])
    assert not outcome.accepted
    assert planner.current is current
    assert planner.started == started
    with pytest.raises(ValueError, match="outside the current plan"):
        planner.replan(started + current.horizon + 1.0)


@pytest.mark.parametrize(("obstacle", "key"), [
    ({"sphere": {"center": [0.1, 0.1, 0.1], "radius": 0.03, "velocity": "fast"}},
     "obstacles[0].sphere.velocity"),
    ({"sphere": {"center": [0.1, 0.1, 0.1], "radius": 0.03, "acceleration": [1, "x", 0]}},
     "obstacles[0].sphere.acceleration[1]"),
    ({"sphere": {"center": "here", "radius": 0.03, "velocity": [0, 1, 0]}},
     "obstacles[0].sphere.center"),
    ({"sphere": {"center": [0.1, 0.1, 0.1], "radius": 0.03, "velocity": [0, 1]}},
     "obstacles[0].sphere.velocity"),
    ({"sphere": {"center": [0.1, 0.1, 0.1], "radius": 0.03,
                 "acceleration": [0, 0, float("nan")]}}, "obstacles[0].sphere.acceleration[2]"),
    ("junk", "obstacles[0]"),
    ({"sphere": None}, "obstacles[0].sphere"),
    ({"sphere": {"center": [0.1, 0.1, 0.1], "radius": 0.03, "velocity": 0,
                 "acceleration": [0, 0, -1]}}, "obstacles[0].sphere.velocity"),
    ({"sphere": {"center": [0.1, 0.1, 0.1], "radius": 0.03, "velocity": np.zeros(3),
                 "acceleration": [0, 0, -1]}}, "obstacles[0].sphere.velocity"),  # as at rest
    ({"sphere": {"center": np.zeros(3), "radius": 0.03, "velocity": [0, 1, 0]}},
     "obstacles[0].sphere.center"),
])
def test_malformed_obstacles_given_to_a_replan_are_a_refused_replan(planner, obstacle, key):
    """Obstacles from a caller (a tracker, a network): what is not numbers of the right
    shape is a refused replan naming the key, the plan kept, never numpy's error."""
    current = planner.current
    outcome = planner.replan(planner.started + 0.01, obstacles=[obstacle])
    assert outcome.status == "failed"
    assert planner.current is current
    (line,) = outcome.solution.diagnosis[0].constraint.splitlines()
    assert f": {key}: " in line


def test_a_measured_state_is_projected_onto_the_degree(planner):
    state = planner.state(planner.started + 0.1)
    m = state.position.shape[0] - 1
    s = np.linspace(0.0, 1.0, 25)
    curve = bz.basis(m, s) @ state.position
    speed = bz.basis(m, s) @ state.velocity
    measured = State.measured(curve, speed, m)
    np.testing.assert_allclose(measured.position, state.position, atol=1e-10)
    np.testing.assert_allclose(measured.velocity, state.velocity, atol=1e-10)
    with pytest.raises(ValueError, match="cannot fix"):
        State.measured(curve[:3], speed[:3], m)


def test_a_start_is_checked():
    with pytest.raises(ValueError, match="three"):
        Start(np.zeros((4, 3)), np.zeros((5, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match="not finite"):
        Start(np.zeros((4, 3)), np.full((4, 3), np.nan), np.zeros((4, 3)))


def test_the_readme_replanning_example_runs(monkeypatch, capsys):
    import re

    text = (SCENARIO.parents[1] / "README.md").read_text(encoding="utf-8")
    section = text.split("## Moving obstacles and replanning", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)
    monkeypatch.chdir(SCENARIO.parents[1])
    exec(compile(code, "README.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("solved ")
    assert printed[0].endswith(" True")
    assert printed[1] == "True True"


def test_a_replan_sees_an_accelerating_obstacle_where_and_as_fast_as_it_then_is():
    """At mission time ``at`` the thrown ball is at ``c + v at + a at^2 / 2`` with the
    velocity ``v + a at``: the replanned scenario's ball then moves as the original one
    does from ``at`` on."""
    scenario = load_scenario(SCENARIO.parent / "thrown_ball.yaml")
    shape = scenario.obstacles[0].shape
    state = State(np.outer(np.linspace(0, 1, 7), [0.0, 0.0, 0.24]), np.zeros((7, 3)),
                  np.zeros((7, 3)))
    at = 0.3
    replanned = replanned_scenario(scenario, state, at, 1.0).obstacles[0].shape
    later = np.linspace(0.0, 0.9, 7)
    from rodplan.dsl import geometry

    np.testing.assert_allclose(
        np.asarray(replanned.center) + geometry.obstacle_offset(replanned, later),
        np.asarray(shape.center) + geometry.obstacle_offset(shape, at + later), atol=1e-12)
    np.testing.assert_allclose(replanned.acceleration, shape.acceleration)
