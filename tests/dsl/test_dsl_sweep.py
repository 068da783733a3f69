"""Sweep files: variants as a product of product, zip and random; errors at file:line."""

from __future__ import annotations

from pathlib import Path

import pytest

from rodplan.dsl import ScenarioError
from rodplan.dsl.sweep import load_sweep, parse_key_path, variants

CASE1 = Path(__file__).resolve().parents[2] / "scenarios" / "paper_case1_ellipse.yaml"


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "sweep.yaml"
    path.write_text(text.replace("BASE", str(CASE1)))
    return path


def rendered(path: Path) -> list[str]:
    with pytest.raises(ScenarioError) as caught:
        load_sweep(path)
    return [d.render() for d in caught.value.diagnostics]


def test_key_paths():
    assert parse_key_path("obstacles[0].sphere.center[1]") == (
        "obstacles", 0, "sphere", "center", 1)
    with pytest.raises(ValueError, match="not a key path"):
        parse_key_path("bounds speed")


def test_product_zip_and_random_combine_as_a_product(tmp_path):
    path = write(tmp_path, """\
scenario: BASE
product:
  discretization.degree: [[4, 4], [6, 6]]
  obstacles[0].sphere.radius: {start: 0.02, stop: 0.04, num: 3}
zip:
  bounds.speed: [0.3, 0.35]
  bounds.angular_rate: [2.0, 2.5]
random:
  count: 2
  seed: 7
  obstacles[0].sphere.center[0]: {uniform: [0.05, 0.15]}
  solver.initial_guess: {choice: [interpolate, static]}
""")
    built = variants(load_sweep(path))
    assert len(built) == 2 * 3 * 2 * 2
    assert all(v.valid for v in built)
    first = built[0]
    assert first.name == "paper_case1_ellipse-0000"
    assert first.scenario.discretization.degree == (4, 4)
    assert first.scenario.obstacles[0].shape.radius == pytest.approx(0.02)
    assert first.scenario.bounds.speed == 0.3
    assert first.scenario.bounds.angular_rate == 2.0
    radii = sorted({v.values["obstacles[0].sphere.radius"] for v in built})
    assert radii == pytest.approx([0.02, 0.03, 0.04])
    # zip pairs its lists, never crosses them
    assert {(v.values["bounds.speed"], v.values["bounds.angular_rate"]) for v in built} == {
        (0.3, 2.0), (0.35, 2.5)}
    draws = [v.values["obstacles[0].sphere.center[0]"] for v in built[:2]]
    assert all(0.05 <= x <= 0.15 for x in draws)
    assert draws[0] != draws[1]
    again = variants(load_sweep(path))  # reproducible
    assert [v.values for v in again] == [v.values for v in built]
    assert built[0].scenario.name != built[1].scenario.name


def test_errors_of_the_sweep_file_name_the_line_and_suggest(tmp_path):
    path = write(tmp_path, """\
scenario: BASE
prodct: {}
product:
  obstacles[0].sphere.radius: {start: 0.02, stop: 0.05, numb: 3}
random:
  count: 0
  obstacles[0].sphere.center[0]: {uniform: [0.15, 0.05]}
""")
    name = str(path)
    assert rendered(path) == [
        f"{name}:2:1: prodct: unknown key (expected one of 'scenario', 'name', 'product', "
        "'zip', 'random'; did you mean 'product'?)",
        f"{name}:4:3: product.obstacles[0].sphere.radius.num: required key is missing",
        f"{name}:4:57: product.obstacles[0].sphere.radius.numb: unknown key (expected one of "
        "'start', 'stop', 'num'; did you mean 'num'?)",
        f"{name}:6:10: random.count: too small (found 0, expected a value >= 1)",
        f"{name}:7:44: random.obstacles[0].sphere.center[0].uniform: the interval is empty "
        "(found a list of 2 items, expected [low, high] with low <= high)",
    ]


def test_zip_lengths_and_key_paths_are_checked(tmp_path):
    path = write(tmp_path, """\
scenario: BASE
zip:
  bounds.speed: [0.3, 0.35]
  bounds.angular_rate: [2.0]
""")
    (line,) = rendered(path)
    assert line.startswith(f"{path}:4:")
    assert "zip lists must have equal lengths (found 1 values, expected 2, as bounds.speed)" \
        in line
    path = write(tmp_path, "scenario: BASE\nproduct:\n  bounds speed: [1]\n")
    (line,) = rendered(path)
    assert "not a key path" in line


def test_a_missing_base_scenario_is_reported_at_its_key(tmp_path):
    path = write(tmp_path, "scenario: nowhere.yaml\nproduct: {bounds.speed: [0.3]}\n")
    (line,) = rendered(path)
    assert line.startswith(f"{path}:1:11: scenario: the base scenario ")
    assert "no such file" in line


def test_the_base_is_read_as_the_scenario_loader_reads_it(tmp_path):
    # no name: the default comes from the file name, as `rodplan check` makes it
    text = "\n".join(line for line in CASE1.read_text().splitlines()
                     if not line.startswith("name:"))
    (tmp_path / "my case.yaml").write_text(text + "\n")
    path = tmp_path / "sweep.yaml"
    path.write_text("scenario: my case.yaml\nproduct: {bounds.speed: [0.3]}\n")
    (variant,) = variants(load_sweep(path))
    assert variant.valid
    assert variant.name == "my_case-0000"
    # a byte that is not UTF-8: the loader's message, not a bare exception name
    (tmp_path / "bad.yaml").write_bytes(b"name: x\n\xff\n")
    path.write_text("scenario: bad.yaml\nproduct: {bounds.speed: [0.3]}\n")
    (line,) = rendered(path)
    assert line == (f"{path}:1:11: scenario: the base scenario {tmp_path / 'bad.yaml'}: "
                    "the file is not UTF-8 text")
    # an empty base is empty, and its YAML errors are at its own lines
    (tmp_path / "empty.yaml").write_text("")
    path.write_text("scenario: empty.yaml\nproduct: {bounds.speed: [0.3]}\n")
    (line,) = rendered(path)
    assert line.startswith(f"{tmp_path / 'empty.yaml'}:1:1: the file is empty")


def test_an_invalid_variant_points_at_the_sweep_line_that_set_it(tmp_path):
    path = write(tmp_path, """\
scenario: BASE
product:
  obstacles[0].sphere.radius: [0.03, -0.01]
  bounds.sped: [0.3]
""")
    built = variants(load_sweep(path))
    assert len(built) == 2
    assert not any(v.valid for v in built)
    texts = [d.render() for d in built[1].diagnostics]
    assert f"{path}:3:3: obstacles[0].sphere.radius: in variant 1 (obstacles[0].sphere.radius"\
           "=-0.01, bounds.sped=0.3): too small (found -0.01, expected a value > 0)" in texts
    assert any(text.startswith(f"{path}:4:3: bounds.sped: in variant 1") and
               "did you mean 'speed'?" in text for text in texts)


def test_a_list_item_the_base_does_not_have_is_an_error(tmp_path):
    path = write(tmp_path, "scenario: BASE\nproduct:\n  obstacles[3].sphere.radius: [0.1]\n")
    (variant,) = variants(load_sweep(path))
    (diagnostic,) = variant.diagnostics
    assert diagnostic.render() == (
        f"{path}:3:3: product.obstacles[3].sphere.radius: in variant 0 (obstacles[3].sphere."
        "radius=0.1): obstacles has 1 items, so there is no [3] to set "
        "obstacles[3].sphere.radius")


def test_a_variant_the_checks_refuse_is_invalid(tmp_path):
    path = write(tmp_path, "scenario: BASE\nproduct:\n  time.horizon: [0.5]\n")
    (variant,) = variants(load_sweep(path))
    assert not variant.valid
    assert "the horizon is too short" in variant.diagnostics[0].message
    assert variant.diagnostics[0].line == 3


def test_the_shipped_sweeps_are_valid_in_every_variant():
    folder = CASE1.parent / "sweeps"
    shipped = sorted(folder.glob("*.yaml"))
    assert shipped
    for path in shipped:
        built = variants(load_sweep(path))
        assert built
        assert all(v.valid for v in built), [d.render() for v in built for d in v.diagnostics]
