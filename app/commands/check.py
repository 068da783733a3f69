"""``rodplan check FILE [FILE...]``: validate scenarios and run the pre-solve checks."""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Annotated, Any

import typer

from rodplan.compiler.compile import compile_scenario
from rodplan.compiler.nlp import CompiledNLP
from rodplan.compiler.presolve import edge_diagnostics
from rodplan.dsl import Diagnostic, Scenario, ScenarioError, check, load_scenario
from rodplan.dsl.models import is_sheet
from rodplan.dsl.sweep import is_sweep_file, load_sweep, variants
from rodplan.errors import BAD_INPUT

if TYPE_CHECKING:
    from rodplan.dsl.sheet import SheetScenario


def summary(file: str, scenario: Scenario | SheetScenario) -> str:
    """One line: name, rod length (or sheet size), agents, degrees, obstacles and horizon."""
    if is_sheet(scenario):
        return sheet_summary(file, scenario)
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


def sheet_summary(file: str, scenario: SheetScenario) -> str:
    """One line of a sheet: name, size, agents, degrees and obstacles."""
    count = len(scenario.obstacles)
    return (f"{file}: {scenario.name}: sheet {scenario.size[0]:.4g} x {scenario.size[1]:.4g} m, "
            f"{scenario.formation.sheet.describe_agents()}, degree "
            f"{tuple(scenario.discretization.degree)}, {count} "
            f"obstacle{'s' if count != 1 else ''}")


def _sheet_report(file: str, scenario: SheetScenario, quiet: bool,
                  diagnostics: list[Diagnostic]) -> dict[str, Any]:
    """A sheet scenario's report: the language's ``diagnostics``, then what its fitted
    edges show, and its size compiled: its JSON report."""
    from rodplan.compiler.sheet import compile_sheet
    from rodplan.compiler.sheet import edge_diagnostics as sheet_edge_diagnostics

    if not any(d.is_error for d in diagnostics):
        diagnostics = [*diagnostics, *sheet_edge_diagnostics(scenario)]
    ok = not any(d.is_error for d in diagnostics)
    size = None
    if ok:
        nlp = compile_sheet(scenario)
        size = {"variables": nlp.variables, "constraints": nlp.constraints,
                "rows": nlp.rows_by_key(), "pinned": {}}
    if not quiet:
        typer.echo(sheet_summary(file, scenario))
        if size is not None:
            typer.echo(describe_size(size))
        for diagnostic in diagnostics:
            typer.echo(diagnostic.render())
    return {"file": file, "valid": ok, "scenario": scenario.model_dump(mode="json"),
            "diagnostics": [d.to_json() for d in diagnostics], "problem": size}


def check_file(file: str) -> tuple[Scenario | None, list[Diagnostic]]:
    """Load and check one file: the scenario (``None`` if it does not load) and diagnostics."""
    try:
        scenario = load_scenario(file)
    except ScenarioError as error:
        return None, list(error.diagnostics)
    return scenario, check(scenario)


def check_sweep(file: str, echo) -> tuple[dict[str, Any] | None, list[Diagnostic]]:
    """Load a sweep file and check every variant: the counts and the invalid variants'
    diagnostics.  ``echo`` receives the variant count first (before the variants are made)."""
    try:
        loaded = load_sweep(file)
    except ScenarioError as error:
        return None, list(error.diagnostics)
    sizes = loaded.sweep.sizes()
    count = loaded.sweep.count()
    factors = " x ".join(f"{key} {size}" for key, size in sizes.items()
                         if getattr(loaded.sweep, key))
    echo(f"{file}: a sweep of {count} variant{'s' if count != 1 else ''} ({factors}) of "
         f"{loaded.sweep.scenario}")
    built = variants(loaded)
    invalid = [variant for variant in built if not variant.valid]
    diagnostics = [item for variant in invalid for item in variant.diagnostics]
    return {"variants": count, "valid": count - len(invalid), "invalid": len(invalid)}, \
        diagnostics


def check_command(
    files: Annotated[list[str], typer.Argument(help="Scenario or sweep files (YAML).",
                                               metavar="FILE...")],
    json_output: Annotated[
        bool,
        typer.Option("--json", help="Print the normalized scenarios and the diagnostics as JSON."),
    ] = False,
) -> None:
    """Validate scenario files and run the pre-solve checks; for a sweep file, every variant.

    Exits with status 0 when every file is valid (warnings and notes allowed),
    2 otherwise.
    """
    reports = [(_sweep_report if is_sweep_file(file) else _scenario_report)(file, json_output)
               for file in files]
    valid = all(report["valid"] for report in reports)
    if json_output:
        typer.echo(json.dumps({"valid": valid, "files": reports}, indent=2))
    if not valid:
        raise typer.Exit(code=BAD_INPUT)


def _sweep_report(file: str, quiet: bool) -> dict[str, Any]:
    """Check a sweep file (printing its lines unless ``quiet``): its JSON report."""
    counts, diagnostics = check_sweep(file, (lambda line: None) if quiet else typer.echo)
    ok = counts is not None and counts["invalid"] == 0 and \
        not any(d.is_error for d in diagnostics)
    if not quiet:
        if counts is not None:
            typer.echo(f"  {counts['valid']} valid, {counts['invalid']} invalid")
        for diagnostic in diagnostics:
            typer.echo(diagnostic.render())
    return {"file": file, "valid": ok, "sweep": counts,
            "diagnostics": [d.to_json() for d in diagnostics]}


def _scenario_report(file: str, quiet: bool) -> dict[str, Any]:
    """Check a scenario file, compile it for its size (printing unless ``quiet``): its
    JSON report."""
    scenario, diagnostics = check_file(file)
    if is_sheet(scenario):
        return _sheet_report(file, scenario, quiet, diagnostics)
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
    if not quiet:
        if scenario is not None:
            typer.echo(summary(file, scenario))
        if size is not None:
            typer.echo(describe_size(size))
        for diagnostic in diagnostics:
            typer.echo(diagnostic.render())
    return {"file": file, "valid": ok,
            "scenario": scenario.model_dump(mode="json") if scenario else None,
            "diagnostics": [d.to_json() for d in diagnostics], "problem": size}
