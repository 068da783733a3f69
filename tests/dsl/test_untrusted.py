"""Reading untrusted files (dsl.untrusted): bounded, regular files only, shallow finite JSON."""

from __future__ import annotations

import json
import os
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rodplan.dsl.untrusted import (
    MAX_JSON_DEPTH,
    UntrustedFileError,
    decode_utf8,
    json_depth,
    loads_json,
    read_bytes,
    read_json,
)


def test_a_regular_file_within_the_limit_is_read(tmp_path):
    path = tmp_path / "a.json"
    path.write_bytes(b'{"a": [1, 2.5]}')
    assert read_bytes(path, 100) == b'{"a": [1, 2.5]}'
    assert read_json(path) == {"a": [1, 2.5]}


def test_a_file_over_the_limit_is_refused_before_it_is_read(tmp_path):
    path = tmp_path / "big"
    path.write_bytes(b"x" * 101)
    with pytest.raises(UntrustedFileError, match="101 bytes, more than the limit of 100"):
        read_bytes(path, 100)


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX devices and FIFOs")
@pytest.mark.parametrize("kind", ["device", "fifo"])
def test_devices_and_fifos_are_refused_at_once(tmp_path, kind):
    path = "/dev/zero" if kind == "device" else tmp_path / "fifo"
    if kind == "fifo":
        os.mkfifo(path)
    with pytest.raises(UntrustedFileError, match="not a regular file"):
        read_bytes(path, 100)


@pytest.mark.parametrize(("make", "message"), [
    (lambda p: None, "no such file"),
    (lambda p: p.mkdir(), "is a folder"),
])
def test_missing_files_and_folders(tmp_path, make, message):
    path = tmp_path / "x"
    make(path)
    with pytest.raises(UntrustedFileError, match=message):
        read_bytes(path, 100)


def test_the_first_byte_that_is_not_utf8_is_located():
    with pytest.raises(UntrustedFileError, match=r"^2:3: not UTF-8 text \(byte 0xff\)"):
        decode_utf8(b"{\n  \xff}")


@pytest.mark.parametrize(("text", "message"), [
    ("[" * 10_000 + "]" * 10_000, "nested 10000 levels deep"),
    ("[NaN]", "non-finite number NaN"),
    ("[-Infinity]", "non-finite number -Infinity"),
    ("[1e999]", "overflows to infinity"),
    ("[" + "9" * 5000 + "]", "an integer of 5000 digits"),
    ('{"a": }', "1:7: not JSON"),
])
def test_hostile_json_is_one_error(text, message):
    with pytest.raises(UntrustedFileError, match=message):
        loads_json(text)


def test_the_depth_limit_is_inclusive():
    deepest = "[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH
    assert loads_json(deepest) is not None
    with pytest.raises(UntrustedFileError):
        loads_json("[" + deepest + "]")


@given(st.recursive(st.none() | st.booleans() | st.integers() | st.text(),
                    lambda inner: st.lists(inner, max_size=3)
                    | st.dictionaries(st.text(), inner, max_size=3), max_leaves=30))
def test_depth_counts_brackets_outside_strings(document):
    def depth(value) -> int:
        if isinstance(value, list):
            return 1 + max((depth(item) for item in value), default=0)
        if isinstance(value, dict):
            return 1 + max((depth(item) for item in value.values()), default=0)
        return 0

    assert json_depth(json.dumps(document)) == depth(document)
