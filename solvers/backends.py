"""NLP backends behind one small protocol.

A backend knows nothing of scenarios: it takes a :class:`CompiledNLP`, solves
it, and maps its own return status onto four canonical ones.  Backends import
CasADi's plugins lazily (at solve time), and pass ``options`` through
unchanged.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

import casadi as ca
import numpy as np

from compiler.nlp import CompiledNLP

Status = Literal["solved", "infeasible", "not_converged", "failed"]
STATUSES: tuple[Status, ...] = ("solved", "infeasible", "not_converged", "failed")


@dataclass(frozen=True)
class SolveOptions:
    """What a user may ask of any backend (``solver`` in the scenario)."""

    max_iter: int = 3000
    max_time: float | None = None
    tol: float = 1e-6
    options: dict[str, Any] = field(default_factory=dict)
    progress: Callable[[dict[str, float]], None] | None = None


@dataclass(frozen=True)
class RawResult:
    """What a backend returns: the flat solution and the solver's own words.

    ``setup_seconds`` is the time to build the solver (CasADi derives the
    Jacobian and the Hessian of the Lagrangian then), ``solve_seconds`` the
    time of the solve itself.
    """

    x: np.ndarray
    lam_g: np.ndarray
    lam_x: np.ndarray
    objective: float
    status: Status
    return_status: str
    iterations: int
    solve_seconds: float
    backend: str
    setup_seconds: float = 0.0
    stats: dict[str, Any] = field(default_factory=dict, repr=False)


class Backend(Protocol):
    """The protocol every NLP backend follows."""

    name: str

    def available(self) -> bool: ...

    def solve(self, nlp: CompiledNLP, options: SolveOptions) -> RawResult: ...


def _nlp_dict(nlp: CompiledNLP) -> dict[str, ca.SX]:
    return {"x": nlp.x, "f": nlp.f, "g": nlp.g}


def _run(solver: ca.Function, nlp: CompiledNLP, name: str, status_of,
         setup_seconds: float) -> RawResult:
    start = time.perf_counter()
    result = solver(x0=nlp.x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
    seconds = time.perf_counter() - start
    stats = solver.stats()
    x = np.array(result["x"]).reshape(-1)
    objective = float(result["f"])
    status, return_status = status_of(stats)
    if not (np.all(np.isfinite(x)) and np.isfinite(objective)):
        status = "failed"
    return RawResult(
        x=x,
        lam_g=np.array(result["lam_g"]).reshape(-1),
        lam_x=np.array(result["lam_x"]).reshape(-1),
        objective=objective,
        status=status,
        return_status=return_status,
        iterations=int(stats.get("iter_count", len(stats.get("iterations", {}).get("obj", [])))),
        solve_seconds=seconds,
        backend=name,
        setup_seconds=setup_seconds,
        stats={k: v for k, v in stats.items() if isinstance(v, (int, float, str, bool))},
    )


class _ProgressCallback(ca.Callback):
    """Forwards IPOPT's per-iteration numbers to a Python function."""

    def __init__(self, nlp: CompiledNLP, report: Callable[[dict[str, float]], None]):
        ca.Callback.__init__(self)
        self._sizes = (nlp.variables, nlp.constraints)
        self._report = report
        self._iteration = 0
        self._lbg, self._ubg = nlp.lbg, nlp.ubg
        self._start = time.perf_counter()
        self.construct("progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        name = ca.nlpsol_out(i)
        n, m = self._sizes
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(n)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(m)
        if name == "f":
            return ca.Sparsity.dense(1)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        g = np.array(arg[ca.nlpsol_out().index("g")]).reshape(-1)
        violation = float(np.max(np.concatenate([self._lbg - g, g - self._ubg, [0.0]])))
        self._report({
            "iteration": self._iteration,
            "objective": float(arg[ca.nlpsol_out().index("f")]),
            "violation": violation,
            "elapsed": time.perf_counter() - self._start,
        })
        self._iteration += 1
        return [0]


IPOPT_STATUS: dict[str, Status] = {
    "Solve_Succeeded": "solved",
    "Solved_To_Acceptable_Level": "solved",
    "Infeasible_Problem_Detected": "infeasible",
    "Restoration_Failed": "infeasible",
    "Maximum_Iterations_Exceeded": "not_converged",
    "Maximum_CpuTime_Exceeded": "not_converged",
    "Maximum_WallTime_Exceeded": "not_converged",
    "Search_Direction_Becomes_Too_Small": "not_converged",
    "User_Requested_Stop": "not_converged",
    "Diverging_Iterates": "failed",
    "Error_In_Step_Computation": "failed",
    "Not_Enough_Degrees_Of_Freedom": "failed",
    "Invalid_Problem_Definition": "failed",
    "Invalid_Option": "failed",
    "Invalid_Number_Detected": "failed",
    "Unrecoverable_Exception": "failed",
    "NonIpopt_Exception_Thrown": "failed",
    "Insufficient_Memory": "failed",
    "Internal_Error": "failed",
}


class Ipopt:
    """IPOPT (interior point) through CasADi, exact derivatives, MUMPS."""

    name = "ipopt"

    def available(self) -> bool:
        return bool(ca.has_nlpsol("ipopt"))

    def solve(self, nlp: CompiledNLP, options: SolveOptions) -> RawResult:
        ipopt = {
            "max_iter": options.max_iter,
            "tol": options.tol,
            "print_level": 0,
            "sb": "yes",
        }
        if options.max_time is not None:
            ipopt["max_wall_time"] = float(options.max_time)
        ipopt.update(options.options)
        settings: dict[str, Any] = {"ipopt": ipopt, "print_time": False}
        if options.progress is not None:
            callback = _ProgressCallback(nlp, options.progress)
            settings["iteration_callback"] = callback
        start = time.perf_counter()
        solver = ca.nlpsol("rodplan", "ipopt", _nlp_dict(nlp), settings)
        setup = time.perf_counter() - start

        def status_of(stats):
            code = str(stats.get("return_status", "Internal_Error"))
            return IPOPT_STATUS.get(code, "failed"), code

        return _run(solver, nlp, self.name, status_of, setup)


BACKENDS: dict[str, Backend] = {backend.name: backend for backend in (Ipopt(),)}
"""Every backend rodplan knows, by name (an explicit table, not a registry).

Of the other NLP plugins of the CasADi wheel (sqpmethod, blocksqp,
feasiblesqpmethod, qrsqp, bonmin, scpgen, alpaqa, fatrop), CasADi's ``sqpmethod``
with ``qrqp`` was tried on Case 1 at (4, 4): it stopped after 151 s with
Search_Direction_Becomes_Too_Small, where IPOPT solves in 0.4 s, so none is
wired; a backend is one class here when one proves itself.
"""


class UnknownBackend(ValueError):
    """A solver name that is not in :data:`BACKENDS`."""


def backend(name: str) -> Backend:
    """The backend called ``name``; an error that lists the available ones otherwise."""
    available = [key for key, value in BACKENDS.items() if value.available()]
    if name not in BACKENDS or not BACKENDS[name].available():
        raise UnknownBackend(
            f"unknown solver {name!r}; available: {', '.join(available) or 'none'}"
        )
    return BACKENDS[name]


def solve(nlp: CompiledNLP, name: str = "ipopt", options: SolveOptions | None = None) -> RawResult:
    """Solve a compiled NLP with the named backend."""
    return backend(name).solve(nlp, options or SolveOptions())
