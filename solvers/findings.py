"""One item of a diagnosis: a constraint, by scenario key, that is violated or tight, and where.

The solver's rows (:func:`solvers.solution.diagnose`), the certificate
(:func:`solvers.certificate.judge`), the pipeline (a bound not decided) and the
solution file (non-finite values) all report in this one frozen type; the
solution file stores it as a JSON object with the same names
(``docs/solution-format.md``, ``diagnosis``) and reads it back validated
(:meth:`Finding.from_dict`), since a file may come from anyone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

MAX_TEXT = 2000
"""The longest text a finding read from a file may hold."""


@dataclass(frozen=True)
class Finding:
    """``key`` (a scenario key path, or ``solver`` / ``certificate``) and what went wrong.

    ``constraint`` says which constraint in words; ``position`` is the
    ``FILE:LINE:COLUMN`` of the key in the scenario, where known;
    ``violation`` by how much the constraint is violated (in its row's scale;
    ``None`` when not measured); ``s`` (m) and ``t`` (s) where on the rod and
    when; ``advice`` what would relax it.  A ``tight`` finding is not violated
    but pushes back hardest at the solver's last point: ``multiplier`` is its
    Lagrange multiplier.
    """

    key: str
    constraint: str
    position: str | None = None
    violation: float | None = None
    s: float | None = None
    t: float | None = None
    advice: str = ""
    tight: bool = False
    multiplier: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of the solution file (``advice``, ``tight``, ``multiplier`` only
        when they say something)."""
        out: dict[str, Any] = {"key": self.key, "constraint": self.constraint,
                               "position": self.position, "violation": self.violation,
                               "s": self.s, "t": self.t}
        if self.advice:
            out["advice"] = self.advice
        if self.tight:
            out["tight"] = True
            out["multiplier"] = self.multiplier
        return out

    @classmethod
    def from_dict(cls, data: Any) -> Finding:
        """A finding from untrusted JSON data; ``ValueError`` naming the field otherwise."""
        if not isinstance(data, dict):
            raise ValueError("expected an object")
        return cls(
            key=_text(data, "key", required=True),
            constraint=_text(data, "constraint", required=True),
            position=_text(data, "position") or None,
            violation=_number(data, "violation"),
            s=_number(data, "s"),
            t=_number(data, "t"),
            advice=_text(data, "advice") or "",
            tight=_flag(data, "tight"),
            multiplier=_number(data, "multiplier"),
        )


def _text(data: dict[str, Any], name: str, required: bool = False) -> str | None:
    value = data.get(name)
    if value is None and not required:
        return None
    if not isinstance(value, str) or (required and not value) or len(value) > MAX_TEXT:
        raise ValueError(f"{name}: expected a text of 1 to {MAX_TEXT} characters")
    return value


def _number(data: dict[str, Any], name: str) -> float | None:
    value = data.get(name)
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float) or \
            not math.isfinite(value):
        raise ValueError(f"{name}: expected a finite number or null")
    return float(value)


def _flag(data: dict[str, Any], name: str) -> bool:
    value = data.get(name, False)
    if not isinstance(value, bool):
        raise ValueError(f"{name}: expected true or false")
    return value
