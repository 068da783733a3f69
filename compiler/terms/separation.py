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

Which k need rows: on a patch of the lower strain bound's direction field
``u``, ``u . r_s >= nu_min`` gives ``||r(y) - r(x)|| >= nu_min (y - x)`` for any two
points of the patch, so pairs with ``k nu_min delta >= max(a)`` are apart already
(:func:`chord_gaps`); the chords of the others get rows, at most
:data:`MAX_CHORDS` of them (without a lower strain bound, the neighbours only).
Pairs further apart across patches are left to the certificate, which proves
every pair (``solvers.certificate``).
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


def chord_gaps(agents: int, nu_min: float, length: float, scales: np.ndarray) -> list[int]:
    """The gaps k (in agents) whose chords need rows (see the module docstring)."""
    delta = length / (agents - 1)
    largest = float(np.max(scales))
    needed = 1
    if nu_min > 0:
        while needed < agents - 1 and (needed + 1) * nu_min * delta < largest:
            needed += 1
    return list(range(1, min(needed, MAX_CHORDS, agents - 1) + 1))


def scenario_gaps(scenario: Any) -> list[int]:
    """The chords of a scenario's ``formation.separation`` given rows (none without one).

    Only the ``certified`` formulation bounds ``u . r_s`` (the ``paper`` one bounds
    the auxiliary strain), so only there does the lower strain bound separate
    the pairs further apart: otherwise the neighbours' chord alone.
    """
    rod = scenario.formation
    scales = rod.separation_scales()
    if scales is None:
        return []
    certified = scenario.discretization.formulation == "certified"
    return chord_gaps(rod.agents, scenario.bounds.strain[0] if certified else 0.0,
                      scenario.length, scales)


def chord_operator(m: int, agents: int, gap: int) -> np.ndarray:
    """``S`` with ``S @ c`` the control points along s of ``c(s + gap delta) - c(s)`` on
    ``s in [0, s_f - gap delta]`` (reparameterized to [0, 1]); ``(m+1, m+1)``."""
    fraction = gap / (agents - 1)
    if fraction >= 1.0:
        return np.zeros((m + 1, m + 1))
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
