"""Hostile text in messages: nothing read from a file reaches the terminal unescaped.

A key holding a terminal escape sequence (``"\\e]0;title\\a"``, which YAML's
double-quoted strings allow) was printed raw in "unknown key", setting the
terminal's title.  Every diagnostic is rendered in one place
(:meth:`dsl.Diagnostic.render`), which escapes control, formatting and
separator characters in every part.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from rodplan.cli import app
from rodplan.dsl import Diagnostic, ScenarioError, check, loads_scenario, safe_text

runner = CliRunner()
BASE = (Path(__file__).parent / "base_scenario.yaml").read_text(encoding="utf-8")
"""The smallest valid scenario, which each hostile input is added to."""
UNSAFE = ("\x1b", "\x07", "\x9b", "\u202e", "\u2028", "\r", "\x00")
HOSTILE = {
    "a key with an escape sequence": '"\\e]0;pwned\\a": 1\n',
    "a nested key": 'time: {"\\e[2J\\e[H": 1}\n',
    "an option key": 'solver: {options: {"\\e[31mred": 1}}\n',
    "an option value": 'solver: {options: {mu_strategy: "\\e[31mred"}}\n',
    "a bidi override in a key": '"abc\\u202edef": 1\n',
    "a line separator in a key": '"a\\u2028b": 1\n',
    "a C1 control": '"\\x9b31m": 1\n',
    "a carriage return": '"a\\rb": 1\n',
    "a control character in a name": 'name: "x\\e[2Jy"\n',
    "a control character in a number": 'margin: "1\\e"\n',
    "an obstacle name with a newline": 'obstacles: [{name: "a\\nb\\e[1m", sphere: '
                                       '{center: [0, 0, 0.1], radius: 0.05}}]\n',
}


@pytest.mark.parametrize("name", list(HOSTILE))
@pytest.mark.parametrize("command", ["check", "solve"])
def test_nothing_unsafe_reaches_the_terminal(tmp_path, name, command):
    path = tmp_path / "t.yaml"
    path.write_text(BASE + HOSTILE[name], encoding="utf-8")
    args = [command, str(path)] + (["--out", str(tmp_path / "out"), "--no-record"]
                                   if command == "solve" else [])
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    for character in UNSAFE:
        assert character not in result.output, (name, character, result.output)
    lines = [line for line in result.output.splitlines() if line.startswith(str(path))]
    assert lines, result.output
    assert any("\\x1b" in line or "\\u202e" in line or "\\u2028" in line or "\\x9b" in line
               or "\\r" in line for line in lines), result.output


def test_the_escape_is_shown_as_python_writes_it():
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(BASE + '"\\e]0;pwned\\a": 1\n', filename="t.yaml")
    (line,) = [d.render() for d in caught.value.diagnostics]
    assert line.startswith("t.yaml:5:1: \\x1b]0;pwned\\x07: unknown key (expected one of")


def test_an_obstacle_name_in_a_check_message_stays_on_one_line():
    scenario = loads_scenario(BASE + 'obstacles: [{name: "a\\nb", sphere: {center: [0, 0, 0.1], '
                              'radius: 0.05}}]\n', filename="t.yaml")
    (error,) = [d.render() for d in check(scenario) if d.is_error]
    assert "sphere 'a\\nb' (margin 0 m)" in error
    assert "\n" not in error


def test_every_part_of_a_diagnostic_is_escaped():
    diagnostic = Diagnostic("error", "m\x1b", ("a\x1b", 0, "\u202e"), "f\x1b.yaml", 1, 2,
                            found="\x07", expected="\x9b", suggestion="s\x1b")
    rendered = diagnostic.render()
    assert rendered == ("f\\x1b.yaml:1:2: a\\x1b[0].\\u202e: m\\x1b (found \\x07, expected "
                        "\\x9b; did you mean 's\\x1b'?)")
    assert safe_text("plain é ü 中 text, 'quotes' \\ and tabs\t") == \
        "plain é ü 中 text, 'quotes' \\ and tabs\\t"
