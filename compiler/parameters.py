"""Scenario numbers as NLP parameters, so that one solver serves a whole family.

Obstacle positions and sizes, margins, bounds, targets, weights and a fixed
horizon enter the transcription as entries of a parameter vector ``p``
rather than as constants.  Two scenarios that differ only in such numbers
then compile to the same expressions ``f(x, p)`` and ``g(x, p)`` (the same
*structure*), and a backend can reuse the solver it built for the first one
(derivatives and all) for the second, passing only the new ``p``
(``solvers.backends.SolverCache``).

What stays structure: the degrees, elevation and patches, the formulation,
which bounds and cost terms are present, the kinds and number of obstacles,
each formation's fit and attitude kind, whether the horizon is free, and the
rod's length.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


@dataclass(frozen=True)
class Parameter:
    """One named block of ``p``: the scenario key it came from and its slice."""

    key: str
    start: int
    shape: tuple[int, ...]

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=int)) if self.shape else 1


@dataclass
class Parameters:
    """Collects the parameters of one compilation (a builder, local to it)."""

    symbols: list[ca.SX] = field(default_factory=list)
    values: list[np.ndarray] = field(default_factory=list)
    entries: list[Parameter] = field(default_factory=list)

    def __call__(self, key: str, value) -> ca.SX:
        """A symbol for ``value`` (a number or an array), recorded under ``key``.

        A scalar gives a 1 x 1 symbol, a vector ``(k,)`` a column, a matrix
        ``(r, c)`` an ``r x c`` symbol (filled column-major, as CasADi does).
        """
        array = np.asarray(value, dtype=float)
        if array.ndim > 2:
            raise ValueError(f"{key}: a parameter has at most two axes, got {array.shape}")
        rows = array.shape[0] if array.ndim >= 1 else 1
        cols = array.shape[1] if array.ndim == 2 else 1
        start = sum(symbol.numel() for symbol in self.symbols)
        symbol = ca.SX.sym(f"p{len(self.symbols)}", rows, cols)
        self.symbols.append(symbol)
        self.values.append(array.reshape(rows, cols).reshape(-1, order="F"))
        self.entries.append(Parameter(key, start, array.shape))
        return symbol

    def vector(self) -> ca.SX:
        return ca.vertcat(*[ca.vec(s) for s in self.symbols]) if self.symbols else ca.SX(0, 1)

    def numbers(self) -> np.ndarray:
        return np.concatenate(self.values) if self.values else np.zeros(0)

