r"""The one boundary between what went wrong and the exit status a command ends with.

Commands and the helpers they share raise; they do not print and exit.  Every
command is wrapped by :func:`exits` (``rodplan.cli.build_app`` does it), which
turns the errors a user can cause into their message on stderr and an exit
status, once, here:

==========================================  =====  ==========================
error                                       exit   what it means
==========================================  =====  ==========================
:class:`CommandFailed`                      its    a refused option, file or
                                            code   folder, or a plan not used
:class:`~rodplan.dsl.ScenarioError`         2      a scenario's mistakes
:class:`~rodplan.solvers.solution_file.\    2      a malformed solution file
SolutionFileError`
:class:`~rodplan.outputs.OutputError`       2      an output folder not usable
:class:`~rodplan.recording.RecordingError`  3      a plan that cannot be drawn
==========================================  =====  ==========================

Anything else is a bug of ours and keeps its traceback.  The statuses a
command ends with on purpose (3: not solved, or a certificate that fails;
128 + n: signal n) are :data:`NOT_SOLVED` and ``rodplan.interrupts``.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable
from typing import Any, TypeVar

BAD_INPUT = 2
"""A bad scenario, file, option or output folder: nothing was solved or written."""
NOT_SOLVED = 3
"""A plan that is not solved, or whose certificate fails (or cannot be decided)."""

USER_ERRORS: tuple[tuple[str, str, int], ...] = (
    ("rodplan.dsl.errors", "ScenarioError", BAD_INPUT),
    ("rodplan.solvers.solution_file", "SolutionFileError", BAD_INPUT),
    ("rodplan.outputs", "OutputError", BAD_INPUT),
    ("rodplan.recording", "RecordingError", NOT_SOLVED),
)
"""``(module, exception, exit status)``: the errors a user can cause, beside
:class:`CommandFailed`.  Looked up in ``sys.modules`` only: an exception of a
module not imported cannot have been raised, and the command line stays lazy."""


class CommandFailed(Exception):
    """A command ends with ``lines`` on stderr and exit status ``code``."""

    def __init__(self, *lines: str, code: int = BAD_INPUT) -> None:
        super().__init__("\n".join(lines))
        self.lines = lines
        self.code = code


def bad_option(option: str, message: str) -> CommandFailed:
    """``OPTION: message`` (exit 2): the error to raise for a bad option value."""
    return CommandFailed(f"{option}: {message}")


def cannot_write(target: Any, error: OSError) -> CommandFailed:
    """``TARGET: cannot write: reason`` (exit 2): a file that could not be written."""
    return CommandFailed(f"{target}: cannot write: {error.strerror or error}")


def exit_status(error: BaseException) -> int | None:
    """The exit status of a user's error, ``None`` for anything else (a bug of ours)."""
    if isinstance(error, CommandFailed):
        return error.code
    for module, name, code in USER_ERRORS:
        loaded = sys.modules.get(module)
        if loaded is not None and isinstance(error, getattr(loaded, name)):
            return code
    return None


Command = TypeVar("Command", bound=Callable[..., Any])


def exits(command: Command) -> Command:
    """``command`` with its users' errors printed on stderr and mapped to exit statuses."""
    import typer

    @functools.wraps(command)
    def run(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except Exception as error:
            code = exit_status(error)
            if code is None:
                raise
            lines = error.lines if isinstance(error, CommandFailed) else (str(error),)
            for line in lines:
                typer.echo(line, err=True)
            raise typer.Exit(code=code) from None

    return run  # type: ignore[return-value]
