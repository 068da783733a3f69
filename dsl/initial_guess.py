"""``solver.initial_guess: <path>``: where a warm-start file may be, and what it must hold.

The file is untrusted, like the scenario naming it, so:

* **where** (:func:`locate`): a path of a scenario loaded from a file (or from
  text: the current folder) is relative to that file's folder and, after every
  symbolic link is resolved, must lie inside that folder or below it.  A
  scenario that names no source (built in Python, or a sweep variant whose path
  the sweep itself resolved) is not confined;
* **what** (:func:`read_guess`): the file is read by
  :func:`dsl.untrusted.read_json` (a regular file, at most
  :data:`~dsl.untrusted.MAX_SOLUTION_BYTES`, UTF-8, nested at most
  :data:`~dsl.untrusted.MAX_JSON_DEPTH` levels, no ``NaN`` or ``1e999``), and it
  must be a solution document: an object with ``fields`` (each of
  :data:`FIELDS` an ``(m + 1) x (n + 1) x 3`` array of finite numbers, the same
  m and n, each in ``[1, MAX_DEGREE]``) and a ``horizon`` in
  ``(0, MAX_HORIZON]`` seconds.

Both raise :class:`GuessError`, which the checks (``rodplan check`` and the
pre-solve check of ``rodplan solve``) and the compiler report at
``solver.initial_guess``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rodplan.dsl.limits import MAX_DEGREE, MAX_HORIZON
from rodplan.dsl.untrusted import MAX_SOLUTION_BYTES, UntrustedFileError, read_json

FIELDS = ("r", "theta", "l", "h", "v", "w")
"""The fields of a solution file (``compiler.surfaces.FIELDS``)."""

GUESS_WORDS = ("interpolate", "static")
"""The values of ``solver.initial_guess`` that are not paths."""


class GuessError(ValueError):
    """A warm-start file refused: what is wrong, and what was found and expected."""

    def __init__(self, message: str, found: str | None = None,
                 expected: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.found = found
        self.expected = expected


@dataclass(frozen=True)
class Guess:
    """A warm start: each field's control points ``(m + 1, n + 1, 3)`` and the horizon."""

    fields: dict[str, np.ndarray]
    horizon: float

    @property
    def degree(self) -> tuple[int, int]:
        """(m, n) of the fields."""
        rows, columns, _ = self.fields["r"].shape
        return rows - 1, columns - 1


def folder_of(source_file: str | None) -> Path | None:
    """The folder a scenario's paths are relative to (and confined in): its file's
    folder (the current folder for text, ``<string>``), or ``None`` without a source."""
    if not source_file:
        return None
    if source_file.startswith("<"):
        return Path(".")
    return Path(source_file).parent


def locate(path: str, folder: Path | None) -> Path:
    """The file ``path`` names, resolved; with a ``folder``, relative to it and inside it.

    Raises
    ------
    GuessError
        A path that leads outside ``folder`` (through ``..``, an absolute path or a
        symbolic link), or that cannot be resolved (a loop of links).
    """
    candidate = Path(path)
    if folder is None:
        return candidate
    if not candidate.is_absolute():
        candidate = folder / candidate
    try:
        inside = folder.resolve()
        resolved = candidate.resolve()
    except (OSError, RuntimeError):  # a loop of symbolic links
        raise GuessError("the path cannot be resolved (a loop of symbolic links?)",
                         repr(path)) from None
    if resolved.is_relative_to(inside):
        return resolved
    written = Path(os.path.normpath(Path.cwd() / candidate))
    found = repr(path) if not written.is_relative_to(Path(os.path.normpath(
        Path.cwd() / folder))) else f"{path!r}, a symbolic link to {str(resolved)!r}"
    raise GuessError(
        "the solution file must be inside the scenario's folder (a scenario may not make "
        "rodplan read other files)", found=found,
        expected=f"a path inside {str(folder)!r} (after symbolic links are resolved)")


def read_guess(path: Path, shown: str | None = None) -> Guess:
    """The warm start held by the solution file ``path`` (see the module's rules);
    ``shown``: how messages name it (default ``path``).

    Raises
    ------
    GuessError
        The file cannot be read, is not JSON, or is not a solution document.
    """
    expected = "a solution file written by rodplan solve"
    try:
        document = read_json(path, MAX_SOLUTION_BYTES)
    except UntrustedFileError as error:
        reason = str(error)
        if reason.startswith(("is ", "cannot ")):
            reason = f"it {reason}"
        raise GuessError(f"the solution file cannot be used: {reason}",
                         repr(shown if shown is not None else str(path)), expected) from None
    if not isinstance(document, dict):
        raise GuessError("the solution file is not a JSON object", _kind(document), expected)
    fields = document.get("fields")
    if not isinstance(fields, dict):
        raise GuessError("the solution file has no 'fields' object",
                         "no 'fields'" if fields is None else f"'fields': {_kind(fields)}",
                         expected)
    shape: tuple[int, ...] | None = None
    arrays = {}
    for name in FIELDS:
        if name not in fields:
            raise GuessError(f"the solution file has no field '{name}'",
                             "fields " + ", ".join(repr(key) for key in list(fields)[:8]),
                             "fields " + ", ".join(FIELDS))
        array = _control_points(fields[name], name)
        if shape is not None and array.shape != shape:
            raise GuessError(f"the solution file's field '{name}' has another shape than 'r'",
                             f"{_shape(array.shape)} against {_shape(shape)}",
                             "every field of the same degree")
        shape = array.shape
        arrays[name] = array
    horizon = document.get("horizon")
    if isinstance(horizon, bool) or not isinstance(horizon, int | float) or not (
            math.isfinite(horizon) and 0 < horizon <= MAX_HORIZON):
        raise GuessError("the solution file's horizon is not usable",
                         "no 'horizon'" if horizon is None else repr(horizon)[:40],
                         f"a number of seconds in (0, {MAX_HORIZON:g}]")
    return Guess(arrays, float(horizon))


def _control_points(value: Any, name: str) -> np.ndarray:
    """``value`` as an ``(m + 1, n + 1, 3)`` array of finite numbers, or a GuessError."""
    expected = f"an (m + 1) x (n + 1) x 3 array of numbers, 1 <= m, n <= {MAX_DEGREE}"
    what = f"the solution file's field '{name}'"
    if not isinstance(value, list):
        raise GuessError(f"{what} is not an array", _kind(value), expected)
    try:
        objects = np.array(value, dtype=object)
    except ValueError:  # ragged beyond what an object array holds
        objects = None
    if objects is None or objects.ndim != 3 or objects.shape[2] != 3 or not (
            2 <= objects.shape[0] <= MAX_DEGREE + 1 and 2 <= objects.shape[1] <= MAX_DEGREE + 1):
        ragged = objects is None or any(isinstance(item, list) for item in objects.flat)
        found = "a ragged array" if ragged else _shape(objects.shape)
        raise GuessError(f"{what} is not of the right shape", found, expected)
    for item in objects.flat:
        if isinstance(item, bool) or not isinstance(item, int | float) or not math.isfinite(item):
            raise GuessError(f"{what} holds something that is not a finite number",
                             "null" if item is None else repr(item)[:40], expected)
    return objects.astype(float)


def _shape(shape: tuple[int, ...]) -> str:
    return "an array of shape " + " x ".join(str(size) for size in shape)


def _kind(value: Any) -> str:
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "an array"
    if isinstance(value, str):
        return "a string"
    if value is None:
        return "null"
    return "a " + type(value).__name__


__all__ = ["FIELDS", "GUESS_WORDS", "Guess", "GuessError", "folder_of", "locate",
           "read_guess"]
