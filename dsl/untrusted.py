"""Reading files that may come from anyone: bounded, regular files only, shallow JSON.

A scenario, sweep or solution file travels between people, so every reader
checks before it works: the path names a regular file (not ``/dev/zero``, a
FIFO that would block, or a folder), its size is within the limit *before* a
byte is read, its text is UTF-8 (the first bad byte is located), and a JSON
document nests at most :data:`MAX_JSON_DEPTH` levels (Python's parser would
otherwise die of recursion).  Every refusal is one :class:`UntrustedFileError`
whose message the caller prefixes with the file's name.
"""

from __future__ import annotations

import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import numpy as np

MAX_SCENARIO_BYTES = 4 * 1024 * 1024
"""The largest scenario or sweep file read (4 MiB; the shipped ones are under 4 KiB)."""

MAX_SOLUTION_BYTES = 64 * 1024 * 1024
"""The largest solution file read (64 MiB; a solution embeds its scenario, itself up to
:data:`MAX_SCENARIO_BYTES`)."""

MAX_JSON_DEPTH = 64
"""The deepest nesting of arrays and objects in a JSON document (solution files use 5)."""


MAX_INTEGER_DIGITS = 40
"""The longest integer literal in a JSON document (Python refuses over 4300 digits with a
plain ``ValueError``; no number of a solution file needs more than 20)."""


class UntrustedFileError(ValueError):
    """A file refused before or while reading it; the message does not name the file."""


def read_bytes(path: str | os.PathLike[str], limit: int) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    The file is opened without blocking (a FIFO answers at once) and checked
    with ``fstat`` on the open descriptor, so what is checked is what is read.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        descriptor = os.open(Path(path), flags)
    except FileNotFoundError:
        raise UntrustedFileError("no such file") from None
    except IsADirectoryError:
        raise UntrustedFileError("is a folder, not a file") from None
    except PermissionError:
        raise UntrustedFileError("permission denied") from None
    except OSError as error:
        raise UntrustedFileError(
            f"cannot be read ({error.strerror or type(error).__name__})") from None
    try:
        info = os.fstat(descriptor)
        if stat.S_ISDIR(info.st_mode):
            raise UntrustedFileError("is a folder, not a file")
        if not stat.S_ISREG(info.st_mode):
            raise UntrustedFileError("is not a regular file (a device, FIFO or socket)")
        if info.st_size > limit:
            raise UntrustedFileError(f"is {info.st_size} bytes, more than the limit of "
                                     f"{limit} bytes")
        chunks = []
        remaining = limit + 1
        while remaining > 0:
            chunk = os.read(descriptor, min(remaining, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            remaining -= len(chunk)
    except OSError as error:
        raise UntrustedFileError(
            f"cannot be read ({error.strerror or type(error).__name__})") from None
    finally:
        os.close(descriptor)
    data = b"".join(chunks)
    if len(data) > limit:  # it grew while being read
        raise UntrustedFileError(f"is more than the limit of {limit} bytes")
    return data


def decode_utf8(data: bytes) -> str:
    """``data`` as UTF-8 text, or an error naming the line and column of the first bad byte."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        line, column = line_column(data, error.start)
        raise UntrustedFileError(
            f"{line}:{column}: not UTF-8 text (byte 0x{data[error.start]:02x})") from None


def line_column(data: bytes, offset: int) -> tuple[int, int]:
    """The 1-based line and column of byte ``offset``."""
    line = data[:offset].count(b"\n") + 1
    return line, offset - (data.rfind(b"\n", 0, offset) + 1) + 1


_JSON_STRING = re.compile(r'"(?:[^"\\]|\\.)*"', re.DOTALL)
_BRACKET_STEP = np.zeros(256, dtype=np.int8)
_BRACKET_STEP[[ord("["), ord("{")]] = 1
_BRACKET_STEP[[ord("]"), ord("}")]] = -1


def json_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in JSON ``text`` (strings skipped), in linear
    time and without recursion."""
    bare = _JSON_STRING.sub("", text).encode("utf-8", "replace")
    steps = _BRACKET_STEP[np.frombuffer(bare, dtype=np.uint8)]
    return int(np.cumsum(steps[steps != 0], dtype=np.int64).max(initial=0))


def _reject_constant(name: str) -> float:
    raise UntrustedFileError(f"non-finite number {name} (the format allows none)")


def loads_json(text: str) -> Any:
    """The JSON document ``text``: no ``NaN``/``Infinity``, no number that overflows to
    infinity (``1e999``), no integer of more than :data:`MAX_INTEGER_DIGITS` digits,
    nesting at most :data:`MAX_JSON_DEPTH`."""
    depth = json_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise UntrustedFileError(f"nested {depth} levels deep, more than the limit of "
                                 f"{MAX_JSON_DEPTH}")

    def finite_float(literal: str) -> float:
        value = float(literal)
        if not np.isfinite(value):
            raise UntrustedFileError(f"number {literal} overflows to infinity")
        return value

    def bounded_int(literal: str) -> int:
        if len(literal) > MAX_INTEGER_DIGITS:
            raise UntrustedFileError(f"an integer of {len(literal)} digits, more than the "
                                     f"limit of {MAX_INTEGER_DIGITS}")
        return int(literal)

    try:
        return json.loads(text, parse_constant=_reject_constant, parse_float=finite_float,
                          parse_int=bounded_int)
    except json.JSONDecodeError as error:
        raise UntrustedFileError(f"{error.lineno}:{error.colno}: not JSON: {error.msg}") from None
    except RecursionError:  # not reached below MAX_JSON_DEPTH; kept as a last guard
        raise UntrustedFileError("nested too deeply") from None


def read_json(path: str | os.PathLike[str], limit: int = MAX_SOLUTION_BYTES) -> Any:
    """The JSON document in the regular file ``path`` (see :func:`read_bytes`, :func:`loads_json`).

    A ``line:column:`` prefix in the message locates the fault within the file.
    """
    return loads_json(decode_utf8(read_bytes(path, limit)))


__all__ = ["MAX_INTEGER_DIGITS", "MAX_JSON_DEPTH", "MAX_SCENARIO_BYTES", "MAX_SOLUTION_BYTES",
           "UntrustedFileError", "decode_utf8", "json_depth", "line_column", "loads_json",
           "read_bytes", "read_json"]
