"""The solution file rodplan.solution/1: round trip, finiteness, atomic writes."""

from __future__ import annotations

import dataclasses
import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from rodplan.compiler.compile import compile_scenario
from rodplan.dsl import load_scenario
from rodplan.solvers.backends import SolveOptions, solve
from rodplan.solvers.files import atomic_write_bytes, atomic_write_text
from rodplan.solvers.margins import motion_margins
from rodplan.solvers.solution import invert
from rodplan.solvers.solution_file import (
    FORMAT,
    SolutionFileError,
    dumps,
    read_solution,
    solution_document,
    write_solution,
)

ROOT = Path(__file__).resolve().parents[2]
CASE1 = ROOT / "scenarios" / "paper_case1_ellipse.yaml"


@cache
def solved_case1():
    scenario = load_scenario(CASE1)
    scenario = scenario.model_copy(update={
        "discretization": scenario.discretization.model_copy(update={"degree": (4, 4)})})
    nlp = compile_scenario(scenario)
    solution = invert(nlp, solve(nlp, "ipopt", SolveOptions()), build_seconds=0.01)
    return solution, scenario


def assert_same_solution(a, b):
    for item in dataclasses.fields(a):
        if item.name == "fields":
            assert a.fields.keys() == b.fields.keys()
            for name in a.fields:
                np.testing.assert_array_equal(a.fields[name], b.fields[name])
        else:
            assert getattr(a, item.name) == getattr(b, item.name), item.name


def test_document_has_every_key_of_the_spec():
    solution, scenario = solved_case1()
    document = solution_document(solution, scenario, "scenarios/paper_case1_ellipse.yaml",
                                 motion_margins(solution, scenario), rodplan_version="9.9")
    assert document["format"] == FORMAT == "rodplan.solution/1"
    assert document["rodplan_version"] == "9.9"
    assert document["scenario"] == scenario.model_dump(mode="json")
    assert document["scenario_path"] == "scenarios/paper_case1_ellipse.yaml"
    assert document["degree"] == [4, 4]
    assert document["euler_convention"] == "ZYX"
    assert document["status"] == "solved"
    assert "diagnosis" not in document
    assert set(document["solver"]) == {"name", "return_status", "iterations", "objective",
                                       "build_seconds", "solve_seconds", "setup_seconds"}
    assert set(document["fields"]) == {"r", "theta", "l", "h", "v", "w"}
    for points in document["fields"].values():
        assert np.asarray(points).shape == (5, 5, 3)
    assert {m["key"] for m in document["margins"]} >= {"bounds.speed", "obstacles[0]"}
    json.loads(dumps(document))


def test_round_trip_gives_back_the_same_solution(tmp_path):
    solution, scenario = solved_case1()
    document = solution_document(solution, scenario, str(CASE1))
    path = write_solution(tmp_path / "solution.json", document)
    again, normalized = read_solution(path)
    assert_same_solution(solution, again)
    assert normalized == scenario.model_dump(mode="json")
    times = np.linspace(0.0, solution.horizon, 7)
    for name, values in solution.agents(5, times).items():
        np.testing.assert_array_equal(values, again.agents(5, times)[name])


def test_non_finite_values_make_a_failed_but_valid_file(tmp_path):
    solution, scenario = solved_case1()
    fields = {name: value.copy() for name, value in solution.fields.items()}
    fields["r"][1, 2, 0] = math.nan
    fields["v"][0, 0, 1] = math.inf
    broken = dataclasses.replace(solution, fields=fields, objective=math.nan)
    document = solution_document(broken, scenario, None)
    text = dumps(document)  # allow_nan=False: raises if anything slipped through
    assert "NaN" not in text
    assert "Infinity" not in text
    assert document["status"] == "failed"
    assert document["fields"]["r"][1][2][0] == 0.0
    assert document["solver"]["objective"] is None
    assert document["diagnosis"][0]["key"] == "solver"
    assert set(document["non_finite"]) == {"fields.r[1][2][0]", "fields.v[0][0][1]", "objective"}
    again, _ = read_solution(write_solution(tmp_path / "solution.json", document))
    assert again.status == "failed"
    assert math.isnan(again.objective)


def test_read_rejects_other_formats_and_nan(tmp_path):
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "something/2"}))
    with pytest.raises(SolutionFileError, match="format: not a rodplan solution file"):
        read_solution(other)
    nan = tmp_path / "nan.json"
    nan.write_text('{"format": "rodplan.solution/1", "horizon": NaN}')
    with pytest.raises(SolutionFileError, match="non-finite"):
        read_solution(nan)
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(SolutionFileError, match="not JSON"):
        read_solution(broken)
    missing = tmp_path / "missing.json"
    missing.write_text(json.dumps({"format": FORMAT}))
    with pytest.raises(SolutionFileError, match="missing key"):
        read_solution(missing)


def test_atomic_writes_leave_no_temporary_files(tmp_path):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "one\n")
    atomic_write_text(target, "two\n")
    atomic_write_bytes(tmp_path / "out.bin", b"\x00\x01")
    assert target.read_text() == "two\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.bin", "out.txt"]


def test_an_interrupted_write_keeps_the_old_file(tmp_path, monkeypatch):
    target = tmp_path / "out.txt"
    atomic_write_text(target, "old\n")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("rodplan.solvers.files.os.replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(target, "new\n")
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_the_refinement_is_written_read_back_and_checked(tmp_path):
    solution, scenario = solved_case1()
    refinement = {"split": "auto", "patches": [[0.0, 1.0, 0.0, 1.0]],
                  "rounds": [{"patches": 1, "status": "solved", "return_status": "x",
                              "iterations": 3, "build_seconds": 0.1, "setup_seconds": 0.1,
                              "solve_seconds": 0.1}]}
    refined = dataclasses.replace(solution, refinement=refinement)
    path = write_solution(tmp_path / "solution.json", solution_document(refined, scenario, None))
    again, _ = read_solution(path)
    assert again.refinement == refinement
    document = json.loads(path.read_text())
    document["refinement"] = {"patches": "everything"}
    path.write_text(json.dumps(document))
    with pytest.raises(SolutionFileError, match="refinement must hold lists"):
        read_solution(path)
