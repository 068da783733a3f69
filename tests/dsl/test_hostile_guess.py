"""Hostile ``solver.initial_guess`` files: where they may be, and what they must hold.

Before issue 14 a corrupt, empty, wrongly shaped or NaN warm-start file was a
JSONDecodeError, KeyError or IndexError traceback in ``check`` and ``solve``
(``check`` only asked whether the file existed), and a scenario could make
rodplan read any file.  Now the file is read as untrusted, must be a solution
document, and must lie inside the scenario's folder; every fault is exit 2 at
``solver.initial_guess`` in both commands.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from rodplan.cli import app
from rodplan.compiler.compile import compile_scenario, resolve, warm_start
from rodplan.dsl import ScenarioError, check, load_scenario, loads_scenario
from rodplan.dsl.initial_guess import FIELDS, GuessError, locate, read_guess

runner = CliRunner()
BASE = ((Path(__file__).parent / "base_scenario.yaml").read_text(encoding="utf-8")
        + "discretization: {degree: [3, 3]}\n")


def document(shape=(4, 4), horizon=2.0, **changes) -> dict:
    field = np.zeros((*shape, 3))
    field[..., 0] = np.linspace(0, 1, shape[1])[None, :]
    field[..., 2] = np.linspace(0, 0.24, shape[0])[:, None]
    out = {"format": "rodplan.solution/1", "fields": dict.fromkeys(FIELDS, field.tolist()),
           "horizon": horizon}
    out["fields"] = {name: np.asarray(value).tolist() for name, value in out["fields"].items()}
    for key, value in changes.items():
        if key in FIELDS:
            out["fields"][key] = value
        else:
            out[key] = value
    return out


def scenario_beside(folder: Path, guess: str, name: str = "s.yaml") -> Path:
    path = folder / name
    path.write_text(BASE + f"solver: {{initial_guess: {json.dumps(guess)}}}\n")
    return path


def both_refuse(path: Path, out: Path, *needles: str) -> None:
    """``rodplan check`` and ``rodplan solve`` both exit 2 at solver.initial_guess."""
    for args in (["check", str(path)], ["solve", str(path), "--out", str(out), "--no-record"]):
        result = runner.invoke(app, args)
        assert result.exit_code == 2, (args[0], result.output)
        assert "Traceback" not in result.output
        assert f"{path}:6:25: solver.initial_guess: " in result.output, result.output
        for needle in needles:
            assert needle in result.output, (needle, result.output)
    assert not out.exists()


BAD_CONTENTS = {
    "empty": (b"", "not JSON: Expecting value"),
    "truncated": (b'{"fields": {"r": [[', "not JSON"),
    "not utf-8": (b'{"horizon": "\xff"}', "1:14: not UTF-8 text (byte 0xff)"),
    "NaN": (b'{"fields": {}, "horizon": NaN}', "non-finite number NaN"),
    "1e999": (b'{"fields": {}, "horizon": 1e999}', "number 1e999 overflows to infinity"),
    "deep": (b"[" * 100_000, "nested 100000 levels deep, more than the limit of 64"),
    "a list": (b"[1, 2, 3]", "the solution file is not a JSON object"),
    "no fields": (json.dumps({"horizon": 1}).encode(), "has no 'fields' object"),
    "a missing field": (json.dumps(document(w=None) | {"fields": {
        k: v for k, v in document()["fields"].items() if k != "w"}}).encode(),
        "has no field 'w'"),
    "a wrong shape": (json.dumps(document(h=np.zeros((4, 4, 2)).tolist())).encode(),
                      "field 'h' is not of the right shape (found an array of shape 4 x 4 x 2"),
    "a ragged field": (json.dumps(document(r=[[[0, 0, 0]] * 4] * 3 + [[[0, 0, 0]] * 2]))
                       .encode(), "field 'r' is not of the right shape (found a ragged array"),
    "degrees that differ": (json.dumps(document(v=np.zeros((5, 4, 3)).tolist())).encode(),
                            "field 'v' has another shape than 'r'"),
    "a null": (json.dumps(document(theta=[[[0, None, 0]] * 4] * 4)).encode(),
               "holds something that is not a finite number (found null"),
    "a string": (json.dumps(document(l=[[[0, "1", 0]] * 4] * 4)).encode(),
                 "holds something that is not a finite number (found '1'"),
    "a boolean": (json.dumps(document(l=[[[0, True, 0]] * 4] * 4)).encode(),
                  "holds something that is not a finite number (found True"),
    "degree 0": (json.dumps(document(shape=(1, 4))).encode(), "is not of the right shape"),
    "degree 30": (json.dumps(document(shape=(31, 4))).encode(), "is not of the right shape"),
    "no horizon": (json.dumps(document(horizon=None)).encode(), "horizon is not usable"),
    "a negative horizon": (json.dumps(document(horizon=-1)).encode(),
                           "horizon is not usable (found -1"),
    "a huge horizon": (json.dumps(document(horizon=1e300)).encode(), "horizon is not usable"),
}


@pytest.mark.parametrize("name", list(BAD_CONTENTS))
def test_a_bad_warm_start_file_is_an_error_in_check_and_solve(tmp_path, name):
    content, needle = BAD_CONTENTS[name]
    (tmp_path / "guess.json").write_bytes(content)
    both_refuse(scenario_beside(tmp_path, "guess.json"), tmp_path / "out", needle)


def test_a_missing_file_a_folder_and_a_fifo_are_errors_in_check_and_solve(tmp_path):
    both_refuse(scenario_beside(tmp_path, "nothing.json"), tmp_path / "out", "no such file")
    (tmp_path / "folder.json").mkdir()
    both_refuse(scenario_beside(tmp_path, "folder.json"), tmp_path / "out",
                "is a folder, not a file")
    if hasattr(os, "mkfifo"):
        os.mkfifo(tmp_path / "pipe.json")
        both_refuse(scenario_beside(tmp_path, "pipe.json"), tmp_path / "out",
                    "is not a regular file")


@pytest.mark.parametrize("guess", ["../outside.json", "/etc/passwd", "sub/../../outside.json"])
def test_a_path_out_of_the_scenarios_folder_is_refused(tmp_path, guess):
    folder = tmp_path / "study"
    folder.mkdir()
    (tmp_path / "outside.json").write_text(json.dumps(document()))
    path = scenario_beside(folder, guess)
    both_refuse(path, tmp_path / "out",
                "the solution file must be inside the scenario's folder",
                f"found {guess!r}", f"expected a path inside {str(folder)!r}")


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="no symbolic links here")
def test_a_symbolic_link_out_of_the_folder_is_refused_one_inside_is_followed(tmp_path):
    folder = tmp_path / "study"
    (folder / "runs").mkdir(parents=True)
    (tmp_path / "secret.json").write_text(json.dumps(document()))
    (folder / "link.json").symlink_to(tmp_path / "secret.json")
    both_refuse(scenario_beside(folder, "link.json"), tmp_path / "out",
                f"'link.json', a symbolic link to {str(tmp_path / 'secret.json')!r}")
    (folder / "runs" / "solution.json").write_text(json.dumps(document()))
    (folder / "inside.json").symlink_to(folder / "runs" / "solution.json")
    scenario = load_scenario(scenario_beside(folder, "inside.json"))
    assert [d for d in check(scenario) if d.is_error] == []
    nlp = compile_scenario(scenario)
    assert nlp.layout.unpack(nlp.x0)["horizon"][0] == 2.0
    (folder / "loop.json").symlink_to(folder / "loop.json")
    both_refuse(scenario_beside(folder, "loop.json"), tmp_path / "out")


def test_a_good_file_beside_the_scenario_is_read_and_resampled(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "solution.json").write_text(json.dumps(document(shape=(3, 5))))
    path = scenario_beside(tmp_path, "runs/solution.json")
    result = runner.invoke(app, ["check", str(path)])
    assert result.exit_code == 0, result.output
    fields = warm_start(tmp_path / "runs" / "solution.json", (3, 3))
    assert fields["r"].shape == (4, 4, 3)
    assert fields["horizon"][0] == 2.0


def test_a_scenario_without_a_source_is_not_confined_but_still_checked(tmp_path):
    good, bad = tmp_path / "far" / "good.json", tmp_path / "far" / "bad.json"
    good.parent.mkdir()
    good.write_text(json.dumps(document()))
    bad.write_text("{")
    scenario = loads_scenario(BASE, filename="s.yaml")
    built = type(scenario).model_validate(scenario.model_dump(mode="json"))  # no source
    assert built.source is None
    warm = built.model_copy(update={"solver": built.solver.model_copy(
        update={"initial_guess": str(good)})})
    assert [d for d in check(warm) if d.is_error] == []
    assert compile_scenario(warm).variables > 0
    broken = built.model_copy(update={"solver": built.solver.model_copy(
        update={"initial_guess": str(bad)})})
    (error,) = [d.render() for d in check(broken) if d.is_error]
    assert error.startswith("<scenario>: solver.initial_guess: the solution file cannot be used")
    with pytest.raises(ScenarioError, match=r"solver\.initial_guess: the solution file cannot"):
        compile_scenario(broken)


def test_text_without_a_file_is_confined_to_the_current_folder(tmp_path, monkeypatch):
    (tmp_path / "here.json").write_text(json.dumps(document()))
    monkeypatch.chdir(tmp_path)
    scenario = loads_scenario(BASE + "solver: {initial_guess: here.json}\n")
    assert [d for d in check(scenario) if d.is_error] == []
    outside = loads_scenario(BASE + f"solver: {{initial_guess: {tmp_path.parent}/x.json}}\n")
    (error,) = [d.render() for d in check(outside) if d.is_error]
    assert "must be inside the scenario's folder" in error


def test_the_compiler_refuses_a_file_that_went_bad_after_the_check(tmp_path):
    guess = tmp_path / "guess.json"
    guess.write_text(json.dumps(document()))
    scenario = load_scenario(scenario_beside(tmp_path, "guess.json"))
    assert [d for d in check(scenario) if d.is_error] == []
    guess.write_text('{"fields": ')
    with pytest.raises(ScenarioError) as caught:
        compile_scenario(scenario)
    assert str(caught.value).startswith(
        f"{guess}: solver.initial_guess: the solution file cannot be used: 1:12: not JSON")
    with pytest.raises(ScenarioError, match="must be inside the scenario's folder"):
        resolve("../x.json", tmp_path)


def test_the_readers_raise_only_guess_errors(tmp_path):
    for content, _ in BAD_CONTENTS.values():
        path = tmp_path / "g.json"
        path.write_bytes(content)
        with pytest.raises(GuessError):
            read_guess(path)
    with pytest.raises(GuessError):
        locate("../g.json", tmp_path / "sub")
