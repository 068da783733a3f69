"""The family-by-family derivatives equal CasADi's own, and IPOPT takes the same path."""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
import pytest

from rodplan.compiler import bernstein as bz
from rodplan.compiler.compile import compile_scenario
from rodplan.compiler.nlp import NLP
from rodplan.compiler.rows import Linear, Products
from rodplan.compiler.sheet import compile_sheet
from rodplan.dsl import load_scenario
from rodplan.dsl.loader import validate_data
from rodplan.solvers import backends
from rodplan.solvers.backends import SolveOptions, SolverCache, solve
from rodplan.solvers.derivatives import by_terms, familywise, linear_rows
from tests.conftest import SCENARIOS


def reference(nlp: NLP) -> tuple[ca.Function, ca.Function]:
    """The Jacobian and the Lagrangian's Hessian (upper triangle) of the whole problem,
    derived at once, as CasADi does for ``nlpsol`` when it is given none."""
    x, p, f, g = nlp.x, nlp.p, nlp.f, nlp.g
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    jac = ca.Function("whole_jac_g", [x, p], [g, ca.jacobian(g, x)])
    hess = ca.Function("whole_hess_l", [x, p, lam_f, lam_g],
                       [ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])])
    return jac, hess


PROBLEMS = {
    # rods of several families (bounds, a sphere, boxes, a moving ball, a free horizon)
    "case 1 (4, 4)": ("paper_case1_ellipse.yaml", {"degree": (4, 4)}),
    "gate between boxes": ("gate_between_boxes.yaml", {}),
    "crossing ball": ("crossing_ball.yaml", {}),
    # directed lower bounds on lifted patches, on elevated control points (expressions),
    # on chords (the separation), and on a ball thrown (its offset T^2: not affine)
    "case 1 (4, 4) split 2 x 2": ("paper_case1_ellipse.yaml",
                                  {"degree": (4, 4), "split": (2, 2)}),
    "case 1 (4, 4) elevate 1": ("paper_case1_ellipse.yaml",
                                {"degree": (4, 4), "elevate": (1, 1)}),
    "case 1 (4, 4) separated": ("paper_case1_ellipse.yaml", {"degree": (4, 4)}),
    "thrown ball": ("thrown_ball.yaml", {"degree": (4, 4)}),
    # and a sheet
    "sheet dome": ("sheet_dome.yaml", None),
}


@functools.cache
def problem(name: str) -> NLP:
    """The problem ``name`` of :data:`PROBLEMS`, compiled once for the module's tests."""
    path, discretization = PROBLEMS[name]
    scenario = load_scenario(SCENARIOS / path)
    if discretization is None:
        return compile_sheet(scenario)
    if name.endswith("separated"):
        data = scenario.model_dump(mode="json")
        data["formation"].update(separation=0.0001)
        scenario = validate_data(data, scenario.source)
    return compile_scenario(scenario.model_copy(update={
        "discretization": scenario.discretization.model_copy(update=discretization)}))


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_every_row_is_in_exactly_one_family(name):
    nlp = problem(name)
    families = nlp.row_families()
    assert len(families) > 1
    rows = np.concatenate(families)
    assert np.array_equal(np.sort(rows), np.arange(nlp.constraints))
    assert all(np.all(np.diff(family) > 0) for family in families)


@pytest.mark.parametrize("name", list(PROBLEMS))
def test_the_derivatives_equal_those_of_the_whole_problem(name):
    nlp = problem(name)
    ours = familywise(nlp)
    jac, hess = reference(nlp)
    assert ours["jac_g"].sparsity_out(1) == jac.sparsity_out(1)
    assert ours["hess_lag"].sparsity_out(0) == hess.sparsity_out(0)
    rng = np.random.default_rng(7)
    for _ in range(3):
        x = nlp.x0 + rng.normal(scale=0.3, size=nlp.variables)
        lam_f, lam_g = rng.uniform(0.5, 2.0), rng.normal(size=nlp.constraints)
        g_ours, j_ours = (np.array(a) for a in ours["jac_g"](x, nlp.p0))
        g_theirs, j_theirs = (np.array(a) for a in jac(x, nlp.p0))
        np.testing.assert_allclose(g_ours, g_theirs, rtol=0, atol=0)
        np.testing.assert_allclose(j_ours, j_theirs, rtol=1e-12, atol=1e-12)
        h_ours = np.array(ours["hess_lag"](x, nlp.p0, lam_f, lam_g))
        h_theirs = np.array(hess(x, nlp.p0, lam_f, lam_g))
        scale = max(1.0, np.abs(h_theirs).max())
        np.testing.assert_allclose(h_ours, h_theirs, rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize(("name", "read_off"), [
    ("case 1 (4, 4)", 2),  # the lower strain bound and the sphere
    ("case 1 (4, 4) split 2 x 2", 2),
    ("case 1 (4, 4) elevate 1", 2),
    ("case 1 (4, 4) separated", 3),  # and the chord of neighbours
    ("gate between boxes", 1),  # boxes have planes, not products
    ("thrown ball", 1),  # the ball's rows are left to CasADi: T^2 in the factor
])
def test_rows_written_as_products_are_derived_from_their_terms(name, read_off):
    """Every block of product rows is read off its terms but those whose factors are not
    affine in x; what is read off equals CasADi's derivatives of the same rows (above, for
    the whole problem; here block by block)."""
    nlp = problem(name)
    lam = ca.SX.sym("lam", nlp.constraints)
    derived = 0
    for start, products in nlp.written_rows():
        if not isinstance(products, Products):
            continue
        rows = list(range(start, start + products.count))
        ours = by_terms(products, nlp.x, lam[rows])
        if ours is None:
            continue
        derived += 1
        jacobian, hessian = ours
        theirs = ca.jacobian(nlp.g[rows], nlp.x)
        upper = ca.triu(ca.hessian(ca.dot(lam[rows], nlp.g[rows]), nlp.x)[0])
        assert jacobian.sparsity() == theirs.sparsity()
        assert hessian.sparsity() == upper.sparsity()
        values = ca.Function("check", [nlp.x, nlp.p, lam], [jacobian - theirs, hessian - upper])
        rng = np.random.default_rng(3)
        for difference in values(rng.normal(size=nlp.variables), nlp.p0,
                                 rng.normal(size=nlp.constraints)):
            assert np.abs(np.array(difference)).max() < 1e-12
    assert derived == read_off


def test_terms_that_do_not_fit_the_rows_are_left_to_casadi():
    nlp = problem("case 1 (4, 4)")
    start, products = nlp.written_rows()[0]
    assert by_terms(products, nlp.x, ca.SX.sym("lam", 3)) is None  # fewer rows than terms
    scaled = Products(products.first, products.second, nlp.x[0])  # a divisor of a variable
    assert by_terms(scaled, nlp.x, ca.SX.sym("lam", nlp.constraints - start)) is None


def test_a_refinement_stage_is_derived_from_its_operator():
    """z - S B T^T: the Jacobian CasADi finds, and no Hessian; a B not affine is left to
    CasADi."""
    x = ca.SX.sym("x", 12 + 6)
    surface, z = ca.reshape(x[:12], 3, 4), ca.reshape(x[12:], 2, 3)
    rng = np.random.default_rng(5)
    s_operator, t_operator = rng.normal(size=(2, 3)), rng.normal(size=(3, 4))
    stage = Linear(z, surface, s_operator, t_operator)
    rows = ca.vec(z - bz.transform_surface(surface, s_operator, t_operator))
    jacobian, hessian = linear_rows([stage, Linear(z, surface[:2, :3])], x)
    expected = ca.vertcat(ca.jacobian(rows, x), ca.jacobian(ca.vec(z - surface[:2, :3]), x))
    assert np.allclose(np.array(ca.evalf(jacobian)), np.array(ca.evalf(expected)),
                       rtol=0, atol=1e-14)
    assert hessian.nnz() == 0
    assert linear_rows([Linear(z, surface**2, s_operator, t_operator)], x) is None


def test_without_the_hessian_only_the_jacobian_is_built():
    assert set(familywise(problem("case 1 (4, 4)"), hessian=False)) == {"jac_g"}


def test_a_problem_of_one_family_leaves_the_derivatives_to_casadi():
    x = ca.SX.sym("x", 2)
    nlp = NLP(x=x, f=ca.sumsqr(x), g=x[0] * x[1], lbx=-np.ones(2), ubx=np.ones(2),
              lbg=np.zeros(1), ubg=np.ones(1), x0=np.zeros(2), p=ca.SX(0, 1),
              p0=np.zeros(0))
    assert familywise(nlp) == {}


def test_families_that_miss_a_row_leave_the_derivatives_to_casadi():
    """Families holding one row twice and another not at all (the same count of rows) are
    not a partition: no derivatives are built from them."""

    class Overlapping(NLP):
        def family_rows(self):
            return {"a": np.array([0, 1]), "b": np.array([1])}

    x = ca.SX.sym("x", 2)
    nlp = Overlapping(x=x, f=ca.sumsqr(x), g=ca.vertcat(x[0] * x[1], x[0], x[1] ** 2),
                      lbx=-np.ones(2), ubx=np.ones(2), lbg=np.zeros(3), ubg=np.ones(3),
                      x0=np.zeros(2), p=ca.SX(0, 1), p0=np.zeros(0))
    assert familywise(nlp) == {}


@pytest.mark.parametrize("name", ["case 1 (4, 4)", "case 1 (4, 4) split 2 x 2"])
def test_ipopt_takes_the_same_path_as_with_casadis_own_derivatives(name, monkeypatch):
    """The same iterations to the same optimum.  (Derivatives read off product terms round
    differently from CasADi's, so the points agree to the solver's tolerance only: on
    split 2 x 2 the direction fields, which the optimum leaves free, by 1e-3, and r by
    1e-5; unrefined problems are infeasible or solved alike, but their iterations towards
    an infeasible verdict follow rounding.)"""
    nlp = problem(name)
    ours = solve(nlp, "ipopt", SolveOptions(max_iter=300), cache=SolverCache())
    monkeypatch.setattr(backends, "familywise", lambda nlp, hessian=True: {})
    theirs = solve(nlp, "ipopt", SolveOptions(max_iter=300), cache=SolverCache())
    assert ours.status == theirs.status == "solved"
    assert ours.iterations == theirs.iterations
    assert ours.objective == pytest.approx(theirs.objective, rel=1e-8)


def test_a_limited_memory_hessian_is_not_derived(monkeypatch):
    asked = []

    def spy(nlp, hessian=True):
        asked.append(hessian)
        return familywise(nlp, hessian=hessian)

    monkeypatch.setattr(backends, "familywise", spy)
    raw = solve(problem("case 1 (4, 4)"), "ipopt",
                SolveOptions(max_iter=5, options={"hessian_approximation": "limited-memory"}),
                cache=SolverCache())
    assert asked == [False]
    assert raw.status in ("solved", "not_converged")
