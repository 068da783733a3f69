"""Replanning in flight: a :class:`Planner` keeps a certified plan and replans from a state.

The mission's clock starts at the first plan's t = 0.  ``Planner.replan(at, ...)``
makes a new plan whose own t = 0 is the mission time ``at``:

* it starts from a :class:`State` (by default the current plan's own state at
  ``at``; or a measured one, :meth:`State.measured`): the initial formation is
  the state's position curve, pinned, and rows hold its velocity and attitude
  (``compiler.terms.start``), so position and velocity are continuous;
* obstacles are where the scenario says at ``at`` (a moving one's centre
  ``center + velocity at + acceleration at^2 / 2``, its velocity then
  ``velocity + acceleration at``), or as the caller updates them;
* a fixed horizon keeps the mission's end (``horizon - at`` remains); a free one
  keeps its bounds, less the time already flown;
* it is solved on the current plan's patches from the current plan's remainder
  (its restriction to ``[at, end]``, de Casteljau in t), and, from the second
  replan on, from the previous replan's primal-dual point.  The replans' NLP is
  compiled once, when the planner is made (a replan at t = 0), and its solvers
  built then: a replan only renumbers it (the new numbers are parameters and pins,
  ``solvers.backends.SolverCache``), unless its obstacles change in kind;
* a warm replan first tries IPOPT's fast warm settings (:data:`REPLAN_FAST`) within
  :data:`FAST_ITERATIONS`; one that converges but that the certificate refuses by a hair
  is polished (:data:`POLISH`: solved on, from its own primal-dual point, to a tighter
  constraint tolerance); if the attempt still does not solve and certify (a disturbed
  state can take it hundreds of iterations), the replan is solved again from the same
  start, cold (the scenario's own settings, no multipliers), as the first replan is;
* it is certified like any plan (every judged entry; the kinematic residuals,
  which a certificate only reports, are left out).  A replan that does not solve or certify is a
  status: the current plan stays the plan (:attr:`Planner.current`).
"""

from __future__ import annotations

import copy
import time as clock
from dataclasses import dataclass, replace
from types import SimpleNamespace
from typing import Any

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.bernstein import NotDecided
from rodplan.compiler.compile import compile_scenario, guess_separations
from rodplan.compiler.hull import Patches
from rodplan.compiler.nlp import CompiledNLP
from rodplan.compiler.table import needs_directions, obstacle_numbers
from rodplan.compiler.terms.start import KEY as START_KEY
from rodplan.compiler.terms.start import Start
from rodplan.dsl import Scenario, ScenarioError, geometry
from rodplan.dsl.geometry import SHAPE_PLACES
from rodplan.dsl.loader import validate_data
from rodplan.dsl.solver_options import canonical
from rodplan.pipeline import Plan, plan
from rodplan.solvers.backends import SolveOptions, SolverCache, WarmStart, prepare, solve
from rodplan.solvers.certificate import CannotCertify, Certificate, certify, judge
from rodplan.solvers.findings import Finding
from rodplan.solvers.refine import Refined, Round
from rodplan.solvers.solution import Solution, invert


@dataclass(frozen=True)
class State:
    """The rod at one time: control points along s (degree m, ``(m+1, 3)`` each) of its
    position, velocity (m/s) and attitude (Z-Y-X Euler angles)."""

    position: np.ndarray
    velocity: np.ndarray
    theta: np.ndarray

    def __post_init__(self) -> None:
        """A state is untrusted input (a measurement): three finite ``(m+1, 3)`` arrays."""
        Start(np.asarray(self.position, dtype=float), np.asarray(self.velocity, dtype=float),
              np.asarray(self.theta, dtype=float))

    @classmethod
    def of_plan(cls, solution: Solution, at: float) -> State:
        """The state of a plan at its own time ``at`` (s, clipped to [0, T])."""
        u = float(np.clip(at / solution.horizon, 0.0, 1.0))
        weights = bz.basis(solution.degree[1], np.array([u]))[0]  # (n+1,)
        r, theta = solution.fields["r"], solution.fields["theta"]
        rate = bz.derivative_surface(r, 1) / solution.horizon
        rate_weights = bz.basis(solution.degree[1] - 1, np.array([u]))[0]
        return cls(np.einsum("j,ijc->ic", weights, r),
                   np.einsum("j,ijc->ic", rate_weights, rate),
                   np.einsum("j,ijc->ic", weights, theta))

    @classmethod
    def measured(cls, positions: Any, velocities: Any, degree: int,
                 theta: Any | None = None) -> State:
        """A state from the N agents' measured positions and velocities ``(N, 3)`` (agent i
        at s_i = i s_f / (N - 1)), projected by least squares onto degree ``degree`` in s;
        ``theta`` (``(N, 3)`` Euler angles) defaults to level, yaw 0."""
        positions = np.asarray(positions, dtype=float)
        velocities = np.asarray(velocities, dtype=float)
        if positions.ndim != 2 or positions.shape[1] != 3 or velocities.shape != positions.shape:
            raise ValueError("positions and velocities must both be (N, 3)")
        if positions.shape[0] < degree + 1:
            raise ValueError(f"{positions.shape[0]} agents cannot fix a curve of degree {degree}")
        s = np.linspace(0.0, 1.0, positions.shape[0])
        angles = np.zeros_like(positions) if theta is None else np.asarray(theta, dtype=float)
        return cls(*(bz.project_curve(s, values, degree)
                     for values in (positions, velocities, angles)))


@dataclass(frozen=True)
class Replan:
    """The outcome of one replan: when (mission time), the new plan's solution and
    certificate (``None`` unless it solved), and what it cost."""

    at: float
    status: str
    solution: Solution
    certificate: Certificate | None
    seconds: float
    """Wall time of the replan: building the scenario, compiling, solving, certifying."""
    iterations: int
    setup_seconds: float
    """The solver's derivative setup (zero, or nearly, once the structure is cached)."""
    compile_seconds: float = 0.0
    """Building the replanned scenario and compiling it."""
    solve_seconds: float = 0.0
    """The solver's own time (setup excluded)."""
    certify_seconds: float = 0.0
    """Certifying the new plan."""
    attempts: int = 1
    """Solves it took: 1 for one that solved and certified at once; one more for a fast
    warm attempt (:data:`REPLAN_FAST`) refused by a hair and polished (:data:`POLISH`),
    one more when the replan was solved again, cold (so 2 or 3); 0 for a replan refused
    before any solve.  ``iterations`` and the seconds (setup, solve, certify) count every
    solve."""
    polished: bool = False
    """Whether the fast attempt was polished (:data:`POLISH`)."""

    @property
    def accepted(self) -> bool:
        """Whether the replan solved and certified (and so became the current plan)."""
        return self.status == "solved"


def replanned_scenario(scenario: Scenario, state: State, at: float, remaining: float,
                       obstacles: list[dict[str, Any]] | None = None) -> Scenario:
    """The scenario of a plan that starts at mission time ``at`` from ``state``.

    ``remaining``: the horizon left (a fixed horizon) or the current plan's
    (the free horizon's guess).  ``obstacles`` replaces the scenario's (as
    scenario data, at mission time 0 for ones that move).

    Raises
    ------
    ScenarioError
        When the replanned scenario is not valid (e.g. no time is left).
    """
    data = scenario.model_dump(mode="json")
    data["formation"]["length"] = scenario.length
    data["formations"]["initial"] = {
        "bezier": state.position.tolist(), "parameterization": "uniform", "fit": "exact",
        "attitude": "free", "at_rest": False}
    items = data["obstacles"] if obstacles is None else copy.deepcopy(list(obstacles))
    for item in items:
        for shape, place in SHAPE_PLACES.items():
            body = item.get(shape) if isinstance(item, dict) else None
            if isinstance(body, dict):
                _advance(body, place, at)
    data["obstacles"] = items
    timing = data["time"]
    if scenario.time.is_free:
        low, high = scenario.time.bounds
        timing["bounds"] = [max(low - at, 1e-3 * remaining), max(high - at, remaining)]
        timing["guess"] = remaining
    else:
        timing["horizon"] = float(scenario.time.horizon) - at
    return validate_data(data, scenario.source)


def _advance(body: dict[str, Any], place: str, at: float) -> None:
    """A moving obstacle's data (``body``, its shape's mapping) moved to mission time
    ``at``: its ``place`` by ``velocity at + acceleration at^2 / 2`` and, if it
    accelerates, its velocity to ``velocity + acceleration at``.  Data that is not lists
    of numbers of the right shapes is left as it is, for validation to report at its
    key."""
    given = {key: body.get(key) for key in ("velocity", "acceleration")}
    if all(value is None for value in given.values()) or not all(
            isinstance(value, list | tuple) for value in (*given.values(), body.get(place))
            if value is not None):  # scenario data is lists (YAML, JSON)
        return
    try:
        velocity, acceleration = (np.zeros(3) if value is None
                                  else np.asarray(value, dtype=float)
                                  for value in given.values())
        where = np.asarray(body[place], dtype=float)
    except (KeyError, TypeError, ValueError):
        return
    if velocity.shape != (3,) or acceleration.shape != (3,) or where.shape[-1:] != (3,) or \
            not all(np.isfinite(array).all() for array in (velocity, acceleration, where)):
        return
    motion = SimpleNamespace(velocity=velocity, acceleration=acceleration)
    with np.errstate(all="ignore"):  # an overflow is validation's to report, at its key
        body[place] = (where + geometry.obstacle_offset(motion, at)).tolist()
        if given["acceleration"] is not None:  # the velocity at the new t = 0
            body["velocity"] = geometry.obstacle_rate(motion, at).tolist()


REPLAN_FAST: dict[str, Any] = {"mu_max": 1e-7, "mumps_scaling": 0,
                                "mumps_permuting_scaling": 0, "fast_step_computation": "yes"}
"""IPOPT options of a warm replan's fast attempt (under ``solver.options``, which override
them), chosen by measurement (``bench/replan.py``; warm replans side by side in one
process, see the README, *Replanning*).  Capping the adaptive barrier parameter keeps
IPOPT from re-centring the previous plan's slack direction fields at a large barrier and
walking back; near the previous optimum MUMPS's scalings of the KKT system cost more
than they give.  The same optimum as the scenario's own warm settings, in fewer
iterations.  IPOPT's fast step computation (no residual check of the search direction,
so no iterative refinement) cut the fast attempt's IPOPT time by a tenth in the same
iterations: its directions are taken on trust, and the certificate and the second attempt
judge where they lead.  (A monotone barrier from 1e-7 took half the iterations, but only because it
stopped at the barrier's own optimum, 9e-5 above the plan's cost: within ``tol``, yet not
the optimum a cold solve finds.)  On a disturbed state the cap can end a bound a hair
outside (refused by the certificate) or take hundreds of iterations: hence
:data:`FAST_ITERATIONS` and the second attempt."""

FAST_ITERATIONS = 25
"""Iterations the fast attempt may take (it takes 8 to 14 near the previous optimum)
before the replan is solved again, cold."""


POLISH: dict[str, Any] = {"constr_viol_tol": 1e-8}
"""IPOPT options that a polish adds to the fast attempt's (over ``solver.options``).

IPOPT's own test of the constraints (``constr_viol_tol``, 1e-4 by default, unscaled)
lets a converged solve end at about the certificate's tolerance (a bound within 1e-6 of
its value), so now and then the certificate refuses a replan by a hair: a thrown ball's
disturbed loop (``tests/rodplan/test_simulate.py``, seed 5) had a replan 4.9e-7 m/s
above its 0.35 m/s speed bound after both attempts.  Asking every fast attempt for
1e-8 took one more iteration in every undisturbed replan (9 to 10, 2.5 ms of 25);
instead, a fast attempt refused by a hair (:data:`HAIRLINE`) is polished: solved on from
its own primal-dual point with this tolerance, for at most :data:`POLISH_ITERATIONS`,
and certified again, before any cold solve (``bench/replan.py``, README
*Replanning*)."""

POLISH_ITERATIONS = 10
"""Iterations a polish may take (from a converged point, it takes a few)."""

HAIRLINE = 1e-5
"""The largest violation, relative to its bound (or absolute where the bound is below 1),
of a certificate's failed entry that a polish may mend: ten times the certificate's own
tolerance (``solvers.certificate.TOL``)."""


def _polish_options(backend: str, fast: SolveOptions) -> SolveOptions:
    """The polish's options: the fast attempt's with :data:`POLISH` over them (in either
    spelling) and at most :data:`POLISH_ITERATIONS`."""
    kept = {name: value for name, value in fast.options.items()
            if canonical(backend, name) not in POLISH}
    return replace(fast, options={**kept, **POLISH}, max_iter=POLISH_ITERATIONS)


def _by_a_hair(raw: Any, certificate: Certificate | None) -> bool:
    """Whether a converged solve's certificate failed only by a hair (:data:`HAIRLINE`)."""
    if raw.status != "solved" or certificate is None or certificate.passed:
        return False
    return all(entry.margin is not None
               and -entry.margin <= HAIRLINE * max(1.0, abs(entry.bound))
               for entry in certificate.failures)


def _fast_options(backend: str, options: SolveOptions) -> SolveOptions | None:
    """The fast attempt's options: :data:`REPLAN_FAST` under the scenario's own (in either
    spelling, ``mu_init`` or ``ipopt.mu_init``) and at most :data:`FAST_ITERATIONS`; ``None``
    for backends other than IPOPT."""
    if backend != "ipopt":
        return None
    given = options.options
    named = {canonical(backend, name) for name in given}
    fast = {**{k: v for k, v in REPLAN_FAST.items() if k not in named}, **given}
    return replace(options, options=fast, max_iter=min(options.max_iter, FAST_ITERATIONS))


class Planner:
    """Plans a scenario once, then replans in flight (see the module docstring).

    ``Planner(scenario)`` solves and certifies the first plan (``rodplan.plan``);
    if it does not solve, :attr:`current` is ``None`` and :meth:`replan` refuses.
    """

    def __init__(self, scenario: Scenario, *, options: SolveOptions | None = None) -> None:
        if not isinstance(scenario, Scenario):  # a sheet's (dsl.sheet.SheetScenario)
            raise TypeError(f"a Planner replans a rod's scenario, not a "
                            f"{type(scenario).__name__}")
        self.scenario = scenario
        self.first: Plan = plan(scenario)
        self.options = options or SolveOptions(
            max_iter=scenario.solver.max_iter, max_time=scenario.solver.max_time,
            tol=scenario.solver.tol, options=dict(scenario.solver.options))
        solved = self.first.solution.status == "solved"
        self.current: Solution | None = self.first.solution if solved else None
        self.started = 0.0
        """The mission time of the current plan's t = 0."""
        self.history: list[Replan] = []
        refinement = self.first.solution.refinement or {}
        self.patches = Patches(tuple(tuple(p) for p in refinement["patches"])) \
            if refinement.get("patches") else None
        """The patches of the first plan, which every replan solves on (one structure)."""
        self.pairs = refinement.get("pairs", "near")
        """The separation's rows of the first plan (``compiler.terms.separation``)."""
        self._warm: tuple[Any, Any] | None = None  # (nlp, raw) of the last replan
        self._signature: tuple | None = None  # of the scenario the last replan solved
        self.cache = SolverCache()
        """The planner's own solvers (IPOPT, cold and warm), kept whatever else runs."""
        self._template: CompiledNLP | None = None  # the replans' NLP, compiled ahead
        self._template_signature: tuple | None = None
        if self.current is not None:
            self._prepare()

    def _prepare(self) -> None:
        """Compile the replans' structure once (a replan at t = 0 from the plan's own
        state) and build its solvers, cold, fast warm and polish, so that no replan in flight
        compiles or pays a derivative setup unless its obstacles change in kind."""
        current = self.current
        state = State.of_plan(current, 0.0)
        start = Start(state.position, state.velocity, state.theta)
        try:
            scenario = replanned_scenario(self.scenario, state, 0.0, current.horizon)
            nlp = compile_scenario(scenario, patches=self.patches, start=start,
                                   guess=_remainder(current, 0.0), pairs=self.pairs)
        except ScenarioError:  # each replan compiles, and says why it cannot
            return
        name = scenario.solver.name
        prepare(nlp, name, self.options, cache=self.cache)
        warm = WarmStart(np.zeros(nlp.variables), np.zeros(nlp.constraints))  # sizes only:
        fast = _fast_options(name, replace(self.options, warm=warm))  # they pick the warm one
        if fast is not None:
            prepare(nlp, name, fast, cache=self.cache)
            prepare(nlp, name, _polish_options(name, fast), cache=self.cache)
        self._template, self._template_signature = nlp, _signature(scenario)

    def state(self, at: float) -> State:
        """The current plan's state at mission time ``at``."""
        if self.current is None:
            raise RuntimeError("no plan to take a state from: the first plan did not solve")
        return State.of_plan(self.current, at - self.started)

    def replan(self, at: float, state: State | None = None,
               obstacles: list[dict[str, Any]] | None = None) -> Replan:
        """A new certified plan from ``state`` (default: the current plan's) at mission
        time ``at``, with ``obstacles`` (scenario data) if given; see the module docstring."""
        if self.current is None:
            raise RuntimeError("cannot replan: the first plan did not solve")
        began = clock.perf_counter()
        local = at - self.started
        current = self.current
        if not 0.0 <= local < current.horizon:
            raise ValueError(f"mission time {at} s is outside the current plan "
                             f"[{self.started}, {self.started + current.horizon}] s")
        state = state or State.of_plan(current, local)
        if state.position.shape != current.fields["r"][:, 0].shape:
            return self._refused(at, began, f"a state of degree {state.position.shape[0] - 1} "
                                 f"for plans of degree m = {current.degree[0]}")
        remaining = current.horizon - local
        try:
            scenario = replanned_scenario(self.scenario, state, at, remaining, obstacles)
        except ScenarioError as error:
            return self._refused(at, began, str(error))
        guess = _remainder(current, local)
        signature = _signature(scenario)
        nlp, warm = self._renumbered(scenario, signature, state, guess)
        if nlp is None:  # obstacles of another kind than the template's
            start = Start(state.position, state.velocity, state.theta)
            nlp = compile_scenario(scenario, patches=self.patches, start=start, guess=guess,
                                   pairs=self.pairs)
        compiled = clock.perf_counter()
        solution, certificate, raw, spent = self._solved(nlp, scenario, warm, began, compiled)
        if solution.status == "solved":
            self.current, self.started, self._warm = solution, at, (nlp, raw)
            self._signature = signature
        done = clock.perf_counter()
        outcome = Replan(at, solution.status, solution, certificate, done - began,
                         spent["iterations"], spent["setup"], compiled - began, spent["solve"],
                         spent["certify"], spent["attempts"], spent["polished"])
        self.history.append(outcome)
        return outcome

    def _renumbered(self, scenario: Scenario, signature: tuple, state: State,
                    guess: dict[str, np.ndarray]) -> tuple[CompiledNLP | None, WarmStart | None]:
        """The replan's NLP without compiling, and the multipliers to start from: the last
        replan's NLP and primal-dual point if ``scenario`` (of :func:`_signature`
        ``signature``) has its structure; else the template's (cold, the separations
        guessed anew) if it has that one; else ``(None, None)`` (compile)."""
        if self._warm is not None and signature == self._signature:
            template, previous = self._warm
            nlp = renumbered(template, scenario, state, guess, previous.x)
            if nlp is not None:
                return replace(nlp, x0=nlp.consistent_start(nlp.x0)), WarmStart.of(previous)
        if self._template is not None and signature == self._template_signature:
            nlp = renumbered(self._template, scenario, state, guess, self._template.x0)
            if nlp is not None:
                x0 = nlp.x0
                if self.patches is not None:  # as a compilation guesses them, for guess
                    values = nlp.layout.unpack(x0)
                    horizon = values.get("horizon", guess["horizon"])  # clipped to its bounds
                    values.update(guess_separations(scenario, values["r"], self.patches,
                                                    nlp.layout, float(horizon[0])))
                    x0 = nlp.layout.pack(values)
                return replace(nlp, x0=nlp.consistent_start(x0)), None
        return None, None

    def _solved(self, nlp: CompiledNLP, scenario: Scenario, warm: WarmStart | None,
                began: float, compiled: float) -> tuple[Solution, Certificate | None, Any,
                                                         dict[str, Any]]:
        """Solve and certify a replan: warm, the fast attempt first (polished if its
        certificate refused it by a hair, :data:`POLISH`) and, if it does not solve and
        certify, a cold solve from the same start (see the module docstring).
        Returns the solution, its certificate, the last solve's raw result and what the
        solves spent.  When both fail, the solution is the cold one's, its diagnosis
        followed by the fast attempt's."""
        name = scenario.solver.name
        fast = None if warm is None else _fast_options(name, replace(self.options, warm=warm))
        spent = {"iterations": 0, "setup": 0.0, "solve": 0.0, "certify": 0.0, "attempts": 0,
                 "polished": False}
        first = None
        for attempt in (self.options,) if fast is None else (fast, self.options):
            if first is not None:
                attempt = self._within_time_left(attempt, compiled)
                if attempt is None:
                    break
            raw, solution, certificate = self._attempt(nlp, name, attempt, scenario, began,
                                                       compiled, spent)
            polish = None
            if attempt is fast and _by_a_hair(raw, certificate):  # polish it (POLISH)
                polish = self._within_time_left(
                    replace(_polish_options(name, fast), warm=WarmStart.of(raw)), compiled)
            if polish is not None:
                spent["polished"] = True
                raw, solution, certificate = self._attempt(
                    replace(nlp, x0=raw.x), name, polish, scenario, began, compiled, spent)
            if solution.status == "solved":
                return solution, certificate, raw, spent
            if first is not None:
                solution = replace(solution, diagnosis=solution.diagnosis + tuple(
                    replace(finding, constraint=f"(fast warm attempt) {finding.constraint}")
                    for finding in first.diagnosis))
            first = solution
        return first, None, raw, spent

    def _within_time_left(self, options: SolveOptions, compiled: float) -> SolveOptions | None:
        """``options`` limited to the time the replan has left of ``solver.max_time``
        (counted from ``compiled``); ``None`` when none is left."""
        if self.options.max_time is None:
            return options
        left = self.options.max_time - (clock.perf_counter() - compiled)
        return replace(options, max_time=left) if left > 0.0 else None

    def _attempt(self, nlp: CompiledNLP, name: str, options: SolveOptions,
                 scenario: Scenario, began: float, compiled: float,
                 spent: dict[str, Any]) -> tuple[Any, Solution, Certificate | None]:
        """One solve of a replan and its certificate, its costs added to ``spent``."""
        raw = solve(nlp, name, options, cache=self.cache)
        solved = clock.perf_counter()
        solution, certificate = self._certified(nlp, raw, scenario, began, compiled)
        spent["attempts"] += 1
        spent["iterations"] += raw.iterations
        spent["setup"] += raw.setup_seconds
        spent["solve"] += raw.solve_seconds
        spent["certify"] += clock.perf_counter() - solved
        return raw, solution, certificate

    def _certified(self, nlp: CompiledNLP, raw: Any, scenario: Scenario, began: float,
                   compiled: float) -> tuple[Solution, Certificate | None]:
        """The solution of one solve of a replan, judged by its certificate (``None``
        unless it solved); ``status`` is ``"failed"`` when the certificate cannot decide."""
        solution = invert(nlp, raw, 0.0, self.options.tol)
        if self.patches is not None:  # one round on the first plan's patches
            round_ = Round(len(self.patches), raw.status, raw.return_status, raw.iterations,
                           compiled - began, raw.setup_seconds, raw.solve_seconds)
            solution = replace(solution, refinement=Refined(
                nlp, raw, self.patches, (round_,), compiled - began, False,
                self.pairs).to_dict())
        if solution.status != "solved":
            return solution, None
        try:
            certificate = certify(solution, scenario, kinematics=False)
        except (NotDecided, CannotCertify) as error:  # the replan is not taken
            return replace(solution, status="failed", diagnosis=(
                Finding(key="certificate", constraint=f"not decided: {error}"),)), None
        return judge(solution, certificate, scenario), certificate

    def _refused(self, at: float, began: float, reason: str) -> Replan:
        failed = replace(self.current, status="failed",
                         diagnosis=(Finding(key="replan", constraint=reason),))
        outcome = Replan(at, "failed", failed, None, clock.perf_counter() - began, 0, 0.0,
                         attempts=0)
        self.history.append(outcome)
        return outcome


def _remainder(solution: Solution, local: float) -> dict[str, np.ndarray]:
    """The plan's fields restricted to ``[local, T]`` in t (de Casteljau), and the horizon
    left: the same motion from ``local`` on, as the new plan's start."""
    n = solution.degree[1]
    u = float(np.clip(local / solution.horizon, 0.0, 1.0 - 1e-9))
    restriction = bz.restriction_matrix(n, u, 1.0)
    out = {name: np.einsum("jk,ikc->ijc", restriction, field)
           for name, field in solution.fields.items()}
    out["horizon"] = np.array([solution.horizon * (1.0 - u)])
    return out


def _signature(scenario: Scenario) -> tuple:
    """What a replan's structure depends on beyond the first replan's: the obstacles'
    kinds, which move, and the margins that are constants of the rows (those of
    halfspaces, boxes and polytopes; a sphere's or ellipsoid's is in its frame, a
    parameter)."""
    return tuple((obstacle.shape_key, geometry.is_moving(obstacle.shape),
                  geometry.is_accelerating(obstacle.shape),
                  None if needs_directions(obstacle.shape)
                  else scenario.obstacle_margin(obstacle))
                 for obstacle in scenario.obstacles)


def renumbered(template: CompiledNLP, scenario: Scenario, state: State,
               guess: dict[str, np.ndarray], x: np.ndarray) -> CompiledNLP | None:
    """``template`` (a replan's NLP) with the numbers of another replan of the same
    structure, without compiling: the parameters of the obstacles, the start's velocity
    and attitude and a fixed horizon; the pins of the start's position; a free horizon's
    bounds; and a start ``x`` (the previous solution) with the fields and horizon of
    ``guess``.  ``None`` when ``scenario`` has numbers the template has no place for
    (then compile).  ``tests/rodplan/test_planner.py`` checks it against a compilation.
    """
    numbers: dict[str, Any] = {"replan.velocity": state.velocity, "replan.theta": state.theta}
    for index in range(len(scenario.obstacles)):
        numbers.update(obstacle_numbers(scenario, index))
    free = scenario.time.is_free
    if not free:
        numbers["time.horizon"] = float(scenario.time.horizon)
    p0 = np.array(template.p0, dtype=float, copy=True)
    placed = set()
    for entry in template.parameters:
        if entry.key in numbers:
            value = np.asarray(numbers[entry.key], dtype=float)
            if value.shape != tuple(entry.shape):
                return None
            rows = value.shape[0] if value.ndim >= 1 else 1
            p0[entry.start:entry.start + entry.size] = value.reshape(rows, -1).reshape(
                -1, order="F")
            placed.add(entry.key)
    if placed != set(numbers):
        return None
    layout = template.layout
    r = layout.block("r")
    pins, lbx, ubx = [], np.array(template.lbx, copy=True), np.array(template.ubx, copy=True)
    for pin in template.pins:
        if pin.key == START_KEY:
            where = np.unravel_index(pin.indices - r.start, r.shape)
            if not np.all(where[1] == 0):
                return None
            pin = replace(pin, values=state.position[where[0], where[2]])
            lbx[pin.indices] = ubx[pin.indices] = pin.values
        pins.append(pin)
    start = np.array(x, dtype=float, copy=True)
    for name in ("r", "theta", "horizon"):
        if name in layout:
            start[layout.block(name).slice] = np.asarray(guess[name], dtype=float).reshape(-1)
    if free:
        block = layout.block("horizon").slice
        lbx[block], ubx[block] = scenario.time.bounds
        start[block] = np.clip(start[block], *scenario.time.bounds)
    pinned = lbx == ubx
    start[pinned] = lbx[pinned]
    return replace(template, p0=p0, lbx=lbx, ubx=ubx, x0=start, pins=tuple(pins),
                   horizon=None if free else float(scenario.time.horizon))


__all__ = ["FAST_ITERATIONS", "HAIRLINE", "POLISH", "POLISH_ITERATIONS", "REPLAN_FAST",
           "Planner", "Replan", "State", "renumbered", "replanned_scenario"]
