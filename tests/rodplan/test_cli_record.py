"""`rodplan solve` writing recording.rrd, `rodplan record` and `rodplan replay`."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import rerun as rr
from rerun.chunk import RrdReader
from typer.testing import CliRunner

from rodplan import recording
from rodplan.agents import sample_times
from rodplan.cli import app
from rodplan.commands import replay as replay_module
from rodplan.solvers.solution_file import read_solution

ROOT = Path(__file__).resolve().parents[2]
CASE1 = str(ROOT / "scenarios" / "paper_case1_ellipse.yaml")
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


pytestmark = pytest.mark.usefixtures("strict_rerun")


@pytest.fixture(scope="module")
def solved(tmp_path_factory):
    out = tmp_path_factory.mktemp("case1")
    result = invoke("solve", CASE1, "--degree", "4,4", "--out", str(out), "--quiet",
                    "--agents", "5", "--rate", "10")
    assert result.exit_code == 0, result.output
    return out


def contents(path: Path) -> dict[tuple[str, bool], tuple[int, list[str], list[list[int]]]]:
    """Per (entity, static): rows, component names, and each component's instances per row."""
    found: dict[tuple[str, bool], list] = {}
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == "/__properties":  # the recording's start time and name
            continue
        batch = chunk.to_record_batch()
        names = sorted(name for name in batch.schema.names
                       if ":" in name and not name.startswith("rerun."))
        entry = found.setdefault((chunk.entity_path, chunk.is_static), [0, set(), {}])
        entry[0] += chunk.num_rows
        entry[1].update(names)
        for name in names:
            entry[2].setdefault(name, []).extend(batch.column(name).value_lengths().to_pylist())
    return {key: (rows, sorted(names), [lengths[n] for n in sorted(lengths)])
            for key, (rows, names, lengths) in found.items()}


def test_solve_writes_the_recording_beside_the_solution(solved):
    assert sorted(p.name for p in solved.iterdir()) == ["agents.csv", "recording.rrd",
                                                         "solution.json"]
    solution, _ = read_solution(solved / "solution.json")
    found = contents(solved / "recording.rrd")
    times = len(sample_times(solution.horizon, 10.0))
    rows, names, lengths = found["/world/agents", False]
    assert rows == times
    assert names == ["Points3D:positions"]
    assert lengths == [[5] * times]
    assert found["/bounds/speed", False][0] == times


def test_a_recording_from_the_reloaded_solution_equals_the_solve_one(solved, tmp_path):
    again = tmp_path / "again.rrd"
    result = invoke("record", str(solved / "solution.json"), "--agents", "5", "--rate", "10",
                    "-o", str(again))
    assert result.exit_code == 0, result.output
    assert f"wrote {again} (5 agents, 10 Hz)" in result.output
    assert contents(again) == contents(solved / "recording.rrd")
    ids = [RrdReader(path).recordings()[0].recording_id
           for path in (again, solved / "recording.rrd")]
    assert ids[0] == ids[1]


def test_record_defaults_to_recording_rrd_beside_the_solution(solved, tmp_path):
    shutil.copy(solved / "solution.json", tmp_path / "solution.json")
    result = invoke("record", str(tmp_path / "solution.json"), "--colour", "time")
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["recording.rrd", "solution.json"]
    solution, _ = read_solution(tmp_path / "solution.json")
    rows, _, lengths = contents(tmp_path / "recording.rrd")["/world/agents", False]
    assert rows == len(sample_times(solution.horizon, 20.0))
    assert lengths == [[10] * rows]  # formation.agents of the scenario


def test_record_rejects_bad_files_and_options(solved, tmp_path):
    other = tmp_path / "other.json"
    other.write_text("{}")
    result = invoke("record", str(other))
    assert result.exit_code == 2
    assert "not a rodplan solution file" in result.output
    assert "Traceback" not in result.output
    result = invoke("record", str(solved / "solution.json"), "--rate", "0")
    assert result.exit_code == 2
    assert "--rate" in result.output
    result = invoke("record", str(solved / "solution.json"), "-o",
                    str(tmp_path / "missing" / "a.rrd"))
    assert result.exit_code == 2
    assert "cannot write" in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other.json"]


def test_no_record_skips_it_and_removes_a_stale_one(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "recording.rrd").write_text("stale\n")
    result = invoke("solve", CASE1, "--degree", "4,4", "--out", str(out), "--quiet",
                    "--no-record")
    assert result.exit_code == 0, result.output
    # the earlier run's recording is not left beside this run's plan
    assert sorted(p.name for p in out.iterdir()) == ["agents.csv", "solution.json"]


def test_ctrl_c_while_recording_leaves_no_files(tmp_path, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(recording, "_log_frames", interrupted)
    out = tmp_path / "out"
    result = invoke("solve", CASE1, "--degree", "4,4", "--out", str(out), "--quiet")
    assert result.exit_code == 130
    assert "interrupted" in result.output
    assert not out.exists()  # made by this run, and removed again as it wrote nothing


@pytest.fixture
def viewer(monkeypatch):
    """Replace the viewer process: record its command line and what the file held."""
    calls = []

    def run(command):
        path = Path(command[-1])
        readable = path.is_file() and len(RrdReader(path).recordings()) == 1
        calls.append({"command": command, "path": path, "readable": readable})
        return 0

    monkeypatch.setattr(replay_module, "run_viewer", run)
    return calls


def test_replay_without_a_display_suggests_web(solved, monkeypatch, viewer):
    monkeypatch.setattr(replay_module, "has_display", lambda: False)
    result = invoke("replay", str(solved / "recording.rrd"))
    assert result.exit_code == 1
    lines = result.output.strip().splitlines()
    assert len(lines) == 1
    assert "--web" in lines[0]
    assert "Traceback" not in result.output
    assert viewer == []


def test_replay_web_serves_the_file_and_prints_the_address(solved, monkeypatch, viewer):
    monkeypatch.setattr(replay_module, "has_display", lambda: False)
    result = invoke("replay", str(solved / "recording.rrd"), "--web", "--web-port", "9100")
    assert result.exit_code == 0, result.output
    assert "http://127.0.0.1:9100/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A9876%2Fproxy" \
        in result.output
    (call,) = viewer
    assert call["command"][:3] == [sys.executable, "-m", "rerun"]
    assert "--serve-web" in call["command"]
    bind = call["command"].index("--bind")
    assert call["command"][bind + 1] == "127.0.0.1"
    assert call["path"] == solved / "recording.rrd"


def test_replay_records_a_solution_first_and_cleans_up(solved, monkeypatch, viewer):
    monkeypatch.setattr(replay_module, "has_display", lambda: True)
    result = invoke("replay", str(solved / "solution.json"))
    assert result.exit_code == 0, result.output
    (call,) = viewer
    assert call["command"] == [sys.executable, "-m", "rerun", str(call["path"])]
    assert call["readable"]
    assert call["path"].parent != solved
    assert not call["path"].exists()
    assert sorted(p.name for p in solved.iterdir()) == ["agents.csv", "recording.rrd",
                                                         "solution.json"]


def test_replay_reports_a_missing_file_and_the_viewer_status(tmp_path, monkeypatch, solved):
    monkeypatch.setattr(replay_module, "has_display", lambda: True)
    result = invoke("replay", str(tmp_path / "none.rrd"))
    assert result.exit_code == 2
    assert "no such recording" in result.output
    monkeypatch.setattr(replay_module, "run_viewer", lambda command: 4)
    assert invoke("replay", str(solved / "recording.rrd")).exit_code == 4


def test_display_detection_reads_the_environment(monkeypatch):
    monkeypatch.setattr(sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert not replay_module.has_display()
    monkeypatch.setenv("WAYLAND_DISPLAY", "wayland-0")
    assert replay_module.has_display()


def test_the_viewer_command_runs_the_shipped_rerun_cli(tmp_path):
    command = replay_module.viewer_command(tmp_path / "a.rrd", False, 9090, 9876)
    completed = subprocess.run([*command[:-1], "--version"], capture_output=True, text=True,
                               check=False)
    assert completed.returncode == 0, completed.stderr
    assert rr.__version__ in completed.stdout


def test_recording_again_into_a_run_folder_keeps_its_set_consistent(tmp_path):
    from rodplan.outputs import set_problems

    out = tmp_path / "out"
    assert invoke("solve", CASE1, "--degree", "4,4", "--out", str(out), "--quiet").exit_code == 0
    before = (out / "agents.csv").read_bytes()
    result = invoke("record", str(out / "solution.json"), "--agents", "3", "--rate", "5")
    assert result.exit_code == 0, result.output
    assert set_problems(out) == []  # solution.json names the new recording
    assert (out / "agents.csv").read_bytes() == before
    assert sorted(p.name for p in out.iterdir()) == ["agents.csv", "recording.rrd",
                                                      "solution.json"]


def test_recording_again_never_removes_an_edited_agents_csv(tmp_path):
    out = tmp_path / "out"
    assert invoke("solve", CASE1, "--degree", "4,4", "--out", str(out), "--quiet").exit_code == 0
    with (out / "agents.csv").open("a") as handle:
        handle.write("# my comment\n")
    edited = (out / "agents.csv").read_bytes()
    result = invoke("record", str(out / "solution.json"), "--agents", "3", "--rate", "5")
    assert result.exit_code == 0, result.output
    assert (out / "agents.csv").read_bytes() == edited
