"""The pure steps of one plan, composed once for ``rodplan solve`` and ``rodplan sweep``.

compile -> solve (refining the patches with ``split: auto``, ``solvers.refine``) ->
invert -> certify -> judge -> dense margins -> document.
Nothing here writes a file or prints; the commands do.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from rodplan.compiler.bernstein import NotDecided
from rodplan.dsl import Scenario
from rodplan.solvers.backends import SolveOptions
from rodplan.solvers.certificate import Certificate, certify, judge
from rodplan.solvers.findings import Finding
from rodplan.solvers.margins import Margin, motion_margins
from rodplan.solvers.refine import solve_refined
from rodplan.solvers.solution import Solution, invert
from rodplan.solvers.solution_file import solution_document


@dataclass(frozen=True)
class Plan:
    """A solved (or failed) scenario: the judged solution, its certificate (``None``
    unless the solver converged), the dense margins and the solution document."""

    solution: Solution
    certificate: Certificate | None
    margins: list[Margin]
    document: dict[str, Any]


def plan(scenario: Scenario, scenario_path: str | None = None, agents: int | None = None,
         progress: Callable[[dict[str, float]], None] | None = None,
         stage: Callable[[str], None] | None = None) -> Plan:
    """Compile, solve, invert and certify ``scenario``.

    ``agents`` (default ``formation.agents``) is the N of the certificate's
    distance checks.  Raises :class:`~dsl.ScenarioError` only for a scenario
    the compiler refuses (e.g. ``fit: exact`` on a curve that is not a
    polynomial of the degree).
    """
    options = SolveOptions(
        max_iter=scenario.solver.max_iter,
        max_time=scenario.solver.max_time,
        tol=scenario.solver.tol,
        options=dict(scenario.solver.options),
        progress=progress,
        stage=stage,
    )
    refined = solve_refined(scenario, options)
    solution = replace(invert(refined.nlp, refined.raw, refined.build_seconds, options.tol),
                       refinement=refined.to_dict())
    certificate = None
    if solution.status == "solved":
        options.tell("certifying")
        try:
            certificate = certify(solution, scenario, agents=agents)
        except NotDecided as error:  # a bound not decided within its patch budget
            solution = replace(solution, status="failed", diagnosis=(
                Finding(key="certificate", constraint=f"not decided: {error}"),))
        else:
            solution = judge(solution, certificate, scenario)
    margins = motion_margins(solution, scenario)
    document = solution_document(solution, scenario, scenario_path, margins,
                                 certificate=certificate)
    return Plan(solution, certificate, margins, document)
