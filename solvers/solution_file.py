"""The solution file ``rodplan.solution/1`` (``/work/shared/spec/solution-format.md``).

:func:`solution_document` turns a :class:`~solvers.solution.Solution` into the
JSON document of the spec, plus two added keys: ``margins`` (the dense check of
the motion, :func:`solvers.margins.motion_margins`) and ``diagnosis`` (only when
the status is not ``solved``).  The document never holds NaN or Infinity: a
non-finite control point becomes 0.0 and any other non-finite number ``null``,
the status becomes ``failed`` and ``non_finite`` lists the JSON paths replaced.

:func:`write_solution` writes it atomically; :func:`read_solution` reads it back
into a ``Solution`` (and the normalized scenario, as a dict).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np

from compiler.surfaces import FIELDS
from solvers.backends import STATUSES
from solvers.certificate import Certificate
from solvers.files import atomic_write_text
from solvers.margins import Margin
from solvers.solution import Solution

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
    diagnosis = _finite(list(solution.diagnosis), "diagnosis", replaced, None)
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
                {"key": "solver", "constraint": "non-finite values in the solver's result",
                 "position": None, "violation": None, "s": None, "t": None},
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


def _reject_constant(name: str) -> float:
    raise SolutionFileError(f"non-finite number {name} (the format allows none)")


def load_document(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The JSON document at ``path``, checked to be ``rodplan.solution/1``."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as error:
        raise SolutionFileError(f"{path}: cannot read: {error.strerror}") from None
    try:
        document = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as error:
        raise SolutionFileError(
            f"{path}:{error.lineno}:{error.colno}: not JSON: {error.msg}") from None
    except SolutionFileError as error:
        raise SolutionFileError(f"{path}: {error}") from None
    found = document.get("format") if isinstance(document, dict) else None
    if found != FORMAT:
        raise SolutionFileError(
            f"{path}: format: not a rodplan solution file (found {found!r}, expected {FORMAT!r})")
    return document


def solution_from(document: dict[str, Any], path: str) -> Solution:
    """The ``Solution`` of a document from :func:`load_document`, ``path`` naming it."""
    try:
        m, n = (int(value) for value in document["degree"])
        fields = {}
        for name in FIELDS:
            array = np.asarray(document["fields"][name], dtype=float)
            if array.shape != (m + 1, n + 1, 3):
                raise SolutionFileError(
                    f"{path}: fields.{name}: shape {array.shape}, expected {(m + 1, n + 1, 3)}")
            fields[name] = array
        solver = document["solver"]
        status = document["status"]
        if status not in STATUSES:
            raise SolutionFileError(
                f"{path}: status: {status!r} (expected one of {', '.join(STATUSES)})")

        def number(value: Any) -> float:
            return math.nan if value is None else float(value)

        return Solution(
            fields=fields,
            length=number(document["length"]),
            horizon=number(document["horizon"]),
            degree=(m, n),
            status=status,
            return_status=str(solver["return_status"]),
            backend=str(solver["name"]),
            iterations=int(solver["iterations"]),
            objective=number(solver["objective"]),
            build_seconds=number(solver["build_seconds"]),
            solve_seconds=number(solver["solve_seconds"]),
            setup_seconds=number(solver.get("setup_seconds", 0.0)),
            diagnosis=tuple(document.get("diagnosis", ())),
            refinement=_refinement(document.get("refinement")),
        )
    except KeyError as error:
        raise SolutionFileError(f"{path}: missing key {error.args[0]!r}") from None
    except (TypeError, ValueError) as error:
        if isinstance(error, SolutionFileError):
            raise
        raise SolutionFileError(f"{path}: malformed value: {error}") from None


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
