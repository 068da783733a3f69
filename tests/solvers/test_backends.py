"""The backend table: names, the unknown-name error, and the blockSQP cross-check."""

from __future__ import annotations

import numpy as np
import pytest

from rodplan.compiler.compile import compile_scenario
from rodplan.dsl.solver_options import InvalidOptions
from rodplan.solvers import backends
from rodplan.solvers.backends import (
    BACKENDS,
    Ipopt,
    SolveOptions,
    SolverCache,
    UnknownBackend,
    backend,
    solve,
    structure_key,
)
from rodplan.solvers.solution import invert


def test_every_backend_is_listed_under_its_name():
    assert list(BACKENDS) == ["ipopt", "blocksqp"]
    assert all(BACKENDS[name].name == name for name in BACKENDS)


def test_an_unknown_name_lists_the_available_backends():
    with pytest.raises(UnknownBackend, match="available: ipopt, blocksqp"):
        backend("snopt")


@pytest.mark.slow
def test_blocksqp_reaches_the_optimum_ipopt_finds_on_case1_at_degree_4(load_case, capfd):
    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4)))
    reference = solve(nlp, "ipopt", SolveOptions(tol=1e-10))
    raw = solve(nlp, "blocksqp", SolveOptions(max_iter=1000))
    # measured: converged in 356 iterations with two BLAS threads; with one, its line
    # search failed at iteration 239, 1e-5 from the optimum (the restoration phase that
    # would take over needs HSL's ma27, which the wheel lacks, and is off)
    assert raw.status in ("solved", "failed"), raw.return_status
    assert raw.objective == pytest.approx(reference.objective, rel=1e-4)
    if raw.status == "solved":
        assert raw.objective == pytest.approx(reference.objective, rel=1e-6)
        ours, theirs = invert(nlp, raw).fields["r"], invert(nlp, reference).fields["r"]
        assert np.abs(ours - theirs).max() < 1e-4
    assert "qpOASES" not in capfd.readouterr().out


def test_a_blocksqp_error_is_a_failed_status_naming_what_was_missing(load_case, monkeypatch):
    """A CasADi error inside blockSQP (its restoration phase asked for by options loads
    HSL's ma27, which the wheel lacks) is a status, never a traceback."""
    import rodplan.solvers.backends as backends

    def missing(*args, **kwargs):
        raise RuntimeError("Error in Function::call for 'rodplan' [Blocksqp]\n"
                           "PluginInterface::load_plugin: Cannot load shared library "
                           "'libcasadi_linsol_ma27.so':\n   (\n Searched directories: ...")

    monkeypatch.setattr(backends, "_run", missing)
    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4)))
    raw = solve(nlp, "blocksqp", SolveOptions(max_iter=5))
    assert raw.status == "failed"
    assert raw.return_status == "error: Cannot load shared library 'libcasadi_linsol_ma27.so':"
    assert raw.x.shape == (nlp.variables,)


def _numbers_changed(scenario):
    """Case 1 with other numbers only: bounds and the sphere."""
    sphere = scenario.obstacles[0]
    return scenario.model_copy(update={
        "bounds": scenario.bounds.model_copy(update={"speed": 0.33, "strain": (0.72, 2.2)}),
        "obstacles": (sphere.model_copy(update={"sphere": sphere.shape.model_copy(
            update={"radius": 0.032, "center": (0.115, 0.05, 0.16)})}),),
    })


def test_scenarios_that_differ_only_in_numbers_share_one_solver(load_case):
    base = load_case("paper_case1_ellipse", degree=(4, 4))
    other = _numbers_changed(base)
    first, second = compile_scenario(base), compile_scenario(other)
    assert structure_key(first) == structure_key(second)
    assert not np.array_equal(first.p0, second.p0)
    cache = SolverCache()
    shared = [Ipopt().solve(nlp, SolveOptions(), cache) for nlp in (first, second)]
    assert (cache.misses, cache.hits) == (1, 1)
    assert shared[1].setup_seconds < shared[0].setup_seconds
    for nlp, result in zip((first, second), shared, strict=True):
        cold = Ipopt().solve(nlp, SolveOptions(), SolverCache())
        assert result.status == cold.status == "solved"
        assert result.iterations == cold.iterations
        np.testing.assert_array_equal(result.x, cold.x)
    assert shared[0].objective != pytest.approx(shared[1].objective)


def test_a_lookup_digests_only_the_problem_it_looks_up(load_case, monkeypatch):
    """One serialization per solve: the key kept with a solver was digested when it was
    built, so a reuse pays for its own problem only.  (Deferring the kept key's digest to
    the first reuse spared a single solve 8 ms on Case 1 but made that reuse pay twice,
    20 ms against a cold solve's 0.18 s, where issue 13 allows 5 %.)"""
    digested = []

    def counting(nlp):
        digested.append(nlp)
        return structure_key(nlp)

    monkeypatch.setattr(backends, "structure_key", counting)
    base = load_case("paper_case1_ellipse", degree=(4, 4))
    cache = SolverCache()
    counts = []
    for scenario in (base, _numbers_changed(base), _numbers_changed(base)):
        Ipopt().solve(compile_scenario(scenario), SolveOptions(max_iter=3), cache)
        counts.append(len(digested))
    assert counts == [1, 2, 3]
    assert (cache.misses, cache.hits) == (1, 2)


def test_a_change_of_structure_builds_another_solver(load_case):
    base = load_case("paper_case1_ellipse", degree=(4, 4))
    accelerated = base.model_copy(update={"bounds": base.bounds.model_copy(
        update={"acceleration": 2.0})})
    assert structure_key(compile_scenario(base)) != structure_key(
        compile_scenario(accelerated))
    assert structure_key(compile_scenario(base)) != structure_key(
        compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4), split=(2, 1))))


def test_iteration_and_time_limits_do_not_split_the_cache(load_case):
    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4)))
    cache = SolverCache()
    short = Ipopt().solve(nlp, SolveOptions(max_iter=5), cache)
    assert (short.status, short.return_status, short.iterations) == (
        "not_converged", "Maximum_Iterations_Exceeded", 5)
    timed = Ipopt().solve(nlp, SolveOptions(max_time=1e-9), cache)
    assert (timed.status, timed.return_status) == ("not_converged", "Maximum_WallTime_Exceeded")
    full = Ipopt().solve(nlp, SolveOptions(), cache)
    assert full.status == "solved"
    assert (cache.misses, cache.hits) == (1, 2)


def test_the_cache_keeps_only_its_size():
    cache = SolverCache(size=2)
    for key in ("a", "b", "a", "c"):
        cache.get((key,), lambda key=key: key.upper())
    assert list(cache.entries) == [("a",), ("c",)]
    assert (cache.hits, cache.misses) == (1, 3)


def test_a_primal_dual_warm_start_resolves_other_numbers_in_few_iterations(load_case):
    import dataclasses

    from rodplan.solvers.backends import WarmStart

    base = load_case("paper_case1_ellipse", degree=(4, 4))
    first_nlp, second_nlp = compile_scenario(base), compile_scenario(_numbers_changed(base))
    cache = SolverCache()
    first = Ipopt().solve(first_nlp, SolveOptions(), cache)
    cold = Ipopt().solve(second_nlp, SolveOptions(), cache)
    warm = Ipopt().solve(dataclasses.replace(second_nlp, x0=first.x),
                         SolveOptions(warm=WarmStart.of(first)), cache)
    assert warm.status == cold.status == "solved"
    assert warm.iterations < cold.iterations / 2
    assert warm.objective == pytest.approx(cold.objective, rel=1e-5)
    # multipliers of another structure are not used
    other = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4), split=(2, 1)))
    result = Ipopt().solve(other, SolveOptions(warm=WarmStart.of(first)), cache)
    assert result.status == "solved"


def test_a_stop_request_ends_the_solve_at_the_next_iteration(load_case):
    """What an interrupt handler does where CasADi swallows its KeyboardInterrupt."""
    from rodplan.compiler.compile import compile_scenario
    from rodplan.solvers.backends import STOP, SolveOptions, solve

    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4)))
    STOP.set()
    try:
        raw = solve(nlp, "ipopt", SolveOptions())
    finally:
        STOP.clear()
    assert raw.return_status == "User_Requested_Stop"
    assert raw.iterations <= 1


def test_mumps_gets_rodplans_workspace_and_factorizes_as_with_ipopts_default(load_case,
                                                                            monkeypatch):
    """Every IPOPT solver is built with ``IPOPT_MEMORY`` (MUMPS's workspace, 100 % over
    its estimate instead of IPOPT's 1000 %), which a scenario cannot override, and the
    solve is the one IPOPT's default gives: the same iterations, bit for bit the same
    point (more workspace changes only where MUMPS keeps its factors)."""
    import json

    import rodplan.solvers.backends as backends

    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4)))
    cache = SolverCache()
    ours = Ipopt().solve(nlp, SolveOptions(), cache)
    (key,) = cache.entries
    assert json.loads(key[-1])["mumps_mem_percent"] == 100
    with pytest.raises(InvalidOptions, match="how much memory MUMPS may take"):
        Ipopt().solve(nlp, SolveOptions(options={"mumps_mem_percent": 1000}), SolverCache())
    monkeypatch.setattr(backends, "IPOPT_MEMORY", {})
    roomy = Ipopt().solve(nlp, SolveOptions(), SolverCache())
    assert (ours.status, ours.iterations, ours.objective) == (
        roomy.status, roomy.iterations, roomy.objective)
    for name in ("x", "lam_x", "lam_g"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(roomy, name))


def test_the_lean_solver_builds_no_lagrangian_gradient_and_returns_the_same(load_case,
                                                                            monkeypatch):
    """Without CasADi's ``nlp_grad`` (``NLPSOL_LEAN``) a solve returns what it returned with
    it, bit for bit: rodplan reads nothing that function computes."""
    import rodplan.solvers.backends as backends

    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4)))
    lean_solver, _ = Ipopt().prepare(nlp, SolveOptions(), SolverCache())
    assert not lean_solver.has_function("nlp_grad")
    lean = Ipopt().solve(nlp, SolveOptions(), SolverCache())
    monkeypatch.setattr(backends, "NLPSOL_LEAN", {})
    full_solver, _ = Ipopt().prepare(nlp, SolveOptions(), SolverCache())
    assert full_solver.has_function("nlp_grad")
    full = Ipopt().solve(nlp, SolveOptions(), SolverCache())
    assert (lean.status, lean.iterations, lean.objective) == (
        full.status, full.iterations, full.objective)
    for name in ("x", "lam_x", "lam_g"):
        np.testing.assert_array_equal(getattr(lean, name), getattr(full, name))
