"""``formation.separation``: agents close along the rod kept apart, by rows that do not grow
with the number of agents.

Agent i sits at s_i = i delta, delta = s_f / (N - 1).  Two agents k places apart
are joined by the *chord* c_k(s, t) = r(s + k delta, t) - r(s, t), s in
[0, s_f - k delta]: a Bernstein surface of r's degree, linear in r's control
points (two de Casteljau restrictions along s, :func:`chord_operator`).  With
the separation's semi-axes a (isotropic: a = (D, D, D)), the agents are apart
when ``||c_k / a|| >= 1``; :func:`compiler.terms.bounds.directed_lower_bound`
makes that hold for every s (so for every pair k apart, whatever N) with one
direction field per patch.

Which pairs get rows is a value passed to the compiler (``pairs``):

* ``"near"`` (a first solve): the chords of the gaps k that the lower strain
  bound does not already keep apart *along a straight piece*: with
  ``||r_s|| >= nu_min``, two agents k places apart on a piece of rod that does not
  bend are ``k nu_min delta`` apart, so :func:`chord_gaps` stops at the first k
  with ``k nu_min delta >= max(a)`` (at most :data:`MAX_CHORDS`; the neighbours only
  without a lower strain bound).  This is a choice of rows, not a proof: a rod
  that bends or folds can bring further pairs together, and the certificate
  judges every pair (``solvers.certificate``).
* ``"every"`` (when the certificate finds a pair too close,
  ``app.pipeline.plan``): the chords of every gap k = 1 .. K,
  ``K = min(MAX_CHORDS, N - 1)``, and :mod:`compiler.terms.far_pairs` for the
  pairs further apart, so every pair of the N agents is kept apart at every t by
  rows that do not grow with N.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.hull import Refinement
from rodplan.compiler.rows import Origin, Rows
from rodplan.compiler.surfaces import Surfaces
from rodplan.compiler.terms.bounds import directed_lower_bound
from rodplan.dsl.limits import MAX_SEPARATION_CHORDS

MAX_CHORDS = MAX_SEPARATION_CHORDS
"""The most chords (agent gaps) given rows (what the problem-size limit counts)."""


PAIRS = ("near", "every")
"""The choices of pairs given rows (see the module docstring)."""


def chord_gaps(agents: int, nu_min: float, length: float, scales: np.ndarray,
               pairs: str = "near") -> list[int]:
    """The gaps k (in agents) whose chords get rows (see the module docstring)."""
    most = min(MAX_CHORDS, agents - 1)
    if pairs == "every":
        return list(range(1, most + 1))
    delta = length / (agents - 1)
    largest = float(np.max(scales))
    needed = 1
    if nu_min > 0:
        while needed < agents - 1 and (needed + 1) * nu_min * delta < largest:
            needed += 1
    return list(range(1, min(needed, most) + 1))


def scenario_gaps(scenario: Any, pairs: str = "near") -> list[int]:
    """The chords of a scenario's ``formation.separation`` given rows (none without one).

    Only the ``certified`` formulation bounds ``||r_s||`` from below (the ``paper``
    one bounds the auxiliary strain), so only there does ``"near"`` count on it.
    """
    rod = scenario.formation
    scales = rod.separation_scales()
    if scales is None:
        return []
    certified = scenario.discretization.formulation == "certified"
    return chord_gaps(rod.agents, scenario.bounds.strain[0] if certified else 0.0,
                      scenario.length, scales, pairs)


def layout_gaps(scenario: Any, layout: Any) -> list[int]:
    """The chords of ``formation.separation`` that a compiled layout gives rows."""
    return [gap for gap in scenario_gaps(scenario, "every")
            if separation_block(gap) in layout]


def far_pairs_needed(scenario: Any, pairs: str) -> bool:
    """Whether ``pairs`` gives rows to pairs beyond the chords (``"every"``, with pairs the
    chords do not reach)."""
    gaps = scenario_gaps(scenario, pairs)
    return pairs == "every" and bool(gaps) and gaps[-1] < scenario.formation.agents - 1


def chord_operator(m: int, agents: int, gap: int) -> np.ndarray:
    """``S`` with ``S @ c`` the control points along s of ``c(s + gap delta) - c(s)`` on
    ``s in [0, s_f - gap delta]`` (reparameterized to [0, 1]); ``(m+1, m+1)``.

    For the two leaders (``gap = agents - 1``) that interval is the point s = 0 and the
    chord ``c(s_f) - c(0)`` is of degree 0 in s: ``(1, m+1)``.
    """
    fraction = gap / (agents - 1)
    if fraction >= 1.0:
        ends = np.zeros((1, m + 1))
        ends[0, 0], ends[0, m] = -1.0, 1.0
        return ends
    return bz.restriction_matrix(m, fraction, 1.0) - bz.restriction_matrix(m, 0.0, 1 - fraction)


def chord_surface(r: Any, operator: np.ndarray) -> Any:
    """The chord of a position surface: numpy ``(m+1, n+1, 3)`` or a list of CasADi
    components."""
    if isinstance(r, np.ndarray):
        return np.einsum("ij,jkc->ikc", operator, r)
    return [bz.transform_surface(component, operator, None) for component in r]


def separation_certified(surfaces: Surfaces, scales: Any, agents: int, gap: int,
                         directions: ca.SX, refinement: Refinement,
                         origin: Origin) -> list[Rows]:
    """``||c_gap(s, t) / a|| >= 1`` for every (s, t): the rows of one chord.

    The rows' points are placed at the chord's start s (the first agent of the
    pair), as fractions of s_f.
    """
    operator = chord_operator(surfaces.degree[0], agents, gap)
    chord = chord_surface(surfaces.r, operator)
    scaled = [chord[c] / scales[c] for c in range(3)]
    out = directed_lower_bound(scaled, directions, 1.0, refinement, origin)
    shrink = 1.0 - gap / (agents - 1)  # the chord's s in [0, 1] is s / (s_f - gap delta)
    return [replace(block, points=block.points * np.array([shrink, 1.0])) for block in out]


def separation_block(gap: int) -> str:
    """The layout block of the direction fields of chord ``gap``."""
    return f"directions[formation.separation][{gap}]"
