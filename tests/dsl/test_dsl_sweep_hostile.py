"""Hostile sweep files (issue 14): names that would leave the output folder, sweeps too
large to build, and the files read through the loader's bounded reader."""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from rodplan.dsl import ScenarioError
from rodplan.dsl import sweep as sweep_module
from rodplan.dsl.limits import MAX_NAME_LENGTH, MAX_SWEEP_VARIANTS
from rodplan.dsl.sweep import load_sweep, safe_component, variants

HANG = 30.0
"""Seconds that tell bounded work from unbounded (reading /dev/zero, 10^12 agents):
a guard against a hang, not a measure of speed (benchmarks measure speed)."""

CASE1 = Path(__file__).resolve().parents[2] / "scenarios" / "paper_case1_ellipse.yaml"


def base_named(folder: Path, name_line: str | None, file: str = "base.yaml") -> Path:
    """Case 1 with its ``name:`` line replaced (``None``: no name at all)."""
    lines = [line for line in CASE1.read_text().splitlines() if not line.startswith("name:")]
    if name_line is not None:
        lines.insert(0, name_line)
    path = folder / file
    path.write_text("\n".join(lines) + "\n")
    return path


def refused(path: Path) -> list[str]:
    with pytest.raises(ScenarioError) as caught:
        load_sweep(path)
    return [d.render() for d in caught.value.diagnostics]


@pytest.mark.parametrize("name", [
    "../../../x", "..", "/tmp/elsewhere", "a/b", "a\\b", ".hidden", "x\ny", "x\x00y",
    "x\x1b]0;title\x07", "n\u00e9v", "a b", "x" * (MAX_NAME_LENGTH - 4)])
def test_a_base_name_that_cannot_name_a_folder_is_one_error_at_the_sweep_line(tmp_path, name):
    base_named(tmp_path, f"name: {json.dumps(name)}")
    path = tmp_path / "sweep.yaml"
    # a swept `name` changes the scenarios' names, never the folders' names
    path.write_text("scenario: base.yaml\nproduct: {name: [harmless]}\n")
    (line,) = refused(path)
    assert line.startswith(f"{path}:1:11: scenario: the base scenario's name (written at "
                           f"{tmp_path / 'base.yaml'}:1:7) cannot name the variants' folders")
    assert not any(character in line for character in "\n\x1b\x00")
    assert f"at most {MAX_NAME_LENGTH - 5} characters" in line


def test_a_base_name_that_is_not_text_is_refused(tmp_path):
    base_named(tmp_path, "name: [1, 2]")
    path = tmp_path / "sweep.yaml"
    path.write_text("scenario: base.yaml\nproduct: {bounds.speed: [0.3]}\n")
    (line,) = refused(path)
    assert "cannot name the variants' folders (found a list of 2 items" in line


def test_a_default_name_too_long_for_the_variants_is_cut_to_fit(tmp_path):
    stem = "s" * 120  # no name: the file's stem names the variants, cut to fit
    base_named(tmp_path, None, file=f"{stem}.yaml")
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {stem}.yaml\nproduct: {{bounds.speed: [0.3, 0.35]}}\n")
    built = variants(load_sweep(path))
    assert [v.name for v in built] == [f"{'s' * (MAX_NAME_LENGTH - 5)}-000{i}" for i in (0, 1)]
    assert all(v.valid for v in built)


def test_the_longest_name_allowed_makes_names_of_the_limit(tmp_path):
    name = "n" * (MAX_NAME_LENGTH - 5)
    base_named(tmp_path, f"name: {name}")
    path = tmp_path / "sweep.yaml"
    path.write_text("scenario: base.yaml\nproduct: {bounds.speed: [0.3]}\n")
    (variant,) = variants(load_sweep(path))
    assert len(variant.name) == MAX_NAME_LENGTH
    assert safe_component(variant.name)


def test_safe_components():
    assert safe_component("case_1.v-2")
    for bad in ("", ".", "..", ".x", "a/b", "a\\b", "a b", "x" * (MAX_NAME_LENGTH + 1),
                "\u00e9", "a\x00"):
        assert not safe_component(bad), bad


def test_a_sweep_of_10_to_the_20_variants_is_refused_before_one_is_made(tmp_path):
    keys = [*(f"obstacles[0].sphere.center[{i}]" for i in range(3)), "bounds.speed",
            "bounds.angular_rate"]
    product = "".join(f"  {key}: {{start: 0.1, stop: 1, num: 10000}}\n" for key in keys)
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {CASE1}\nproduct:\n{product}")
    start = time.perf_counter()
    (line,) = refused(path)
    assert time.perf_counter() - start < HANG
    assert line.startswith(f"{path}:2:1: product: the sweep has {10_000 ** 5} variants, "
                           f"more than the limit of {MAX_SWEEP_VARIANTS}")


def test_the_size_is_the_product_of_the_three_sets_at_the_largest(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(f"""\
scenario: {CASE1}
product:
  bounds.speed: {{start: 0.3, stop: 0.4, num: 100}}
zip:
  bounds.angular_rate: [{", ".join(["2.5"] * 101)}]
""")
    (line,) = refused(path)
    assert line.startswith(f"{path}:4:1: zip: the sweep has 10100 variants, more than the "
                           f"limit of {MAX_SWEEP_VARIANTS} (found product 100, zip 101, random 1")


def test_a_sweep_of_exactly_the_limit_loads(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(f"""\
scenario: {CASE1}
product:
  bounds.speed: {{start: 0.3, stop: 0.4, num: 100}}
random:
  count: 100
  bounds.angular_rate: {{uniform: [2.0, 2.5]}}
""")
    loaded = load_sweep(path)  # counted, not built
    assert loaded.sweep.count() == MAX_SWEEP_VARIANTS


@pytest.mark.parametrize(("section", "key"), [("random", "count"), ("product", "num")])
def test_one_set_larger_than_the_limit_is_refused_at_its_key(tmp_path, section, key):
    body = (f"random:\n  count: {MAX_SWEEP_VARIANTS + 1}\n  bounds.speed: {{uniform: [0.3, 0.4]}}"
            if section == "random" else
            f"product:\n  bounds.speed: {{start: 0.3, stop: 0.4, num: {MAX_SWEEP_VARIANTS + 1}}}")
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {CASE1}\n{body}\n")
    (line,) = refused(path)
    assert f".{key}: too large" in line
    assert f"expected a value <= {MAX_SWEEP_VARIANTS}" in line


def test_both_files_are_read_by_the_loader_s_reader(tmp_path, monkeypatch):
    """The sweep file and its base go through dsl.loader.read_text (bounded, regular
    files only), so the sweep has no reader of its own to get wrong."""
    read = []
    original = sweep_module.read_text

    def recording(path):
        read.append(Path(path))
        return original(path)

    monkeypatch.setattr(sweep_module, "read_text", recording)
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {CASE1}\nproduct: {{bounds.speed: [0.3]}}\n")
    load_sweep(path)
    assert read == [path, CASE1]


def test_a_sweep_file_over_the_size_limit_is_refused_unread(tmp_path):
    from rodplan.dsl.untrusted import MAX_SCENARIO_BYTES

    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {CASE1}\n# {'x' * MAX_SCENARIO_BYTES}\n")
    (line,) = refused(path)
    assert line.startswith(f"{path}: is ")
    assert f"more than the limit of {MAX_SCENARIO_BYTES} bytes" in line


@pytest.mark.skipif(not hasattr(__import__("os"), "mkfifo"), reason="no FIFOs")
@pytest.mark.parametrize("which", ["sweep", "base"])
def test_a_fifo_is_refused_at_once_not_waited_on(tmp_path, which):
    import os
    import subprocess
    import sys

    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    path = fifo
    if which == "base":
        path = tmp_path / "sweep.yaml"
        path.write_text("scenario: fifo.yaml\nproduct: {bounds.speed: [0.3]}\n")
    code = ("import sys\nfrom dsl import ScenarioError\nfrom dsl.sweep import load_sweep\n"
            "try:\n    load_sweep(sys.argv[1])\nexcept ScenarioError as error:\n"
            "    print(error)\n")
    done = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True,
                          text=True, timeout=20)  # a blocked reader fails here, not hangs
    assert done.returncode == 0, done.stderr
    assert "is not a regular file" in done.stdout


def test_a_base_that_is_not_a_yaml_file_is_not_read(tmp_path):
    secret = tmp_path / "id_rsa"
    secret.write_text("BEGIN PRIVATE KEY abcdef\n")
    path = tmp_path / "sweep.yaml"
    path.write_text(f"scenario: {secret}\nproduct: {{bounds.speed: [0.3]}}\n")
    (message,) = refused(path)
    assert "the base scenario must be a YAML file" in message
    assert "PRIVATE" not in message


def test_a_base_whose_text_is_not_a_scenario_is_not_echoed(tmp_path):
    (tmp_path / "notes.yaml").write_text("BEGIN PRIVATE KEY abcdef\n")
    path = tmp_path / "sweep.yaml"
    path.write_text("scenario: notes.yaml\nproduct: {bounds.speed: [0.3]}\n")
    (message,) = refused(path)
    assert "the top level is not a mapping (found a text" in message
    assert "PRIVATE" not in message
