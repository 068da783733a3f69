"""The pure steps of one plan, composed once for ``rodplan solve`` and ``rodplan sweep``.

compile -> solve (refining the patches with ``split: auto``, ``solvers.refine``) ->
invert -> certify -> judge (-> once more with rows for every pair of a separation that
the certificate found too close) -> dense margins -> document.
Nothing here writes a file or prints; the commands do.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

from rodplan.compiler.bernstein import NotDecided
from rodplan.compiler.terms import separation
from rodplan.dsl import Scenario
from rodplan.solvers.backends import SolveOptions
from rodplan.solvers.certificate import Certificate, certify, judge
from rodplan.solvers.findings import Finding
from rodplan.solvers.margins import Margin, motion_margins
from rodplan.solvers.refine import Refined, solve_refined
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

    A ``formation.separation`` first gets rows for the pairs close along the rod
    (``compiler.terms.separation``, ``pairs="near"``); when the certificate then
    finds two agents too close (a rod that bent or folded), the scenario is
    solved again with rows for every pair (``pairs="every"``) within what is left
    of ``solver.max_time``, and that plan is the one certified and returned (its
    ``refinement`` lists the rounds of both solves).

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
    began = time.perf_counter()
    refined = solve_refined(scenario, options)
    solution, certificate = _certified(refined, scenario, options, agents)
    if _too_close(solution, scenario):
        # the first solve's rows keep the pairs close along the rod apart; a rod
        # that bends or folds brought others together: every pair gets rows
        options.tell("separating every pair (the certificate found two agents too close)")
        spent = time.perf_counter() - began
        if options.max_time is None or spent < options.max_time:
            remaining = None if options.max_time is None else options.max_time - spent
            again = solve_refined(scenario, replace(options, max_time=remaining), pairs="every")
            refined = again.after(refined)
            solution, certificate = _certified(refined, scenario, options, agents)
    margins = motion_margins(solution, scenario)
    document = solution_document(solution, scenario, scenario_path, margins,
                                 certificate=certificate)
    return Plan(solution, certificate, margins, document)


def _certified(refined: Refined, scenario: Scenario, options: SolveOptions,
               agents: int | None) -> tuple[Solution, Certificate | None]:
    """The solution of a solve, with its certificate and judged (when it solved)."""
    solution = replace(invert(refined.nlp, refined.raw, refined.build_seconds, options.tol),
                       refinement=refined.to_dict())
    if solution.status != "solved":
        return solution, None
    options.tell("certifying")
    try:
        certificate = certify(solution, scenario, agents=agents)
    except NotDecided as error:  # a bound not decided within its patch budget
        return replace(solution, status="failed", diagnosis=(
            Finding(key="certificate", constraint=f"not decided: {error}"),)), None
    return judge(solution, certificate, scenario), certificate


def _too_close(solution: Solution, scenario: Scenario) -> bool:
    """Whether a plan solved with the first solve's rows (``pairs: near``) failed its
    certificate on ``formation.separation`` where rows for every pair would hold it."""
    refinement = solution.refinement or {}
    return (solution.status == "failed" and refinement.get("pairs") == "near"
            and any(finding.key == "formation.separation" for finding in solution.diagnosis)
            and (separation.scenario_gaps(scenario, "every")
                 != separation.scenario_gaps(scenario, "near")
                 or separation.far_pairs_needed(scenario, "every")))
