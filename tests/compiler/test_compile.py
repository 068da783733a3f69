"""The transcription: structure of the NLP, independent of the agents, traceable rows."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from rodplan.compiler import table
from rodplan.compiler.compile import compile_scenario
from rodplan.dsl.models import Bounds, Cost

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def with_agents(loaded, agents: int):
    return loaded.model_copy(update={"formation": loaded.formation.model_copy(
        update={"agents": agents})})


def nlp_fingerprint(nlp) -> tuple:
    function = ca.Function("nlp", [nlp.x, nlp.p], [nlp.f, nlp.g])
    return (function.serialize(), nlp.lbx.tobytes(), nlp.ubx.tobytes(), nlp.lbg.tobytes(),
            nlp.ubg.tobytes(), nlp.x0.tobytes(), nlp.p0.tobytes())


def test_the_nlp_does_not_depend_on_the_number_of_agents(load_case):
    base = load_case("paper_case1_ellipse")
    two = compile_scenario(with_agents(base, 2))
    million = compile_scenario(with_agents(base, 10**6))
    assert nlp_fingerprint(two) == nlp_fingerprint(million)


def test_compiling_leaves_the_scenario_unchanged(load_case):
    loaded = load_case("obstacle_course")
    before = loaded.model_dump(mode="json")
    compile_scenario(loaded)
    assert loaded.model_dump(mode="json") == before


def test_problem_size_is_that_of_the_fields(load_case):
    certified = compile_scenario(load_case("paper_case1_ellipse"))
    m, n = certified.degree
    # certified: r and theta (3 components each), the free horizon, and one direction
    # field (2 x 2 control points, 3 components) per patch for the lower strain bound and
    # for the sphere; no auxiliaries without refinement, and l, h, v, w follow from the
    # pose (no kinematics rows)
    assert certified.variables == 6 * (m + 1) * (n + 1) + 1 + 2 * 12
    assert certified.layout.names == ("r", "theta", "horizon", "directions[bounds.strain]",
                                      "directions[obstacles[0]]")
    assert "formation" not in certified.rows_by_key()
    paper = compile_scenario(load_case("paper_case1_ellipse", formulation="paper"))
    assert paper.variables == 18 * (m + 1) * (n + 1) + 1 + 12
    assert paper.layout.names == ("r", "theta", "l", "h", "v", "w", "horizon",
                                  "directions[obstacles[0]]")
    assert paper.rows_by_key()["formation"] == 4 * 3 * (m + 1) * (n + 1)


def test_a_strain_bound_without_a_lower_limit_has_no_lower_rows(load_case):
    """``strain: [0, nu_max]`` (no lower limit) builds no lower rows and no Inf in g."""
    scenario = load_case("paper_case1_ellipse")
    free = scenario.model_copy(update={"bounds": scenario.bounds.model_copy(
        update={"strain": (0.0, 2.25)})})
    nlp = compile_scenario(free)
    assert "directions[bounds.strain]" not in nlp.layout
    labels = {block.origin.label for block in nlp.blocks if block.origin.key == "bounds.strain"}
    assert labels == {"strain (certified, on r_s), upper"}
    g = nlp.g_at(nlp.x0)
    assert np.all(np.isfinite(g))
    assert not np.any(np.isnan(nlp.lbg))
    assert not np.any(nlp.lbg == np.inf)
    paper = compile_scenario(free.model_copy(update={"discretization":
                             free.discretization.model_copy(update={"formulation": "paper"})}))
    g = paper.g_at(paper.x0)
    assert np.all(np.isfinite(g))
    assert not np.any(np.isnan(paper.lbg))
    assert not np.any(paper.lbg == np.inf)


def test_certified_strains_satisfy_the_collocated_kinematics(load_case):
    """The derived l, h, v, w are exactly the paper's collocation solved for them."""
    scenario = load_case("paper_case1_ellipse")
    certified = compile_scenario(scenario)
    paper = compile_scenario(scenario.model_copy(update={"discretization":
                             scenario.discretization.model_copy(update={"formulation": "paper"})}))
    rng = np.random.default_rng(0)
    x = certified.x0 + 0.01 * rng.normal(size=certified.variables)
    fields = certified.field_values(x)
    values = {**fields, "horizon": x[certified.layout.block("horizon").slice],
              "directions[obstacles[0]]": certified.layout.unpack(x)["directions[obstacles[0]]"]}
    x_paper = paper.layout.pack({name: values[name] for name in paper.layout.names})
    g = paper.g_at(x_paper)
    for block in paper.blocks:
        if block.origin.key == "formation":
            assert np.abs(g[block.start:block.stop]).max() < 1e-12, block.origin.label


def test_every_row_names_its_scenario_key_and_source_line(load_case):
    nlp = compile_scenario(load_case("obstacle_course"))
    keys = set(nlp.rows_by_key())
    assert {"bounds.strain", "bounds.bending", "bounds.speed", "bounds.angular_rate",
            "bounds.pitch"} <= keys
    # the formations fix their edges (and the columns beside them, at rest) as bounds
    assert set(nlp.pinned_by_key()) == {"formations.initial", "formations.final"}
    for pin in nlp.pins:
        assert pin.position.startswith(str(SCENARIOS / "obstacle_course.yaml"))
        assert np.array_equal(nlp.lbx[pin.indices], pin.values)
        assert np.array_equal(nlp.ubx[pin.indices], pin.values)
        assert np.array_equal(nlp.x0[pin.indices], pin.values)
    assert {f"obstacles[{i}]" for i in range(5)} <= keys
    for block in nlp.blocks:
        assert block.origin.position is not None
        assert block.origin.position.startswith(str(SCENARIOS / "obstacle_course.yaml"))
    assert sum(nlp.rows_by_key().values()) == nlp.constraints


def test_the_table_covers_every_bound_and_cost_term_of_the_language():
    families = {key for key, _ in table.CONSTRAINTS}
    assert {f"bounds.{name}" for name in Bounds.model_fields} <= families
    assert {"formation", "formations", "obstacles"} <= families
    assert set(table.COSTS) == set(Cost.model_fields)


def test_the_interpolated_guess_satisfies_the_kinematics(load_case):
    nlp = compile_scenario(load_case("paper_case1_ellipse"))
    g = nlp.g_at(nlp.x0)
    for block in nlp.blocks:
        consistent = block.origin.label.startswith("kinematics") or block.origin.label in (
            "formations.initial position (project)", "formations.initial attitude",
            "formations.final position (project)")
        if consistent:
            assert np.abs(g[block.start:block.stop]).max() < 1e-9, block.origin.label


def test_auxiliary_variables_start_consistent_and_keep_the_jacobian_sparse(load_case):
    refined = load_case("paper_case1_ellipse", split=(2, 2), elevate=(1, 1))
    lifted, direct = compile_scenario(refined), compile_scenario(refined, lift=False)
    g = lifted.g_at(lifted.x0)
    for block in lifted.blocks:
        if "refined control points" in block.origin.label:
            assert np.abs(g[block.start:block.stop]).max() < 1e-12
    # the bounded rows are short: each refined control point is a variable of its own
    # (their defining rows, one stage per patch, are as long as the surface)
    bounded = [row for block in lifted.blocks if "refined control points" not in
               block.origin.label for row in range(block.start, block.stop)]
    short = ca.jacobian_sparsity(lifted.g[bounded], lifted.x)
    long = ca.jacobian_sparsity(direct.g, direct.x)
    assert len(bounded) == direct.constraints
    assert short.nnz() < long.nnz() / 5
    # the same constraint values on the original rows at the same point
    g_direct = direct.g_at(direct.x0)
    for block in direct.blocks:
        match = next(b for b in lifted.blocks if b.origin == block.origin)
        assert np.allclose(g[match.start:match.stop], g_direct[block.start:block.stop],
                           atol=1e-12)


def test_boxes_and_polytopes_get_one_separating_plane_per_patch(load_case):
    loaded = load_case("obstacle_course")
    nlp = compile_scenario(loaded)
    p, q = loaded.discretization.split
    for index, obstacle in enumerate(loaded.obstacles):
        name = table.plane_block(index)
        if obstacle.shape.kind in ("box", "polytope"):
            assert nlp.layout.block(name).shape == (p * q, 4)
        else:
            assert name not in nlp.layout


@pytest.mark.parametrize("name", sorted(p.stem for p in SCENARIOS.glob("*.yaml")))
def test_every_shipped_scenario_compiles(name, load_case):
    from rodplan.compiler.sheet import compile_sheet
    from rodplan.dsl.sheet import SheetScenario

    scenario = load_case(name)
    nlp = compile_sheet(scenario) if isinstance(scenario, SheetScenario) else \
        compile_scenario(scenario)
    assert nlp.constraints > 0
    assert np.all(np.isfinite(nlp.x0))


def test_scenario_numbers_are_named_parameters(load_case):
    """Bounds, obstacles, targets, weights and a fixed horizon enter as parameters."""
    scenario = load_case("paper_case1_ellipse")
    nlp = compile_scenario(scenario)
    entries = {entry.key: nlp.p0[entry.start:entry.start + entry.size]
               for entry in nlp.parameters}
    assert entries["bounds.speed"].tolist() == [0.35]
    assert entries["bounds.strain[0]"].tolist() == [0.7]
    assert entries["obstacles[0].center"].tolist() == [0.11, 0.05, 0.16]
    np.testing.assert_allclose(entries["obstacles[0] frame"], np.eye(3).reshape(-1) / 0.03)
    assert entries["cost.leader_tracking.weight"].tolist() == [1.0]
    # the targets are bounds of the pinned variables, numbers too
    assert set(nlp.pinned_by_key()) == {"formations.initial", "formations.final"}
    assert sum(entry.size for entry in nlp.parameters) == nlp.p.numel() == nlp.p0.size
    fixed = compile_scenario(scenario.model_copy(update={"time": scenario.time.model_copy(
        update={"horizon": 2.0})}))
    assert any(entry.key == "time.horizon" for entry in fixed.parameters)
    # no number is left in f or g where a parameter stands for it: moving the sphere
    # changes p0 and nothing else
    moved = scenario.model_copy(update={"obstacles": (scenario.obstacles[0].model_copy(
        update={"sphere": scenario.obstacles[0].shape.model_copy(
            update={"center": (0.12, 0.05, 0.16)})}),)})
    other = compile_scenario(moved)
    assert nlp_fingerprint(other)[:5] == nlp_fingerprint(nlp)[:5]
    assert not np.array_equal(other.p0, nlp.p0)


def test_a_variable_pinned_twice_stays_a_row_and_the_problem_cannot_be_solved(load_case):
    """At degree n = 1 the column beside the initial edge is the final edge: at rest
    there and a final formation elsewhere clash, which no bound can hold."""
    from rodplan.solvers.backends import SolveOptions, solve

    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(6, 1)))
    twice = [b for b in nlp.blocks if b.origin.label.endswith("(pinned twice)")]
    assert twice
    assert twice[0].origin.key == "formations.final"
    assert solve(nlp, "ipopt", SolveOptions(max_iter=200)).status != "solved"
