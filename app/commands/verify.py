"""``rodplan verify SOLUTION``: recompute a solution's certificate from the file alone.

Prints the certificate as a table (:func:`certificate_lines`) and exits 0 when
every constraint holds, 3 when one does not, 2 for a file that is not a
readable solution (wrong shapes, NaN, a scenario that does not validate) or an
option beyond :mod:`dsl.limits` (``--agents`` at most ``MAX_AGENTS``).
"""

from __future__ import annotations

from typing import Annotated, Any

import numpy as np
import typer

from rodplan.compiler.bernstein import NotDecided
from rodplan.errors import NOT_SOLVED, CommandFailed, bad_option
from rodplan.preflight import check_agents, check_samples
from rodplan.solvers.certificate import TOL, CannotCertify, Certificate, Entry, certify
from rodplan.solvers.sheet_solution import SHEET_FORMAT
from rodplan.solvers.solution import Solution
from rodplan.solvers.solution_file import FORMAT, load_document, read_certificate
from rodplan.trusted import read_plan

MIN_TOL = 1e-12
"""The finest tolerance accepted: below it, rounding decides, not the control points."""


def _verdict(entry: Entry) -> str:
    return {True: "ok", False: "FAILS", None: "-"}[entry.passed]


def _number(value: float | None) -> str:
    return "-" if value is None else f"{value:.6g}"


def certificate_lines(certificate: Certificate) -> list[str]:
    """The certificate as a table: one line per entry, the verdict last."""
    verdict = "passed" if certificate.passed else \
        f"FAILED ({len(certificate.failures)} of the judged constraints)"
    lines = [f"certificate ({certificate.agents} agents, tol {certificate.tol:g}, "
             f"{certificate.seconds:.2f} s): {verdict}",
             f"  {'key':<20} {'quantity':<42} {'bound':>13} {'certified extreme':>25} "
             f"{'margin':>10}  where"]
    for entry in certificate.entries:
        relation = "<=" if entry.kind == "max" else ">="
        bound = "" if entry.bound is None else f"{relation} {entry.bound:.6g}"
        interval = f"[{entry.lower:.6g}, {entry.upper:.6g}]"
        margin = "-" if entry.margin is None else f"{entry.margin:+.3g}"
        where = ", ".join(f"{axis}={value:.4g}" for axis, value in (("s", entry.s), ("t", entry.t))
                          if value is not None)
        lines.append(f"  {entry.key:<20} {entry.quantity:<42} {bound:>13} {interval:>25} "
                     f"{margin:>10}  {where:<22} {_verdict(entry)}")
    return lines


def load(solution_file: str) -> tuple[Solution, Any, Certificate | None]:
    """The solution, its scenario model and its stored certificate, from one reading of
    the file, validated but not re-certified (:func:`rodplan.trusted.load_plan` is what
    uses a plan); a bad file exits 2 with a one-line message."""
    plan = read_plan(solution_file)
    certificate = read_certificate(plan.document, solution_file)
    return plan.solution, plan.scenario, certificate


def _verify_sheet(document: dict[str, Any], path: str) -> None:
    """``rodplan verify`` of a sheet: the certificate recomputed from the file's volume and
    scenario (:func:`solvers.sheet_certificate.certify_sheet`), one line per finding."""
    from rodplan.solvers.sheet_certificate import certify_sheet
    from rodplan.solvers.sheet_solution import sheet_solution_from

    solution, scenario = sheet_solution_from(document, path)
    try:
        with np.errstate(all="ignore"):
            certificate = certify_sheet(scenario, solution.r, solution.theta, solution.horizon)
    except NotDecided as error:
        raise CommandFailed(f"{path}: not decided: {error}", code=NOT_SOLVED) from None
    for finding in certificate.findings:
        relation = "<=" if finding.kind == "max" else ">="
        typer.echo(f"  {finding.key:<20} {finding.label:<32} {finding.value:.6g} {relation} "
                   f"{finding.limit:.6g}  {'ok' if finding.holds else 'FAILS'}")
    verdict = "passed" if certificate.certified else "FAILED"
    typer.echo(f"certificate of the sheet (on the continuum of (s1, s2, t)): {verdict}")
    if not certificate.certified:
        raise typer.Exit(code=NOT_SOLVED)


def verify_command(
    solution_file: Annotated[str, typer.Argument(help="A solution.json.", metavar="SOLUTION")],
    agents: Annotated[int | None, typer.Option(
        "--agents", min=2, help="Agents whose distances are certified (default "
                                "formation.agents).")] = None,
    tol: Annotated[float, typer.Option(
        "--tol", help="Tolerance: relative for bounds, metres for distances.",
        metavar="X")] = TOL,
) -> None:
    """Certify a saved solution on the continuum, from the file alone.

    Exits with 0 when every constraint holds, 3 when one does not (or cannot
    be decided to the tolerance), 2 for a bad file or option.
    """
    if not MIN_TOL <= tol <= 1.0:
        raise bad_option("--tol", f"expected a tolerance in [{MIN_TOL:g}, 1], found {tol:g}")
    check_agents(agents)
    document = load_document(solution_file, (FORMAT, SHEET_FORMAT))
    if document.get("format") == SHEET_FORMAT:
        _verify_sheet(document, solution_file)
        return
    solution, scenario, _ = load(solution_file)
    if agents is None:  # the file's own count, within the same limits as --agents
        check_samples(scenario.formation.agents, 1, f"{solution_file}: formation.agents")
    try:
        with np.errstate(all="ignore"):  # huge control points overflow to inf: then they fail
            certificate = certify(solution, scenario, agents=agents, tol=tol)
    except CannotCertify as error:
        raise CommandFailed(f"{solution_file}: cannot certify: {error}") from None
    except NotDecided as error:  # the branch and bound ran out of patches
        raise CommandFailed(f"{solution_file}: not decided to tol {tol:g}: {error}",
                            code=NOT_SOLVED) from None
    for line in certificate_lines(certificate):
        typer.echo(line)
    if not certificate.passed:
        raise typer.Exit(code=NOT_SOLVED)
