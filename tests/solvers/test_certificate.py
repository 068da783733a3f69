"""Certificates: proven intervals that contain the truth, and failures named exactly."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rodplan.cli import app
from rodplan.compiler import bernstein as bz
from rodplan.compiler.bernstein import NotDecided
from rodplan.solvers.certificate import Certificate, _pair_minimum, certify, judge
from rodplan.solvers.clearance import surface_clearance
from rodplan.solvers.margins import body_rate_norm, motion_margins
from rodplan.solvers.rates import rate_range
from rodplan.solvers.solution_file import (
    load_document,
    read_certificate,
    read_solution,
    solution_document,
    write_solution,
)

TOL = 1e-6
CASE1 = Path(__file__).resolve().parents[2] / "scenarios" / "paper_case1_ellipse.yaml"


@pytest.fixture(scope="module")
def case1(case1_solved):
    return case1_solved


def entry(certificate: Certificate, key: str, quantity_start: str, kind: str = "max"):
    (found,) = [e for e in certificate.entries
                if e.key == key and e.quantity.startswith(quantity_start) and e.kind == kind]
    return found


# --------------------------------------------------------------------------- the pieces


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("axis", [0, 1])
def test_rate_range_contains_the_true_maximum_of_the_body_rate(seed, axis):
    rng = np.random.default_rng(seed)
    theta = rng.normal(scale=0.6, size=(rng.integers(2, 7), rng.integers(2, 7), 3))
    theta[..., 1] = np.clip(theta[..., 1], -1.3, 1.3)  # pitch within +-75 deg
    scale = float(rng.uniform(0.2, 3.0))
    found = rate_range(theta, axis, scale, tol=1e-10)

    def norm(u, w):
        derivative = bz.evaluate_surface(bz.derivative_surface(theta, axis), u, w) / scale
        return body_rate_norm(bz.evaluate_surface(theta, u, w), derivative)

    grid = np.linspace(0.0, 1.0, 401)
    assert norm(grid, grid).max() <= found.upper + 1e-12  # sound: above every value
    at = norm(np.array([found.s_unit]), np.array([found.t_unit]))[0, 0]
    assert at == pytest.approx(found.lower, abs=1e-12)  # and the lower end is attained
    assert found.upper - found.lower <= 1e-8


@pytest.mark.parametrize("seed", range(6))
def test_pair_minimum_is_the_smallest_distance_between_curves_over_time(seed):
    rng = np.random.default_rng(seed)
    curves = rng.normal(size=(8, rng.integers(2, 8), 3))
    first, second = np.triu_indices(8, 1)
    lower, upper, pair, t_unit = _pair_minimum(curves, first, second, 1e-9)
    t = np.linspace(0.0, 1.0, 20001)
    values = bz.basis(curves.shape[1] - 1, t)
    paths = np.einsum("tj,ajk->atk", values, curves)
    truth = np.linalg.norm(paths[first] - paths[second], axis=-1).min()
    assert lower <= truth + 1e-12
    assert truth <= upper + 1e-6  # the sampled truth is only within the grid of the true one
    assert upper - lower <= 1e-8
    attained = np.linalg.norm(bz.evaluate_curve(curves[first[pair]] - curves[second[pair]],
                                                np.array([t_unit]))[0])
    assert attained == pytest.approx(upper, abs=1e-12)


# --------------------------------------------------------------------------- a real solution


def test_the_certificate_of_case1_passes_and_contains_the_dense_check(case1):
    solution, scenario = case1
    certificate = certify(solution, scenario)
    assert certificate.passed, list(certificate.failures)
    assert certificate.agents == scenario.formation.agents
    judged = {e.key for e in certificate.entries if e.passed is not None}
    assert judged >= {"bounds.speed", "bounds.strain", "bounds.bending", "bounds.angular_rate",
                      "bounds.pitch", "obstacles[0]", "formations.initial", "formations.final"}
    for margin in motion_margins(solution, scenario, samples=201):
        kind = "min" if margin.kind == "min" else "max"
        quantity = "clearance" if margin.key.startswith("obstacles") else (
            "norm(J" if margin.key in ("bounds.bending", "bounds.angular_rate") else
            "abs(pitch)" if margin.key == "bounds.pitch" else "norm(r_")
        found = entry(certificate, margin.key, quantity, kind)
        if kind == "max":
            assert margin.value <= found.upper + 1e-12, (margin, found)
        else:
            assert found.lower <= margin.value + 1e-12, (margin, found)
        width = TOL * (found.bound or 1.0)
        assert found.upper - found.lower <= max(width, 1e-12), found
    assert solution.horizon > 0
    judged_solution = judge(solution, certificate, scenario)
    assert judged_solution is solution


def test_a_control_point_moved_into_the_obstacle_fails_on_the_obstacle(case1):
    solution, scenario = case1
    r = solution.fields["r"].copy()
    centre = np.array(scenario.obstacles[0].shape.center)
    r[4, 4] += 0.7 * (centre - r[4, 4])  # r(L, T): the surface enters the sphere there
    assert surface_clearance(r, scenario.obstacles[0], 1e-6).upper < 0
    moved = dataclasses.replace(solution, fields={**solution.fields, "r": r})
    failures = certify(moved, scenario).failures
    obstacle = [e for e in failures if e.key == "obstacles[0]"]
    assert obstacle
    assert obstacle[0].upper < 0  # a proven penetration, not an unproven margin
    # with every bound loosened and the final formation soft, the obstacle is all that fails
    loose = scenario.model_copy(update={
        "bounds": scenario.bounds.model_copy(update={"strain": (0.0, 100.0), "speed": 100.0}),
        "formations": scenario.formations.model_copy(update={
            "final": scenario.formations.final.model_copy(update={"fit": "soft"})})})
    assert [e.key for e in certify(moved, loose).failures] == ["obstacles[0]"]


def test_a_shrunk_horizon_fails_on_the_speed_bound_exactly(case1):
    solution, scenario = case1
    short = dataclasses.replace(solution, horizon=solution.horizon * 0.95)
    certificate = certify(short, scenario)
    assert [(e.key, e.quantity) for e in certificate.failures] == [
        ("bounds.speed", "norm(r_t) (m/s)")]
    speed = certificate.failures[0]
    assert speed.lower > scenario.bounds.speed
    judged = judge(short, certificate, scenario)
    assert judged.status == "failed"
    assert judged.return_status == solution.return_status
    assert judged.diagnosis[0].key == "bounds.speed"
    assert judged.diagnosis[0].violation == pytest.approx(speed.upper - 0.35)
    # where the bound is written: the scenario file's line of ``speed: 0.35``
    assert judged.diagnosis[0].position.endswith("paper_case1_ellipse.yaml:38:10")


def test_the_certificate_round_trips_through_the_solution_file(case1, tmp_path):
    solution, scenario = case1
    certificate = certify(solution, scenario, agents=25)
    path = write_solution(tmp_path / "solution.json",
                          solution_document(solution, scenario, None, certificate=certificate))
    document = load_document(path)
    assert document["certificate"]["passed"] is True
    assert read_certificate(document) == Certificate.from_dict(certificate.to_dict())
    again, stored = read_solution(path)
    from rodplan.recording import as_scenario

    recomputed = certify(again, as_scenario(stored), agents=25)
    assert [e.upper for e in recomputed.entries] == [e.upper for e in certificate.entries]


def test_many_agents_are_checked_pairwise_and_beyond_the_limit_by_neighbours(case1):
    solution, scenario = case1
    certificate = certify(solution, scenario, agents=1000)
    neighbours = entry(certificate, "formation.agents", "distance between neighbouring", "min")
    every = entry(certificate, "formation.agents", "distance between any two", "min")
    assert every.lower <= neighbours.lower + 1e-12
    # neighbours 1 / 999 of the rod apart: about the smallest stretch times L / 999
    stretch = entry(certificate, "bounds.strain", "norm(r_s)", "min").lower
    assert neighbours.upper == pytest.approx(stretch * solution.length / 999, rel=1e-2)


# --------------------------------------------------------------------------- rodplan verify


runner = CliRunner()


def test_verify_passes_a_good_file_and_fails_a_shrunk_horizon(case1, tmp_path):
    solution, scenario = case1
    good = write_solution(tmp_path / "good.json", solution_document(solution, scenario, None))
    result = runner.invoke(app, ["verify", str(good)])
    assert result.exit_code == 0, result.output
    assert "certificate (10 agents, tol 1e-06" in result.output
    assert "passed" in result.output.splitlines()[0]
    document = json.loads(good.read_text())
    document["horizon"] *= 0.95
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(document))
    result = runner.invoke(app, ["verify", str(bad), "--agents", "50"])
    assert result.exit_code == 3, result.output
    failing = [line for line in result.output.splitlines() if line.endswith("FAILS")]
    assert len(failing) == 1
    assert failing[0].split()[:2] == ["bounds.speed", "norm(r_t)"]


@pytest.mark.parametrize(("edit", "message"), [
    (lambda d: d["fields"].__setitem__("r", d["fields"]["r"][:-1]), "fields.r: shape"),
    (lambda d: d.__setitem__("horizon", "NaN"), "non-finite number NaN"),
    (lambda d: d.__setitem__("horizon", None), "horizon is nan"),
])
def test_verify_on_a_broken_file_says_what_is_wrong_and_exits_2(case1, tmp_path, edit, message):
    solution, scenario = case1
    document = solution_document(solution, scenario, None)
    edit(document)
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(document).replace('"NaN"', "NaN"))
    result = runner.invoke(app, ["verify", str(path)])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output


def test_verify_refuses_a_tolerance_below_rounding_and_reports_an_undecided_one(
        case1, tmp_path, monkeypatch):
    solution, scenario = case1
    good = write_solution(tmp_path / "good.json", solution_document(solution, scenario, None))
    result = runner.invoke(app, ["verify", str(good), "--tol", "1e-300"])
    assert result.exit_code == 2
    assert "expected a tolerance in [1e-12, 1]" in result.output
    from rodplan.solvers import certificate as module

    def undecided(*args, **kwargs):
        raise NotDecided("surface_range did not reach tol=1e-12 within 10 patches")

    monkeypatch.setattr(module, "rate_range", undecided)
    result = runner.invoke(app, ["verify", str(good)])
    assert result.exit_code == 3
    assert "not decided to tol 1e-06" in result.output
    assert "Traceback" not in result.output
