"""Hostile solution files and option values against export, record, verify and replay.

* a solution is used for its plan only once re-certified: one edited to drive
  the agents through the obstacle, its status still ``solved`` and its stored
  certificate still passing, is refused (exit 3) unless ``--unverified``;
* a malformed one (a negated horizon, ``null`` control points, ``/dev/zero``)
  is exit 2, one line, no traceback;
* ``export`` only ever replaces the files it names: ``--out`` is checked before
  any work, and a folder's other files are never removed;
* option values beyond :mod:`dsl.limits` (``--rate inf``, ``--agents 1e20``)
  are exit 2, not an OverflowError or MemoryError;
* ``replay --web`` stopped by SIGTERM stops rerun's web server too.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import signal
import socket
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rodplan import preflight
from rodplan.cli import app
from rodplan.commands import export as export_module
from rodplan.commands import record as record_module
from rodplan.commands import replay as replay_module
from rodplan.dsl.limits import MAX_RATE, MAX_SAMPLES
from rodplan.solvers.certificate import certify
from rodplan.solvers.solution_file import (
    SolutionFileError,
    load_document,
    solution_document,
    write_solution,
)
from rodplan.trusted import PlanRefused, recertify

HANG = 30.0
"""Seconds that tell bounded work from unbounded (reading /dev/zero, 10^12 agents):
a guard against a hang, not a measure of speed (benchmarks measure speed)."""

ROOT = Path(__file__).resolve().parents[2]
OBSTACLE_CENTER = [0.11, 0.05, 0.16]  # scenarios/paper_case1_ellipse.yaml's sphere
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, [str(arg) for arg in args], catch_exceptions=False)


def one_line(result, *expected: str) -> str:
    """The one line of stderr; each of ``expected`` in it; no traceback anywhere."""
    assert "Traceback" not in result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    for text in expected:
        assert text in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def run(tmp_path_factory, case1_solved):
    """A run folder holding Case 1 solved at (4, 4), as ``rodplan solve`` writes it."""
    solution, scenario = case1_solved
    folder = tmp_path_factory.mktemp("run")
    certificate = certify(solution, scenario)
    write_solution(folder / "solution.json",
                   solution_document(solution, scenario, None, certificate=certificate))
    return folder


@pytest.fixture
def good(run, tmp_path):
    """A fresh copy of the solved solution in ``tmp_path``."""
    path = tmp_path / "solution.json"
    path.write_bytes((run / "solution.json").read_bytes())
    return path


def through_the_obstacle(document: dict) -> dict:
    """The plan with every interior control point of r moved to the sphere's centre: the
    edges (the formations) are unchanged, the status is still solved and the stored
    certificate still passes, but the agents fly through the obstacle."""
    hostile = copy.deepcopy(document)
    r = hostile["fields"]["r"]
    for row in r:
        for j in range(1, len(row) - 1):
            row[j] = list(OBSTACLE_CENTER)
    return hostile


@pytest.fixture
def hostile(good):
    document = json.loads(good.read_text())
    path = good.parent / "hostile.json"
    path.write_text(json.dumps(through_the_obstacle(document)))
    return path


def edited(good: Path, edit) -> Path:
    document = json.loads(good.read_text())
    edit(document)
    path = good.parent / "edited.json"
    path.write_text(json.dumps(document))
    return path


# --------------------------------------------------------------------------- re-certification


def test_the_hostile_plan_claims_to_be_solved_and_certified(hostile):
    document = json.loads(hostile.read_text())
    assert document["status"] == "solved"
    assert document["certificate"]["passed"] is True


def test_recertify_refuses_the_hostile_plan_and_names_the_obstacle(hostile, good):
    with pytest.raises(PlanRefused) as caught:
        recertify(load_document(hostile), str(hostile))
    assert "obstacles[0]" in caught.value.keys
    assert str(caught.value).startswith(f"{hostile}: ")
    assert "obstacles[0]" in str(caught.value)
    assert caught.value.plan is not None
    assert not caught.value.plan.certificate.passed
    plan = recertify(load_document(good), str(good))
    assert plan.certificate.passed
    assert plan.solution.status == "solved"


def test_export_refuses_the_hostile_plan_and_writes_nothing(hostile, tmp_path):
    out = tmp_path / "a.csv"
    result = invoke("export", hostile, "--agents", "5", "--out", out)
    assert result.exit_code == 3, result.output
    one_line(result, str(hostile), "obstacles[0]", "--unverified")
    assert not out.exists()
    result = invoke("export", hostile, "--agents", "5", "--format", "bernstein", "--out",
                    tmp_path / "curves")
    assert result.exit_code == 3
    assert not (tmp_path / "curves").exists()


def test_record_refuses_the_hostile_plan(hostile, tmp_path):
    result = invoke("record", hostile, "-o", tmp_path / "a.rrd")
    assert result.exit_code == 3, result.output
    one_line(result, "obstacles[0]")
    assert not (tmp_path / "a.rrd").exists()


def test_replay_refuses_the_hostile_plan(hostile, monkeypatch):
    calls = []
    monkeypatch.setattr(replay_module, "has_display", lambda: True)
    monkeypatch.setattr(replay_module, "run_viewer", lambda command: calls.append(command) or 0)
    result = invoke("replay", hostile)
    assert result.exit_code == 3, result.output
    one_line(result, "obstacles[0]")
    assert calls == []
    result = invoke("replay", hostile, "--unverified")
    assert result.exit_code == 0, result.output
    one_line(result, "warning", "obstacles[0]", "--unverified")
    assert len(calls) == 1


def test_unverified_uses_the_plan_after_one_warning(hostile, tmp_path):
    out = tmp_path / "a.csv"
    result = invoke("export", hostile, "--agents", "5", "--out", out, "--unverified")
    assert result.exit_code == 0, result.output
    one_line(result, f"{hostile}: warning:", "obstacles[0]", "used anyway (--unverified)")
    assert len(out.read_text().splitlines()) > 5
    result = invoke("record", hostile, "-o", tmp_path / "a.rrd", "--unverified",
                    "--agents", "3", "--rate", "5")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "a.rrd").stat().st_size > 0


def test_the_recording_marks_the_recomputed_certificate_not_the_stored_one(hostile, tmp_path,
                                                                          monkeypatch):
    seen = []

    def capture(solution, scenario, target, agents, rate, colour="speed", certificate=None):
        seen.append(certificate)
        return target

    monkeypatch.setattr(record_module, "write_recording", capture)
    result = invoke("record", hostile, "-o", tmp_path / "a.rrd", "--unverified")
    assert result.exit_code == 0, result.output
    (certificate,) = seen
    assert certificate is not None
    assert not certificate.passed
    assert "obstacles[0]" in {entry.key for entry in certificate.failures}


def test_a_good_plan_is_re_certified_quickly_and_exported(good, tmp_path):
    start = time.perf_counter()
    result = invoke("export", good, "--agents", "5", "--out", tmp_path / "a.csv")
    assert result.exit_code == 0, result.output
    assert result.stderr == ""
    assert time.perf_counter() - start < HANG


def test_export_still_refuses_a_plan_that_is_not_solved_even_unverified(good, tmp_path):
    failed = edited(good, lambda d: d.update(status="failed"))
    for extra in ((), ("--unverified",)):
        result = invoke("export", failed, "--agents", "3", "--out", tmp_path / "a.csv", *extra)
        assert result.exit_code == 3, result.output
        one_line(result, "status: failed, not solved")
    assert not (tmp_path / "a.csv").exists()


def test_a_forged_certificate_in_a_failed_plan_does_not_help(good, tmp_path):
    """A plan not solved is refused by record when its certificate fails; its stored
    ``certificate.passed: true`` is not read."""
    path = edited(good, lambda d: d.update(through_the_obstacle(d), status="failed"))
    result = invoke("record", path, "-o", tmp_path / "a.rrd")
    assert result.exit_code == 3
    one_line(result, "obstacles[0]")


# --------------------------------------------------------------------------- malformed files


MALFORMED = [
    (lambda d: d.__setitem__("horizon", -d["horizon"]), "horizon: -"),
    (lambda d: d["fields"]["r"][1][2].__setitem__(0, None), "fields.r[1][2][0]: null"),
    (lambda d: d.__setitem__("degree", [10**12, 4]), "degree:"),
    (lambda d: d.__setitem__("scenario", "x"), "scenario: not an object"),
    (lambda d: d["scenario"]["bounds"].__setitem__("speed", -1), "scenario.bounds.speed"),
]


@pytest.mark.parametrize(("edit", "message"), MALFORMED)
@pytest.mark.parametrize("command", ["export", "record", "verify", "replay"])
def test_a_malformed_solution_is_exit_2_in_one_line(good, tmp_path, monkeypatch, edit, message,
                                                    command):
    monkeypatch.setattr(replay_module, "has_display", lambda: True)
    monkeypatch.setattr(replay_module, "run_viewer", lambda command: 0)
    path = edited(good, edit)
    extra = {"export": ["--agents", "3", "--out", tmp_path / "a.csv"],
             "record": ["-o", tmp_path / "a.rrd"]}.get(command, [])
    result = invoke(command, path, *extra)
    assert result.exit_code == 2, result.output
    one_line(result, f"{path}: ", message)


def test_infinity_overflowing_numbers_are_exit_2(good):
    path = good.parent / "overflow.json"
    path.write_text(good.read_text().replace('"horizon": ', '"horizon": 1e999, "was": ', 1))
    result = invoke("export", path, "--agents", "3")
    assert result.exit_code == 2
    one_line(result, "overflows")


@pytest.mark.parametrize("special", ["/dev/zero", "fifo"])
def test_a_device_or_fifo_as_solution_is_exit_2_at_once(tmp_path, special):
    if special == "fifo":
        special = tmp_path / "solution.json"
        os.mkfifo(special)
    start = time.perf_counter()
    result = invoke("export", special, "--agents", "3", "--out", tmp_path / "a.csv")
    assert result.exit_code == 2
    one_line(result, "not a regular file")
    assert time.perf_counter() - start < HANG


def test_deep_nesting_in_a_solution_is_exit_2(tmp_path):
    path = tmp_path / "deep.json"
    path.write_text("[" * 100_000)
    result = invoke("verify", path)
    assert result.exit_code == 2
    one_line(result, "deep")


# --------------------------------------------------------------------------- export never deletes


def not_reached(*args, **kwargs):
    raise AssertionError("the solution was read before --out was checked")


def tree(folder: Path) -> dict[str, bytes]:
    return {str(path.relative_to(folder)): path.read_bytes()
            for path in sorted(folder.rglob("*")) if path.is_file()}


def test_bernstein_into_a_run_folder_keeps_every_file_there(good, tmp_path):
    (tmp_path / "agents.csv").write_text("the earlier run's table\n")
    (tmp_path / "notes.md").write_text("my notes\n")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "data.txt").write_text("mine\n")
    before = tree(tmp_path)
    result = invoke("export", good, "--agents", "12", "--format", "bernstein", "--out", tmp_path)
    assert result.exit_code == 0, result.output
    after = tree(tmp_path)
    assert {name: after[name] for name in before} == before
    assert sorted(set(after) - set(before)) == [f"agent-{i:02d}.json" for i in range(12)]
    assert not [path for path in tmp_path.iterdir() if path.name.startswith(".")]


def test_a_smaller_export_replaces_only_its_own_files_and_says_what_is_left(good, tmp_path):
    target = tmp_path / "curves"
    assert invoke("export", good, "--agents", "12", "--format", "bernstein",
                  "--out", target).exit_code == 0
    (target / "README").write_text("flight team notes\n")
    old = (target / "agent-11.json").read_bytes()
    result = invoke("export", good, "--agents", "3", "--format", "bernstein", "--out", target)
    assert result.exit_code == 0, result.output
    one_line(result, "12 other agent-*.json files", "left as they are")
    names = sorted(path.name for path in target.iterdir())
    assert names == sorted(["README", *(f"agent-{i:02d}.json" for i in range(12)),
                            "agent-0.json", "agent-1.json", "agent-2.json"])
    assert (target / "agent-11.json").read_bytes() == old
    assert json.loads((target / "agent-2.json").read_text())["agent"] == 2


def test_the_default_bernstein_folder_is_made_beside_the_solution(good):
    before = good.read_bytes()
    result = invoke("export", good, "--agents", "3", "--format", "bernstein")
    assert result.exit_code == 0, result.output
    assert sorted(path.name for path in (good.parent / "bernstein-3").iterdir()) == [
        "agent-0.json", "agent-1.json", "agent-2.json"]
    assert good.read_bytes() == before


def test_bernstein_out_an_ordinary_file_is_exit_2_before_any_work(good, tmp_path, monkeypatch):
    monkeypatch.setattr(export_module, "load_plan", not_reached)
    precious = tmp_path / "thesis.tex"
    precious.write_text("\\documentclass{article}\n")
    result = invoke("export", good, "--agents", "3", "--format", "bernstein", "--out", precious)
    assert result.exit_code == 2, result.output
    one_line(result, str(precious), "not a folder")
    assert precious.read_text() == "\\documentclass{article}\n"


@pytest.mark.parametrize("fmt", ["csv", "json", "npz"])
def test_a_file_format_out_an_existing_folder_is_exit_2_before_any_work(good, tmp_path,
                                                                         monkeypatch, fmt):
    monkeypatch.setattr(export_module, "load_plan", not_reached)
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "main.py").write_text("print('hello')\n")
    result = invoke("export", good, "--agents", "3", "--format", fmt, "--out", folder)
    assert result.exit_code == 2, result.output
    one_line(result, str(folder), "is a folder")
    assert tree(folder) == {"main.py": b"print('hello')\n"}


@pytest.mark.parametrize("fmt", ["csv", "bernstein"])
def test_out_in_a_missing_or_read_only_folder_is_exit_2_before_any_work(good, tmp_path,
                                                                         monkeypatch, fmt):
    monkeypatch.setattr(export_module, "load_plan", not_reached)
    missing = tmp_path / "no" / "such" / "out"
    result = invoke("export", good, "--agents", "3", "--format", fmt, "--out", missing)
    assert result.exit_code == 2
    one_line(result, "cannot write", "does not exist")
    assert not (tmp_path / "no").exists()
    # running as root, a read-only folder is writable: the check itself is what is tested
    from rodplan import preflight as targets

    monkeypatch.setattr(targets.os, "access", lambda path, mode: False)
    result = invoke("export", good, "--agents", "3", "--format", fmt, "--out", tmp_path / "out")
    assert result.exit_code == 2
    one_line(result, "cannot write", "not writable")


def test_out_a_device_is_refused_not_replaced(good, monkeypatch):
    monkeypatch.setattr(export_module, "load_plan", not_reached)
    result = invoke("export", good, "--agents", "3", "--out", "/dev/null")
    assert result.exit_code == 2
    one_line(result, "/dev/null", "not a regular file")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_out_a_dangling_link_for_bernstein_is_exit_2(good, tmp_path, monkeypatch):
    monkeypatch.setattr(export_module, "load_plan", not_reached)
    link = tmp_path / "curves"
    link.symlink_to(tmp_path / "nowhere")
    result = invoke("export", good, "--agents", "3", "--format", "bernstein", "--out", link)
    assert result.exit_code == 2
    one_line(result, "symbolic link")
    assert link.is_symlink()
    assert not (tmp_path / "nowhere").exists()


def test_an_agent_name_taken_by_a_folder_is_exit_2_and_nothing_written(good, tmp_path):
    target = tmp_path / "curves"
    (target / "agent-1.json").mkdir(parents=True)
    (target / "agent-1.json" / "keep").write_text("x")
    result = invoke("export", good, "--agents", "3", "--format", "bernstein", "--out", target)
    assert result.exit_code == 2
    one_line(result, "agent-1.json", "not a file")
    assert tree(target) == {"agent-1.json/keep": b"x"}


def test_out_the_solution_itself_is_refused(good):
    before = good.read_bytes()
    for command, extra in (("export", ["--agents", "3", "--format", "json", "--out"]),
                           ("record", ["-o"])):
        result = invoke(command, good, *extra, good)
        assert result.exit_code == 2, result.output
        one_line(result, "is the file being read")
    assert good.read_bytes() == before


def test_record_out_a_folder_is_exit_2_before_any_work(good, tmp_path, monkeypatch):
    monkeypatch.setattr(record_module, "load_plan", not_reached)
    result = invoke("record", good, "-o", tmp_path)
    assert result.exit_code == 2
    one_line(result, "is a folder")


# --------------------------------------------------------------------------- option values


BAD_RATES = ["inf", "-inf", "nan", "0", "-1", str(MAX_RATE * 10)]


@pytest.mark.parametrize("rate", BAD_RATES)
@pytest.mark.parametrize("command", ["export", "record"])
def test_a_rate_beyond_the_limits_is_exit_2(good, tmp_path, command, rate):
    extra = ["--agents", "3"] if command == "export" else []
    start = time.perf_counter()
    result = invoke(command, good, *extra, "--rate", rate, "--out", tmp_path / "out.x")
    assert result.exit_code == 2, result.output
    one_line(result, "--rate: expected samples per second in (0, 1000]")
    assert time.perf_counter() - start < HANG


def test_check_rate_shared_with_solve_refuses_non_finite_rates():
    from rodplan.errors import CommandFailed

    assert preflight.check_rate(None) == 20.0
    assert preflight.check_rate(MAX_RATE) == MAX_RATE
    for rate in (math.inf, math.nan, -math.inf, MAX_RATE * 1.01, 0.0):
        with pytest.raises(CommandFailed) as caught:
            preflight.check_rate(rate)
        assert caught.value.code == 2
        assert caught.value.lines[0].startswith("--rate: ")


def test_solve_refuses_an_infinite_rate_before_it_solves(tmp_path):
    start = time.perf_counter()
    result = invoke("solve", ROOT / "scenarios" / "paper_case1_ellipse.yaml", "--rate", "inf",
                    "--out", tmp_path / "out", "--quiet")
    assert result.exit_code == 2, result.output
    assert "--rate" in result.output
    assert "Traceback" not in result.output
    assert time.perf_counter() - start < HANG
    assert not (tmp_path / "out").exists()


TOO_MANY = [
    ("export", ["--agents", str(10**20)], "--agents"),
    ("export", ["--agents", "1000000", "--rate", "1000"], "samples"),
    ("export", ["--agents", "1000", "--times", ",".join(["0"] * 100_000)], "samples"),
    ("export", ["--agents", str(10**20), "--format", "bernstein"], "--agents"),
    ("record", ["--agents", str(10**20)], "--agents"),
    ("record", ["--agents", "1000000", "--rate", "1000"], "samples"),
    ("verify", ["--agents", str(10**20)], "--agents"),
]


@pytest.mark.parametrize(("command", "args", "message"), TOO_MANY)
def test_too_many_agents_or_samples_is_exit_2_at_once(good, tmp_path, command, args, message):
    start = time.perf_counter()
    out = ["--out", tmp_path / "out.x"] if command != "verify" else []
    if "bernstein" in args:
        out = ["--out", tmp_path / "curves"]
    result = invoke(command, good, *args, *out)
    assert result.exit_code == 2, result.output
    one_line(result, message)
    assert time.perf_counter() - start < HANG
    assert sorted(path.name for path in tmp_path.iterdir()) == ["solution.json"]


def test_a_file_with_a_huge_formation_is_exit_2_in_verify_and_record(good, tmp_path):
    path = edited(good, lambda d: d["scenario"]["formation"].__setitem__("agents", 10**12))
    for command, extra in (("verify", []), ("record", ["-o", tmp_path / "a.rrd"])):
        start = time.perf_counter()
        result = invoke(command, path, *extra)
        assert result.exit_code == 2, result.output
        one_line(result, "formation.agents")
        assert time.perf_counter() - start < HANG


def test_times_are_counted_before_they_are_parsed():
    from rodplan.errors import CommandFailed

    start = time.perf_counter()
    with pytest.raises(CommandFailed) as caught:
        export_module.parse_times("0," * MAX_SAMPLES, 1.0)
    assert caught.value.lines == (f"--times: more than {MAX_SAMPLES} times",)
    assert time.perf_counter() - start < HANG


@pytest.mark.parametrize(("times", "message"), [("0,x", "expected numbers"),
                                                 ("0,nan", "expected finite numbers"),
                                                 ("0,1e999", "expected finite numbers"),
                                                 ("-1", "outside the plan's horizon")])
def test_bad_times_are_one_line(good, tmp_path, times, message):
    result = invoke("export", good, "--agents", "3", "--times", times, "--out", tmp_path / "a")
    assert result.exit_code == 2
    one_line(result, "--times: ", message)


# --------------------------------------------------------------------------- replay and SIGTERM


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def listening(port: int) -> bool:
    with socket.socket() as probe:
        probe.settimeout(0.2)
        return probe.connect_ex(("127.0.0.1", port)) == 0


def alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie left for an init that does not reap is not running)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    return "\nState:\tZ" not in status


def processes_with(text: str) -> list[int]:
    """The processes whose command line holds ``text`` (what this test started)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and int(entry.name) != os.getpid():
            try:
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if text in command and alive(int(entry.name)):
                found.append(int(entry.name))
    return found


def kill_all(pids: list[int]) -> None:
    for pid in pids:
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)


def wait_until(condition, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.1)
    return condition()


@pytest.mark.skipif(os.name != "posix", reason="process groups and SIGTERM are POSIX")
def test_run_viewer_stops_the_viewer_and_its_children_on_sigterm(tmp_path):
    """A stand-in for ``python -m rerun``: a wrapper that runs its server as a child, as
    rerun_cli does; SIGTERM to the command must stop both."""
    pid_file = tmp_path / "server.pid"
    marker = f"rodplan-fake-server-{os.getpid()}-{time.monotonic_ns()}"
    server = f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); " \
             f"time.sleep(120)  # {marker}"
    wrapper = f"import subprocess, sys; sys.exit(subprocess.call([sys.executable, '-c', " \
              f"{server!r}]))"
    script = tmp_path / "viewer.py"
    script.write_text(textwrap.dedent(f"""
        import sys
        from rodplan.commands.replay import run_viewer
        sys.exit(run_viewer([sys.executable, "-c", {wrapper!r}]))
    """))
    command = subprocess.Popen([sys.executable, str(script)], cwd=ROOT)
    try:
        assert wait_until(lambda: pid_file.exists() and pid_file.read_text(), 30), \
            "the fake server did not start"
        server_pid = int(pid_file.read_text())
        command.send_signal(signal.SIGTERM)
        assert command.wait(timeout=15) == 128 + signal.SIGTERM
        assert wait_until(lambda: not alive(server_pid), 5), "the server outlived SIGTERM"
    finally:
        if command.poll() is None:
            command.kill()
            command.wait()
        kill_all(processes_with(marker))


@pytest.mark.skipif(os.name != "posix", reason="process groups and SIGTERM are POSIX")
def test_replay_web_killed_by_sigterm_leaves_no_server_on_its_ports(run, tmp_path):
    """The real web viewer (rerun serves without a display): after SIGTERM, both ports are
    free again, so the next ``replay --web`` can use them."""
    recording = tmp_path / "recording.rrd"
    result = invoke("record", run / "solution.json", "--agents", "3", "--rate", "5",
                    "-o", recording)
    assert result.exit_code == 0, result.output
    web_port, grpc_port = free_port(), free_port()
    marker = f"--web-viewer-port {web_port}"
    command = subprocess.Popen(
        [sys.executable, "-m", "rodplan", "replay", "--web", "--web-port", str(web_port),
         "--grpc-port", str(grpc_port), str(recording)],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        if not wait_until(lambda: listening(web_port) or command.poll() is not None, 60):
            pytest.skip("rerun's web viewer did not start here within 60 s")
        if command.poll() is not None:
            pytest.skip(f"rerun's web viewer cannot run here: {command.stdout.read()[-300:]}")
        assert processes_with(marker), "the rerun server is not running"
        command.send_signal(signal.SIGTERM)
        assert command.wait(timeout=20) == 128 + signal.SIGTERM
        assert wait_until(lambda: not listening(web_port) and not listening(grpc_port), 10), \
            "a server still holds the ports"
        assert processes_with(marker) == []
    finally:
        if command.poll() is None:
            command.kill()
            command.wait()
        kill_all(processes_with(marker))


def test_solution_file_error_is_the_malformed_case_of_recertify(good):
    document = load_document(good)
    document["horizon"] = -1.0
    with pytest.raises(SolutionFileError, match=r"horizon: -1\.0"):
        recertify(document, str(good))


# --------------------------------------------------------------------------- issue 16's inputs


@pytest.mark.parametrize(("args", "expected"), [
    (("--tol", "0"), "--tol: expected a tolerance > 0"),
    (("--tol", "-1e-3"), "--tol: expected a tolerance > 0"),
    (("--tol", "nan"), "--tol: expected a tolerance > 0"),
    (("--tol", "inf"), "--tol: expected a tolerance > 0"),
    (("--yaw-tol", "0"), "--yaw-tol: expected a tolerance > 0"),
    (("--yaw-tol", "nan"), "--yaw-tol: expected a tolerance > 0"),
])
def test_a_crazyswarm_tolerance_that_proves_nothing_is_exit_2(good, tmp_path, args, expected):
    result = invoke("export", good, "--format", "crazyswarm", "--agents", "3", "--out",
                    tmp_path / "cs", *args)
    assert result.exit_code == 2
    one_line(result, expected)
    assert not (tmp_path / "cs").exists()


@pytest.mark.parametrize("pieces", ["0", "32", "-1", "1e9", "x"])
def test_max_pieces_outside_what_the_firmware_holds_is_a_usage_error(good, tmp_path, pieces):
    result = invoke("export", good, "--format", "crazyswarm", "--agents", "3", "--out",
                    tmp_path / "cs", "--max-pieces", pieces)
    assert result.exit_code == 2
    assert "--max-pieces" in result.output
    assert "Traceback" not in result.output
    assert not (tmp_path / "cs").exists()


def test_crazyswarm_refuses_a_file_or_a_link_to_nowhere_where_its_folder_goes(good, tmp_path):
    (tmp_path / "file").write_text("a user's file\n")
    (tmp_path / "link").symlink_to(tmp_path / "nowhere")
    for target in ("file", "link"):
        result = invoke("export", good, "--format", "crazyswarm", "--agents", "3", "--out",
                        tmp_path / target)
        assert result.exit_code == 2, result.output
        assert "Traceback" not in result.output
    assert (tmp_path / "file").read_text() == "a user's file\n"
    assert not (tmp_path / "nowhere").exists()


def test_crazyswarm_never_replaces_a_folder_where_an_agent_table_goes(good, tmp_path):
    target = tmp_path / "cs"
    (target / "agent-1.csv").mkdir(parents=True)
    result = invoke("export", good, "--format", "crazyswarm", "--agents", "3", "--out", target)
    assert result.exit_code == 2
    one_line(result, "agent-1.csv", "is not a file")
    assert not (target / "agent-0.csv").exists()  # refused before anything is written


@pytest.mark.parametrize("fmt", ["parquet", "curves"])
def test_parquet_and_curves_refuse_a_folder_as_their_file(good, tmp_path, fmt):
    (tmp_path / "out").mkdir()
    result = invoke("export", good, "--format", fmt, "--agents", "3", "--out", tmp_path / "out")
    assert result.exit_code == 2
    one_line(result, "is a folder, expected a file name")


@pytest.mark.parametrize("table", ["xlsx", "", "CSV"])
def test_an_unknown_table_format_is_a_usage_error_before_the_solve(tmp_path, table):
    result = invoke("solve", ROOT / "scenarios" / "paper_case1_ellipse.yaml", "--out",
                    tmp_path / "out", "--table", table)
    assert result.exit_code == 2
    assert "--table" in result.output
    assert "status:" not in result.output
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("special", ["/dev/zero", "fifo"])
def test_check_reads_no_device_or_fifo_while_telling_a_sweep_from_a_scenario(tmp_path,
                                                                            special):
    if special == "fifo":
        special = tmp_path / "sweep.yaml"
        os.mkfifo(special)
    start = time.perf_counter()
    result = invoke("check", special)
    assert result.exit_code == 2
    assert "not a regular file" in result.output
    assert "Traceback" not in result.output
    assert time.perf_counter() - start < HANG


def test_a_solution_asking_to_separate_a_million_agents_is_judged_without_their_pairs(
        good, tmp_path):
    """10^12 pairs are never compared one by one: the continuum bound judges them all."""
    document = json.loads(good.read_text())
    document["scenario"]["formation"].update(agents=1_000_000, separation=1e-9)
    path = tmp_path / "many.json"
    path.write_text(json.dumps(document))
    start = time.perf_counter()
    result = invoke("verify", path)
    assert result.exit_code == 0, result.output
    assert "separation of any two agents" in result.output
    assert "Traceback" not in result.output
    assert time.perf_counter() - start < HANG
