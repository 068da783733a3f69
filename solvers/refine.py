"""Adaptive refinement (``discretization.split: auto``): split only where it is needed.

The certified rows bound control points, so a hull that is too loose can make a
feasible scenario look infeasible.  With ``split: auto`` a solve that does not
succeed is followed by another on finer patches where the certified families
are violated or tight:

1. compile on the current patches (at first those of
   ``compiler.compile.patches_of``) and solve;
2. if the solver did not succeed, score each patch by its rows' violation plus
   the size of their multipliers (a tight row carries a large one), and halve
   in s and t (de Casteljau, ``Patches.split``) the ``SPLIT_AT_MOST`` best
   patches among those scoring at least ``SELECT`` of the best;
3. solve again on the new patches, from the scenario's own initial guess: a
   round that failed leaves an iterate that is a poor start (on
   ``baton_turn.yaml``, warm from it, refinement went to the most patches and
   did not converge, where from the guess it solved on 4 patches;
   ``gate_between_boxes`` and ``tight_curl`` solve either way: measured when
   this was chosen, see the git log of these lines);
4. repeat until solved or the budget is spent: ``MAX_ROUNDS`` solves (each
   but the last at most ``ROUND_ITERATIONS`` iterations), ``MAX_PATCHES``
   patches, ``TIME_BUDGET``, and the scenario's ``solver.max_time`` for the
   whole, compilation and setup included; refinement also stops when a round
   did not lower the largest violation by ``PROGRESS`` (the hull was not what
   held it back, as for a horizon too short for the speed bound).

A plan found this way is certified like any other: the rows are the same
rows on other patches.  The rounds and the final patches are reported in the
summary and in ``solution.json`` (``refinement``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from rodplan.compiler.compile import compile_scenario, patches_of
from rodplan.compiler.hull import Patches
from rodplan.compiler.nlp import CompiledNLP
from rodplan.dsl.models import Scenario
from rodplan.solvers.backends import RawResult, SolveOptions, solve

MAX_ROUNDS = 4
"""Solves at most, the first included."""

MAX_PATCHES = 16
"""Patches at most; a round that would exceed it is not run."""

ROUND_ITERATIONS = 300
"""The iteration limit of every round but the last (``solver.max_iter`` if smaller).

The shipped scenarios that solve on their first patches take well under this
(``bench/solve.py``, ``bench/results/solve.json``); a round that needs more is better
spent on finer patches."""

SELECT = 0.25
"""A patch may be split when its score is at least this fraction of the largest."""

SPLIT_AT_MOST = 4
"""Patches split in one round, the highest scores first."""

PROGRESS = 0.5
"""A round after the first must bring the largest violation below this times the last."""

TIME_BUDGET = (5.0, 10.0)
"""``(seconds, factor)``: a refining round starts only while the time spent is below
``max(seconds, factor x the first round's)``, so that refinement costs a bounded
multiple of a plain solve where it cannot help (a horizon too short for the
speed bound, say)."""


@dataclass(frozen=True)
class Round:
    """One solve of a refinement: on how many patches, its outcome and its cost."""

    patches: int
    status: str
    return_status: str
    iterations: int
    build_seconds: float
    setup_seconds: float
    solve_seconds: float

    def to_dict(self) -> dict[str, Any]:
        return {"patches": self.patches, "status": self.status,
                "return_status": self.return_status, "iterations": self.iterations,
                "build_seconds": self.build_seconds, "setup_seconds": self.setup_seconds,
                "solve_seconds": self.solve_seconds}


@dataclass(frozen=True)
class Refined:
    """The last round's problem, its result with the rounds' iterations and times
    summed, its patches, and every round."""

    nlp: CompiledNLP
    raw: RawResult
    patches: Patches
    rounds: tuple[Round, ...]
    build_seconds: float
    adaptive: bool
    pairs: str = "near"
    """Which pairs of ``formation.separation`` had rows (``compiler.terms.separation``)."""

    def after(self, earlier: Refined) -> Refined:
        """This solve as the continuation of ``earlier`` (another of the same scenario): its
        problem and result, every round of both, the iterations and times summed."""
        rounds = earlier.rounds + self.rounds
        return replace(self, rounds=rounds,
                       build_seconds=earlier.build_seconds + self.build_seconds,
                       raw=replace(self.raw, **_totals(rounds)))

    def to_dict(self) -> dict[str, Any]:
        """The ``refinement`` entry of ``solution.json``."""
        return {"split": "auto" if self.adaptive else "fixed",
                "patches": self.patches.as_list(),
                "rounds": [r.to_dict() for r in self.rounds],
                "pairs": self.pairs}


def _totals(rounds) -> dict[str, Any]:
    """The iterations and solver seconds of ``rounds`` together (a ``RawResult``'s)."""
    return {"iterations": sum(r.iterations for r in rounds),
            "setup_seconds": sum(r.setup_seconds for r in rounds),
            "solve_seconds": sum(r.solve_seconds for r in rounds)}


def patch_scores(nlp: CompiledNLP, raw: RawResult, g: np.ndarray) -> np.ndarray:
    """Per patch: the largest violation plus multiplier of its rows (order one rows)."""
    count = 1 + max((int(b.patches.max()) for b in nlp.blocks if b.count), default=-1)
    scores = np.zeros(max(count, 0))
    violation = np.maximum.reduce([nlp.lbg - g, g - nlp.ubg, np.zeros_like(g)])
    weight = violation + np.abs(raw.lam_g)
    for block in nlp.blocks:
        patches = block.patches
        mask = patches >= 0
        if mask.any():
            np.maximum.at(scores, patches[mask], weight[block.start:block.stop][mask])
    return scores


def refine_patches(patches: Patches, scores: np.ndarray) -> Patches | None:
    """The patches with the high scorers halved in s and t.

    ``None`` when nothing scores (no certified row is tight or violated).
    """
    if scores.size == 0 or not np.isfinite(scores).all() or scores.max() <= 0:
        return None
    eligible = np.flatnonzero(scores >= SELECT * scores.max())
    chosen = set(eligible[np.argsort(-scores[eligible], kind="stable")][:SPLIT_AT_MOST].tolist())
    rectangles: list = []
    for index, rectangle in enumerate(patches.rectangles):
        rectangles.extend(Patches((rectangle,)).split(0).rectangles if index in chosen
                          else (rectangle,))
    return Patches(tuple(rectangles))


def solve_refined(scenario: Scenario, options: SolveOptions,
                  patches: Patches | None = None, pairs: str = "near") -> Refined:
    """Compile and solve ``scenario``, refining adaptively when its split is ``auto``.

    ``options.max_time`` bounds every round together, compilation and solver
    setup included (a round is not started once it is spent).  When
    refinement stops after a round cut short by ``ROUND_ITERATIONS``, the
    round with the smallest violation (the fewest patches among equals) is
    continued from its own last iterate up to ``solver.max_iter``: the status
    reported is never one of the cap.  ``pairs``: which pairs of a
    ``formation.separation`` get rows (``compiler.terms.separation``).
    """
    adaptive = scenario.discretization.adaptive
    patches = patches or patches_of(scenario)
    began_all = time.perf_counter()
    deadline = None if options.max_time is None else began_all + options.max_time
    rounds: list[Round] = []
    worst = np.inf
    tried: list[tuple[float, int, CompiledNLP, RawResult, Patches]] = []

    def run(nlp: CompiledNLP, limit: int, build: float) -> RawResult:
        remaining = None if deadline is None else max(deadline - time.perf_counter(), 1e-3)
        raw = solve(nlp, scenario.solver.name,
                    replace(options, max_time=remaining, max_iter=limit))
        rounds.append(Round(len(patches), raw.status, raw.return_status, raw.iterations,
                            build, raw.setup_seconds, raw.solve_seconds))
        return raw

    while True:
        began = time.perf_counter()
        options.tell(f"compiling ({len(patches)} patch{'es' if len(patches) != 1 else ''}"
                     f"{f', round {len(rounds) + 1}' if rounds else ''})")
        nlp = compile_scenario(scenario, patches=patches, pairs=pairs)
        build = time.perf_counter() - began
        capped = adaptive and len(rounds) + 1 < MAX_ROUNDS and options.max_iter > ROUND_ITERATIONS
        raw = run(nlp, ROUND_ITERATIONS if capped else options.max_iter, build)
        now = time.perf_counter()
        interrupted = raw.return_status == "User_Requested_Stop"  # Ctrl-C, not a limit
        if (not capped or raw.status == "solved" or interrupted
                or (deadline is not None and now >= deadline)):
            break
        first = rounds[0].build_seconds + rounds[0].setup_seconds + rounds[0].solve_seconds
        within_budget = now - began_all < max(TIME_BUDGET[0], TIME_BUDGET[1] * first)
        refined = None
        if np.all(np.isfinite(raw.x)):
            g = nlp.g_at(raw.x)
            violation = float(np.max(np.maximum(nlp.lbg - g, g - nlp.ubg), initial=0.0))
            tried.append((violation, len(patches), nlp, raw, patches))
            if within_budget and (len(rounds) == 1 or violation <= PROGRESS * worst):
                worst = min(worst, violation)
                refined = refine_patches(patches, patch_scores(nlp, raw, g))
        if refined is None or len(refined) > MAX_PATCHES:
            if tried:
                _, _, nlp, raw, patches = min(tried, key=lambda item: item[:2])
            if raw.iterations >= ROUND_ITERATIONS:  # the cap, not the problem, stopped it
                raw = run(replace(nlp, x0=raw.x), options.max_iter - raw.iterations, 0.0)
            break
        patches = refined
    total = replace(raw, **_totals(rounds))
    return Refined(nlp, total, patches, tuple(rounds), sum(r.build_seconds for r in rounds),
                   adaptive, pairs)
