"""``rodplan check`` and ``rodplan solve`` agree on what is valid.

Both load through :mod:`dsl` and run :func:`dsl.check` before anything else, so
for every hostile scenario below both exit 2 with the same first error, and
neither solves, writes or prints a traceback.  Before issue 14 ``check``
passed a 300-character name, ``agents: 1e12``, huge horizons and ellipsoid
axes of 1e-300 that ``solve`` then failed on, and ``solver.options`` such as
``output_file`` that ``solve`` obeyed.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rodplan.cli import app

HANG = 30.0
"""Seconds that tell bounded work from unbounded (reading /dev/zero, 10^12 agents):
a guard against a hang, not a measure of speed (benchmarks measure speed)."""

runner = CliRunner()
BASE = (Path(__file__).parent / "base_scenario.yaml").read_text(encoding="utf-8")
"""The smallest valid scenario, which each hostile input is added to."""
HOSTILE = {
    "obstacle far away": "obstacles: [{sphere: {center: [1e12, 0, 0], radius: 0.1}}]\n",
    "agents 1e12": "formation: {agents: 1e12}\n",
    "horizon 1e12": "time: {horizon: 1e12}\n",
    "horizon 1e9": "time: {horizon: 1e9}\n",
    "t_max 1e9": "time: {bounds: [0.01, 1e9]}\n",
    "degree 1e12": "discretization: {degree: [1e12, 6]}\n",
    "degree 1000": "discretization: {degree: [1000, 1000]}\n",
    "elevate 1e6": "discretization: {elevate: 1e6}\n",
    "split 1e6": "discretization: {split: [1000000, 1]}\n",
    "too many patches": "discretization: {split: [32, 32]}\n",
    "too many bounded points": "discretization: {degree: [24, 24], split: [8, 8]}\n",
    "a 300-character name": "name: " + "n" * 300 + "\n",
    "ellipsoid axes of 1e-300": "obstacles: [{ellipsoid: {center: [5, 5, 5], semi_axes: "
                                "[1e-300, 1, 1]}}]\n",
    "octal agents": "formation: {agents: 010}\n",
    "hexadecimal agents": "formation: {agents: 0x10}\n",
    "sexagesimal horizon": "time: {horizon: 1:30}\n",
    "a date as a speed": "margin: 2001-12-14\n",
    "yes as a number": "margin: yes\n",
    "deep nesting": "description: " + "[" * 10_000 + "\n",
    "output_file": "solver: {options: {output_file: notes.txt}}\n",
    "option_file_name": "solver: {options: {option_file_name: /etc/passwd}}\n",
    "hsllib": "solver: {options: {hsllib: libevil.so, linear_solver: ma57}}\n",
    "max_iter [1, 2]": "solver: {options: {max_iter: [1, 2]}}\n",
    "no_such_option": "solver: {options: {no_such_option: 1}}\n",
    "an unknown backend": "solver: {name: someday}\n",
    "a guess outside": "solver: {initial_guess: /etc/passwd}\n",
    "a corrupt guess": "solver: {initial_guess: corrupt.json}\n",
    "an empty guess": "solver: {initial_guess: empty.json}\n",
    "a NaN guess": "solver: {initial_guess: nan.json}\n",
    "a wrongly shaped guess": "solver: {initial_guess: shape.json}\n",
    "a missing guess": "solver: {initial_guess: nothing.json}\n",
    "an escape sequence": '"\\e]0;pwned\\a": 1\n',
}


def _folder(tmp_path: Path) -> Path:
    (tmp_path / "notes.txt").write_text("a user's notes\n")
    (tmp_path / "corrupt.json").write_text('{"fields": ')
    (tmp_path / "empty.json").write_text("")
    (tmp_path / "nan.json").write_text('{"fields": {"r": NaN}, "horizon": 1}')
    (tmp_path / "shape.json").write_text(json.dumps(
        {"fields": {key: [[1, 2], [3, 4]] for key in ("r", "theta", "l", "h", "v", "w")},
         "horizon": 1}))
    return tmp_path


def _errors(output: str, path: Path) -> list[str]:
    return [line for line in output.splitlines() if line.startswith(str(path))
            and ": warning: " not in line and ": note: " not in line
            and "rod length" not in line]


@pytest.mark.parametrize("name", list(HOSTILE))
def test_check_and_solve_both_refuse(tmp_path, name):
    folder = _folder(tmp_path)
    path = folder / "hostile.yaml"
    path.write_text(BASE + HOSTILE[name], encoding="utf-8")
    out = folder / "out"
    start = time.perf_counter()
    checked = runner.invoke(app, ["check", str(path)])
    solved = runner.invoke(app, ["solve", str(path), "--out", str(out), "--no-record",
                                 "--quiet"])
    assert time.perf_counter() - start < HANG
    assert (checked.exit_code, solved.exit_code) == (2, 2), (checked.output, solved.output)
    for result in (checked, solved):
        assert "Traceback" not in result.output
        assert result.exception is None or isinstance(result.exception, SystemExit)
    assert _errors(checked.output, path)[0] == _errors(solved.output, path)[0]
    assert not out.exists()
    assert (folder / "notes.txt").read_text() == "a user's notes\n"


def test_a_valid_scenario_is_valid_for_both(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text(BASE + "discretization: {degree: [3, 3]}\nsolver: {options: "
                    "{ipopt.print_level: 0, mu_strategy: adaptive, nlp_scaling_max_gradient: "
                    "10}}\n")
    checked = runner.invoke(app, ["check", str(path)])
    solved = runner.invoke(app, ["solve", str(path), "--out", str(tmp_path / "out"),
                                 "--no-record", "--quiet"])
    assert checked.exit_code == 0, checked.output
    assert solved.exit_code in (0, 3), solved.output  # solved, or a plan not certified
    assert (tmp_path / "out" / "solution.json").is_file()


@pytest.mark.parametrize("name", ["agents 1e12", "deep nesting", "output_file"])
def test_as_processes_too(tmp_path, name):
    """The real command line: exit 2, one line on stderr, no traceback."""
    folder = _folder(tmp_path)
    path = folder / "hostile.yaml"
    path.write_text(BASE + HOSTILE[name], encoding="utf-8")
    for args in (["check", str(path)],
                 ["solve", str(path), "--out", str(folder / "out"), "--no-record"]):
        done = subprocess.run([sys.executable, "-m", "rodplan", *args], capture_output=True,
                              text=True, timeout=60, cwd=folder)
        assert done.returncode == 2, (done.stdout, done.stderr)
        assert "Traceback" not in done.stdout + done.stderr
        assert f"{path}:5:" in done.stdout + done.stderr
    assert (folder / "notes.txt").read_text() == "a user's notes\n"
