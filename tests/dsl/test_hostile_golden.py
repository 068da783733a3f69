"""Golden hostile scenarios: ``tests/dsl/hostile/*.yaml`` give exactly their ``.expected``.

Like the golden invalid files of ``scenarios/invalid/`` (``test_dsl_loader.py``):
each file is checked as ``rodplan check`` does (from the repository's root, the
file named by its relative path), and the output must be its ``.expected``
text, line for line.  Each file holds one family of hostile inputs of issue
14; the ``.json`` files beside them are the warm-start files they name.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from rodplan.cli import app

ROOT = Path(__file__).resolve().parents[2]
HOSTILE = sorted((ROOT / "tests" / "dsl" / "hostile").glob("*.yaml"))


def test_every_golden_file_has_its_expected_text():
    assert len(HOSTILE) >= 10
    for path in HOSTILE:
        assert path.with_suffix(".expected").is_file(), path


@pytest.mark.parametrize("path", HOSTILE, ids=lambda p: p.stem)
def test_golden_hostile_file_gives_exactly_its_message(path, monkeypatch, check_report):
    monkeypatch.chdir(ROOT)
    name = str(path.relative_to(ROOT))
    expected = path.with_suffix(".expected").read_text(encoding="utf-8")
    assert check_report(name) == expected
    errors = [line for line in expected.splitlines() if line.startswith(f"{name}:")
              and ": warning: " not in line and ": note: " not in line]
    assert errors
    for line in expected.splitlines():
        assert line.isprintable(), line  # nothing read from the file reaches the terminal raw


@pytest.mark.parametrize("path", HOSTILE, ids=lambda p: p.stem)
def test_golden_hostile_file_is_refused_by_check_and_solve(path, monkeypatch, tmp_path):
    monkeypatch.chdir(ROOT)
    name = str(path.relative_to(ROOT))
    checked = CliRunner().invoke(app, ["check", name])
    solved = CliRunner().invoke(app, ["solve", name, "--out", str(tmp_path / "out"),
                                      "--no-record", "--quiet"])
    assert (checked.exit_code, solved.exit_code) == (2, 2), solved.output
    assert "Traceback" not in checked.output + solved.output
    assert not (tmp_path / "out").exists()
