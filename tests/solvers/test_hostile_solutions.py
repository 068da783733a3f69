"""Hostile solution files: every refusal a one-line SolutionFileError naming the key, at once.

A solution file may come from anyone.  Reading it must neither hang (a FIFO),
exhaust memory (``/dev/zero``, a huge file), die of recursion (deep nesting)
or of a decoding error, nor accept values that make NaN rows or negative
times later (``null``, ``NaN``, ``1e999``, a negated horizon).
"""

from __future__ import annotations

import copy
import json
import math
import os
import signal
import time
from contextlib import contextmanager
from pathlib import Path

import pytest

from rodplan.dsl.limits import MAX_DEGREE, MAX_HORIZON
from rodplan.dsl.untrusted import MAX_JSON_DEPTH, MAX_SOLUTION_BYTES
from rodplan.solvers.solution_file import (
    FORMAT,
    SolutionFileError,
    load_document,
    read_solution,
    solution_document,
    solution_from,
    write_solution,
)

HANG = 30.0
"""Seconds that tell bounded work from unbounded (reading /dev/zero, 10^12 agents):
a guard against a hang, not a measure of speed (benchmarks measure speed)."""


@pytest.fixture(scope="module")
def good(tmp_path_factory, case1_solved):
    """A real solved document (Case 1 at (4, 4)) and its path."""
    solution, scenario = case1_solved
    document = solution_document(solution, scenario, None)
    path = write_solution(tmp_path_factory.mktemp("good") / "solution.json", document)
    return json.loads(path.read_text()), path


@contextmanager
def deadline(seconds: int = 5):
    """Fail (instead of hanging the suite) when the block takes longer than ``seconds``."""
    def expired(number, frame):
        raise TimeoutError(f"took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def refused(path: Path, match: str) -> str:
    """Read ``path``; assert a one-line SolutionFileError naming the file and ``match``."""
    with deadline(), pytest.raises(SolutionFileError) as caught:
        read_solution(path)
    message = str(caught.value)
    assert message.startswith(str(path)), message
    assert "\n" not in message
    assert match in message, message
    return message


def written(tmp_path: Path, document, name: str = "hostile.json") -> Path:
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else json.dumps(document))
    return path


# --------------------------------------------------------------------------- the file itself


def test_dev_zero_is_refused_at_once():
    start = time.perf_counter()
    refused(Path("/dev/zero"), "not a regular file")
    assert time.perf_counter() - start < HANG


def test_a_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "solution.json"
    os.mkfifo(fifo)
    start = time.perf_counter()
    refused(fifo, "not a regular file")
    assert time.perf_counter() - start < HANG


def test_a_folder_and_a_missing_file_are_refused(tmp_path):
    refused(tmp_path, "is a folder")
    refused(tmp_path / "none.json", "no such file")


def test_a_file_beyond_the_size_limit_is_refused_before_it_is_read(tmp_path):
    big = tmp_path / "big.json"
    with big.open("wb") as handle:  # sparse: nothing of it is ever read
        handle.truncate(MAX_SOLUTION_BYTES + 1)
    start = time.perf_counter()
    refused(big, "more than the limit")
    assert time.perf_counter() - start < HANG


def test_non_utf8_bytes_are_located(tmp_path):
    path = tmp_path / "latin1.json"
    path.write_bytes(b'{"format": "rodplan.solution/1",\n "name": "caf\xe9"}')
    message = refused(path, "not UTF-8")
    assert f"{path}:2:" in message


@pytest.mark.parametrize("text", ["[" * 10_000, '{"format": ' + "[" * 100_000 + "]" * 100_000 + "}",
                                  '{"a": ' * 5_000 + "1" + "}" * 5_000])
def test_deep_nesting_is_an_error_not_a_recursion_error(tmp_path, text):
    refused(written(tmp_path, text), "deep")


def test_the_nesting_limit_is_above_what_solutions_use(good):
    _, path = good
    assert load_document(path)["format"] == FORMAT  # 5 levels deep
    assert MAX_JSON_DEPTH >= 5


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999", "-1e999"])
def test_non_finite_numbers_are_refused_in_any_key(good, tmp_path, literal):
    document, _ = good
    text = json.dumps(document).replace('"horizon": ', f'"horizon": {literal}, "was": ', 1)
    refused(written(tmp_path, text), literal if "e" not in literal else "overflows")


def test_an_integer_beyond_the_digit_limit_is_an_error(tmp_path):
    refused(written(tmp_path, '{"format": ' + "9" * 5_000 + "}"),
            "an integer of 5000 digits, more than the limit of 40")


@pytest.mark.parametrize("text", ["[]", '"rodplan.solution/1"', "null", "{}",
                                  '{"format": "rodplan.solution/2"}'])
def test_other_documents_are_not_solutions(tmp_path, text):
    refused(written(tmp_path, text), "format: not a rodplan solution file")


# --------------------------------------------------------------------------- the values


def edited(document, edit):
    changed = copy.deepcopy(document)
    edit(changed)
    return changed


def set_in(*keys_and_value):
    *keys, value = keys_and_value

    def edit(document):
        target = document
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value
    return edit


def delete(*keys):
    def edit(document):
        target = document
        for key in keys[:-1]:
            target = target[key]
        del target[keys[-1]]
    return edit


HOSTILE_VALUES = [
    # control points
    (set_in("fields", "r", 1, 2, 0, None), "fields.r[1][2][0]: null"),
    (set_in("fields", "theta", 0, 0, 1, "0.5"), "fields.theta[0][0][1]: '0.5'"),
    (set_in("fields", "v", 0, 0, 2, True), "fields.v[0][0][2]: true"),
    (set_in("fields", "w", 2, 1, 0, 10**400), "an integer of 401 digits, more than the limit"),
    (set_in("fields", "r", 0, 0, [0.0, 0.0]), "fields.r[0][0]: 2 numbers"),
    (set_in("fields", "r", 0, 0, [[0.0], [0.0], [0.0]]), "fields.r[0][0][0]: a list"),
    (set_in("fields", "h", 3, [[0.0, 0.0, 0.0]]), "fields.h[3]: shape: 1 points"),
    (set_in("fields", "l", [[[0.0] * 3] * 5] * 4), "fields.l: shape: 4 rows"),
    (set_in("fields", "l", None), "fields.l: shape: null"),
    (delete("fields", "w"), "fields.w: missing key"),
    (set_in("fields", [1, 2]), "fields: a list of 2, expected an object"),
    # degree
    (set_in("degree", [10**12, 4]), "degree: [1000000000000, 4]"),
    (set_in("degree", [MAX_DEGREE + 1, 4]), f"two integers in [1, {MAX_DEGREE}]"),
    (set_in("degree", [0, 4]), "degree: [0, 4]"),
    (set_in("degree", [4.0, 4]), "degree: [4.0, 4]"),
    (set_in("degree", [True, 4]), "degree: [true, 4]"),
    (set_in("degree", [4]), "degree: [4]"),
    (set_in("degree", "4,4"), "degree: '4,4'"),
    # horizon and length
    (lambda d: d.__setitem__("horizon", -d["horizon"]), "horizon: -"),
    (set_in("horizon", 0), "horizon: 0, expected a number in (0, 1e+06] s"),
    (set_in("horizon", MAX_HORIZON * 10), "horizon: 10000000.0, expected"),
    (set_in("horizon", 10**400), "an integer of 401 digits, more than the limit"),
    (set_in("horizon", None), "horizon: null in a solved plan (the horizon is nan)"),
    (set_in("horizon", "1.6"), "horizon: '1.6', expected"),
    (set_in("horizon", True), "horizon: true, expected"),
    (delete("horizon"), "horizon: missing key"),
    (set_in("length", -0.24), "length: -0.24, expected a number > 0 m"),
    (set_in("length", None), "length: null in a solved plan"),
    # status and solver
    (set_in("status", "SOLVED"), "status: 'SOLVED' (expected one of solved,"),
    (set_in("status", 1), "status: 1 (expected"),
    (delete("status"), "status: missing key"),
    (set_in("solver", "ipopt"), "solver: 'ipopt', expected an object"),
    (set_in("solver", "iterations", -1), "solver.iterations: -1, expected an integer >= 0"),
    (set_in("solver", "iterations", 1.5), "solver.iterations: 1.5"),
    (set_in("solver", "return_status", ["x"]), "solver.return_status: a list of 1, expected"),
    (set_in("solver", "objective", "0.1"), "solver.objective: '0.1', expected a number or null"),
    (delete("solver", "name"), "solver.name: missing key"),
    (set_in("diagnosis", "everything is fine"), "diagnosis: 'everything is fine', expected"),
    (set_in("diagnosis", [{"key": 1, "constraint": "x"}]),
     "diagnosis[0].key: expected a text of 1 to 2000 characters"),
    (set_in("diagnosis", [{"key": "bounds.speed", "constraint": "x", "violation": "big"}]),
     "diagnosis[0].violation: expected a finite number or null"),
    (set_in("diagnosis", [{"key": "bounds.speed", "constraint": "x", "tight": "yes"}]),
     "diagnosis[0].tight: expected true or false"),
    (set_in("refinement", {"patches": 3}), "refinement: refinement must hold lists"),
]


@pytest.mark.parametrize(("edit", "message"), HOSTILE_VALUES,
                         ids=[message.split(":")[0] + f"-{i}"
                              for i, (_, message) in enumerate(HOSTILE_VALUES)])
def test_every_value_taken_is_validated_and_its_key_named(good, tmp_path, edit, message):
    document, _ = good
    path = written(tmp_path, edited(document, edit))
    refused(path, message)


def test_a_control_character_in_a_value_is_escaped(good, tmp_path):
    document, _ = good
    path = written(tmp_path, edited(document, set_in("status", "\x1b]0;owned\x07")))
    message = refused(path, "status: ")
    assert "\x1b" not in message
    assert "\\x1b" in message


def test_a_control_character_in_a_scenario_key_is_escaped(good, tmp_path):
    from rodplan.trusted import read_plan

    document, _ = good
    document = {**document, "scenario": {**document["scenario"], "\x1b]0;owned\x07": 1}}
    path = written(tmp_path, json.dumps(document))
    with pytest.raises(SolutionFileError) as caught:
        read_plan(path)
    assert "\x1b" not in str(caught.value)
    assert "\\x1b" in str(caught.value)


def test_a_plan_that_is_not_solved_may_hold_nulls_as_written(good, tmp_path):
    """The writer turns a non-finite horizon into ``null`` and the status into ``failed``:
    such a file is valid (its horizon reads as NaN), but a number, if given, is checked."""
    document, _ = good
    failed = edited(document, lambda d: d.update(status="failed", horizon=None, length=None))
    solution = solution_from(failed, "failed.json")
    assert math.isnan(solution.horizon)
    assert math.isnan(solution.length)
    negative = edited(failed, set_in("horizon", -1.0))
    with pytest.raises(SolutionFileError, match=r"horizon: -1\.0, expected"):
        solution_from(negative, "failed.json")


def test_valid_values_are_read_exactly(good):
    document, path = good
    solution, _ = read_solution(path)
    assert solution.horizon == document["horizon"]
    assert solution.degree == tuple(document["degree"])
    assert solution.fields["r"].tolist() == document["fields"]["r"]
    # an integer control point is a number like any other
    as_integers = edited(document, set_in("fields", "r", 0, 0, [0, 0, 0]))
    assert solution_from(as_integers, "x").fields["r"][0, 0].tolist() == [0.0, 0.0, 0.0]
