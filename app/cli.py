"""The ``rodplan`` command line: it only composes the pipeline's pure steps."""

from __future__ import annotations

import importlib
import os
import signal
import sys
from typing import TYPE_CHECKING

from rodplan._version import __version__

if TYPE_CHECKING:
    import typer

COMMANDS: dict[str, str] = {
    "check": "rodplan.commands.check:check_command",
    "schema": "rodplan.commands.schema:schema_command",
    "solve": "rodplan.commands.solve:solve_command",
    "export": "rodplan.commands.export:export_command",
    "record": "rodplan.commands.record:record_command",
    "replay": "rodplan.commands.replay:replay_command",
    "verify": "rodplan.commands.verify:verify_command",
    "sweep": "rodplan.commands.sweep:sweep_command",
    "simulate": "rodplan.commands.simulate:simulate_command",
}
"""Every command, by name: the function that implements it (imported when needed)."""


def _print_version(value: bool) -> None:
    import typer

    if value:
        typer.echo(f"rodplan {__version__}")
        raise typer.Exit()


def _root_callback():
    """The app's root callback (made on first use: ``main`` installs its signal handlers
    before anything as heavy as typer is imported)."""
    import typer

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

    return _root


def build_app(names: tuple[str, ...] = tuple(COMMANDS)) -> typer.Typer:
    """The typer application with the commands ``names`` (all by default).

    The console script registers only the command it runs, so ``rodplan solve``
    does not import what ``sweep`` or ``export`` need; ``rodplan --help`` and
    ``rodplan.cli.app`` have them all.
    """
    import typer

    app = typer.Typer(
        name="rodplan",
        help=(
            "Plan certified-safe motion for large formations (drone swarms, convoys): "
            "the whole formation is one Cosserat rod, every field a Bernstein surface, "
            "so the problem does not grow with the number of agents."
        ),
        no_args_is_help=True,
        context_settings={"help_option_names": ["-h", "--help"]},
        add_completion=False,
        pretty_exceptions_enable=False,
    )
    from rodplan.errors import exits

    app.callback()(_root_callback())
    for name in names:  # each command's user errors become their exit status in one place
        module, function = COMMANDS[name].split(":")
        app.command(name)(exits(getattr(importlib.import_module(module), function)))
    return app


def __getattr__(name: str):
    """``rodplan.cli.app``: the application with every command (built on first use)."""
    if name == "app":
        globals()["app"] = built = build_app()
        return built
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class Interrupted(BaseException):
    """SIGINT or SIGTERM outside a solve: unwinds (temporary files are removed) past
    click, which would turn a KeyboardInterrupt into "Aborted!" and exit 1."""

    def __init__(self, number: int) -> None:
        super().__init__(number)
        self.number = number


def _interrupted(number: int, frame: object) -> None:
    raise Interrupted(number)


class QuietPipe:
    """A text stream whose reader may go away: after a broken pipe (``rodplan verify x |
    head -1``) further output is dropped, so the command ends with its own exit status
    (click would exit 1, and Python would print an error at exit)."""

    def __init__(self, stream) -> None:
        self._stream = stream
        self.broken = False

    def _drop(self) -> None:
        self.broken = True
        try:  # the interpreter's last flush at exit must not fail either
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, self._stream.fileno())
            os.close(devnull)
        except (OSError, ValueError, AttributeError):
            pass

    def write(self, text: str) -> int:
        if not self.broken:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._drop()
        return len(text)

    def flush(self) -> None:
        if not self.broken:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._drop()

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


def main() -> None:
    """Entry point of the ``rodplan`` console script.

    SIGINT and SIGTERM end any command with one line and the shell's status for
    the signal (130, 143), never a traceback, from start-up on; ``solve``
    handles them itself while it solves (its earlier files stay as they were).
    """
    for number in (signal.SIGINT, signal.SIGTERM):
        signal.signal(number, _interrupted)
    sys.stdout = QuietPipe(sys.stdout)
    sys.stderr = QuietPipe(sys.stderr)
    try:
        command = sys.argv[1] if len(sys.argv) > 1 else None
        build_app((command,) if command in COMMANDS else tuple(COMMANDS))()
    except (Interrupted, KeyboardInterrupt) as error:
        number = error.number if isinstance(error, Interrupted) else signal.SIGINT
        sys.stderr.write("\ninterrupted\n")
        sys.stderr.flush()
        raise SystemExit(128 + number) from None
