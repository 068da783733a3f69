"""Hostile sizes: every number that could exhaust memory or time is refused with its limit.

Before issue 14 ``formation.agents: 1e12``, ``time.horizon: 1e12``, ``degree:
[1e12, 6]`` and ``elevate: 1e6`` died of OverflowError or MemoryError,
``degree: [1000, 1000]`` made ``rodplan check`` build the whole NLP and die
after 23 s, ``split: [1000000, 1]`` after 48 s; a 300-character name, huge
horizons and ellipsoid axes of 1e-300 passed ``check`` and failed ``solve``.
Each is now exit 2 from ``rodplan check``, with the limit in the message, in
well under a second.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rodplan.cli import app
from rodplan.dsl import limits, loads_scenario
from rodplan.dsl.limits import (
    ADAPTIVE_PATCHES,
    MAX_AGENTS,
    MAX_BEZIER_POINTS,
    MAX_BOUNDED_POINTS,
    MAX_DEGREE,
    MAX_ELEVATED_DEGREE,
    MAX_HORIZON,
    MAX_NAME_LENGTH,
    MAX_OBSTACLES,
    MAX_PATCHES,
    MAX_POLYTOPE_VERTICES,
    MAX_PROBLEM_POINTS,
    MAX_SAMPLES,
    MAX_SPLIT,
    MIN_SIZE,
)

HANG = 30.0
"""Seconds that tell bounded work from unbounded (reading /dev/zero, 10^12 agents):
a guard against a hang, not a measure of speed (benchmarks measure speed)."""

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
BASE = (Path(__file__).parent / "base_scenario.yaml").read_text(encoding="utf-8")
"""The smallest valid scenario, which each hostile input is added to."""


def _spheres(count: int) -> str:
    return "obstacles:\n" + "".join(
        f"  - sphere: {{center: [{5 + index}, 5, 5], radius: 0.1}}\n" for index in range(count))


def _bezier(count: int) -> str:
    points = ", ".join(f"[1, {index / count}, {index % 2 / 10}]" for index in range(count))
    return BASE.replace("final: {line: {start: [1, 0, 0], end: [1, 0, 0.24]}}",
                        f"final: {{bezier: [{points}]}}")


def _polytope(count: int) -> str:
    import math

    vertices = ", ".join(f"[{5 + math.cos(i)}, {5 + math.sin(i)}, {i % 3}]" for i in range(count))
    return f"obstacles: [{{polytope: {{vertices: [{vertices}]}}}}]\n"


HOSTILE = {
    "agents 1e12": ("formation: {agents: 1e12}\n", f"expected a value <= {MAX_AGENTS}"),
    "agents 1e7": ("formation: {agents: 10000000}\n", f"expected a value <= {MAX_AGENTS}"),
    "horizon 1e12": ("time: {horizon: 1e12}\n", f"more than the limit of {MAX_HORIZON:g} s"),
    "horizon 1e9": ("time: {horizon: 1e9}\n", f"more than the limit of {MAX_HORIZON:g} s"),
    "time bounds": ("time: {bounds: [1, 1e9]}\n", f"expected a value <= {MAX_HORIZON:g}"),
    "time guess": ("time: {guess: 1e8}\n", f"expected a value <= {MAX_HORIZON:g}"),
    "degree 1e12": ("discretization: {degree: [1e12, 6]}\n",
                    f"expected a value <= {MAX_DEGREE}"),
    "degree 1000": ("discretization: {degree: [1000, 1000]}\n",
                    f"expected a value <= {MAX_DEGREE}"),
    "elevate 1e6": ("discretization: {elevate: 1e6}\n",
                    f"expected a value <= {MAX_ELEVATED_DEGREE - 1}"),
    "elevated degree": ("discretization: {degree: [24, 6], elevate: [30, 0]}\n",
                        f"the elevated degree is more than the limit of {MAX_ELEVATED_DEGREE}"),
    "split 1e6": ("discretization: {split: [1000000, 1]}\n",
                  f"more pieces than the limit of {MAX_SPLIT}"),
    "patches": ("discretization: {split: [20, 20]}\n",
                f"more patches than the limit of {MAX_PATCHES}"),
    "bounded points": ("discretization: {degree: [24, 24], split: [8, 8]}\n",
                       f"more than the limit of {MAX_BOUNDED_POINTS}"),
    "bounded points, auto": ("discretization: {degree: [24, 24], elevate: 24}\n",
                             f"more than the limit of {MAX_BOUNDED_POINTS}"),
    "problem points": ("discretization: {degree: [12, 12], split: [8, 8]}\n" + _spheres(20),
                       f"more than the limit of {MAX_PROBLEM_POINTS}"),
    # 9 families of 8 x 8 x 13 x 13 points are within the limit; a separation's 4 chords are not
    "problem points, separation": ("discretization: {degree: [12, 12], split: [8, 8]}\n"
                                   "formation: {separation: 0.001}\n" + _spheres(5),
                                   f"more than the limit of {MAX_PROBLEM_POINTS}"),
    "separation 1e13": ("formation: {separation: 1e13}\n", "the number is not finite or too large"),
    "obstacles": (_spheres(MAX_OBSTACLES + 1), f"expected at most {MAX_OBSTACLES}"),
    "name 300": ("name: " + "n" * 300 + "\n",
                 f"too long (found 300 characters, expected at most {MAX_NAME_LENGTH} "
                 "characters)"),
    "obstacle name": ("obstacles: [{name: " + "o" * 300 + ", sphere: {center: [5, 5, 5], "
                      "radius: 1}}]\n", f"expected at most {MAX_NAME_LENGTH} characters"),
    "ellipsoid 1e-300": ("obstacles: [{ellipsoid: {center: [5, 5, 5], semi_axes: [1e-300, 1, "
                         "1]}}]\n", f"smaller than the limit of {MIN_SIZE:g} m"),
    "sphere 1e-300": ("obstacles: [{sphere: {center: [5, 5, 5], radius: 1e-300}}]\n",
                      f"smaller than the limit of {MIN_SIZE:g} m"),
    "box 1e-300": ("obstacles: [{box: {center: [5, 5, 5], size: [1, 1e-300, 1]}}]\n",
                   f"smaller than the limit of {MIN_SIZE:g} m"),
    "polytope": (_polytope(MAX_POLYTOPE_VERTICES + 1),
                 f"more vertices than the limit of {MAX_POLYTOPE_VERTICES}"),
    # within the number limit, but a certificate would search to 10^-6 m at 10^12 m
    "obstacle far away": ("obstacles: [{sphere: {center: [1e12, 1e12, 1e12], radius: 0.1}}]\n",
                          "a coordinate beyond the limit"),
}
"""name -> (text added to BASE, what the one error must say)."""


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / (re.sub(r"[^a-z0-9]+", "_", name) + ".yaml")
    path.write_text(text if text.startswith("formations:") else BASE + text, encoding="utf-8")
    return path


@pytest.mark.parametrize("name", list(HOSTILE))
def test_check_refuses_with_the_limit_at_once(tmp_path, name):
    text, message = HOSTILE[name]
    path = write(tmp_path, name, text)
    start = time.perf_counter()
    result = runner.invoke(app, ["check", str(path)])
    seconds = time.perf_counter() - start
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    errors = [line for line in result.output.splitlines() if line.startswith(f"{path}:")]
    assert errors, result.output
    assert any(message in line for line in errors), result.output
    assert seconds < HANG, seconds


def test_an_agents_csv_beyond_the_limit_is_a_warning_as_solve_skips_it(tmp_path):
    path = write(tmp_path, "agents", "formation: {agents: 1000000}\ntime: {horizon: 100}\n")
    result = runner.invoke(app, ["check", str(path)])
    assert result.exit_code == 0, result.output
    assert (f"{path}:5:21: warning: formation.agents: rodplan solve will not write agents.csv: "
            f"1000000 agents x 2001 times = 2001000000 samples (the horizon at 20 per second), "
            f"more than the limit of {MAX_SAMPLES}") in result.output


def test_a_bezier_of_too_many_points_is_refused(tmp_path):
    path = tmp_path / "b.yaml"
    path.write_text(_bezier(2000))
    result = runner.invoke(app, ["check", str(path)])
    assert result.exit_code == 2
    assert f"more control points than the limit of {MAX_BEZIER_POINTS}" in result.output
    assert "Traceback" not in result.output  # was: OverflowError, int too large for a float
    path.write_text(_bezier(MAX_BEZIER_POINTS))
    assert loads_scenario(path.read_text()).formations.final.bezier


@pytest.mark.parametrize("text", [
    f"formation: {{agents: {MAX_AGENTS}}}\n",
    f"time: {{horizon: {MAX_HORIZON:g}}}\nformation: {{agents: 2}}\n",
    f"time: {{bounds: [0.01, {MAX_HORIZON:g}]}}\n",
    f"discretization: {{degree: [{MAX_DEGREE}, {MAX_DEGREE}]}}\n",
    f"discretization: {{degree: [12, 6], elevate: [{MAX_ELEVATED_DEGREE - 12}, 0], "
    "split: [1, 1]}\n",
    "discretization: {split: [32, 8]}\n",
    "discretization: {degree: [24, 24], split: [8, 4]}\n",
    "discretization: {degree: [24, 24], elevate: 10}\n",
    "name: " + "n" * MAX_NAME_LENGTH + "\n",
    f"obstacles: [{{ellipsoid: {{center: [5, 5, 5], semi_axes: [{MIN_SIZE}, 1, 1]}}}}]\n",
    _polytope(MAX_POLYTOPE_VERTICES),
])
def test_values_at_the_limits_are_accepted(text):
    assert loads_scenario(BASE + text).formations is not None


def test_the_default_name_of_a_long_file_stem_is_cut_to_the_limit(tmp_path):
    path = tmp_path / ("s" * 200 + ".yaml")
    path.write_text(BASE)
    from rodplan.dsl import load_scenario

    assert load_scenario(path).name == "s" * MAX_NAME_LENGTH


def test_the_bounded_points_count_adaptive_refinement_at_its_most():
    from rodplan.solvers.refine import MAX_PATCHES as REFINED

    assert ADAPTIVE_PATCHES == REFINED
    scenario = loads_scenario(BASE + "discretization: {degree: [12, 6], elevate: 1}\n")
    assert scenario.discretization.bounded_points == ADAPTIVE_PATCHES * 14 * 8


def test_the_table_rate_of_the_check_is_that_of_agents_csv():
    from rodplan.agents import RATE
    from rodplan.dsl.check import TABLE_RATE

    assert TABLE_RATE == RATE


def test_the_language_reference_states_every_limit():
    reference = (ROOT / "docs" / "scenario-language.md").read_text()
    section = reference[reference.index("## Limits"):]
    shown = {
        "MAX_AGENTS": "1 000 000", "MAX_DEGREE": "at most 24", "MAX_ELEVATED_DEGREE": "48",
        "MAX_SPLIT": "at most 32", "MAX_PATCHES": "256 patches", "MAX_BOUNDED_POINTS": "20 000",
        "ADAPTIVE_PATCHES": "16 patches", "MAX_PROBLEM_POINTS": "100 000",
        "MAX_HORIZON": "10^6 s", "MAX_RATE": "1000 per second", "MAX_SAMPLES": "5 x 10^6",
        "MAX_NAME_LENGTH": "100 characters", "MAX_SWEEP_VARIANTS": "10 000 variants",
        "MAX_WORKERS": "256 local workers", "MAX_OBSTACLES": "| 1000 |",
        "MAX_POLYTOPE_VERTICES": "| 32 |", "MAX_BEZIER_POINTS": "100 (degree 99)",
        "MIN_SIZE": "10^-6 m", "MAX_COORDINATE": "at most 10^6 m in magnitude",
        "MAX_SEPARATED_AGENTS": "| 5000 (above, a continuum bound proves every pair) |",
        "MAX_SEPARATION_CHORDS": "its chords, at most 4,",
        "SEPARATION_FAMILIES": "and 6 with a `formation.separation`",
    }
    assert set(shown) == set(limits.__all__)
    values = {"MAX_AGENTS": 1_000_000, "MAX_DEGREE": 24, "MAX_ELEVATED_DEGREE": 48,
              "MAX_SPLIT": 32, "MAX_PATCHES": 256, "MAX_BOUNDED_POINTS": 20_000,
              "ADAPTIVE_PATCHES": 16, "MAX_PROBLEM_POINTS": 100_000, "MAX_HORIZON": 1e6,
              "MAX_RATE": 1000, "MAX_SAMPLES": 5_000_000, "MAX_NAME_LENGTH": 100,
              "MAX_SWEEP_VARIANTS": 10_000, "MAX_WORKERS": 256, "MAX_OBSTACLES": 1000,
              "MAX_POLYTOPE_VERTICES": 32, "MAX_BEZIER_POINTS": 100, "MIN_SIZE": 1e-6,
              "MAX_COORDINATE": 1e6, "MAX_SEPARATED_AGENTS": 5000, "MAX_SEPARATION_CHORDS": 4,
              "SEPARATION_FAMILIES": 6}
    for name, text in shown.items():
        assert getattr(limits, name) == values[name], name
        assert text in section, name
    from rodplan.dsl.untrusted import MAX_JSON_DEPTH, MAX_SCENARIO_BYTES, MAX_SOLUTION_BYTES
    from rodplan.dsl.yaml_source import MAX_DEPTH, MAX_NODES

    assert (MAX_SCENARIO_BYTES, MAX_SOLUTION_BYTES) == (4 * 1024**2, 64 * 1024**2)
    assert "4 MiB (4 194 304 bytes)" in section
    assert "64 MiB, JSON nested at most 64 levels" in section
    assert (MAX_JSON_DEPTH, MAX_DEPTH, MAX_NODES) == (64, 64, 100_000)
    assert "64 levels of nesting, 100 000 values" in section
