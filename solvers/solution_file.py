"""The solution file ``rodplan.solution/1`` (``docs/solution-format.md``, every key).

:func:`solution_document` turns a :class:`~solvers.solution.Solution` into the
JSON document of the format: the plan's fields and statistics, ``margins`` (the
dense check of the motion, :func:`solvers.margins.motion_margins`),
``refinement``, ``certificate`` (when one was computed) and ``diagnosis`` (a
list of :class:`~solvers.findings.Finding` objects, only when the status is
not ``solved``); :mod:`rodplan.outputs` adds ``files``.  The document never holds NaN or Infinity: a
non-finite control point becomes 0.0 and any other non-finite number ``null``,
the status becomes ``failed`` and ``non_finite`` lists the JSON paths replaced.

:func:`write_solution` writes it atomically; :func:`read_solution` reads it back
into a ``Solution`` (and the normalized scenario, as a dict).  A solution file
is untrusted: :func:`load_document` reads it bounded (:mod:`dsl.untrusted`) and
:func:`solution_from` validates every value it takes; whether the plan is safe
is the certificate's to say (:func:`rodplan.trusted.recertify`).
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import asdict
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from rodplan.compiler.surfaces import FIELDS
from rodplan.dsl.limits import MAX_DEGREE, MAX_HORIZON
from rodplan.dsl.untrusted import MAX_SOLUTION_BYTES, UntrustedFileError, read_json
from rodplan.solvers.backends import STATUSES
from rodplan.solvers.certificate import Certificate
from rodplan.solvers.files import atomic_write_text
from rodplan.solvers.findings import Finding
from rodplan.solvers.margins import Margin
from rodplan.solvers.solution import Solution

FORMAT = "rodplan.solution/1"
EULER_CONVENTION = "ZYX"


class SolutionFileError(ValueError):
    """A file that is not a readable ``rodplan.solution/1`` document."""


def package_version() -> str:
    """The installed rodplan's version (``"unknown"`` when run from an uninstalled tree)."""
    try:
        return version("rodplan")
    except PackageNotFoundError:
        return "unknown"


def _finite(value: Any, path: str, replaced: list[str], fill: float | None) -> Any:
    """``value`` as plain JSON data, each non-finite float replaced by ``fill``."""
    if isinstance(value, dict):
        return {key: _finite(item, f"{path}.{key}", replaced, fill) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(item, f"{path}[{i}]", replaced, fill) for i, item in enumerate(value)]
    if isinstance(value, np.ndarray):
        return _finite(value.tolist(), path, replaced, fill)
    if isinstance(value, bool | str) or value is None:
        return value
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        number = float(value)
        if math.isfinite(number):
            return number
        replaced.append(path)
        return fill
    raise TypeError(f"{path}: {type(value).__name__} is not JSON data")


def solution_document(
    solution: Solution,
    scenario: Any,
    scenario_path: str | os.PathLike[str] | None,
    margins: list[Margin] | tuple[Margin, ...] = (),
    rodplan_version: str | None = None,
    certificate: Certificate | None = None,
) -> dict[str, Any]:
    """The ``rodplan.solution/1`` document of ``solution`` (plain JSON data, all finite).

    ``scenario`` is the :class:`~dsl.Scenario` that was solved (or its
    normalized dict); ``scenario_path`` the file it came from, as given;
    ``certificate`` goes under ``certificate`` (:meth:`Certificate.to_dict`).
    """
    replaced: list[str] = []
    normalized = scenario if isinstance(scenario, dict) else scenario.model_dump(mode="json")
    fields = {
        name: _finite(np.asarray(solution.fields[name], dtype=float), f"fields.{name}",
                      replaced, 0.0)
        for name in FIELDS
    }
    scalars = _finite(
        {
            "length": solution.length,
            "horizon": solution.horizon,
            "objective": solution.objective,
            "build_seconds": solution.build_seconds,
            "solve_seconds": solution.solve_seconds,
            "setup_seconds": solution.setup_seconds,
        },
        "",
        replaced,
        None,
    )
    dense = _finite([asdict(margin) for margin in margins], "margins", replaced, None)
    diagnosis = _finite([item.to_dict() for item in solution.diagnosis], "diagnosis", replaced,
                        None)
    stored_certificate = (None if certificate is None
                          else _finite(certificate.to_dict(), "certificate", replaced, None))
    status = solution.status if not replaced else "failed"
    document: dict[str, Any] = {
        "format": FORMAT,
        "rodplan_version": rodplan_version or package_version(),
        "scenario": normalized,
        "scenario_path": None if scenario_path is None else str(scenario_path),
        "length": scalars["length"],
        "horizon": scalars["horizon"],
        "degree": [int(solution.degree[0]), int(solution.degree[1])],
        "euler_convention": EULER_CONVENTION,
        "fields": fields,
        "status": status,
        "solver": {
            "name": solution.backend,
            "return_status": solution.return_status,
            "iterations": int(solution.iterations),
            "objective": scalars["objective"],
            "build_seconds": scalars["build_seconds"],
            "solve_seconds": scalars["solve_seconds"],
            "setup_seconds": scalars["setup_seconds"],
        },
        "margins": dense,
    }
    if solution.refinement is not None:
        document["refinement"] = _finite(solution.refinement, "refinement", replaced, None)
    if certificate is not None:
        document["certificate"] = stored_certificate
    if status != "solved":
        if replaced:
            diagnosis = [
                Finding(key="solver",
                        constraint="non-finite values in the solver's result").to_dict(),
                *diagnosis,
            ]
        document["diagnosis"] = diagnosis
    if replaced:
        document["non_finite"] = [path.lstrip(".") for path in replaced]
    return document


def dumps(document: dict[str, Any]) -> str:
    """The document as JSON text (refuses NaN and Infinity)."""
    return json.dumps(document, indent=1, allow_nan=False) + "\n"


def write_solution(path: str | os.PathLike[str], document: dict[str, Any]) -> Path:
    """Write the document to ``path`` atomically (the folder must exist)."""
    return atomic_write_text(path, dumps(document))


def load_document(path: str | os.PathLike[str],
                  formats: tuple[str, ...] = (FORMAT,)) -> dict[str, Any]:
    """The JSON document at ``path``, checked to be one of ``formats`` (by default
    ``rodplan.solution/1``; a sheet's is ``rodplan.sheet/2``).

    The file is untrusted (:func:`dsl.untrusted.read_json`): only a regular
    file is read (``/dev/zero`` and a FIFO are refused at once), its size is
    checked before a byte is read, a non-UTF-8 byte is located, nesting is
    limited, and ``NaN``, ``Infinity`` and numbers that overflow (``1e999``)
    are refused.  Every refusal is one :class:`SolutionFileError` naming the
    file.
    """
    try:
        document = read_json(path, MAX_SOLUTION_BYTES)
    except UntrustedFileError as error:
        message = str(error)
        # a "line:column:" prefix locates the fault: it joins the name as FILE:LINE:COLUMN
        separator = ":" if _LOCATED.match(message) else ": "
        raise SolutionFileError(f"{path}{separator}{message}") from None
    except ValueError as error:  # e.g. an integer literal beyond Python's digit limit
        raise SolutionFileError(f"{path}: not JSON: {_short(str(error), 120)}") from None
    found = document.get("format") if isinstance(document, dict) else None
    if found in RETIRED_FORMATS:
        raise SolutionFileError(f"{path}: format: {found}, {RETIRED_FORMATS[found]}")
    if found not in formats:
        expected = " or ".join(repr(name) for name in formats)
        raise SolutionFileError(
            f"{path}: format: not a rodplan solution file (found {_describe(found)}, "
            f"expected {expected})")
    return document


_LOCATED = re.compile(r"^\d+:\d+: ")

RETIRED_FORMATS = {
    "rodplan.sheet/1": "a sheet's solution from before sheets had an attitude field (issue "
                       "18), which this version does not read: solve its scenario again",
}
"""Formats rodplan once wrote and no longer reads, and what to do with such a file."""


# --------------------------------------------------------------------------- validation


def _short(text: str, limit: int = 40) -> str:
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _describe(value: Any) -> str:
    """A short, printable description of a JSON value for an error message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, int) and abs(value) > 10**15:
        return f"an integer of {len(str(abs(value)))} digits"
    return _short(repr(value))  # repr escapes control characters


def _is_number(value: Any) -> bool:
    """A JSON number: ``int`` or ``float``, not ``bool`` (``true`` is not 1 here)."""
    return type(value) is float or type(value) is int


def _required(mapping: dict[str, Any], name: str, key: str, path: str) -> Any:
    if name not in mapping:
        raise SolutionFileError(f"{path}: {key}: missing key")
    return mapping[name]


def _float(value: Any, key: str, path: str, expected: str = "a number") -> float:
    """``value`` as a finite float, or a :class:`SolutionFileError` naming ``key``."""
    if not _is_number(value):
        raise SolutionFileError(f"{path}: {key}: {_describe(value)}, expected {expected}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if not math.isfinite(number):
        raise SolutionFileError(f"{path}: {key}: {_describe(value)} is not finite, "
                                f"expected {expected}")
    return number


def _statistic(value: Any, key: str, path: str) -> float:
    """A solver statistic: a finite number, or ``null`` (written for a non-finite one)."""
    return math.nan if value is None else _float(value, key, path, "a number or null")


def _extent(document: dict[str, Any], name: str, path: str, solved: bool,
            limit: float | None, unit: str) -> float:
    """``length`` or ``horizon``: a finite number in ``(0, limit]``.

    ``null`` (the writer's mark of a non-finite value) is read as NaN in a
    plan that is not solved, which holds no plan to use; it is refused in a
    solved one.
    """
    value = _required(document, name, name, path)
    expected = (f"a number in (0, {limit:g}] {unit}" if limit is not None
                else f"a number > 0 {unit}")
    if value is None:
        if not solved:
            return math.nan
        raise SolutionFileError(f"{path}: {name}: null in a solved plan (the {name} is nan), "
                                f"expected {expected}")
    number = _float(value, name, path, expected)
    if not number > 0 or (limit is not None and number > limit):
        raise SolutionFileError(f"{path}: {name}: {_describe(value)}, expected {expected}")
    return number


def _degree(document: dict[str, Any], path: str) -> tuple[int, int]:
    value = _required(document, "degree", "degree", path)
    expected = f"[m, n], two integers in [1, {MAX_DEGREE}]"
    if not isinstance(value, list) or len(value) != 2 or \
            not all(type(item) is int and 1 <= item <= MAX_DEGREE for item in value):
        found = _short(json.dumps(value), 60) if isinstance(value, list) else _describe(value)
        raise SolutionFileError(f"{path}: degree: {found}, expected {expected}")
    return value[0], value[1]


def _control_points(value: Any, key: str, path: str, shape: tuple[int, int]) -> np.ndarray:
    """One field's control points: exactly ``shape + (3,)`` finite numbers (no ``null``)."""
    rows, columns = shape
    expected = f"expected {(rows, columns, 3)} (degree {rows - 1}, {columns - 1})"
    if not isinstance(value, list) or len(value) != rows:
        found = f"{len(value)} rows" if isinstance(value, list) else _describe(value)
        raise SolutionFileError(f"{path}: {key}: shape: {found}, {expected}")
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != columns:
            found = f"{len(row)} points" if isinstance(row, list) else _describe(row)
            raise SolutionFileError(f"{path}: {key}[{i}]: shape: {found}, {expected}")
        for j, point in enumerate(row):
            if not isinstance(point, list) or len(point) != 3:
                found = f"{len(point)} numbers" if isinstance(point, list) else _describe(point)
                raise SolutionFileError(f"{path}: {key}[{i}][{j}]: {found}, expected a point of "
                                        "3 numbers")
            for k, number in enumerate(point):
                if not _is_number(number):
                    raise SolutionFileError(f"{path}: {key}[{i}][{j}][{k}]: "
                                            f"{_describe(number)}, expected a number")
    try:
        array = np.array(value, dtype=float)
    except OverflowError:  # an integer beyond the largest float
        array = np.array([[[_float_or_inf(x) for x in point] for point in row] for row in value])
    if not np.all(np.isfinite(array)):
        i, j, k = (int(index) for index in np.argwhere(~np.isfinite(array))[0])
        raise SolutionFileError(f"{path}: {key}[{i}][{j}][{k}]: {_describe(value[i][j][k])} is "
                                "not finite, expected a number")
    return array


def _float_or_inf(value: int | float) -> float:
    try:
        return float(value)
    except OverflowError:
        return math.inf


def _text(mapping: dict[str, Any], name: str, key: str, path: str) -> str:
    value = _required(mapping, name, key, path)
    if not isinstance(value, str):
        raise SolutionFileError(f"{path}: {key}: {_describe(value)}, expected a string")
    return value


def solution_from(document: dict[str, Any], path: str) -> Solution:
    """The ``Solution`` of a document from :func:`load_document`, ``path`` naming it.

    Everything taken is validated, since the file may come from anyone: the
    degree (integers in ``[1, MAX_DEGREE]``), every field's control points
    (the exact shape, finite numbers, no ``null``), ``length`` (finite, > 0)
    and ``horizon`` (finite, in ``(0, MAX_HORIZON]``; ``null`` only in a plan
    that is not solved), the status, and the solver's statistics.  Each
    refusal is a :class:`SolutionFileError` ``FILE: key: message``.  Valid
    values are no proof of a safe plan: :func:`rodplan.trusted.recertify`
    checks that.
    """
    if not isinstance(document, dict):
        raise SolutionFileError(f"{path}: not a JSON object")
    status = _required(document, "status", "status", path)
    if not isinstance(status, str) or status not in STATUSES:
        raise SolutionFileError(
            f"{path}: status: {_describe(status)} (expected one of {', '.join(STATUSES)})")
    m, n = _degree(document, path)
    stored = _required(document, "fields", "fields", path)
    if not isinstance(stored, dict):
        raise SolutionFileError(f"{path}: fields: {_describe(stored)}, expected an object")
    fields = {
        name: _control_points(_required(stored, name, f"fields.{name}", path),
                              f"fields.{name}", path, (m + 1, n + 1))
        for name in FIELDS
    }
    solved = status == "solved"
    length = _extent(document, "length", path, solved, None, "m")
    horizon = _extent(document, "horizon", path, solved, MAX_HORIZON, "s")
    solver = _required(document, "solver", "solver", path)
    if not isinstance(solver, dict):
        raise SolutionFileError(f"{path}: solver: {_describe(solver)}, expected an object")
    iterations = _required(solver, "iterations", "solver.iterations", path)
    if type(iterations) is not int or iterations < 0:
        raise SolutionFileError(f"{path}: solver.iterations: {_describe(iterations)}, "
                                "expected an integer >= 0")
    diagnosis = document.get("diagnosis", [])
    if not isinstance(diagnosis, list) or not all(isinstance(item, dict) for item in diagnosis):
        raise SolutionFileError(f"{path}: diagnosis: {_describe(diagnosis)}, expected a list "
                                "of objects")
    findings = []
    for k, item in enumerate(diagnosis):
        try:
            findings.append(Finding.from_dict(item))
        except ValueError as error:
            raise SolutionFileError(f"{path}: diagnosis[{k}].{error}") from None
    try:
        refinement = _refinement(document.get("refinement"))
    except ValueError as error:
        raise SolutionFileError(f"{path}: refinement: {error}") from None
    return Solution(
        fields=fields,
        length=length,
        horizon=horizon,
        degree=(m, n),
        status=status,
        return_status=_text(solver, "return_status", "solver.return_status", path),
        backend=_text(solver, "name", "solver.name", path),
        iterations=iterations,
        objective=_statistic(_required(solver, "objective", "solver.objective", path),
                             "solver.objective", path),
        build_seconds=_statistic(_required(solver, "build_seconds", "solver.build_seconds",
                                           path), "solver.build_seconds", path),
        solve_seconds=_statistic(_required(solver, "solve_seconds", "solver.solve_seconds",
                                           path), "solver.solve_seconds", path),
        setup_seconds=_statistic(solver.get("setup_seconds", 0.0), "solver.setup_seconds",
                                 path),
        diagnosis=tuple(findings),
        refinement=refinement,
    )


def _refinement(value: Any) -> dict[str, Any] | None:
    """The ``refinement`` entry as written (the patches and rounds of ``split: auto``)."""
    if value is None:
        return None
    if not isinstance(value, dict) or not isinstance(value.get("patches"), list) or \
            not isinstance(value.get("rounds"), list):
        raise ValueError("refinement must hold lists 'patches' and 'rounds'")
    return value


def read_certificate(document: dict[str, Any], path: str = "") -> Certificate | None:
    """The certificate stored in a document (``None`` when it has none)."""
    stored = document.get("certificate")
    if stored is None:
        return None
    try:
        return Certificate.from_dict(stored)
    except (KeyError, TypeError, ValueError) as error:
        raise SolutionFileError(f"{path}: certificate: malformed ({error})") from None


def read_solution(path: str | os.PathLike[str]) -> tuple[Solution, dict[str, Any]]:
    """The ``Solution`` stored at ``path`` and its normalized scenario (a dict)."""
    document = load_document(path)
    return solution_from(document, str(path)), document.get("scenario", {})
