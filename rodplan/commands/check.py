"""``rodplan check FILE [FILE...]``: validate scenarios and run the pre-solve checks."""

from __future__ import annotations

import json
from typing import Annotated, Any

import typer

from compiler.compile import compile_scenario
from compiler.nlp import CompiledNLP
from compiler.presolve import edge_diagnostics
from dsl import Diagnostic, Scenario, ScenarioError, check, load_scenario


def summary(file: str, scenario: Scenario) -> str:
    """One line: name, rod length, agents, degrees, obstacles and horizon."""
    m, n = scenario.discretization.degree
    count = len(scenario.obstacles)
    time = scenario.time
    if time.is_free:
        low, high = time.bounds
        horizon = f"horizon free in [{low:g}, {high:g}] s"
    else:
        horizon = f"horizon {float(time.horizon):g} s"
    return (
        f"{file}: {scenario.name}: rod length {scenario.length:.4g} m, "
        f"{scenario.formation.agents} agents, degree ({m}, {n}), "
        f"{count} obstacle{'s' if count != 1 else ''}, {horizon}"
    )


def problem_size(nlp: CompiledNLP) -> dict[str, Any]:
    """Variables, constraint rows, and rows per scenario key, of a compiled scenario."""
    return {"variables": nlp.variables, "constraints": nlp.constraints,
            "rows": nlp.rows_by_key(), "pinned": nlp.pinned_by_key()}


def describe_size(size: dict[str, Any]) -> str:
    rows = ", ".join(f"{key} {count}" for key, count in size["rows"].items())
    pinned = ", ".join(f"{key} {count}" for key, count in size["pinned"].items())
    fixed = f" ({sum(size['pinned'].values())} fixed: {pinned})" if pinned else ""
    return (f"  problem: {size['variables']} variables{fixed}, {size['constraints']} constraint "
            f"rows ({rows})")


def check_file(file: str) -> tuple[Scenario | None, list[Diagnostic]]:
    """Load and check one file: the scenario (``None`` if it does not load) and diagnostics."""
    try:
        scenario = load_scenario(file)
    except ScenarioError as error:
        return None, list(error.diagnostics)
    return scenario, check(scenario)


def check_command(
    files: Annotated[list[str], typer.Argument(help="Scenario files (YAML).", metavar="FILE...")],
    json_output: Annotated[
        bool,
        typer.Option("--json", help="Print the normalized scenarios and the diagnostics as JSON."),
    ] = False,
) -> None:
    """Validate scenario files and run the pre-solve checks.

    Exits with status 0 when every file is valid (warnings and notes allowed),
    2 otherwise.
    """
    valid = True
    reports: list[dict[str, Any]] = []
    for file in files:
        scenario, diagnostics = check_file(file)
        ok = scenario is not None and not any(d.is_error for d in diagnostics)
        size = None
        if ok:
            try:
                size = problem_size(compile_scenario(scenario))
            except ScenarioError as error:
                diagnostics, ok = [*diagnostics, *error.diagnostics], False
            else:
                diagnostics = [*diagnostics, *edge_diagnostics(scenario)]
                ok = not any(d.is_error for d in diagnostics)
        valid = valid and ok
        if json_output:
            reports.append(
                {
                    "file": file,
                    "valid": ok,
                    "scenario": scenario.model_dump(mode="json") if scenario else None,
                    "diagnostics": [d.to_json() for d in diagnostics],
                    "problem": size,
                }
            )
            continue
        if scenario is not None:
            typer.echo(summary(file, scenario))
        if size is not None:
            typer.echo(describe_size(size))
        for diagnostic in diagnostics:
            typer.echo(diagnostic.render())
    if json_output:
        typer.echo(json.dumps({"valid": valid, "files": reports}, indent=2))
    if not valid:
        raise typer.Exit(code=2)
