"""``rodplan simulate SCENARIO --replan-every DT``: fly, move the obstacles, replan, record.

The closed loop is :func:`rodplan.simulate.simulate`; the recording
:func:`rodplan.simulate.record_simulation` (one ``.rrd``, written atomically,
default ``runs/<name>/simulation.rrd``).  Prints the table of replans and the
closest executed approach to each obstacle.  Exits 0 when the executed motion
kept every obstacle's margin, 3 when it did not (or the first plan did not
solve), 2 for a bad scenario or option.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from rodplan.errors import NOT_SOLVED, CommandFailed, bad_option, cannot_write
from rodplan.preflight import check_agents, check_file_target

MAX_DISTURB = 100.0
"""The largest ``--disturb`` (m/s per axis)."""


def simulate_command(
    scenario_file: Annotated[str, typer.Argument(help="A scenario file.", metavar="SCENARIO")],
    replan_every: Annotated[float, typer.Option(
        "--replan-every", help="Seconds of mission time between replans.", metavar="DT")],
    disturb: Annotated[float, typer.Option(
        "--disturb", help="Add to each moving obstacle's velocity a random vector, normal with "
                          "this standard deviation per axis (m/s); the planner learns it at "
                          "each replan.", metavar="SIGMA")] = 0.0,
    seed: Annotated[int, typer.Option("--seed", help="Seed of --disturb.")] = 0,
    agents: Annotated[int | None, typer.Option(
        "--agents", min=2, help="Agents drawn (default formation.agents).")] = None,
    out: Annotated[str | None, typer.Option(
        "-o", "--out", help="The recording (default runs/<name>/simulation.rrd).",
        metavar="FILE")] = None,
) -> None:
    """Fly a scenario in a closed loop, replanning every DT seconds, and record the run.

    Exits with 0 when the flown motion kept every obstacle's margin, 3 when it
    did not or the first plan did not solve, 2 for a bad scenario or option.
    """
    from rodplan.api import check
    from rodplan.dsl import ScenarioError, load_scenario
    from rodplan.dsl.sheet import SheetScenario
    from rodplan.simulate import MAX_REPLANS, record_simulation, replan_table, simulate

    if not (math.isfinite(replan_every) and replan_every > 0):
        raise bad_option("--replan-every", f"expected seconds > 0, found {replan_every:g}")
    if not (math.isfinite(disturb) and 0.0 <= disturb <= MAX_DISTURB):
        raise bad_option("--disturb", f"expected 0 to {MAX_DISTURB:g} m/s, found {disturb:g}")
    check_agents(agents)
    scenario = load_scenario(scenario_file)
    if isinstance(scenario, SheetScenario):  # replanning is a rod's (rodplan.Planner)
        raise CommandFailed(f"{scenario_file}: a sheet: rodplan simulate replans rods only "
                            "(solve a sheet with rodplan solve)")
    errors = [d for d in check(scenario) if d.is_error]
    if errors:
        raise ScenarioError(errors)
    target = Path(out) if out is not None else Path("runs") / scenario.name / "simulation.rrd"
    if out is None:
        target.parent.mkdir(parents=True, exist_ok=True)
    check_file_target(target, "--out", source=scenario_file)
    try:
        simulation = simulate(scenario, replan_every, disturb=disturb, seed=seed)
    except ValueError as error:
        if "did not solve" in str(error):
            raise CommandFailed(str(error), code=NOT_SOLVED) from None
        raise bad_option("--replan-every", str(error)) from None
    for line in replan_table(simulation):
        typer.echo(line)
    for obstacle, clearance in zip(scenario.obstacles, simulation.clearance, strict=True):
        margin = scenario.obstacle_margin(obstacle)
        name = obstacle.name or f"obstacles[{scenario.obstacles.index(obstacle)}]"
        verdict = "ok" if clearance >= margin - 1e-9 else "VIOLATED"
        typer.echo(f"closest approach to {name}: {clearance:.4g} m (margin {margin:g} m) "
                   f"{verdict}")
    try:
        record_simulation(simulation, target, agents=agents)
    except OSError as error:
        raise cannot_write(target, error) from None
    typer.echo(f"wrote {target} ({len(simulation.replans)} replans, at most {MAX_REPLANS})")
    if not simulation.clear:
        raise typer.Exit(code=NOT_SOLVED)
