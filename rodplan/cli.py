"""The ``rodplan`` command line: it only composes the pipeline's pure steps."""

from __future__ import annotations

import importlib
import sys

import typer

from rodplan._version import __version__

COMMANDS: dict[str, str] = {
    "check": "rodplan.commands.check:check_command",
    "schema": "rodplan.commands.schema:schema_command",
    "solve": "rodplan.commands.solve:solve_command",
    "export": "rodplan.commands.export:export_command",
    "record": "rodplan.commands.record:record_command",
    "replay": "rodplan.commands.replay:replay_command",
    "verify": "rodplan.commands.verify:verify_command",
    "sweep": "rodplan.commands.sweep:sweep_command",
}
"""Every command, by name: the function that implements it (imported when needed)."""


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"rodplan {__version__}")
        raise typer.Exit()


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


def build_app(names: tuple[str, ...] = tuple(COMMANDS)) -> typer.Typer:
    """The typer application with the commands ``names`` (all by default).

    The console script registers only the command it runs, so ``rodplan solve``
    does not import what ``sweep`` or ``export`` need; ``rodplan --help`` and
    ``rodplan.cli.app`` have them all.
    """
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
    app.callback()(_root)
    for name in names:
        module, function = COMMANDS[name].split(":")
        app.command(name)(getattr(importlib.import_module(module), function))
    return app


def __getattr__(name: str):
    """``rodplan.cli.app``: the application with every command (built on first use)."""
    if name == "app":
        globals()["app"] = built = build_app()
        return built
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def main() -> None:
    """Entry point of the ``rodplan`` console script."""
    command = sys.argv[1] if len(sys.argv) > 1 else None
    build_app((command,) if command in COMMANDS else tuple(COMMANDS))()
