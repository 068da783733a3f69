"""A compiled NLP through scipy's SLSQP with finite differences: the seed paper's solver setup.

The paper solved its NLP with MATLAB's fmincon (SQP, derivatives by finite
differences).  Here the same problem rodplan hands to IPOPT,

    minimize f(x)  s.t.  lbg <= g(x) <= ubg,  lbx <= x <= ubx,

goes to ``scipy.optimize.minimize(method="SLSQP")`` with ``f`` and ``g`` as
plain numpy callables (CasADi Functions evaluated numerically, their exact
derivatives never formed): forward differences for the gradient and for the
constraint Jacobians (``jac="2-point"``), a dense BFGS Hessian and a dense
least-squares QP per iteration.  Rows with ``lbg == ubg`` become one equality
block, every finite ``lbg`` or ``ubg`` otherwise one inequality block; both
read one evaluation of ``g`` per point (a small cache), as fmincon's
``nonlcon`` returns both at once.

SLSQP has no time limit of its own: a callback raises ``StopIteration`` once
``max_time`` has passed, checked after each iteration (so a run may overshoot
by one iteration).
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from scipy.optimize import Bounds, minimize

from rodplan.compiler.nlp import NLP
from rodplan.solvers.backends import RawResult, Status

__all__ = ["SlsqpResult", "raw_result", "solve_slsqp"]

STOPPED_BY_CALLBACK = 99
"""``OptimizeResult.status`` when the callback raised ``StopIteration`` (scipy's code)."""


@dataclass(frozen=True)
class SlsqpResult:
    """What SLSQP returned, in rodplan's canonical status words.

    ``status``: ``solved`` (SLSQP's exit mode 0), ``not_converged`` (the
    iteration or time limit), ``failed`` otherwise; ``message`` is scipy's own.
    ``violation`` is the largest violation of the rows and bounds at ``x``;
    ``evaluations`` counts calls of f and of g (finite differences included).
    """

    x: np.ndarray
    objective: float
    status: Status
    message: str
    iterations: int
    seconds: float
    evaluations: dict[str, int]
    violation: float
    time_limited: bool

    def to_dict(self) -> dict[str, Any]:
        return {"objective": self.objective, "status": self.status, "message": self.message,
                "iterations": self.iterations, "seconds": self.seconds,
                "evaluations": dict(self.evaluations), "violation": self.violation,
                "time_limited": self.time_limited}


def _violation(nlp: NLP, x: np.ndarray, g: np.ndarray) -> float:
    parts = [nlp.lbg - g, g - nlp.ubg, nlp.lbx - x, x - nlp.ubx, [0.0]]
    with np.errstate(invalid="ignore"):
        return float(np.nanmax(np.concatenate(parts)))


def solve_slsqp(nlp: NLP, max_time: float | None = 300.0, max_iter: int = 3000,
                ftol: float = 1e-6) -> SlsqpResult:
    """Solve ``nlp`` (a compiled scenario or the per-agent problem) with SLSQP.

    ``ftol`` is SLSQP's accuracy goal (its default, 1e-6, rodplan's IPOPT
    ``tol``); ``max_time`` in seconds, ``None`` for none.
    """
    # the scenario's numbers (parameters p, where the problem has them) fixed at p0
    p, p0 = getattr(nlp, "p", ca.SX(0, 1)), getattr(nlp, "p0", np.zeros(0))
    f, g = (ca.substitute(expr, p, ca.DM(p0)) if p.numel() else expr
            for expr in (nlp.f, nlp.g))
    objective_function = ca.Function("f", [nlp.x], [f])
    rows_function = ca.Function("g", [nlp.x], [g])
    counts = {"f": 0, "g": 0}

    def objective(x: np.ndarray) -> float:
        counts["f"] += 1
        return float(objective_function(x))

    # the equality and the inequality blocks difference the same points: g is
    # evaluated once per point, as fmincon evaluates its nonlcon once
    cache: OrderedDict[bytes, np.ndarray] = OrderedDict()
    capacity = int(np.asarray(nlp.x0).size) + 2

    def rows(x: np.ndarray) -> np.ndarray:
        key = np.asarray(x, dtype=float).tobytes()
        if key in cache:
            cache.move_to_end(key)
            return cache[key]
        counts["g"] += 1
        value = np.array(rows_function(x)).reshape(-1)
        cache[key] = value
        if len(cache) > capacity:
            cache.popitem(last=False)
        return value

    lbg, ubg = np.asarray(nlp.lbg, dtype=float), np.asarray(nlp.ubg, dtype=float)
    equal = np.isfinite(lbg) & (lbg == ubg)
    lower = np.isfinite(lbg) & ~equal
    upper = np.isfinite(ubg) & ~equal

    def equalities(x: np.ndarray) -> np.ndarray:
        return rows(x)[equal] - lbg[equal]

    def inequalities(x: np.ndarray) -> np.ndarray:
        g = rows(x)
        return np.concatenate([g[lower] - lbg[lower], ubg[upper] - g[upper]])

    constraints = []
    if equal.any():
        constraints.append({"type": "eq", "fun": equalities})
    if lower.any() or upper.any():
        constraints.append({"type": "ineq", "fun": inequalities})

    start = time.perf_counter()
    stopped = {"time": False}

    def callback(intermediate_result) -> None:
        if max_time is not None and time.perf_counter() - start > max_time:
            stopped["time"] = True
            raise StopIteration

    x0 = np.clip(np.asarray(nlp.x0, dtype=float), nlp.lbx, nlp.ubx)
    result = minimize(objective, x0, method="SLSQP", jac="2-point",
                      bounds=Bounds(nlp.lbx, nlp.ubx), constraints=constraints,
                      callback=callback, options={"maxiter": max_iter, "ftol": ftol})
    seconds = time.perf_counter() - start
    x = np.asarray(result.x, dtype=float)
    if result.status == 0:
        status: Status = "solved"
    elif result.status in (9, STOPPED_BY_CALLBACK):
        status = "not_converged"
    else:
        status = "failed"
    value = float(objective_function(x))
    if not (np.all(np.isfinite(x)) and np.isfinite(value)):
        status = "failed"
    return SlsqpResult(
        x=x, objective=value, status=status, message=str(result.message),
        iterations=int(result.nit), seconds=seconds, evaluations=dict(counts),
        violation=_violation(nlp, x, np.array(rows_function(x)).reshape(-1)),
        time_limited=stopped["time"])


def raw_result(result: SlsqpResult) -> RawResult:
    """The result as a backend's :class:`RawResult` (no multipliers), for ``invert``."""
    return RawResult(x=result.x, lam_g=np.zeros(0), lam_x=np.zeros(0),
                     objective=result.objective, status=result.status,
                     return_status=result.message, iterations=result.iterations,
                     solve_seconds=result.seconds, backend="scipy-slsqp")
