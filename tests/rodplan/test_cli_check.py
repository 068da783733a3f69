"""`rodplan check` and `rodplan schema`: exit codes, outputs, no tracebacks."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from rodplan.cli import app
from rodplan.commands.schema import schema_text

ROOT = Path(__file__).resolve().parents[2]
INFEASIBLE = ("paper_case2_helix",)
"""Shipped on purpose: the paper's Case 2 at its degree, provably infeasible before any solve."""
VALID = sorted(p for p in (ROOT / "scenarios").glob("*.yaml") if p.stem not in INFEASIBLE)
INVALID = sorted((ROOT / "scenarios" / "invalid").glob("*.yaml"))
runner = CliRunner()


def invoke(*args: str):
    return runner.invoke(app, list(args), catch_exceptions=False)


def test_every_shipped_scenario_checks_with_exit_0(monkeypatch):
    monkeypatch.chdir(ROOT)
    names = [str(path.relative_to(ROOT)) for path in VALID]
    result = invoke("check", *names)
    assert result.exit_code == 0, result.output
    summaries = [line for line in result.output.splitlines()
                 if ": rod length " in line or ": sheet " in line]
    assert len(summaries) == len(VALID)
    assert summaries[0].startswith(f"{names[0]}: {VALID[0].stem}: rod length ")
    case1 = next(line for line in result.output.splitlines() if "paper_case1_ellipse:" in line)
    assert case1 == (
        "scenarios/paper_case1_ellipse.yaml: paper_case1_ellipse: rod length 0.24 m, 10 agents, "
        "degree (6, 6), 1 obstacle, horizon free in [0.01, 1000] s"
    )


def test_a_provably_infeasible_scenario_is_an_error_before_any_solve(monkeypatch):
    monkeypatch.chdir(ROOT)
    result = invoke("check", "scenarios/paper_case2_helix.yaml")
    assert result.exit_code == 2, result.output
    assert ("scenarios/paper_case2_helix.yaml:27:7: formations.final.helix: with fit: project "
            "at degree 6") in result.output
    assert "so no split helps: raise discretization.degree[0] or use fit: soft" in result.output


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.stem)
def test_golden_invalid_files_print_exactly_their_message(path, monkeypatch):
    monkeypatch.chdir(ROOT)
    result = invoke("check", str(path.relative_to(ROOT)))
    assert result.exit_code == 2
    assert result.output == path.with_suffix(".expected").read_text(encoding="utf-8")
    assert "Traceback" not in result.output


def test_one_invalid_file_among_valid_ones_gives_2(monkeypatch):
    monkeypatch.chdir(ROOT)
    result = invoke(
        "check",
        "scenarios/paper_case1_ellipse.yaml",
        "scenarios/invalid/empty.yaml",
        "scenarios/nonexistent.yaml",
        "scenarios",
    )
    assert result.exit_code == 2
    lines = result.output.splitlines()
    assert lines[-3:] == [
        "scenarios/invalid/empty.yaml:1:1: the file is empty "
        "(expected a mapping with at least 'formations' and 'bounds')",
        "scenarios/nonexistent.yaml: no such file",
        "scenarios: is a directory, not a scenario file",
    ]


def test_warnings_alone_keep_exit_0(tmp_path):
    path = tmp_path / "w.yaml"
    path.write_text(
        "formations:\n  initial: {line: {start: [0, 0, 0], end: [0, 0, 1]}}\n"
        "  final: {line: {start: [1, 0, 0], end: [1, 0, 1]}}\n"
        "bounds: {strain: [0.7, 2.25], bending: 1, speed: 1, angular_rate: 1}\n"
        "time: {horizon: 10, guess: 5}\n"
    )
    result = invoke("check", str(path))
    assert result.exit_code == 0
    assert f"{path}:5:28: warning: time.guess: ignored: the horizon is fixed" in result.output


def test_json_output(monkeypatch):
    monkeypatch.chdir(ROOT)
    result = invoke(
        "check", "--json", "scenarios/paper_case1_ellipse.yaml", "scenarios/invalid/two_curves.yaml"
    )
    assert result.exit_code == 2
    report = json.loads(result.output)
    assert report["valid"] is False
    good, bad = report["files"]
    assert good["valid"] is True
    assert good["scenario"]["formation"]["length"] == 0.24
    assert good["diagnostics"][0]["severity"] == "note"
    assert bad["scenario"] is None
    first = bad["diagnostics"][0]
    assert (first["file"], first["line"], first["column"]) == (
        "scenarios/invalid/two_curves.yaml",
        4,
        5,
    )
    assert first["path"] == ["formations", "initial"]
    assert bad["problem"] is None
    # r and theta, T, and the direction fields of the lower strain bound and the sphere
    assert good["problem"]["variables"] == 6 * 7 * 7 + 1 + 2 * 12
    assert sum(good["problem"]["rows"].values()) == good["problem"]["constraints"]


def test_check_prints_the_problem_size_by_scenario_key(monkeypatch):
    monkeypatch.chdir(ROOT)
    result = invoke("check", "scenarios/paper_case1_ellipse.yaml")
    assert result.exit_code == 0
    (line,) = [text for text in result.output.splitlines() if "problem:" in text]
    assert line.startswith("  problem: 319 variables (105 fixed: formations.initial 84, "
                           "formations.final 21), 345 constraint rows (bounds.strain 102,")
    assert "bounds.speed 42" in line
    # 8 x 8 control points of the sphere's direction product, 4 unit directions
    assert "obstacles[0] 68" in line


def test_schema_command_prints_the_shipped_schema():
    result = invoke("schema")
    assert result.exit_code == 0
    assert json.loads(result.output) == json.loads(
        (ROOT / "scenarios" / "rodplan.schema.json").read_text()
    )
    assert result.output.rstrip("\n") == schema_text()


def test_no_arguments_is_a_usage_error():
    result = runner.invoke(app, ["check"])
    assert result.exit_code == 2


TEXTS = [path.read_text(encoding="utf-8") for path in VALID]


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.data())
def test_fuzzed_files_never_show_a_traceback(tmp_path, data):
    text = data.draw(st.sampled_from(TEXTS))
    document = yaml.safe_load(text)
    key = data.draw(st.sampled_from(sorted(document)))
    document[key] = data.draw(
        st.one_of(
            st.none(), st.integers(), st.text(max_size=8), st.lists(st.integers(), max_size=3)
        )
    )
    content = yaml.safe_dump(document)[: data.draw(st.integers(min_value=0, max_value=4000))]
    path = tmp_path / "fuzz.yaml"
    path.write_text(content, encoding="utf-8")
    result = runner.invoke(app, ["check", str(path)])
    assert result.exception is None or isinstance(result.exception, SystemExit)
    assert result.exit_code in (0, 2)
    assert "Traceback" not in result.output


@pytest.mark.parametrize(
    ("content", "lines"),
    [
        (b"", 1),
        (b"- a list\n", 1),
        (b"name: \xff\n", 1),
        (b"a: [1\n", 1),
        (b"bounds: !!python/name:os.system\n", 2),
    ],
)
def test_as_a_subprocess_user_errors_exit_2_without_traceback(tmp_path, content, lines):
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    completed = subprocess.run(
        [sys.executable, "-m", "rodplan", "check", str(path)],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert completed.returncode == 2
    assert completed.stdout.startswith(str(path))
    assert len(completed.stdout.splitlines()) == lines
    assert "Traceback" not in completed.stdout + completed.stderr


def test_as_a_subprocess_valid_files_exit_0():
    completed = subprocess.run(
        [sys.executable, "-m", "rodplan", "check", *map(str, VALID)],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert completed.returncode == 0, completed.stdout + completed.stderr


README_SWEEP = """\
scenario: {base}
product:
  discretization.degree: [[4, 4], [6, 6]]
  obstacles[0].sphere.radius: {{start: 0.02, stop: 0.05, num: 4}}
zip:
  bounds.speed: [0.3, 0.35]
  bounds.angular_rate: [2.0, 2.5]
random:
  count: 20
  seed: 1
  obstacles[0].sphere.center[0]: {{uniform: [0.05, 0.15]}}
"""


def test_check_counts_a_sweeps_variants_first_and_checks_each(tmp_path):
    """The README's sweep: 320 variants, said before any is made."""
    sweep = tmp_path / "study.yaml"
    sweep.write_text(README_SWEEP.format(base=ROOT / "scenarios" / "paper_case1_ellipse.yaml"))
    result = invoke("check", str(sweep))
    first, second, *errors = result.output.splitlines()
    assert first == (f"{sweep}: a sweep of 320 variants (product 8 x zip 2 x random 20) of "
                     f"{ROOT / 'scenarios' / 'paper_case1_ellipse.yaml'}")
    # the largest spheres, drawn far enough along x, reach into the final formation
    valid, invalid = (int(n) for n in re.fullmatch(r"  (\d+) valid, (\d+) invalid",
                                                     second).groups())
    assert valid + invalid == 320
    assert len(errors) == invalid > 0
    assert all("in variant" in line and "inside sphere obstacles[0]" in line for line in errors)
    assert result.exit_code == 2


def test_check_reports_a_sweeps_invalid_variants_at_their_lines(tmp_path):
    sweep = tmp_path / "bad.yaml"
    sweep.write_text(f"scenario: {ROOT / 'scenarios' / 'paper_case1_ellipse.yaml'}\n"
                     "product:\n  bounds.speed: [0.35, -1.0]\n")
    result = invoke("check", str(sweep))
    assert result.exit_code == 2
    lines = result.output.splitlines()
    assert lines[1] == "  1 valid, 1 invalid"
    assert lines[2].startswith(f"{sweep}:3:")
    assert "in variant 1" in lines[2]
    report = json.loads(invoke("check", "--json", str(sweep)).output)
    assert report["valid"] is False
    assert report["files"][0]["sweep"] == {"variants": 2, "valid": 1, "invalid": 1}


def test_a_scenario_with_a_key_named_scenario_is_still_a_scenario(tmp_path):
    """Only ``scenario`` with ``product``, ``zip`` or ``random`` makes a sweep file."""
    odd = tmp_path / "odd.yaml"
    odd.write_text("scenario: x\n")
    result = invoke("check", str(odd))
    assert result.exit_code == 2
    assert "a sweep of" not in result.output
