"""The Python API: the pipeline's pure steps as functions, validated as the files are.

::

    import rodplan

    scenario = rodplan.scenario({                # or rodplan.load("case.yaml")
        "formations": {"initial": {"line": {"start": [0, 0, 0], "end": [0, 0, 0.24]}},
                       "final": {"line": {"start": [1, 0, 0], "end": [1, 0, 0.24]}}},
        "bounds": {"strain": [0.7, 2.25], "bending": 1.55, "speed": 0.35,
                   "angular_rate": 2.5},
    })
    result = rodplan.plan(scenario, degree=(4, 4))   # compile, solve, certify
    result.solution.status                           # "solved"
    data = rodplan.sample(result.solution, agents=5, times=[0.0, 0.5])
    rodplan.save(result, scenario, "runs/mine")      # solution.json, agents.csv, recording.rrd

Every user mistake is a :class:`dsl.ScenarioError` whose diagnostics name the
key path (and, for a file, its line); a solver failure is a status of the
returned plan, never an exception.  Nothing here prints.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from compiler.presolve import edge_diagnostics
from dsl import Diagnostic, Scenario, ScenarioError, load_scenario, loads_scenario
from dsl import check as check_language
from dsl.loader import validate_data
from dsl.yaml_source import SourceMap
from rodplan.interrupts import interrupt_flag
from rodplan.pipeline import Plan
from rodplan.pipeline import plan as plan_scenario
from solvers.certificate import TOL, Certificate, certify
from solvers.solution import Solution

PYTHON_SOURCE = "<python>"
"""The file name of a scenario built in Python, as its diagnostics show it."""


def load(path: str | os.PathLike[str]) -> Scenario:
    """The scenario in the YAML file ``path`` (:class:`ScenarioError` with every error)."""
    return load_scenario(path)


def loads(text: str, filename: str = "<string>") -> Scenario:
    """The scenario in the YAML ``text`` (named ``filename`` in diagnostics)."""
    return loads_scenario(text, filename=filename)


def scenario(data: Mapping[str, Any]) -> Scenario:
    """A scenario built in Python from the same keys as a file, validated the same way.

    ``data`` is what a scenario file would hold (nested dicts and lists;
    numbers or expression strings such as ``"pi/2"`` and ``"90deg"``).
    Raises :class:`ScenarioError` whose diagnostics name the key paths.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError([Diagnostic("error", "the top level is not a mapping", (),
                                        PYTHON_SOURCE, found=type(data).__name__,
                                        expected="a mapping of the scenario's keys")])
    return validate_data(dict(data), SourceMap(PYTHON_SOURCE))


def with_overrides(scenario: Scenario, *, degree: tuple[int, int] | None = None,
                   elevate: int | tuple[int, int] | None = None,
                   split: str | tuple[int, int] | None = None, solver: str | None = None,
                   max_time: float | None = None) -> Scenario:
    """A new scenario with other discretization or solver choices, validated as in a file
    (``degree=(0, -3)`` is a :class:`ScenarioError` at ``discretization.degree``).

    The given scenario is not changed; a scenario loaded from a file keeps its
    source, so errors still name the file.
    """
    data = scenario.model_dump(mode="json")
    discretization = {key: value for key, value in
                      (("degree", degree), ("elevate", elevate), ("split", split))
                      if value is not None}
    solver_update = {key: value for key, value in (("name", solver), ("max_time", max_time))
                     if value is not None}
    if not discretization and not solver_update:
        return scenario
    data["discretization"] = {**data["discretization"], **_plain(discretization)}
    data["solver"] = {**data["solver"], **solver_update}
    source = scenario.source if scenario.source is not None else SourceMap(PYTHON_SOURCE)
    return validate_data(data, source)


def _plain(values: dict[str, Any]) -> dict[str, Any]:
    return {key: list(value) if isinstance(value, tuple) else value
            for key, value in values.items()}


def check(scenario: Scenario) -> list[Diagnostic]:
    """The language checks and, when they pass, the pre-solve proofs of infeasibility
    (what ``rodplan check`` reports): errors, warnings and notes."""
    diagnostics = check_language(scenario)
    if not any(d.is_error for d in diagnostics):
        diagnostics = [*diagnostics, *edge_diagnostics(scenario)]
    return diagnostics


def plan(scenario: Scenario, *, agents: int | None = None,
         progress: Callable[[dict[str, float]], None] | None = None,
         **overrides: Any) -> Plan:
    """Compile, solve and certify ``scenario`` (with :func:`with_overrides` ``overrides``).

    Raises :class:`ScenarioError` for a scenario that :func:`check` refuses;
    a solve that fails is ``plan.solution.status`` with its diagnosis.
    ``progress`` is called with ``iteration``, ``objective``, ``violation``
    and ``elapsed`` after each solver iteration.  Ctrl-C or SIGTERM (in the
    main thread) stops the solver at its next iteration and raises
    ``KeyboardInterrupt`` once it has returned (:mod:`rodplan.interrupts`).
    """
    if overrides:
        scenario = with_overrides(scenario, **overrides)
    errors = [d for d in check(scenario) if d.is_error]
    if errors:
        raise ScenarioError(errors)
    with interrupt_flag() as flag:
        result = plan_scenario(scenario, scenario.source_file, agents=agents, progress=progress)
    if flag["interrupted"]:
        raise KeyboardInterrupt
    return result


def sample(solution: Solution, agents: int, times: Any) -> dict[str, np.ndarray]:
    """Each of ``agents`` evenly spaced agents at ``times`` (seconds): arrays ``s`` (N,),
    ``position``, ``velocity`` (world, N x T x 3), ``quaternion`` ([x, y, z, w],
    N x T x 4) and ``body_rate`` (N x T x 3)."""
    from rodplan.agents import check_table

    times = np.atleast_1d(np.asarray(times, dtype=float))
    check_table(int(agents), times.size)
    if times.size and (not np.all(np.isfinite(times)) or times.min() < 0
                       or times.max() > solution.horizon):
        raise ValueError(f"times must lie in [0, {solution.horizon:g}] s")
    return solution.agents(int(agents), times)


def verify(solution: Solution, scenario: Scenario, *, agents: int | None = None,
           tol: float = TOL) -> Certificate:
    """The certificate of ``solution`` for ``scenario`` on the continuum (what ``rodplan
    verify`` prints): ``certificate.passed`` and one entry per judged constraint."""
    return certify(solution, scenario, agents=agents, tol=tol)


def read(path: str | os.PathLike[str], *, unverified: bool = False) -> tuple[Solution,
                                                                               Scenario]:
    """The plan in a solution file and its scenario, re-certified (the file is untrusted).

    Raises :class:`solvers.solution_file.SolutionFileError` for a malformed
    file and :class:`rodplan.trusted.PlanRefused` when the recomputed
    certificate fails, unless ``unverified``.
    """
    from rodplan.trusted import PlanRefused, read_plan, recertify

    plan_read = read_plan(path)
    try:
        checked = recertify(plan_read.document, str(path))
    except PlanRefused:
        if not unverified:
            raise
        checked = plan_read
    return checked.solution, checked.scenario


def save(result: Plan, scenario: Scenario, folder: str | os.PathLike[str], *,
         agents: int | None = None, rate: float | None = None,
         record: bool = True) -> list[Path]:
    """Write a plan's output set into ``folder`` as ``rodplan solve`` does, as one unit
    (:mod:`rodplan.outputs`): ``solution.json``, ``agents.csv`` (when solved) and
    ``recording.rrd``.  Returns the paths written (a failed plan, into a folder holding
    a solved one, goes to its ``failed/`` subfolder)."""
    from rodplan.agents import RATE
    from rodplan.outputs import Outputs, write_set

    with Outputs.open(folder) as outputs:
        written, _ = write_set(outputs, result, scenario,
                               agents if agents is not None else scenario.formation.agents,
                               RATE if rate is None else rate, record)
    return written


def record(solution: Solution, scenario: Scenario, path: str | os.PathLike[str], *,
           agents: int | None = None, rate: float | None = None,
           certificate: Certificate | None = None) -> Path:
    """A rerun recording (``.rrd``) of the plan at ``path`` (see :mod:`rodplan.recording`)."""
    from rodplan.agents import RATE
    from rodplan.recording import record as record_plan

    return record_plan(solution, scenario, path, agents=agents,
                       rate=RATE if rate is None else rate, certificate=certificate)


__all__ = ["PYTHON_SOURCE", "Plan", "check", "load", "loads", "plan", "read", "record",
           "sample", "save", "scenario", "verify", "with_overrides"]
