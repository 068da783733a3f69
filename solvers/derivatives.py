"""IPOPT's derivatives built one family of rows at a time.

Left to itself, CasADi derives the constraint Jacobian ``dg/dx`` and the
Hessian of the Lagrangian ``lam_f f + lam_g . g`` of the whole problem at once:
the graph colouring behind each sees every row and every variable together.
rodplan's rows come in families (one bound, one obstacle: a label of
:meth:`~compiler.nlp.NLP.row_families`), and each family touches only some
of the variables (a patch's control points, its own separating directions).
Deriving each family on just the variables it touches, and scattering the
pieces into place, gives the same two matrices (the same sparsity, the same
values to rounding: ``tests/solvers/test_derivatives.py``) in less time: the
colourings are of small matrices, and the Hessian of a family's rows is a
dense block on few variables.  Measured side by side (``bench/solve.py``,
``bench/results/solve-familywise.json``, README *Speed*): the derivative setup
1.1 to 1.7 times faster on the shipped cases (Case 1 at (6, 6) 0.157 to 0.140 s,
split 2 x 2 0.92 to 0.71 s, the obstacle course 2.3 to 1.5 s), the same iterations.
Smaller pieces (a block of rows each, or single rows) were slower: most of the
work is in the rows' own expressions, which a family's rows share.

Rows whose making the compiler records (:meth:`~compiler.nlp.NLP.written_rows`) are
not derived symbolically at all.  Those written as Bernstein products (the directed
lower bounds: the lower strain bound, spheres and ellipsoids, the separation's
chords) have their Jacobian and Hessian read off the products' terms
(:func:`by_terms`), every entry one product of a weight and a control point (or a
multiplier); the rows that define a refinement stage's auxiliary variables, linear,
have a numeric operator for Jacobian and no Hessian (:func:`linear_rows`).  On Case 1
at (6, 6) the lower strain and sphere families took 18 and 26 ms of CasADi's sweeps
and take 4 and 5 ms so; on split 2 x 2 the five families of stage rows took 0.16 s
and take 0.04 s.  Measured side by side, the derivative setup of the shipped cases
1.5 to 2.5 times faster (``bench/results/solve-written.json``, README *Speed*).
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.nlp import NLP
from rodplan.compiler.rows import Linear, Products


def familywise(nlp: NLP, *, hessian: bool = True) -> dict[str, ca.Function]:
    """The ``nlpsol`` options ``jac_g`` and (with ``hessian``) ``hess_lag`` for ``nlp``.

    ``jac_g`` is ``(x, p) -> (g, dg/dx)``; ``hess_lag`` is ``(x, p, lam_f, lam_g) ->``
    the upper triangle of the Hessian of ``lam_f f(x, p) + lam_g . g(x, p)`` in ``x``:
    the functions CasADi would generate (:func:`casadi.nlpsol`, options ``jac_g`` and
    ``hess_lag``), built family by family.  Empty for a problem of one family (CasADi's
    own are then the same) or whose families do not hold every row once.
    """
    families = nlp.row_families()
    x, p, g, f = nlp.x, nlp.p, nlp.g, nlp.f
    n, m = x.numel(), g.numel()
    if len(families) < 2 or not np.array_equal(np.sort(np.concatenate(families)),
                                               np.arange(m)):
        return {}  # one family, or not every row exactly once: CasADi's own derivatives
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", m)
    # one pass for all rows: which columns each family touches
    row_of, col_of = (np.asarray(k, dtype=int) for k in ca.jacobian_sparsity(g, x).get_triplet())
    family_of = np.empty(m, dtype=int)
    for family, rows in enumerate(families):
        family_of[rows] = family
    jacobian = [[], [], []]  # global rows, columns and the values of the nonzeros
    lagrangian = lam_f * ca.triu(ca.hessian(f, x)[0]) if hessian else None
    written = dict(nlp.written_rows())
    for family, rows in enumerate(families):
        rows = [int(row) for row in rows]
        touched = np.zeros(n, dtype=bool)  # (np.unique would import numpy.ma: 10 ms)
        touched[col_of[family_of[row_of] == family]] = True
        cols = np.flatnonzero(touched).tolist()
        if not cols:
            continue  # rows of numbers only: no derivative
        gb, xb = g[rows], x[cols]
        derived = as_written(rows, written, xb, lam_g, hessian)
        block, part = derived if derived is not None else (ca.jacobian(gb, xb), None)
        r, c = block.sparsity().get_triplet()
        jacobian[0] += [rows[i] for i in r]
        jacobian[1] += [cols[j] for j in c]
        jacobian[2].append(ca.vec(block.nz[:]))
        if hessian:
            if part is None:
                part = ca.triu(ca.hessian(ca.dot(lam_g[rows], gb), xb)[0])
            r, c = part.sparsity().get_triplet()
            if r:
                # each family's block in place; where two share a variable pair, summed
                lagrangian = lagrangian + ca.SX.triplet(
                    [cols[i] for i in r], [cols[j] for j in c], ca.vec(part.nz[:]), n, n)
    values = ca.vertcat(*jacobian[2]) if jacobian[2] else ca.SX(0, 1)
    jac = ca.SX.triplet(jacobian[0], jacobian[1], values, m, n)
    options = {"jac_g": ca.Function("nlp_jac_g", [x, p], [g, jac], ["x", "p"],
                                    ["g", "jac_g_x"])}
    if hessian:
        options["hess_lag"] = ca.Function(
            "nlp_hess_l", [x, p, lam_f, lam_g], [lagrangian],
            ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    return options


def as_written(rows: list[int], written: dict[int, Products | Linear], x: ca.SX, lam: ca.SX,
               hessian: bool = True) -> tuple[ca.SX, ca.SX | None] | None:
    """The Jacobian in ``x`` of the rows ``rows`` (of ``g``, in order) and the upper triangle
    of the Hessian of ``lam[rows] . g[rows]``, from how the rows were written: ``written``
    maps the first row of each such block to its making (:meth:`NLP.written_rows`).
    ``None`` unless blocks that can all be derived so cover ``rows`` exactly."""
    blocks, at = [], 0
    while at < len(rows):
        making = written.get(rows[at])
        if making is None or rows[at:at + making.count] != list(
                range(rows[at], rows[at] + making.count)):
            return None
        blocks.append((making, rows[at:at + making.count]))
        at += making.count
    if all(isinstance(making, Linear) for making, _ in blocks):  # one batch: a stage's rows
        return linear_rows([making for making, _ in blocks], x, hessian)
    jacobians, lagrangian = [], ca.SX(x.numel(), x.numel())
    for making, block in blocks:
        derived = (by_terms(making, x, lam[block], hessian) if isinstance(making, Products)
                   else linear_rows([making], x, hessian))
        if derived is None:
            return None
        jacobians.append(derived[0])
        if hessian and derived[1].nnz():
            lagrangian = lagrangian + derived[1]
    return ca.vertcat(*jacobians), lagrangian if hessian else None


def linear_rows(linear: list[Linear], x: ca.SX,
                hessian: bool = True) -> tuple[ca.SX, ca.SX | None] | None:
    """The Jacobian in ``x`` of blocks of rows ``vec(z - S B T^T)``
    (:class:`~compiler.rows.Linear`), stacked: ``dz/dx - (T kron S) dB/dx`` with the
    operators numeric and every ``B`` affine in ``x`` (derived once for all blocks); and
    their Hessian, zero.  ``None`` where a ``B`` is not affine."""
    symbols = ca.vertcat(*[ca.vec(block.symbol) for block in linear])
    surfaces = ca.vertcat(*[ca.vec(block.surface) for block in linear])
    surface = ca.jacobian(surfaces, x)
    if ca.depends_on(surface, x):
        return None
    if surface.is_constant():  # no parameter in it: the product in numbers, not symbols
        surface = ca.evalf(surface)
    entries, row, col = [[], [], []], 0, 0  # the block-diagonal operator, by triplets
    for block in linear:
        operator = block.operator()
        r, c = np.nonzero(operator)
        entries[0].append(r + row)
        entries[1].append(c + col)
        entries[2].append(operator[r, c])
        row, col = row + operator.shape[0], col + operator.shape[1]
    operator = ca.DM.triplet(*(np.concatenate(part).tolist() for part in entries[:2]),
                             ca.DM(np.concatenate(entries[2])), row, col)
    defined = ca.jacobian(symbols, x)
    if isinstance(surface, ca.DM) and defined.is_constant():  # a matrix of numbers
        jacobian = ca.SX(ca.evalf(defined) - ca.mtimes(operator, surface))
    else:
        jacobian = defined - ca.mtimes(operator, surface)
    return jacobian, ca.SX(x.numel(), x.numel()) if hessian else None


def by_terms(products: Products, x: ca.SX, lam: ca.SX,
             hessian: bool = True) -> tuple[ca.SX, ca.SX | None] | None:
    """The Jacobian in ``x`` of rows written as Bernstein products, and the upper triangle
    of the Hessian of ``lam . rows``, read off the products' terms; ``None`` where they
    cannot be (the rows are not ``lam``'s count, a factor is not affine in ``x``, or the
    divisor depends on it), for the caller to derive symbolically.

    Each product term ``w a_i b_j`` (:func:`~compiler.bernstein.product_terms`) adds
    ``w b_j`` to the row's derivative in ``a_i``, ``w a_i`` to that in ``b_j`` and
    ``lam_e w`` to the Hessian in ``(a_i, b_j)``; factors affine in ``x`` (``a = A x + a0``)
    carry these to ``x`` by the chain rule with their constant Jacobians: ``J = dJ_a A +
    dJ_b B`` and ``H = A^T H_ab B`` plus its transpose.  The same values as CasADi's
    symbolic derivatives (``tests/solvers/test_derivatives.py``), at a fraction of their
    cost: every entry is one product, where the symbolic sweeps revisit the rows'
    expressions once per colour (measured: README, *Speed*).
    """
    if products.count != lam.numel() or ca.depends_on(ca.SX(products.divisor), x):
        return None
    firsts, seconds, terms = [], [], [[], [], [], []]  # rows, a, b (stacked), weights
    rows = size_a = size_b = 0
    for first, second in zip(products.first, products.second, strict=True):
        for a, b in zip(first, second, strict=True):
            (ma, na), (mb, nb) = (a.size1() - 1, a.size2() - 1), (b.size1() - 1, b.size2() - 1)
            out, left, right, weights = _column_major(ma, na, mb, nb)
            terms[0].append(out + rows)
            terms[1].append(left + size_a)
            terms[2].append(right + size_b)
            terms[3].append(weights)
            firsts.append(ca.vec(a))
            seconds.append(ca.vec(b))
            size_a, size_b = size_a + a.numel(), size_b + b.numel()
        rows += (ma + mb + 1) * (na + nb + 1)
    out, left, right = (np.concatenate(part).tolist() for part in terms[:3])
    a, b = ca.vertcat(*firsts), ca.vertcat(*seconds)
    da, db = ca.jacobian(a, x), ca.jacobian(b, x)
    if ca.depends_on(da, x) or ca.depends_on(db, x):
        return None  # a factor not affine in x: its own curvature would be missing
    weight = ca.DM(np.concatenate(terms[3])) * (1.0 / products.divisor)
    by_a = ca.SX.triplet(out, left, b[right] * weight, rows, size_a)
    by_b = ca.SX.triplet(out, right, a[left] * weight, rows, size_b)
    jacobian = ca.mtimes(by_a, da) + ca.mtimes(by_b, db)
    if not hessian:
        return jacobian, None
    pairs = ca.SX.triplet(left, right, lam[out] * weight, size_a, size_b)
    cross = ca.mtimes(ca.mtimes(da.T, pairs), db)
    return jacobian, ca.triu(cross + cross.T)


@functools.cache
def _column_major(ma: int, na: int, mb: int, nb: int) -> tuple[np.ndarray, ...]:
    """:func:`~compiler.bernstein.product_terms` of degrees ``(ma, na)`` and ``(mb, nb)``,
    ``(rows, first, second, weights)`` with every index column-major, as ``casadi.vec``
    flattens."""
    first, second, rows, weights = bz.product_terms((ma, na), (mb, nb))

    def column_major(index: np.ndarray, height: int, width: int) -> np.ndarray:
        i, j = np.divmod(index, width)
        return j * height + i

    return (column_major(rows, ma + mb + 1, na + nb + 1), column_major(first, ma + 1, na + 1),
            column_major(second, mb + 1, nb + 1), weights)
