"""The compiled problem: plain, frozen data that any NLP backend can take.

    minimize    f(x, p)
    subject to  lbg <= g(x, p) <= ubg,   lbx <= x <= ubx,   with p = p0

``x``, ``p``, ``f`` and ``g`` are CasADi SX expressions; the rest is numeric.
``p`` holds the scenario's numbers (``compiler.parameters``): problems that
differ only in ``p0`` (and the numeric bounds and start) share one structure,
and a backend may reuse one solver for all of them.  Each
block of rows of ``g`` keeps the scenario key it came from, so a violated row
can be traced back to the line of the scenario that asked for it.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from rodplan.compiler.layout import Layout
from rodplan.compiler.lifting import consistent_values
from rodplan.compiler.parameters import Parameter
from rodplan.compiler.rows import CostTerm, Linear, Origin, Products, Rows
from rodplan.compiler.surfaces import FIELDS as FIELD_ORDER
from rodplan.compiler.terms.edges import Pin


@dataclass(frozen=True)
class RowBlock:
    """Rows ``start:stop`` of ``g`` and where they came from."""

    origin: Origin
    start: int
    stop: int
    points: np.ndarray = field(repr=False)
    patches: np.ndarray = field(repr=False, default=None)
    written: Products | Linear | None = field(repr=False, default=None)
    """How the rows were written, when a backend can derive them from that."""

    @property
    def count(self) -> int:
        return self.stop - self.start


KNOWN_FUNCTIONS = 8
"""CasADi functions of :meth:`NLP.function` remembered for their expressions (each holds
its problem's expressions alive, so few: a replanning loop uses two)."""
_FUNCTIONS: OrderedDict = OrderedDict()


@dataclass(frozen=True)
class NLP:
    """The problem of the module docstring, all a backend needs (``solvers.backends``)."""

    x: ca.SX
    f: ca.SX
    g: ca.SX
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x0: np.ndarray
    p: ca.SX
    p0: np.ndarray

    @property
    def variables(self) -> int:
        return self.x.numel()

    def function(self, name: str, *outputs: ca.SX) -> ca.Function:
        """A CasADi function ``(x, p) -> outputs``, built once per set of expressions (a
        problem renumbered from another, as a replan's, has the same ones: building it
        again cost 1.5 ms of a 30 ms replan)."""
        ids = (id(self.x), id(self.p), *(id(o) for o in outputs))
        known = _FUNCTIONS.get(ids)
        if known is not None:
            _FUNCTIONS.move_to_end(ids)
            return known[1]
        built = ca.Function(name, [self.x, self.p], list(outputs))
        # kept with the expressions themselves, so that their ids cannot be reused meanwhile
        _FUNCTIONS[ids] = ((self.x, self.p, *outputs), built)
        while len(_FUNCTIONS) > KNOWN_FUNCTIONS:
            _FUNCTIONS.popitem(last=False)
        return built

    def g_at(self, x: np.ndarray) -> np.ndarray:
        """The constraint values ``g(x, p0)``."""
        return np.array(self.function("g", self.g)(x, self.p0)).reshape(-1)

    @property
    def constraints(self) -> int:
        return self.g.numel()

    def family_rows(self) -> dict[str, np.ndarray]:
        """The rows of ``g`` by family label, in order of first appearance: the families a
        backend may derive one at a time (``solvers.derivatives``), every row in exactly
        one.  Here one family of all rows; a compiled scenario's are its labels (one
        bound, one obstacle), and subclasses say theirs here only."""
        return {"": np.arange(self.constraints)}

    def written_rows(self) -> tuple[tuple[int, Products | Linear], ...]:
        """``(start, written)`` for each block of rows ``start:`` of ``g`` whose making a
        backend may derive them from (:class:`~compiler.rows.Products`,
        :class:`~compiler.rows.Linear`).  None here; a compiled scenario's directed lower
        bounds and refinement stages."""
        return ()

    def row_families(self) -> tuple[np.ndarray, ...]:
        """The rows of each family (:meth:`family_rows`)."""
        return tuple(self.family_rows().values())

    def rows_by_family(self) -> dict[str, int]:
        """Number of constraint rows per family label."""
        return {label: rows.size for label, rows in self.family_rows().items()}


@dataclass(frozen=True)
class CompiledNLP(NLP):
    """One transcribed scenario (see the module docstring for its form).

    ``length`` is L; ``horizon`` is T when fixed, ``None`` when T is the
    decision variable ``layout.block('horizon')``; ``degree`` is (m, n).
    ``fields`` gives the control points of r, theta, l, h, v, w as a function
    of ``x`` (variables or expressions, by formulation), stacked in that order,
    each ``(m+1, n+1, 3)`` in C order (see :meth:`field_values`).
    """

    layout: Layout
    fields: ca.SX
    parameters: tuple[Parameter, ...]
    pins: tuple[Pin, ...]
    blocks: tuple[RowBlock, ...]
    costs: tuple[CostTerm, ...]
    degree: tuple[int, int]
    length: float
    horizon: float | None
    formulation: str
    auxiliaries: ca.Function | None = None
    """``(x without the auxiliaries, z, p) ->`` the definitions of the auxiliary variables
    (``compiler.lifting``; ``None`` without any), to make a start consistent
    (:meth:`consistent_start`)."""
    lifting_depth: int = 0
    """Rounds of :func:`compiler.lifting.consistent_values` that settle every auxiliary."""

    def consistent_start(self, x: np.ndarray) -> np.ndarray:
        """``x`` with its auxiliary variables set to their definitions at the rest of ``x``
        (a start assembled from pieces, e.g. a replan's, ``rodplan.planner``)."""
        x = np.array(x, dtype=float, copy=True)
        if self.auxiliaries is None:
            return x
        block = self.layout.block("auxiliary").slice
        x[block] = consistent_values(self.auxiliaries, x[:block.start], x[block], self.p0,
                                     self.lifting_depth)
        return x

    def field_values(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """Every field's control points ``(m+1, n+1, 3)`` at a numeric ``x``."""
        m, n = self.degree
        flat = np.array(self.function("fields", self.fields)(x, self.p0)).reshape(-1)
        size = (m + 1) * (n + 1) * 3
        return {name: flat[k * size:(k + 1) * size].reshape(m + 1, n + 1, 3)
                for k, name in enumerate(FIELD_ORDER)}

    def rows_by_key(self) -> dict[str, int]:
        """Number of constraint rows per scenario key path, in order of appearance."""
        counts: dict[str, int] = {}
        for block in self.blocks:
            counts[block.origin.key] = counts.get(block.origin.key, 0) + block.count
        return counts

    def pinned_by_key(self) -> dict[str, int]:
        """Number of variables fixed by the formations, per scenario key."""
        counts: dict[str, int] = {}
        for pin in self.pins:
            counts[pin.key] = counts.get(pin.key, 0) + pin.indices.size
        return counts

    def written_rows(self) -> tuple[tuple[int, Products | Linear], ...]:
        """The blocks that say how they were written (see :meth:`NLP.written_rows`)."""
        return tuple((block.start, block.written) for block in self.blocks
                     if block.written is not None)

    def family_rows(self) -> dict[str, np.ndarray]:
        """The rows of ``g`` by block label (see :meth:`NLP.family_rows`)."""
        return families_of((block.origin.label, block.start, block.stop) for block in self.blocks)


def families_of(blocks) -> dict[str, np.ndarray]:
    """The rows of ``(label, start, stop)`` blocks, gathered by label in order of first
    appearance."""
    rows: dict[str, list[np.ndarray]] = {}
    for label, start, stop in blocks:
        rows.setdefault(label, []).append(np.arange(start, stop))
    return {label: np.concatenate(parts) for label, parts in rows.items()}


def assemble(layout: Layout, constraints: Sequence[Rows], costs: Sequence[CostTerm],
             x: ca.SX, lbx: np.ndarray, ubx: np.ndarray, x0: np.ndarray, fields: ca.SX, *,
             p: ca.SX, p0: np.ndarray, parameters: tuple[Parameter, ...], pins: tuple[Pin, ...],
             degree: tuple[int, int], length: float, horizon: float | None,
             formulation: str, auxiliaries: ca.Function | None = None,
             lifting_depth: int = 0) -> CompiledNLP:
    """Stack the rows and sum the costs into one :class:`CompiledNLP`."""
    blocks, start = [], 0
    for part in constraints:
        blocks.append(RowBlock(part.origin, start, start + part.count, part.points,
                               part.patches, part.written))
        start += part.count
    g = ca.vertcat(*[part.expr for part in constraints]) if constraints else ca.SX(0, 1)
    f = sum((term.expr for term in costs), ca.SX(0.0))
    empty = np.zeros(0)
    return CompiledNLP(
        x=x,
        f=ca.SX(f),
        g=g,
        lbx=np.asarray(lbx, dtype=float),
        ubx=np.asarray(ubx, dtype=float),
        lbg=np.concatenate([part.lower for part in constraints]) if constraints else empty,
        ubg=np.concatenate([part.upper for part in constraints]) if constraints else empty,
        x0=np.asarray(x0, dtype=float),
        p=p,
        p0=np.asarray(p0, dtype=float),
        layout=layout,
        fields=fields,
        parameters=parameters,
        pins=pins,
        blocks=tuple(blocks),
        costs=tuple(costs),
        degree=degree,
        length=length,
        horizon=horizon,
        formulation=formulation,
        auxiliaries=auxiliaries,
        lifting_depth=lifting_depth,
    )
