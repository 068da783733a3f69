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
from collections.abc import Callable, Mapping, Sequence
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rodplan.compiler.presolve import edge_diagnostics
from rodplan.dsl import Diagnostic, Scenario, ScenarioError, load_scenario, loads_scenario
from rodplan.dsl import check as check_language
from rodplan.dsl.loader import validate_data
from rodplan.dsl.models import is_sheet
from rodplan.dsl.yaml_source import SourceMap
from rodplan.interrupts import interrupt_flag
from rodplan.pipeline import Plan
from rodplan.pipeline import plan as plan_scenario
from rodplan.planner import Planner, Replan, State
from rodplan.solvers.certificate import TOL, Certificate, certify
from rodplan.solvers.solution import Solution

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
    (what ``rodplan check`` reports): errors, warnings and notes (a sheet's: those of
    :func:`dsl.sheet.check_sheet`, then of :func:`compiler.sheet.edge_diagnostics`)."""
    diagnostics = check_language(scenario)
    if not any(d.is_error for d in diagnostics):
        if is_sheet(scenario):
            from rodplan.compiler.sheet import edge_diagnostics as sheet_edge_diagnostics

            diagnostics = [*diagnostics, *sheet_edge_diagnostics(scenario)]
        else:
            diagnostics = [*diagnostics, *edge_diagnostics(scenario)]
    return diagnostics


def plan(scenario: Scenario, *, agents: int | None = None,
         progress: Callable[[dict[str, float]], None] | None = None,
         stage: Callable[[str], None] | None = None,
         **overrides: Any) -> Plan:
    """Compile, solve and certify ``scenario`` (with :func:`with_overrides` ``overrides``).

    Raises :class:`ScenarioError` for a scenario that :func:`check` refuses;
    a solve that fails is ``plan.solution.status`` with its diagnosis.
    ``progress`` is called with ``iteration``, ``objective``, ``violation``
    and ``elapsed`` after each solver iteration, ``stage`` with a few words as each
    stage begins (compiling, deriving, solving, certifying).  Ctrl-C or SIGTERM (in the
    main thread) stops the solver at its next iteration and raises
    ``KeyboardInterrupt`` once it has returned (:mod:`rodplan.interrupts`).

    A sheet's scenario (``formation: {sheet: ...}``) gives a
    :class:`rodplan.sheets.SheetPlan` (``plan.status``, ``plan.solution`` a
    :class:`~solvers.sheet_solution.SheetSolution`, ``plan.certificate``); it takes no
    ``agents`` or overrides (its grid and degrees are in the scenario).
    """
    if is_sheet(scenario):
        return _plan_sheet(scenario, agents, overrides)
    if overrides:
        scenario = with_overrides(scenario, **overrides)
    errors = [d for d in check(scenario) if d.is_error]
    if errors:
        raise ScenarioError(errors)
    with interrupt_flag() as flag:
        result = plan_scenario(scenario, scenario.source_file, agents=agents, progress=progress,
                               stage=stage)
    if flag["interrupted"]:
        raise KeyboardInterrupt
    return result


def _plan_sheet(scenario, agents: int | None, overrides: dict[str, Any]):
    """:func:`plan` of a sheet: checked, then ``rodplan.sheets.plan_sheet``."""
    from rodplan.sheets import plan_sheet

    if agents is not None or overrides:
        given = ", ".join(["agents"] * (agents is not None) + sorted(overrides))
        raise TypeError(f"{given}: not for a sheet (set formation.sheet.agents and "
                        "discretization in the scenario)")
    errors = [d for d in check(scenario) if d.is_error]
    if errors:
        raise ScenarioError(errors)
    with interrupt_flag() as flag:
        result = plan_sheet(scenario)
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
    verify`` prints): ``certificate.passed`` and one entry per judged constraint.  For a
    sheet (a :class:`~solvers.sheet_solution.SheetSolution` and its scenario), the
    :class:`~solvers.sheet_certificate.SheetCertificate` (``certified``, ``findings``)."""
    if is_sheet(scenario):
        from rodplan.solvers.sheet_certificate import certify_sheet

        if agents is not None:
            raise TypeError("agents: not for a sheet (its agents are the scenario's)")
        return certify_sheet(scenario, solution.r, solution.theta, solution.horizon)
    return certify(solution, scenario, agents=agents, tol=tol)


def read(path: str | os.PathLike[str], *, unverified: bool = False) -> tuple[Solution,
                                                                               Scenario]:
    """The plan in a solution file and its scenario, re-certified (the file is untrusted); a
    sheet's file gives a :class:`~solvers.sheet_solution.SheetSolution` and its scenario.

    Raises :class:`solvers.solution_file.SolutionFileError` for a malformed
    file and :class:`rodplan.trusted.PlanRefused` when the recomputed
    certificate fails, unless ``unverified``.
    """
    from rodplan.solvers.sheet_solution import SHEET_FORMAT
    from rodplan.solvers.solution_file import FORMAT, load_document
    from rodplan.trusted import PlanRefused, recertify, sheet_certified

    document = load_document(path, (FORMAT, SHEET_FORMAT))  # read once, validated once
    certified = sheet_certified if document.get("format") == SHEET_FORMAT else recertify
    try:
        checked = certified(document, str(path))
    except PlanRefused as error:
        if not unverified or error.plan is None:
            raise
        checked = error.plan  # validated, its certificate failed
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

    if is_sheet(scenario):  # ``result`` is plan()'s SheetPlan
        from rodplan.sheets import write_sheet_set

        if agents is not None:
            raise TypeError("agents: not for a sheet (its agents are the scenario's)")
        with Outputs.open(folder) as outputs:
            written, _ = write_sheet_set(outputs, result, RATE if rate is None else rate,
                                         record)
        return written
    with Outputs.open(folder) as outputs:
        written, _ = write_set(outputs, result, scenario,
                               agents if agents is not None else scenario.formation.agents,
                               RATE if rate is None else rate, record)
    return written


@dataclass(frozen=True)
class Saved:
    """What :func:`solve_into` made: the plan, the files written and what to know of them
    (a failed plan kept apart from the solved one, a recording not written ...)."""

    plan: Plan
    folder: Path
    written: tuple[Path, ...]
    notes: tuple[str, ...]


class NotSaved(Exception):
    """The output set could not be written (a full disk, a folder taken away): the folder is
    as it was; ``plan`` is the plan made, if the solve got that far."""

    def __init__(self, reason: str, folder: Path, plan: Plan | None) -> None:
        super().__init__(reason)
        self.reason, self.folder, self.plan = reason, folder, plan


class Stopped(KeyboardInterrupt):
    """SIGINT or SIGTERM during :func:`solve_into`: ``signal`` is its number, ``committed``
    whether the run's files had been written (else the folder is as it was)."""

    def __init__(self, signal: int, committed: bool, folder: Path) -> None:
        super().__init__(signal)
        self.signal, self.committed, self.folder = signal, committed, folder


def solve_into(scenario: Scenario, folder: str | os.PathLike[str], *,
               agents: int | None = None, rate: float | None = None, record: bool = True,
               progress: Callable[[dict[str, float]], None] | None = None,
               stage: Callable[[str], None] | None = None,
               diagnostics: Sequence[Diagnostic] | None = None, table: str = "auto") -> Saved:
    """What ``rodplan solve`` does: check, plan, and write the output set into ``folder``.

    The folder is opened (and locked) before the solve, so a folder that
    cannot take the files is refused before any work
    (:class:`~rodplan.outputs.OutputError`); the files are then written as
    one unit (:mod:`rodplan.outputs`).  ``diagnostics`` are the scenario's
    :func:`check` findings when the caller has them (they are not computed
    again); an error among them is a :class:`ScenarioError`.  ``table`` is the
    agent table's format (``auto``, ``csv`` or ``parquet``; see
    :func:`rodplan.outputs.write_set`).  Raises
    :class:`NotSaved` when the files cannot be written and :class:`Stopped`
    after SIGINT or SIGTERM; a solve that fails is the plan's status.
    """
    from rodplan.agents import RATE
    from rodplan.outputs import write_set
    from rodplan.solvers.backends import UnknownBackend, backend

    errors = [d for d in (check(scenario) if diagnostics is None else diagnostics)
              if d.is_error]
    if errors:
        raise ScenarioError(errors)
    try:
        backend(scenario.solver.name)
    except UnknownBackend as error:
        where = scenario.position(("solver", "name"))
        raise ScenarioError([Diagnostic(
            "error", str(error), ("solver", "name"), where.file if where else PYTHON_SOURCE,
            where.line if where else None, where.column if where else None)]) from None
    folder = Path(folder)
    count = agents if agents is not None else scenario.formation.agents
    with writing_run(folder) as (outputs, flag, held):
        planned = held["plan"] = plan_scenario(scenario, scenario.source_file, agents=count,
                                               progress=progress, stage=stage)
        if flag["interrupted"]:
            raise KeyboardInterrupt
        if stage is not None:
            stage("writing")
        written, notes = write_set(outputs, planned, scenario, count,
                                   RATE if rate is None else rate, record=record, table=table)
    return Saved(planned, folder, tuple(written), tuple(notes))


@contextmanager
def writing_run(folder: Path):
    """One run's output set into ``folder``, as ``rodplan solve`` writes it (rods and sheets
    alike): the folder opened (and locked) before any work, SIGINT and SIGTERM held as a
    flag, and what goes wrong inside mapped to :class:`Stopped` (an interrupt) or
    :class:`NotSaved` (files that cannot be written, with the plan the body put in
    ``held["plan"]``).  Yields ``(outputs, flag, held)``.

    Signals wait while the folder's staging area is made and handed to its cleanup: an
    interrupt in between left a stage behind (once in about 60 runs of
    ``tests/rodplan/test_solve_faults.py``).  ``Outputs.open``'s own refusal
    (:class:`~rodplan.outputs.OutputError`) comes out as it is.
    """
    from rodplan.outputs import OutputError, Outputs, signals_held

    held: dict[str, Any] = {"plan": None}
    with ExitStack() as stack:
        flag = stack.enter_context(interrupt_flag())
        try:
            with signals_held():  # its handlers only remember; the flag's are back after
                outputs = stack.enter_context(Outputs.open(folder))
        except KeyboardInterrupt:  # one that came meanwhile, delivered as the hold ends
            raise Stopped(flag["signal"], False, folder) from None
        try:
            yield outputs, flag, held
        except KeyboardInterrupt:
            raise Stopped(flag["signal"], outputs.committed, folder) from None
        except (OutputError, OSError) as error:
            reason = str(error) if isinstance(error, OutputError) else \
                f"{folder}: cannot write: {error.strerror or error}"
            raise NotSaved(reason, folder, held["plan"]) from None


def export(solution: Solution, path: str | os.PathLike[str], *, agents: int,
           rate: float | None = None, times: Any = None, format: str = "csv",
           tol: float = 1e-4, yaw_tol: float = 1e-3, max_pieces: int = 31) -> Path:
    """Write ``agents`` agents' trajectories to ``path`` as ``rodplan export`` does.

    ``format`` is ``csv``, ``json``, ``npz`` (one file, at ``times`` seconds or
    ``rate`` samples per second; default 20) or ``bernstein`` (a folder of
    ``agent-<i>.json``, each the exact Bezier curve of one agent) or
    ``crazyswarm`` (a folder of Crazyswarm tables within the proved ``tol`` m and
    ``yaw_tol`` rad, in at most ``max_pieces`` pieces; :mod:`rodplan.crazyswarm`,
    whose ``TooManyPieces`` says when they cannot be met).  Sizes are checked
    before anything is sampled.  The plan is not re-certified here: a
    plan from :func:`plan` carries its certificate, one from :func:`read` was
    re-certified on reading.
    """
    from rodplan.agents import RATE, check_table, sample_count, sample_times
    from rodplan.crazyswarm import ROW_NUMBERS
    from rodplan.exports import FORMATS, write_agents, write_bernstein, write_crazyswarm

    if format not in FORMATS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, not {format!r}")
    path = Path(path)
    if format == "bernstein":
        check_table(int(agents), solution.degree[1] + 1)
        write_bernstein(path, solution, int(agents))
        return path
    if format == "crazyswarm":
        check_table(int(agents), int(max_pieces) * ROW_NUMBERS)
        write_crazyswarm(path, solution, int(agents), tol, yaw_tol, int(max_pieces))
        return path
    if times is None:
        per_second = RATE if rate is None else float(rate)
        check_table(int(agents), sample_count(solution.horizon, per_second))
        times = sample_times(solution.horizon, per_second)
    times = np.atleast_1d(np.asarray(times, dtype=float))
    check_table(int(agents), times.size)
    if times.size and (not np.all(np.isfinite(times)) or times.min() < 0
                       or times.max() > solution.horizon):
        raise ValueError(f"times must lie in [0, {solution.horizon:g}] s")
    write_agents(path, solution, int(agents), times, format)
    return path


def record(solution: Solution, scenario: Scenario, path: str | os.PathLike[str], *,
           agents: int | None = None, rate: float | None = None,
           certificate: Certificate | None = None) -> Path:
    """A rerun recording (``.rrd``) of the plan at ``path`` (see :mod:`rodplan.recording`;
    a sheet's: :func:`rodplan.sheets.record_sheet`)."""
    from rodplan.agents import RATE
    from rodplan.recording import record as record_plan

    if is_sheet(scenario):
        from rodplan.sheets import record_sheet

        return record_sheet(solution, scenario, Path(path))

    return record_plan(solution, scenario, path, agents=agents,
                       rate=RATE if rate is None else rate, certificate=certificate)


__all__ = ["PYTHON_SOURCE", "NotSaved", "Plan", "Planner", "Replan", "Saved", "State", "Stopped",
           "check", "export", "load", "loads", "plan", "read", "record", "sample", "save",
           "scenario", "solve_into", "verify", "with_overrides"]
