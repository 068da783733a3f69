"""Hostile YAML: silent YAML 1.1 conversions, deep nesting, files that are not files.

Before issue 14, ``speed: 2001-12-14`` was 1975 m/s (a date read as text, then
as arithmetic), ``agents: 010`` was 8, ``1:30`` was 90 and ``0x10`` 16; ``[``
x 10^4 died of ``RecursionError``; ``/dev/zero`` filled the memory and a FIFO
blocked for ever.  Each is now one error at its line, in well under a second.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from rodplan.cli import app
from rodplan.dsl import ScenarioError, load_scenario, loads_scenario
from rodplan.dsl.untrusted import MAX_SCENARIO_BYTES
from rodplan.dsl.yaml_source import MAX_DEPTH, MAX_NODES, load_yaml

HANG = 30.0
"""Seconds that tell bounded work from unbounded (reading /dev/zero, 10^12 agents):
a guard against a hang, not a measure of speed (benchmarks measure speed)."""

runner = CliRunner()
FORMATIONS = """\
formations:
  initial: {line: {start: [0, 0, 0], end: [0, 0, 0.24]}}
  final: {line: {start: [1, 0, 0], end: [1, 0, 0.24]}}
"""
BOUNDS = "bounds: {strain: [0.7, 2.25], bending: 1.55, speed: %s, angular_rate: 2.5}\n"
BASE = FORMATIONS + BOUNDS % "0.35"


def errors_of(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(text, filename="y.yaml")
    return [d.render() for d in caught.value.diagnostics]


@pytest.mark.parametrize(("text", "line"), [
    ("formation: {agents: 010}\n",
     "y.yaml:1:21: formation.agents: not a decimal number: YAML 1.1 reads it as the octal number "
     "8 (found '010', expected 10 (no leading zero), or '010' (quoted) for text)"),
    ("formation: {agents: 0x10}\n",
     "y.yaml:1:21: formation.agents: not a decimal number: YAML 1.1 reads it as the hexadecimal "
     "number 16 (found '0x10', expected 16 in decimal, or '0x10' (quoted) for text)"),
    ("formation: {agents: 0b11}\n",
     "y.yaml:1:21: formation.agents: not a decimal number: YAML 1.1 reads it as the binary "
     "number 3 (found '0b11', expected 3 in decimal, or '0b11' (quoted) for text)"),
    ("formation: {agents: 1:30}\n",
     "y.yaml:1:21: formation.agents: not a decimal number: YAML 1.1 reads it in base 60, as 90 "
     "(found '1:30', expected 90 if that is meant, or '1:30' (quoted) for text)"),
    ("time: {horizon: 1:30.5}\n",
     "y.yaml:1:17: time.horizon: not a decimal number: YAML 1.1 reads it in base 60, as 90.5 "
     "(found '1:30.5', expected 90.5 if that is meant, or '1:30.5' (quoted) for text)"),
    ("margin: -0_10\n",
     "y.yaml:1:9: margin: not a decimal number: YAML 1.1 reads it as the octal number -8 "
     "(found '-0_10', expected -10 (no leading zero), or '-0_10' (quoted) for text)"),
    ("formation: {agents: yes}\n",
     "y.yaml:1:21: formation.agents: not a number (YAML 1.1 would read it as a boolean) "
     "(found 'yes', expected a number)"),
    ("margin: Off\n",
     "y.yaml:1:9: margin: not a number (YAML 1.1 would read it as a boolean) (found 'Off', "
     "expected a number)"),
    ("formation: {agents: '0x10'}\n",
     "y.yaml:1:22: formation.agents: invalid number expression: 0x10 is not a decimal number "
     "(hexadecimal, octal and binary numbers are not accepted): write 16 (found '0x10', "
     "expected numbers, pi, + - * / ( ) and an optional 'deg' suffix)"),
    ("margin: '2*0o17'\n",
     "y.yaml:1:12: margin: invalid number expression: 0o17 is not a decimal number "
     "(hexadecimal, octal and binary numbers are not accepted): write 15 (found '2*0o17', "
     "expected numbers, pi, + - * / ( ) and an optional 'deg' suffix)"),
])
def test_yaml_11_conversions_are_errors_at_their_line(text, line):
    assert errors_of(BASE + text) == [line.replace("y.yaml:1:", "y.yaml:5:")]


def test_a_date_where_a_number_is_expected_is_an_error_not_1975():
    (line,) = errors_of(FORMATIONS + BOUNDS % "2001-12-14")
    assert line == ("y.yaml:4:53: bounds.speed: a date, not a number (YAML 1.1 reads it as a "
                    "timestamp) (found '2001-12-14', expected a number; for arithmetic, put "
                    "spaces around '-': '2001 - 12 - 14')")
    scenario = loads_scenario(FORMATIONS + BOUNDS % "2001 - 12 - 14")
    assert scenario.bounds.speed == 1975


def test_words_yaml_11_converts_are_read_as_written_where_text_is_expected():
    scenario = loads_scenario(BASE + "name: 2001-12-14\ndescription: yes\nobstacles:\n"
                              "  - {name: off, sphere: {center: [5, 5, 5], radius: 0.1}}\n"
                              "  - {name: '010', sphere: {center: [6, 5, 5], radius: 0.1}}\n")
    assert scenario.name == "2001-12-14"
    assert scenario.description == "yes"
    assert [o.name for o in scenario.obstacles] == ["off", "010"]
    assert loads_scenario(BASE + "formation: {agents: 1_000}\n").formation.agents == 1000


def test_yes_and_no_are_not_booleans_true_and_false_are():
    (line,) = errors_of(FORMATIONS.replace("0.24]}}\n  final", "0.24]}, at_rest: no}\n  final",
                                           1) + BOUNDS % "0.35")
    assert line == ("y.yaml:2:67: formations.initial.at_rest: not a boolean (found 'no', "
                    "expected true or false)")
    scenario = loads_scenario(FORMATIONS.replace("0.24]}}\n  final",
                                                 "0.24]}, at_rest: False}\n  final", 1)
                              + BOUNDS % "0.35")
    assert scenario.formations.initial.at_rest is False


@pytest.mark.parametrize("text", [
    "a: " + "[" * 10_000,
    "a: " + "[" * 100 + "]" * 100,
    "a: " + "{b: " * 10_000,
    "a:\n" + "".join("  " * depth + "b:\n" for depth in range(1, 2000)),
    "a:\n" + "".join("  " * depth + "-\n" for depth in range(1, 200)),
    "[" * 1_000_000,
])
def test_deep_nesting_is_one_error_with_its_position_not_a_recursion_error(text):
    start = time.perf_counter()
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(text, filename="d.yaml")
    assert time.perf_counter() - start < HANG
    (diagnostic,) = caught.value.diagnostics
    assert diagnostic.message == (f"the document nests lists and mappings more than {MAX_DEPTH} "
                                  "levels deep")
    assert diagnostic.line is not None
    assert diagnostic.column is not None


def test_nesting_is_counted_where_it_is_passed():
    (line,) = errors_of("a: " + "[" * 200 + "]" * 200)  # the top-level mapping is a level
    assert line == (f"y.yaml:1:{3 + MAX_DEPTH}: the document nests lists and mappings more "
                    f"than {MAX_DEPTH} levels deep (expected at most {MAX_DEPTH} levels)")


def test_nesting_through_aliases_is_bounded_too():
    text = "a0: &a0 [1]\n" + "".join(f"a{i}: &a{i} [*a{i - 1}]\n" for i in range(1, 200))
    loaded = load_yaml(text, "a.yaml")
    assert any("more than 64 levels deep (through aliases)" in d.message for d in loaded.errors)


def test_a_document_of_too_many_values_stops_early():
    text = "a: [" + "1, " * (MAX_NODES * 5) + "]\n"
    start = time.perf_counter()
    (line,) = errors_of(text)
    assert time.perf_counter() - start < HANG
    assert f"the document holds more than {MAX_NODES} values" in line
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}" if i > 1 else "*a"] * 10) + "]\n"
        for i in range(1, 10))
    loaded = load_yaml(bomb, "b.yaml")
    assert any(f"expands to more than {MAX_NODES} values" in d.message for d in loaded.errors)


def _check(*files: str):
    start = time.perf_counter()
    result = runner.invoke(app, ["check", *files])
    return result, time.perf_counter() - start


def test_dev_zero_is_refused_at_once():
    result, seconds = _check("/dev/zero")
    assert result.exit_code == 2
    assert result.output == "/dev/zero: is not a regular file (a device, FIFO or socket)\n"
    assert seconds < 1.0


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_is_refused_at_once_and_never_blocks(tmp_path):
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    outcome: dict = {}

    def run():
        outcome["result"], outcome["seconds"] = _check(str(fifo))

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(10)
    if thread.is_alive():  # unblock the reader so the test run can end, then fail
        with open(fifo, "wb"):
            pass
        pytest.fail("reading a FIFO blocked")
    assert outcome["result"].exit_code == 2
    assert outcome["result"].output == f"{fifo}: is not a regular file (a device, FIFO or socket)\n"
    assert outcome["seconds"] < 1.0


def test_a_huge_file_is_refused_before_it_is_read(tmp_path):
    huge = tmp_path / "huge.yaml"
    with open(huge, "wb") as file:  # sparse: 4 GiB that would take long to read
        file.truncate(4 * 1024**3)
    result, seconds = _check(str(huge))
    assert result.exit_code == 2
    assert result.output == (f"{huge}: is {4 * 1024**3} bytes, more than the limit of "
                             f"{MAX_SCENARIO_BYTES} bytes\n")
    assert seconds < 1.0
    just = tmp_path / "just.yaml"
    just.write_bytes(BASE.encode() + b"#" * (MAX_SCENARIO_BYTES - len(BASE) - 1) + b"\n")
    assert load_scenario(just).name == "just"


def test_a_folder_and_a_missing_file_are_one_line(tmp_path):
    result, _ = _check(str(tmp_path), str(tmp_path / "nothing.yaml"))
    assert result.exit_code == 2
    assert result.output.splitlines() == [f"{tmp_path}: is a directory, not a scenario file",
                                          f"{tmp_path / 'nothing.yaml'}: no such file"]


def test_syntax_errors_read_the_same_with_or_without_libyaml():
    from rodplan.dsl import yaml_source

    text = BASE + "obstacles: [{sphere: {center: [0, 0, 0], radius: 1}\n"
    fast = errors_of(text)
    saved = yaml_source._FastLoader
    yaml_source._FastLoader = None
    try:
        pure = errors_of(text)
    finally:
        yaml_source._FastLoader = saved
    assert fast == pure
    assert fast[0].startswith("y.yaml:")


def test_a_reader_error_is_placed_by_characters(tmp_path):
    path = Path(tmp_path) / "r.yaml"
    path.write_bytes(("# é è\n" + "x" * 300_000 + "\nname: \x01\n").encode("utf-8"))
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    (diagnostic,) = caught.value.diagnostics
    assert (diagnostic.line, diagnostic.column) == (3, 7)
