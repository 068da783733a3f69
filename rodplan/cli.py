"""The ``rodplan`` command line: it only composes the pipeline's pure steps."""

from __future__ import annotations

import typer

from rodplan._version import __version__
from rodplan.commands.check import check_command
from rodplan.commands.export import export_command
from rodplan.commands.record import record_command
from rodplan.commands.replay import replay_command
from rodplan.commands.schema import schema_command
from rodplan.commands.solve import solve_command
from rodplan.commands.sweep import sweep_command
from rodplan.commands.verify import verify_command

app = typer.Typer(
    name="rodplan",
    help=(
        "Plan certified-safe motion for large formations (drone swarms, convoys): "
        "the whole formation is one Cosserat rod, every field a Bernstein surface, "
        "so the problem does not grow with the number of agents."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"rodplan {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False,
        "--version",
        callback=_print_version,
        is_eager=True,
        help="Print the version and exit.",
    ),
) -> None:
    """Plan certified-safe motion for large formations modelled as one Cosserat rod."""


app.command("check")(check_command)
app.command("schema")(schema_command)
app.command("solve")(solve_command)
app.command("export")(export_command)
app.command("record")(record_command)
app.command("replay")(replay_command)
app.command("verify")(verify_command)
app.command("sweep")(sweep_command)


def main() -> None:
    """Entry point of the ``rodplan`` console script."""
    app()
