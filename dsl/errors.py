"""Diagnostics and the one user-facing error type of the scenario language.

A :class:`Diagnostic` is one finding about a scenario file (an error, a warning
or a note) with its source position.  It renders as::

    FILE:LINE:COLUMN: key.path: message (found ..., expected ...; did you mean 'x'?)

warnings and notes carry their severity after the position
(``FILE:LINE:COLUMN: warning: key.path: ...``).  Parts that are unknown are
left out: a diagnostic about a whole file has no line, one about the top level
has no key path.

:class:`ScenarioError` carries every error diagnostic of one file; it is the
only exception the loader and the checks raise for a user's mistake.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

Severity = Literal["error", "warning", "note"]
KeyPath = tuple[str | int, ...]

_NAME = r"[A-Za-z_][A-Za-z0-9_]*"
KEY_PATH = re.compile(rf"^{_NAME}(\[\d+\])*(\.{_NAME}(\[\d+\])*)*$")
"""A key path of the scenario language: names joined by dots, ``[i]`` for list items."""


def parse_key_path(text: str) -> KeyPath:
    """``"obstacles[0].sphere.center[1]"`` -> ``("obstacles", 0, "sphere", "center", 1)``."""
    if not KEY_PATH.match(text):
        raise ValueError(f"not a key path: {text!r}")
    return tuple(int(index) if index else name
                 for name, index in re.findall(rf"({_NAME})|\[(\d+)\]", text))


def safe_text(text: str) -> str:
    """``text`` with every control, formatting or separator character (all that
    :meth:`str.isprintable` refuses but the space) escaped as Python writes it
    (``\\x1b``, ``\\n``, ``\\u202e``), so that nothing read from a file can move the
    cursor, set the terminal's title, break the line or reorder what is shown."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def format_path(path: Sequence[str | int]) -> str:
    """Render a key path: ``('obstacles', 1, 'sphere')`` -> ``obstacles[1].sphere``."""
    text = ""
    for part in path:
        if isinstance(part, int):
            text += f"[{part}]"
        else:
            text += f".{part}" if text else str(part)
    return text


@dataclass(frozen=True)
class Diagnostic:
    """One finding about a scenario, with where it is.

    Attributes
    ----------
    severity
        ``"error"`` (the scenario is refused), ``"warning"`` or ``"note"``.
    message
        What is wrong, in a few words.
    path
        The key path it concerns, e.g. ``("formations", "final", "ellipse")``.
    file, line, column
        Where (1-based); ``None`` when unknown.
    found, expected, suggestion
        Optional details: the offending value, what would be accepted, and a
        replacement for a misspelled key or word.
    """

    severity: Severity
    message: str
    path: KeyPath = ()
    file: str | None = None
    line: int | None = None
    column: int | None = None
    found: str | None = None
    expected: str | None = None
    suggestion: str | None = None

    @property
    def is_error(self) -> bool:
        """Whether this diagnostic makes the scenario invalid."""
        return self.severity == "error"

    def location(self) -> str:
        """``FILE:LINE:COLUMN`` (or as much of it as is known)."""
        text = safe_text(self.file) if self.file is not None else "<scenario>"
        if self.line is not None:
            text += f":{self.line}"
            if self.column is not None:
                text += f":{self.column}"
        return text

    def render(self) -> str:
        """The one-line text shown to the user.

        Every part that may hold text from a file (the file name, the key path, the
        message, found, expected, the suggestion) is passed through :func:`safe_text`
        here, the one place every diagnostic is rendered: a key such as
        ``"\\e]0;title\\a"`` is shown escaped, never sent to the terminal.
        """
        parts = [self.location()]
        if self.severity != "error":
            parts.append(self.severity)
        if self.path:
            parts.append(safe_text(format_path(self.path)))
        text = ": ".join(parts) + ": " + safe_text(self.message)
        details = ", ".join(
            item
            for item in (
                f"found {safe_text(self.found)}" if self.found is not None else None,
                f"expected {safe_text(self.expected)}" if self.expected is not None else None,
            )
            if item is not None
        )
        if self.suggestion is not None:
            hint = f"did you mean '{safe_text(self.suggestion)}'?"
            details = f"{details}; {hint}" if details else hint
        if details:
            text += f" ({details})"
        return text

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready mapping of every attribute (the key path as a list)."""
        return {
            "severity": self.severity,
            "file": self.file,
            "line": self.line,
            "column": self.column,
            "path": list(self.path),
            "message": self.message,
            "found": self.found,
            "expected": self.expected,
            "suggestion": self.suggestion,
            "text": self.render(),
        }


def sort_diagnostics(diagnostics: Iterable[Diagnostic]) -> list[Diagnostic]:
    """Order by file position (unknown positions first), keeping ties stable."""
    return sorted(
        diagnostics,
        key=lambda d: (d.line if d.line is not None else 0, d.column or 0),
    )


class ScenarioError(Exception):
    """Every error found in one scenario file.

    Parameters
    ----------
    diagnostics
        The error diagnostics, at least one.  ``str(error)`` is their rendered
        lines, one per error.
    """

    def __init__(self, diagnostics: Sequence[Diagnostic]) -> None:
        if not diagnostics:
            raise ValueError("a ScenarioError needs at least one diagnostic")
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diagnostics)
        super().__init__("\n".join(d.render() for d in self.diagnostics))

    @property
    def file(self) -> str | None:
        """The file the errors are about."""
        return self.diagnostics[0].file
