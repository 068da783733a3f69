"""Loading: golden invalid scenarios, error rendering, positions, file-level errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from rodplan.dsl import Diagnostic, ScenarioError, load_scenario, loads_scenario
from rodplan.dsl.loader import TRANSLATIONS, allowed_keys

ROOT = Path(__file__).resolve().parents[2]
INVALID = sorted((ROOT / "scenarios" / "invalid").glob("*.yaml"))


def test_there_are_at_least_fifteen_golden_files():
    assert len(INVALID) >= 15
    for path in INVALID:
        assert path.with_suffix(".expected").is_file(), path


@pytest.mark.parametrize("path", INVALID, ids=lambda p: p.stem)
def test_golden_invalid_file_gives_exactly_its_message(path, monkeypatch, check_report):
    monkeypatch.chdir(ROOT)
    name = str(path.relative_to(ROOT))
    expected = path.with_suffix(".expected").read_text(encoding="utf-8")
    assert check_report(name) == expected
    assert any(line for line in expected.splitlines() if ": note: " not in line)


def test_rendering_has_the_documented_shape():
    d = Diagnostic(
        "error",
        "unknown key",
        ("formations", "final", "ellipse", "semiaxes"),
        "a.yaml",
        3,
        7,
        expected="one of 'semi_axes'",
        suggestion="semi_axes",
        found="1",
    )
    assert d.render() == (
        "a.yaml:3:7: formations.final.ellipse.semiaxes: unknown key "
        "(found 1, expected one of 'semi_axes'; did you mean 'semi_axes'?)"
    )
    assert Diagnostic("warning", "w", ("obstacles", 1), "a.yaml", 1, 2).render() == (
        "a.yaml:1:2: warning: obstacles[1]: w"
    )
    assert Diagnostic("error", "no such file", (), "x.yaml").render() == "x.yaml: no such file"


def test_all_errors_of_a_file_come_in_one_pass():
    text = (
        "formations:\n  initial:\n    line: {start: [0, 0, 0], end: [0, 0, x]}\n"
        "  final:\n    line: {start: [1, 0, 0], end: [1, 0]}\n"
        "bounds: {strain: [0.7, 2.25], bending: -1, speed: 0.35, angular_rat: 2.5}\n"
        "extra: 1\n"
    )
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(text, filename="t.yaml")
    rendered = str(caught.value).splitlines()
    assert rendered == [
        "t.yaml:3:42: formations.initial.line.end[2]: invalid number expression: the name 'x' "
        "is not allowed (only 'pi') (found 'x', expected numbers, pi, + - * / ( ) and an "
        "optional 'deg' suffix)",
        "t.yaml:5:35: formations.final.line.end: wrong number of items "
        "(found a list of 2 items, expected a list of 3 numbers)",
        "t.yaml:6:1: bounds.angular_rate: required key is missing",
        "t.yaml:6:40: bounds.bending: too small (found -1, expected a value > 0)",
        "t.yaml:6:57: bounds.angular_rat: unknown key (expected one of 'strain', 'bending', "
        "'speed', 'angular_rate', 'acceleration', 'pitch'; did you mean 'angular_rate'?)",
        "t.yaml:7:1: extra: unknown key (expected one of 'name', 'description', 'formation', "
        "'formations', 'obstacles', 'margin', 'bounds', 'time', 'cost', 'discretization', "
        "'solver')",
    ]
    assert all(d.is_error for d in caught.value.diagnostics)


def test_expression_errors_point_into_quoted_text():
    with pytest.raises(ScenarioError) as caught:
        loads_scenario('bounds: {speed: "0.1 ** 2"}\n', filename="q.yaml")
    speed = next(d for d in caught.value.diagnostics if d.path == ("bounds", "speed"))
    assert (speed.line, speed.column) == (1, 22)


def test_unsafe_tags_are_never_constructed(tmp_path):
    marker = tmp_path / "constructed"
    text = f'name: !!python/object/apply:os.system ["touch {marker}"]\n'
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(text, filename="u.yaml")
    assert not marker.exists()
    rendered = [d.render() for d in caught.value.diagnostics]
    assert rendered[0] == "u.yaml:1:1: formations: required key is missing"
    assert rendered[2].startswith(
        "u.yaml:1:7: name: the tag '!!python/object/apply:os.system' is not allowed"
    )
    for tag in ("!!binary aGVsbG8=", "!custom 1", "!!set {a: null}"):
        with pytest.raises(ScenarioError):
            loads_scenario(f"name: {tag}\n", filename="u.yaml")


def test_file_level_errors_are_one_line(tmp_path):
    cases = {
        str(tmp_path / "missing.yaml"): "no such file",
        str(tmp_path): "is a directory, not a scenario file",
    }
    for name, message in cases.items():
        with pytest.raises(ScenarioError) as caught:
            load_scenario(name)
        assert str(caught.value) == f"{name}: {message}"
    binary = tmp_path / "b.yaml"
    binary.write_bytes(b"name: \xff\n")
    with pytest.raises(ScenarioError) as caught:
        load_scenario(binary)
    assert str(caught.value) == f"{binary}:1:7: the file is not UTF-8 text (found the byte 0xff)"
    for text in ("", "# only a comment\n", "---\n"):
        with pytest.raises(ScenarioError) as caught:
            loads_scenario(text, filename="e.yaml")
        assert str(caught.value).startswith("e.yaml:1:1: the file is empty")
    for text, found in (("- a\n", "a list of 1 item"), ("3\n", "3"), ("hello\n", "a text")):
        with pytest.raises(ScenarioError) as caught:
            loads_scenario(text, filename="n.yaml")
        assert str(caught.value) == (
            f"n.yaml:1:1: the top level is not a mapping (found {found}, "
            "expected a mapping with at least 'formations' and 'bounds')"
        )


def test_control_characters_and_multiple_documents_are_errors():
    with pytest.raises(ScenarioError) as caught:
        loads_scenario("name: a\x07b\n", filename="c.yaml")
    assert str(caught.value).startswith("c.yaml:1:8: the file contains a character")
    with pytest.raises(ScenarioError) as caught:
        loads_scenario("a: 1\n---\nb: 2\n", filename="m.yaml")
    assert "YAML syntax error" in str(caught.value)


def test_aliases_and_merge_keys_work_and_bombs_are_refused():
    text = (
        "formations:\n  initial:\n    line: &l {start: [0, 0, 0], end: [0, 0, 0.24]}\n"
        "  final:\n    line: {<<: *l, start: [0, 0, 0.01]}\n"
        "bounds: {strain: [0.7, 2.25], bending: 1, speed: 1, angular_rate: 1}\n"
    )
    s = loads_scenario(text, filename="a.yaml")
    assert s.formations.final.line.end == (0, 0, 0.24)
    assert s.formations.final.line.start == (0, 0, 0.01)
    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    for level in "bcdefgh":
        previous = chr(ord(level) - 1)
        bomb += f"{level}: &{level} [" + ", ".join([f"*{previous}"] * 10) + "]\n"
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(bomb, filename="bomb.yaml")
    assert "expands to more than" in str(caught.value)


def test_allowed_keys_follow_the_models():
    assert allowed_keys(("obstacles", 3, "box")) == ["center", "size", "euler", "velocity",
                                                    "acceleration"]
    assert "semi_axes" in allowed_keys(("formations", "final", "ellipse"))
    assert allowed_keys(("cost", "leader_tracking", "targets", "first")) == ["position", "euler"]


def test_translations_cover_our_own_error_types():
    from rodplan.dsl.types import ERROR_TYPES

    assert set(ERROR_TYPES) <= set(TRANSLATIONS)
