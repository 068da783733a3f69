"""Solution files are untrusted: a plan is used only once its certificate is recomputed.

A ``solution.json`` travels between people (a colleague's study folder, a
paper's supplement, a plan handed to a flight team), and anyone can edit it:
its ``status`` and its stored ``certificate`` are claims, not proofs.  So
everything that reads a solution to use its plan (``rodplan export``,
``record``, ``replay``, and ``sweep --resume``) goes through
:func:`recertify`:

1. the document is validated (:func:`solvers.solution_file.solution_from`:
   shapes, finite numbers, degree and horizon within :mod:`dsl.limits`) and
   its scenario is validated as a scenario model;
2. the certificate is recomputed from the control points against the
   document's own scenario (:func:`solvers.certificate.certify`; its time is
   measured by ``bench/certify.py``, ``bench/results/certify.json``), and a
   plan whose certificate fails, or cannot be computed, is refused with the
   failing keys.

:func:`load_plan` is the commands' form: one line on stderr and exit 2 for a
malformed file, 3 for a refused plan, unless ``--unverified`` (then one
warning line and the plan is used as it is).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from rodplan.compiler.bernstein import NotDecided
from rodplan.dsl import Scenario
from rodplan.solvers.certificate import TOL, CannotCertify, Certificate, Entry, certify
from rodplan.solvers.solution import Solution
from rodplan.solvers.solution_file import (
    FORMAT,
    SolutionFileError,
    load_document,
    solution_from,
)

RECERTIFY_AGENTS = 2
"""Agents of the recomputed certificate.  The distances between agents are
reported, never judged (the language has no separation bound), so the verdict
does not depend on the count; two keep the all-pairs check, whose cost grows with
the square of the count (measured by ``bench/certify.py``), cheap for a large
``formation.agents``.  Should a separation bound ever be judged, this must become
the number of agents actually used."""


@dataclass(frozen=True)
class SavedPlan:
    """A validated solution file: its plan, its scenario and the recomputed certificate.

    ``certificate`` is ``None`` only for a plan used ``--unverified`` whose
    certificate could not be computed (or before :func:`recertify`).
    """

    solution: Solution
    scenario: Scenario
    document: dict[str, Any]
    certificate: Certificate | None


class PlanRefused(Exception):
    """A solution whose plan must not be used (exit 3): its recomputed certificate fails,
    cannot be computed or decided, or (for :func:`load_plan`'s ``require_solved``) it is
    not solved.

    ``plan`` is the validated plan (its certificate when one was computed), so a
    caller that was told ``--unverified`` may still use it; ``keys`` the
    scenario keys of the failing entries.
    """

    def __init__(self, path: str, detail: str, plan: SavedPlan | None = None,
                 keys: tuple[str, ...] = ()) -> None:
        super().__init__(f"{path}: {detail}")
        self.path = path
        self.detail = detail
        self.plan = plan
        self.keys = keys


def scenario_from(document: dict[str, Any], path: str) -> Scenario:
    """The document's ``scenario`` as a validated model (a :class:`SolutionFileError` if not)."""
    if "scenario" not in document:
        raise SolutionFileError(f"{path}: scenario: missing key")
    stored = document["scenario"]
    if not isinstance(stored, dict):
        raise SolutionFileError(f"{path}: scenario: not an object")
    try:
        return Scenario.model_validate(stored)
    except ValueError as error:  # pydantic's ValidationError is a ValueError
        errors = getattr(error, "errors", None)
        if callable(errors) and errors():
            first = errors()[0]
            where = _printable(".".join(str(part) for part in first.get("loc", ())))
            count = len(errors())
            more = f" (and {count - 1} more)" if count > 1 else ""
            raise SolutionFileError(f"{path}: scenario{'.' if where else ''}{where}: "
                                    f"{_printable(first.get('msg', ''))}{more}") from None
        raise SolutionFileError(f"{path}: scenario: not a valid scenario "
                                f"({_printable(str(error))})") from None
    except (TypeError, RecursionError) as error:
        raise SolutionFileError(f"{path}: scenario: not a valid scenario "
                                f"({type(error).__name__})") from None


def _printable(text: str, limit: int = 160) -> str:
    """``text`` on one line, control characters escaped, at most ``limit`` characters."""
    escaped = "".join(ch if ch.isprintable() else ch.encode("unicode_escape").decode("ascii")
                      for ch in text)
    return escaped if len(escaped) <= limit else escaped[:limit - 3] + "..."


def read_plan(path: str | os.PathLike[str]) -> SavedPlan:
    """The validated plan at ``path``, not yet certified (``certificate`` is ``None``).

    Raises :class:`SolutionFileError` for a file that is not a valid solution.
    """
    document = load_document(path)
    return _validated(document, str(path))


def _validated(document: dict[str, Any], path: str) -> SavedPlan:
    solution = solution_from(document, path)
    return SavedPlan(solution, scenario_from(document, path), document, None)


def _where(entry: Entry) -> str:
    parts = [f"{axis}={value:.4g}" for axis, value in (("s", entry.s), ("t", entry.t))
             if value is not None]
    return f" at {', '.join(parts)}" if parts else ""


def failure_summary(certificate: Certificate) -> tuple[tuple[str, ...], str]:
    """The failing keys of a certificate and one line: ``KEYS: the recomputed certificate
    fails (the worst entry, by how much and where)``."""
    failures = sorted(certificate.failures,
                      key=lambda entry: entry.margin if entry.margin is not None else 0.0)
    keys = tuple(dict.fromkeys(entry.key for entry in failures))
    worst = failures[0]
    relation = "<=" if worst.kind == "max" else ">="
    bound = "" if worst.bound is None else f" {relation} {worst.bound:.6g}"
    margin = "" if worst.margin is None else f", margin {worst.margin:+.3g}"
    more = f"; {len(failures) - 1} more failing" if len(failures) > 1 else ""
    return keys, (f"{', '.join(keys)}: the recomputed certificate fails ({worst.quantity}"
                  f"{bound}: certified {worst.worst:.6g}{margin}{_where(worst)}{more})")


def recertify(document: dict[str, Any], path: str, *, tol: float = TOL,
              agents: int = RECERTIFY_AGENTS) -> SavedPlan:
    """Validate a solution document and recompute its certificate against its own scenario.

    ``document`` is what :func:`solvers.solution_file.load_document` read from
    ``path`` (which only names it in messages).  Returns the :class:`SavedPlan`
    with the recomputed certificate, which passes.

    Raises :class:`SolutionFileError` for a malformed document (exit 2) and
    :class:`PlanRefused` (exit 3) when the certificate fails, cannot be
    computed (a plan that is not solved may have a ``null`` horizon) or is not
    decided to ``tol``; its message is ``FILE: KEYS: ...`` and its ``plan``
    the validated plan.  The ``status`` is not looked at: a plan that is not
    ``solved`` but certifies is returned (callers that need ``solved`` check it).
    """
    return _certified(_validated(document, path), path, tol, agents)


def _certified(plan: SavedPlan, path: str, tol: float = TOL,
               agents: int = RECERTIFY_AGENTS) -> SavedPlan:
    """:func:`recertify` of a plan already validated."""
    try:
        with np.errstate(all="ignore"):  # huge control points overflow to inf: then they fail
            certificate = certify(plan.solution, plan.scenario, agents=agents, tol=tol)
    except NotDecided as error:  # the branch and bound ran out of patches
        raise PlanRefused(path, f"certificate: not decided to tol {tol:g} "
                          f"({_printable(str(error))})", plan, ("certificate",)) from None
    except CannotCertify as error:
        raise PlanRefused(path, f"certificate: cannot be computed ({_printable(str(error))})",
                          plan, ("certificate",)) from None
    plan = SavedPlan(plan.solution, plan.scenario, plan.document, certificate)
    if not certificate.passed:
        keys, summary = failure_summary(certificate)
        raise PlanRefused(path, summary, plan, keys)
    return plan


def sheet_certified(document: dict[str, Any], path: str) -> SavedPlan:
    """A sheet's document validated and re-certified
    (:func:`solvers.sheet_certificate.certify_sheet`), refused as :func:`_certified` does."""
    from rodplan.solvers.sheet_certificate import certify_sheet
    from rodplan.solvers.sheet_solution import sheet_solution_from

    solution, scenario = sheet_solution_from(document, path)
    plan = SavedPlan(solution, scenario, document, None)  # type: ignore[arg-type]
    try:
        with np.errstate(all="ignore"):
            certificate = certify_sheet(scenario, solution.r, solution.theta, solution.horizon)
    except NotDecided as error:
        raise PlanRefused(path, f"certificate: not decided ({_printable(str(error))})", plan,
                          ("certificate",)) from None
    plan = SavedPlan(solution, scenario, document, certificate)  # type: ignore[arg-type]
    if not certificate.certified:
        failing = [f for f in certificate.findings if not f.holds]
        keys = tuple(dict.fromkeys(f.key for f in failing))
        worst = max(failing, key=lambda f: f.ratio)
        relation = "<=" if worst.kind == "max" else ">="
        raise PlanRefused(path, f"{', '.join(keys)}: the recomputed certificate fails "
                                f"({worst.label}: {worst.value:.6g} {relation} "
                                f"{worst.limit:.6g})", plan, keys)
    return plan


def load_plan(path: str, *, unverified: bool = False, require_solved: bool = False,
              use: str = "use", sheets: bool = False) -> SavedPlan:
    """For the commands: read, validate and re-certify the solution file ``path``.

    A malformed file is a :class:`SolutionFileError` (exit 2) and a refused
    plan a :class:`~rodplan.errors.CommandFailed` of exit 3, each one line;
    ``require_solved`` refuses (3) a plan whose status is not ``solved`` even
    when ``unverified`` (it holds no plan to ``use``).  With ``unverified``, a
    plan whose certificate fails is used all the same after one warning line
    on stderr.  With ``sheets``, a sheet's solution (``rodplan.sheet/2``) is read too: its
    ``solution`` is then a :class:`~solvers.sheet_solution.SheetSolution`, its
    ``certificate`` a :class:`~solvers.sheet_certificate.SheetCertificate`.
    """
    import typer

    from rodplan.errors import NOT_SOLVED, CommandFailed
    from rodplan.solvers.sheet_solution import SHEET_FORMAT

    document = load_document(path, (FORMAT, SHEET_FORMAT))
    sheet = document.get("format") == SHEET_FORMAT
    if sheet and not sheets:
        raise SolutionFileError(f"{path}: format: a sheet's solution ({SHEET_FORMAT}): "
                                f"{use} takes a rod's (rodplan verify, export and replay take "
                                "a sheet's)")
    status = document.get("status")
    plan = None if sheet else _validated(document, path)
    if require_solved and (status if sheet else plan.solution.status) != "solved":
        raise CommandFailed(f"{path}: status: {status if sheet else plan.solution.status}, "
                            f"not solved: no plan to {use}", code=NOT_SOLVED)
    try:
        return sheet_certified(document, path) if sheet else _certified(plan, path)
    except PlanRefused as error:
        if unverified and error.plan is not None:
            typer.echo(f"{error.path}: warning: {error.detail}; used anyway (--unverified)",
                       err=True)
            return error.plan
        raise CommandFailed(f"{error}: not used (--unverified to {use} it anyway)",
                            code=NOT_SOLVED) from None


__all__ = ["RECERTIFY_AGENTS", "PlanRefused", "SavedPlan", "failure_summary", "load_plan",
           "read_plan", "recertify", "scenario_from"]
