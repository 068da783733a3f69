"""The one boundary from errors to exit statuses (``rodplan.errors``)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from rodplan.dsl import Diagnostic, ScenarioError
from rodplan.errors import BAD_INPUT, NOT_SOLVED, CommandFailed, exit_status, exits
from rodplan.outputs import OutputError
from rodplan.solvers.solution_file import SolutionFileError

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(("error", "code"), [
    (CommandFailed("x", code=NOT_SOLVED), NOT_SOLVED),
    (CommandFailed("x"), BAD_INPUT),
    (ScenarioError([Diagnostic("error", "bad", ("bounds",), "f.yaml", 1, 1)]), BAD_INPUT),
    (SolutionFileError("f.json: status: missing key"), BAD_INPUT),
    (OutputError("out: another rodplan run is writing this folder"), BAD_INPUT),
    (ValueError("a bug of ours"), None),
    (KeyError("a bug of ours"), None),
])
def test_each_users_error_has_its_status_and_a_bug_has_none(error, code):
    assert exit_status(error) == code


def app_of(body):
    app = typer.Typer()
    app.command()(exits(body))
    return app


def test_a_users_error_is_its_lines_on_stderr_and_its_status():
    def command() -> None:
        raise CommandFailed("first line", "second line", code=NOT_SOLVED)

    result = CliRunner().invoke(app_of(command), [])
    assert result.exit_code == NOT_SOLVED
    assert result.output == "first line\nsecond line\n"
    assert result.exception is None or isinstance(result.exception, SystemExit)


def test_a_bug_keeps_its_traceback():
    def command() -> None:
        raise ZeroDivisionError("a bug of ours")

    result = CliRunner().invoke(app_of(command), [])
    assert isinstance(result.exception, ZeroDivisionError)


def test_the_commands_state_no_exit_status_of_their_own():
    """Statuses are named in rodplan.errors (and rodplan.interrupts), not written as numbers."""
    literal = re.compile(r"Exit\(code=\d")
    found = [f"{path.relative_to(ROOT)}:{number}" for path in sorted((ROOT / "app").rglob("*.py"))
             for number, line in enumerate(path.read_text().splitlines(), 1)
             if literal.search(line)]
    assert found == []
