"""The Python API (rodplan.api, re-exported by rodplan): the README's example runs as written."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import rodplan
from rodplan.outputs import set_problems

ROOT = Path(__file__).resolve().parents[2]
CASE1 = ROOT / "scenarios" / "paper_case1_ellipse.yaml"
SMALL = {
    "formations": {"initial": {"line": {"start": [0, 0, 0], "end": [0, 0, 0.24]}},
                   "final": {"line": {"start": [1, 0, 0], "end": [1, 0, 0.24]}}},
    "bounds": {"strain": [0.7, 2.25], "bending": 1.55, "speed": 0.35, "angular_rate": 2.5},
}


def readme_example() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.DOTALL).group(1)


def test_the_readme_example_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(readme_example(), "README.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("<python>:1:1: discretization.degree[0]: too small")
    assert printed[-2:] == ["solved True", "(8, 2, 3)"]
    folder = tmp_path / "runs" / "api_example"
    assert sorted(p.name for p in folder.iterdir()) == ["agents.csv", "recording.rrd",
                                                         "solution.json"]
    assert set_problems(folder) == []


def test_import_rodplan_is_light():
    """The API is imported on first use: ``import rodplan`` (and the CLI's start) stay fast."""
    code = "import sys, rodplan; print('casadi' in sys.modules, 'numpy' in sys.modules)"
    completed = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                               check=True)
    assert completed.stdout.split() == ["False", "False"]
    assert callable(rodplan.plan)
    assert set(rodplan.__all__) >= {"load", "loads", "scenario", "check", "plan", "sample",
                                    "save", "read", "record", "verify", "with_overrides",
                                    "ScenarioError", "SolutionFileError", "PlanRefused"}


def test_a_scenario_built_in_python_is_validated_like_a_file():
    with pytest.raises(rodplan.ScenarioError) as caught:
        rodplan.scenario({**SMALL, "bounds": {**SMALL["bounds"], "sped": 0.3}})
    assert "did you mean 'speed'" in str(caught.value)
    with pytest.raises(rodplan.ScenarioError, match="not a mapping"):
        rodplan.scenario([1, 2])
    built = rodplan.scenario({**SMALL, "bounds": {**SMALL["bounds"], "speed": "0.1*pi"}})
    assert built.bounds.speed == pytest.approx(0.1 * np.pi)


@pytest.mark.parametrize(("overrides", "key"), [
    ({"degree": (0, -3)}, "discretization.degree[0]"),
    ({"split": (1000000, 1)}, "discretization.split"),
    ({"elevate": -1}, "discretization.elevate"),
    ({"solver": "nope"}, "solver.name"),
    ({"max_time": -1.0}, "solver.max_time"),
])
def test_overrides_are_validated_and_name_the_key(overrides, key):
    scenario = rodplan.load(CASE1)
    with pytest.raises(rodplan.ScenarioError) as caught:
        rodplan.with_overrides(scenario, **overrides)
    assert f"{CASE1}:" in str(caught.value)  # a loaded scenario's errors still name its file
    assert key in str(caught.value)
    assert scenario.discretization.degree == (6, 6)  # not changed


def test_plan_refuses_what_check_refuses():
    text = CASE1.read_text().replace("speed: 0.35", "speed: 0.001") + "time: {horizon: 1}\n"
    scenario = rodplan.loads(text, filename="slow.yaml")
    assert any(d.is_error for d in rodplan.check(scenario))
    with pytest.raises(rodplan.ScenarioError):
        rodplan.plan(scenario)


def test_plan_sample_save_read_and_verify(tmp_path):
    scenario = rodplan.scenario(SMALL)
    seen = []
    result = rodplan.plan(scenario, degree=(4, 4), progress=seen.append)
    assert result.solution.status == "solved"
    assert seen
    assert {"iteration", "objective", "violation", "elapsed"} <= set(seen[-1])
    data = rodplan.sample(result.solution, agents=3, times=[0.0, result.solution.horizon])
    np.testing.assert_allclose(data["position"][:, 0], [[0, 0, 0], [0, 0, 0.12],
                                                        [0, 0, 0.24]], atol=1e-9)
    with pytest.raises(ValueError, match="times must lie"):
        rodplan.sample(result.solution, agents=3, times=[-1.0])
    written = rodplan.save(result, scenario, tmp_path / "run", record=False)
    assert [p.name for p in written] == ["solution.json", "agents.csv"]
    solution, read_scenario = rodplan.read(tmp_path / "run" / "solution.json")
    assert rodplan.verify(solution, read_scenario).passed
    assert rodplan.record(solution, read_scenario, tmp_path / "a.rrd", agents=2).is_file()


def test_read_refuses_a_tampered_plan_unless_unverified(tmp_path):
    scenario = rodplan.load(CASE1)
    result = rodplan.plan(scenario, degree=(4, 4))
    rodplan.save(result, scenario, tmp_path / "run", record=False)
    path = tmp_path / "run" / "solution.json"
    document = json.loads(path.read_text())
    centre = scenario.obstacles[0].shape.center
    document["fields"]["r"] = [[list(centre)] * len(row) for row in document["fields"]["r"]]
    path.write_text(json.dumps(document))
    with pytest.raises(rodplan.PlanRefused, match="obstacles"):
        rodplan.read(path)
    solution, _ = rodplan.read(path, unverified=True)
    assert solution.status == "solved"  # the file's claim, used at the caller's risk


@pytest.mark.parametrize(("change", "key"), [
    ({"formation": {"agents": 1e12}}, "formation.agents"),
    ({"discretization": {"degree": [1000, 1000]}}, "discretization.degree"),
    ({"solver": {"options": {"output_file": "/tmp/victim"}}}, "solver.options.output_file"),
    ({"solver": {"initial_guess": "/etc/passwd"}}, "solver.initial_guess"),
    ({"obstacles": [{"sphere": {"center": [1e12, 0, 0], "radius": 0.1}}]},
     "obstacles[0].sphere.center"),
    ({"name": "../../x"}, "name"),
])
def test_hostile_values_from_python_are_refused_as_in_a_file(change, key):
    """Refused when built or, like ``rodplan solve``, by ``plan``'s check; never solved."""
    with pytest.raises(rodplan.ScenarioError) as caught:
        rodplan.plan(rodplan.scenario({**SMALL, **change}), max_time=1.0)
    assert key in str(caught.value)


@pytest.mark.parametrize("fmt", ["csv", "json", "npz", "bernstein", "crazyswarm"])
def test_export_writes_each_format_of_the_command(case1_solved, tmp_path, fmt):
    solution, _ = case1_solved
    target = tmp_path / ("agents" if fmt == "bernstein" else f"agents.{fmt}")
    written = rodplan.export(solution, target, agents=4, times=[0.0, solution.horizon],
                             format=fmt)
    assert written == target
    if fmt == "csv":
        assert len(target.read_text().splitlines()) == 1 + 4 * 2
    elif fmt == "json":
        assert [item["agent"] for item in json.loads(target.read_text())] == [0, 1, 2, 3]
    elif fmt == "npz":
        with np.load(target, allow_pickle=False) as data:
            assert data["position"].shape == (4, 2, 3)
    elif fmt == "bernstein":
        assert sorted(p.name for p in target.iterdir()) == [f"agent-{i}.json" for i in range(4)]
    else:
        assert sorted(p.name for p in target.iterdir()) == [
            *(f"agent-{i}.csv" for i in range(4)), "initial_positions.yaml"]
    with pytest.raises(ValueError, match="format must be one of"):
        rodplan.export(solution, tmp_path / "x", agents=4, format="xlsx")
    with pytest.raises(ValueError, match="times must lie in"):
        rodplan.export(solution, tmp_path / "x.csv", agents=4, times=[-1.0])


def test_solve_into_writes_the_set_and_names_each_stage(tmp_path):
    scenario = rodplan.with_overrides(rodplan.load(CASE1), degree=(4, 4))
    stages: list[str] = []
    saved = rodplan.solve_into(scenario, tmp_path / "run", record=False, stage=stages.append)
    assert saved.plan.solution.status == "solved"
    assert sorted(p.name for p in saved.written) == ["agents.csv", "solution.json"]
    assert set_problems(tmp_path / "run") == []
    assert stages == ["compiling (1 patch)", "deriving (CasADi builds the derivatives)",
                      "solving (IPOPT)", "certifying", "writing"] or \
        stages == ["compiling (1 patch)", "solving (IPOPT)", "certifying", "writing"]  # cached


def test_solve_into_refuses_a_folder_it_cannot_use_before_solving(tmp_path):
    from rodplan.outputs import OutputError

    (tmp_path / "file").write_text("a user's file\n")
    scenario = rodplan.with_overrides(rodplan.load(CASE1), degree=(4, 4))
    stages: list[str] = []
    with pytest.raises(OutputError):
        rodplan.solve_into(scenario, tmp_path / "file", stage=stages.append)
    assert stages == []
    assert (tmp_path / "file").read_text() == "a user's file\n"


def test_a_signal_while_the_stage_is_made_waits_and_leaves_nothing(tmp_path, monkeypatch):
    """SIGINT inside Outputs.open, after its staging folder exists: held until the folder
    is owned by its cleanup, then a Stopped; nothing of ours is left, and the handlers
    are the caller's again."""
    import signal

    from rodplan import outputs as outputs_module
    from rodplan.api import Stopped, writing_run

    real_open = outputs_module.Outputs.open

    def open_then_interrupted(folder):
        opened = real_open(folder)
        signal.raise_signal(signal.SIGINT)
        return opened

    monkeypatch.setattr(outputs_module.Outputs, "open", staticmethod(open_then_interrupted))
    before = signal.getsignal(signal.SIGINT)
    body = []
    with pytest.raises(Stopped) as stopped, writing_run(tmp_path / "run") as _:
        body.append("ran")
    assert body == []
    assert stopped.value.signal == signal.SIGINT
    assert not stopped.value.committed
    assert not (tmp_path / "run").exists()  # made for this run, and taken away again
    assert signal.getsignal(signal.SIGINT) is before
