"""NLP backends behind one small protocol.

A backend knows nothing of scenarios: it takes an :class:`~compiler.nlp.NLP`, solves
it, and maps its own return status onto four canonical ones.  Backends import
CasADi's plugins lazily (at solve time), and pass on only the ``options`` of
their allow-list (:mod:`dsl.solver_options`: numeric and algorithmic options,
each of its type; nothing that names a file or a library), refusing any other
with :class:`~dsl.solver_options.InvalidOptions` before CasADi sees it.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Protocol

import casadi as ca
import numpy as np

from rodplan.compiler.nlp import NLP
from rodplan.dsl.solver_options import validate_options
from rodplan.solvers.derivatives import familywise

Status = Literal["solved", "infeasible", "not_converged", "failed"]
STATUSES: tuple[Status, ...] = ("solved", "infeasible", "not_converged", "failed")


@dataclass(frozen=True)
class SolveOptions:
    """What a user may ask of any backend (``solver`` in the scenario)."""

    max_iter: int = 3000
    max_time: float | None = None
    tol: float = 1e-6
    options: dict[str, Any] = field(default_factory=dict)
    """Backend options, checked against the backend's allow-list when it solves."""
    progress: Callable[[dict[str, float]], None] | None = None
    warm: WarmStart | None = None
    stage: Callable[[str], None] | None = None
    """Called with a few words as each stage begins (``"deriving"``, ``"solving"``; the
    refinement and the pipeline add theirs), so a long setup is not silent."""

    def tell(self, stage: str) -> None:
        """Report ``stage`` to :attr:`stage`, if set."""
        if self.stage is not None:
            self.stage(stage)


@dataclass(frozen=True)
class WarmStart:
    """The multipliers of an earlier solve of a problem of the same structure.

    With them (and that solve's ``x`` as the problem's ``x0``) IPOPT starts
    from the earlier primal-dual point: a re-solve after a change of numbers
    takes a few iterations, far fewer than from ``x`` alone or cold (Case 1 at
    (6, 6), the sphere moved and the speed bound changed: measured by
    ``bench/solve.py``, ``resolve_case1`` in ``bench/results/solve.json``; README,
    *Speed*).
    """

    lam_x: np.ndarray
    lam_g: np.ndarray

    @classmethod
    def of(cls, raw: RawResult) -> WarmStart:
        return cls(raw.lam_x, raw.lam_g)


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

    def solve(self, nlp: NLP, options: SolveOptions) -> RawResult: ...


def _nlp_dict(nlp: NLP) -> dict[str, ca.SX]:
    return {"x": nlp.x, "p": nlp.p, "f": nlp.f, "g": nlp.g}


def structure_key(nlp: NLP) -> str:
    """A digest of ``f(x, p)`` and ``g(x, p)``: equal for problems that differ only in numbers.

    Two problems with the same key have the same expressions, so a solver built
    for one (its derivatives, sparsity patterns and symbolic factorization)
    solves the other given its ``p0``, bounds and start.
    """
    ids = (id(nlp.x), id(nlp.p), id(nlp.f), id(nlp.g))
    known = _KEYS.get(ids)
    if known is not None:
        _KEYS.move_to_end(ids)
        return known[1]
    function = ca.Function("structure", [nlp.x, nlp.p], [nlp.f, nlp.g])
    key = hashlib.sha256(function.serialize().encode()).hexdigest()
    # kept with the expressions themselves, so that their ids cannot be reused meanwhile
    _KEYS[ids] = ((nlp.x, nlp.p, nlp.f, nlp.g), key)
    while len(_KEYS) > KNOWN_KEYS:
        _KEYS.popitem(last=False)
    return key


KNOWN_KEYS = 32
"""Structure keys remembered for the expressions they were computed from: a problem
renumbered from another (``dataclasses.replace``, the same expressions, as a replan's)
is not serialized again."""
_KEYS: OrderedDict = OrderedDict()


@dataclass
class SolverCache:
    """Solvers built for problem structures, reused for every problem of the same one.

    An explicit, bounded object (least recently used out first), held by the
    caller: ``solve(..., cache=...)``; :data:`SOLVERS` is the process's own,
    which the pipeline, sweeps and the Python API share.  ``hits`` and
    ``misses`` count lookups.
    """

    size: int = 16
    entries: OrderedDict = field(default_factory=OrderedDict)
    hits: int = 0
    misses: int = 0

    def get(self, key: tuple, build: Callable[[], Any]) -> tuple[Any, bool]:
        """The entry for ``key``, built (and kept) if missing; and whether it was found."""
        if key in self.entries:
            self.entries.move_to_end(key)
            self.hits += 1
            return self.entries[key], True
        self.misses += 1
        entry = build()
        self.entries[key] = entry
        while len(self.entries) > self.size:
            self.entries.popitem(last=False)
        return entry, False

    def clear(self) -> None:
        self.entries.clear()


SOLVERS = SolverCache()
"""The process's solver cache (see :class:`SolverCache`)."""


def _run(solver: ca.Function, nlp: NLP, name: str, status_of,
         setup_seconds: float, warm: WarmStart | None = None) -> RawResult:
    start = time.perf_counter()
    multipliers = {} if warm is None else {"lam_x0": warm.lam_x, "lam_g0": warm.lam_g}
    result = solver(x0=nlp.x0, p=nlp.p0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg,
                    **multipliers)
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


class _Monitor(ca.Callback):
    """IPOPT's iteration callback: enforces the limits of one solve and reports progress.

    Built once per cached solver; :meth:`arm` sets the limits, the bounds and
    the progress function of the next solve, so one solver serves every limit
    (``max_iter``, ``max_time``) without being built again.  It stops IPOPT
    (which then says ``User_Requested_Stop``) and remembers why.
    """

    def __init__(self, variables: int, constraints: int):
        ca.Callback.__init__(self)
        self._sizes = (variables, constraints)
        self.arm(None, np.zeros(constraints), np.zeros(constraints), None, None)
        self.construct("monitor", {})

    def arm(self, report: Callable[[dict[str, float]], None] | None, lbg: np.ndarray,
            ubg: np.ndarray, max_iter: int | None, max_time: float | None) -> None:
        self._report, self._lbg, self._ubg = report, lbg, ubg
        self._max_iter, self._max_time = max_iter, max_time
        self._iteration, self._start, self.stopped = 0, time.perf_counter(), None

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
        elapsed = time.perf_counter() - self._start
        if self._report is not None:
            g = np.array(arg[ca.nlpsol_out().index("g")]).reshape(-1)
            violation = float(np.max(np.concatenate([self._lbg - g, g - self._ubg, [0.0]])))
            self._report({
                "iteration": self._iteration,
                "objective": float(arg[ca.nlpsol_out().index("f")]),
                "violation": violation,
                "elapsed": elapsed,
            })
        if self._max_iter is not None and self._iteration >= self._max_iter:
            self.stopped = "Maximum_Iterations_Exceeded"
        elif self._max_time is not None and elapsed >= self._max_time:
            self.stopped = "Maximum_WallTime_Exceeded"
        self._iteration += 1
        return [1 if self.stopped or STOP.is_set() else 0]  # STOP: User_Requested_Stop


STOP = threading.Event()
"""Set by an interrupt handler (Ctrl-C, SIGTERM): the running solve stops at its next
iteration with ``User_Requested_Stop``, even where CasADi swallows the exception the
handler raised.  Whoever sets it clears it when the interrupt has been handled."""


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


IPOPT_WARM: dict[str, Any] = {
    "warm_start_init_point": "yes",
    "warm_start_bound_push": 1e-9,
    "warm_start_mult_bound_push": 1e-9,
    "mu_init": 1e-5,
}
"""IPOPT options of a primal-dual warm start (:class:`WarmStart`), chosen by measurement
on the re-solve above: without the pushes and the small initial barrier, or with larger
ones, it took more iterations (measured when this was chosen; see the git log of these
lines)."""

IPOPT_DEFAULTS: dict[str, Any] = {
    "mu_strategy": "adaptive",
    "perturb_inc_fact_first": 10.0,
    "perturb_inc_fact": 4.0,
    "mumps_pivot_order": 0,
}
"""IPOPT options rodplan sets unless ``solver.options`` says otherwise, chosen by
measurement (``bench/solve.py``: iterations from the default start, the certified
transcription, when these were chosen; see the git log of these lines and the README,
*What made it fast*).  The adaptive barrier update cut Case 1's iterations; the
direction-field rows make the Hessian indefinite, and raising the Hessian
perturbation more gently after the first failed inertia test (factors 10 and 4
instead of IPOPT's 100 and 8) cut them again, on Case 1, the 10x helix and
``obstacle_course.yaml`` (which had not converged within its time limit).  MUMPS's
approximate minimum degree ordering (``mumps_pivot_order`` 0, where IPOPT lets MUMPS
choose) factorizes the refined problems faster, with the patches lifted in one stage
(``compiler.hull.refine``): measured side by side, README *Speed*.  The probing and
LOQO barrier oracles, MUMPS's other orders and its scalings, SPRAL, and no NLP scaling
were each slower or no better."""


IPOPT_MEMORY: dict[str, Any] = {"mumps_mem_percent": 100}
"""The workspace MUMPS allocates for a factorization beyond its own estimate, in percent:
rodplan's setting, which a scenario cannot change (``dsl.solver_options.REFUSED``).
IPOPT's default, 1000, has MUMPS allocate eleven times what it estimated, afresh for
every factorization; above glibc's mmap threshold (at most 32 MB) such a block comes
from the kernel, which zeroes its pages each time (system time was a fifth of IPOPT's on
Case 1 split 2 x 2).  The factorizations are the same (the same iterations and point, bit
for bit: ``tests/solvers/test_backends.py``).  Measured side by side (``bench/solve.py
--out solve-memory``, README *Speed*): split 2 x 2 1.86 to 1.63 s, the obstacle course,
the gate, the baton turn and the tight curl 1.15 to 1.23 times faster, the small cases
within the noise.  500 was as quick on split 2 x 2 but not on the gate, whose workspace
crossed the threshold again.  Should MUMPS run short, IPOPT doubles the percentage and
factorizes again (Case 1 at (10, 10): twice in 64 iterations)."""


NLPSOL_LEAN: dict[str, Any] = {"no_nlp_grad": True, "calc_lam_p": False}
"""``nlpsol`` options that spare CasADi a function nothing reads: by default its
base class builds, for every solver, the gradient of the Lagrangian in ``x`` and
``p`` (a reverse sweep over the whole problem), only to compute ``lam_p``, the
parameters' multipliers, after the solve.  rodplan reads ``x``, ``f``, ``g``,
``lam_x`` and ``lam_g``, which IPOPT itself returns (bit for bit the same without
it: ``tests/solvers/test_backends.py``); Case 1 at (6, 6) builds its solver
0.03 s sooner."""


class Ipopt:
    """IPOPT (interior point) through CasADi, exact derivatives (built family by family:
    :mod:`solvers.derivatives`), MUMPS.

    Solvers are kept in a :class:`SolverCache` by problem structure and
    options, so a problem that differs from an earlier one only in numbers
    pays no derivative setup (``setup_seconds`` is then the cache lookup).
    ``max_iter`` and ``max_time`` are enforced by the iteration callback,
    not built into the solver, so they do not split the cache.
    """

    name = "ipopt"

    def available(self) -> bool:
        return bool(ca.has_nlpsol("ipopt"))

    def solve(self, nlp: NLP, options: SolveOptions,
              cache: SolverCache | None = None) -> RawResult:
        start = time.perf_counter()
        (solver, monitor), warm = self.prepare(nlp, options, cache), self._warm(nlp, options)
        monitor.arm(options.progress, nlp.lbg, nlp.ubg, options.max_iter, options.max_time)
        setup = time.perf_counter() - start
        options.tell("solving (IPOPT)")

        def status_of(stats):
            code = str(stats.get("return_status", "Internal_Error"))
            if code == "User_Requested_Stop" and monitor.stopped:
                code = monitor.stopped
            return IPOPT_STATUS.get(code, "failed"), code

        return _run(solver, nlp, self.name, status_of, setup, warm)

    def prepare(self, nlp: NLP, options: SolveOptions,
                cache: SolverCache | None = None) -> tuple[ca.Function, _Monitor]:
        """The solver (and its iteration monitor) that :meth:`solve` uses for ``nlp`` with
        ``options``: found in ``cache`` (default :data:`SOLVERS`) or built and kept there."""
        allowed = validate_options(self.name, options.options)
        ipopt = {
            **IPOPT_DEFAULTS,
            "max_iter": 10**9,  # the monitor stops at options.max_iter
            "tol": options.tol,
            "print_level": 0,
            "sb": "yes",
        }
        if self._warm(nlp, options) is not None:
            ipopt.update(IPOPT_WARM)
        ipopt.update(allowed)
        ipopt.update(IPOPT_MEMORY)
        key = (self.name, structure_key(nlp), json.dumps(ipopt, sort_keys=True, default=str))

        def build():
            options.tell("deriving (CasADi builds the derivatives)")
            monitor = _Monitor(nlp.variables, nlp.constraints)
            settings: dict[str, Any] = {"ipopt": ipopt, "print_time": False,
                                        "iteration_callback": monitor, **NLPSOL_LEAN}
            exact = ipopt.get("hessian_approximation", "exact") == "exact"
            settings.update(familywise(nlp, hessian=exact))
            return ca.nlpsol("rodplan", "ipopt", _nlp_dict(nlp), settings), monitor

        return (cache if cache is not None else SOLVERS).get(key, build)[0]

    @staticmethod
    def _warm(nlp: NLP, options: SolveOptions) -> WarmStart | None:
        """``options.warm`` if its multipliers fit ``nlp`` (else a cold start)."""
        warm = options.warm
        if warm is not None and (warm.lam_x.size, warm.lam_g.size) != (nlp.variables,
                                                                        nlp.constraints):
            return None  # multipliers of another structure: start cold
        return warm


class Blocksqp:
    """blockSQP (SQP with blockwise quasi-Newton Hessians) through CasADi, MUMPS.

    A cross-check for small problems, not a production backend: on Case 1 it
    converges at (4, 4) to IPOPT's optimum, far slower than IPOPT, and does
    not converge at (6, 6) (the figures are in the README, *Why a solve
    fails*).  It has no wall-time limit and reports no per-iteration progress;
    ``max_time`` and ``progress`` are ignored (bound it from outside).
    """

    name = "blocksqp"

    def available(self) -> bool:
        return bool(ca.has_nlpsol("blocksqp")) and bool(ca.has_linsol("mumps"))

    def solve(self, nlp: NLP, options: SolveOptions) -> RawResult:
        allowed = validate_options(self.name, options.options)
        settings: dict[str, Any] = {
            "linsol": "mumps",   # the default, ma27, needs HSL, which the wheel lacks
            "schur": False,      # the Schur complement step needs ma27 too
            "restore_feas": False,  # so does the feasibility restoration phase: with it,
            # a line search that fails raised "Cannot load ... libcasadi_linsol_ma27"
            # (Case 1 at (4, 4), one BLAS thread, iteration 239); without, that is a status
            "hess_update": 2,    # damped BFGS blocks
            "max_iter": options.max_iter,
            "opttol": options.tol,
            "nlinfeastol": options.tol,
            "print_header": False,
            "print_iteration": False,
            "print_time": False,
        }
        settings.update(allowed)
        start = time.perf_counter()
        solver = ca.nlpsol("rodplan", "blocksqp", _nlp_dict(nlp), settings)
        setup = time.perf_counter() - start

        def status_of(stats):
            code = str(stats.get("unified_return_status", "SOLVER_RET_UNKNOWN"))
            if stats.get("success"):
                return "solved", code
            if code == "SOLVER_RET_LIMITED":
                return "not_converged", code
            if code == "SOLVER_RET_INFEASIBLE":
                return "infeasible", code
            return "failed", code

        began = time.perf_counter()
        try:
            with _silenced_stdout():  # qpOASES prints its licence banner from C
                raw = _run(solver, nlp, self.name, status_of, setup)
        except RuntimeError as error:  # e.g. a plugin the wheel lacks, asked for by options
            return RawResult(
                x=np.asarray(nlp.x0, dtype=float), lam_g=np.zeros(nlp.constraints),
                lam_x=np.zeros(nlp.variables), objective=float("nan"), status="failed",
                return_status=f"error: {_casadi_reason(error)}", iterations=0,
                solve_seconds=time.perf_counter() - began, backend=self.name,
                setup_seconds=setup)
        # one gradient and Jacobian evaluation per iteration, plus the first
        iterations = max(int(raw.stats.get("n_call_nlp_gf_jg", 1)) - 1, 0)
        return replace(raw, iterations=iterations)


def _casadi_reason(error: RuntimeError) -> str:
    """The line of a CasADi error that says what went wrong (a missing plugin's name, or
    the first line)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    for line in lines:
        if "Cannot load shared library" in line:
            return line[line.index("Cannot load"):]
    return lines[0] if lines else type(error).__name__


@contextmanager
def _silenced_stdout() -> Iterator[None]:
    """Send the process's C-level standard output to /dev/null for the block."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no file descriptor 1 (embedded interpreters)
        yield
        return
    with open(os.devnull, "wb") as null:
        os.dup2(null.fileno(), 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


BACKENDS: dict[str, Backend] = {backend.name: backend for backend in (Ipopt(), Blocksqp())}
"""Every backend rodplan knows, by name (an explicit table, not a registry).

Every NLP plugin of the CasADi 3.8.2 wheel was tried on Case 1 (each from the
same start, with a 150 s limit; madnlp, knitro, snopt and worhp are not in the
wheel), when this table was written (see the git log of these lines; IPOPT's own
times are in the README, *Speed*).  Only blockSQP (:class:`Blocksqp`, wired as a
cross-check) and ``sqpmethod`` with a limited-memory Hessian and the daqp, osqp or
proxqp QP solvers converge at (4, 4), each far slower than IPOPT; none but IPOPT
converges at (6, 6).
``sqpmethod`` with the exact Hessian diverges or stalls with every QP solver
and convexification; feasiblesqpmethod needs a feasible start; scpgen needs MX
and then diverges; fatrop's structure detection rejects the problem; alpaqa
stops at its own limits; bonmin is IPOPT underneath (and found a worse local
optimum).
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


def solve(nlp: NLP, name: str = "ipopt", options: SolveOptions | None = None,
          cache: SolverCache | None = None) -> RawResult:
    """Solve a compiled NLP with the named backend (IPOPT reuses ``cache``, by default
    :data:`SOLVERS`; the other backends build their solver each time)."""
    chosen = backend(name)
    if isinstance(chosen, Ipopt):
        return chosen.solve(nlp, options or SolveOptions(), cache=cache)
    return chosen.solve(nlp, options or SolveOptions())


def prepare(nlp: NLP, name: str = "ipopt", options: SolveOptions | None = None,
            cache: SolverCache | None = None) -> None:
    """Build the solver :func:`solve` would use, into ``cache``, without solving (for
    IPOPT; the other backends build theirs at each solve): so a later solve pays no
    derivative setup."""
    chosen = backend(name)
    if isinstance(chosen, Ipopt):
        chosen.prepare(nlp, options or SolveOptions(), cache=cache)
