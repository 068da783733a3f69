"""Shared fixtures: the shipped scenarios, loaded and optionally re-discretized."""

from __future__ import annotations

from pathlib import Path

import pytest

from rodplan.dsl import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.fixture
def load_case():
    """``load_case(name, **discretization)``: a shipped scenario, with discretization changes."""

    def load(name: str, **discretization):
        scenario = load_scenario(SCENARIOS / f"{name}.yaml")
        if discretization:
            scenario = scenario.model_copy(update={
                "discretization": scenario.discretization.model_copy(update=discretization)})
        return scenario

    return load


@pytest.fixture(scope="session")
def case1_solved():
    """The paper's Case 1 solved at degree (4, 4) once per run: ``(solution, scenario)``.

    Frozen data; tests that need a variant make one with ``dataclasses.replace``.
    """
    from rodplan.compiler.compile import compile_scenario
    from rodplan.solvers.backends import SolveOptions, solve
    from rodplan.solvers.solution import invert

    scenario = load_scenario(SCENARIOS / "paper_case1_ellipse.yaml")
    scenario = scenario.model_copy(update={
        "discretization": scenario.discretization.model_copy(update={"degree": (4, 4)})})
    nlp = compile_scenario(scenario)
    solution = invert(nlp, solve(nlp, "ipopt", SolveOptions()))
    assert solution.status == "solved"
    return solution, scenario


@pytest.fixture
def strict_rerun():
    """Make rerun raise on data it cannot log instead of warning and dropping it."""
    import rerun as rr

    previous = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(previous)


def check_report(name: str) -> str:
    """What ``rodplan check`` prints for the scenario file ``name``, built from the library
    alone: the errors, or the summary line and the diagnostics (the golden files' text)."""
    from rodplan.commands.check import summary
    from rodplan.dsl import ScenarioError, check
    from rodplan.dsl.sheet import SheetScenario, check_sheet

    try:
        scenario = load_scenario(name)
    except ScenarioError as error:
        return "\n".join(d.render() for d in error.diagnostics) + "\n"
    checked = check_sheet(scenario) if isinstance(scenario, SheetScenario) else check(scenario)
    return "\n".join([summary(name, scenario), *(d.render() for d in checked)]) + "\n"


@pytest.fixture(name="check_report")
def check_report_fixture():
    """:func:`check_report`, for the golden-file tests."""
    return check_report


@pytest.fixture(scope="session")
def sheet_dome_plan():
    """``scenarios/sheet_dome.yaml`` planned once (``rodplan.sheets.plan_sheet``)."""
    from rodplan.sheets import plan_sheet

    return plan_sheet(load_scenario(SCENARIOS / "sheet_dome.yaml"))
