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
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from rodplan.compiler.nlp import NLP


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
    for family, rows in enumerate(families):
        rows = [int(row) for row in rows]
        touched = np.zeros(n, dtype=bool)  # (np.unique would import numpy.ma: 10 ms)
        touched[col_of[family_of[row_of] == family]] = True
        cols = np.flatnonzero(touched).tolist()
        if not cols:
            continue  # rows of numbers only: no derivative
        gb, xb = g[rows], x[cols]
        block = ca.jacobian(gb, xb)
        r, c = block.sparsity().get_triplet()
        jacobian[0] += [rows[i] for i in r]
        jacobian[1] += [cols[j] for j in c]
        jacobian[2].append(ca.vec(block.nz[:]))
        if hessian:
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
