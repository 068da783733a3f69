"""A continuum lower bound on the separation of every pair of N agents, for any N.

Above ``ALL_PAIRS_LIMIT`` agents the certificate does not compare every pair
(N^2 / 2 curves); it proves a lower bound for all of them at once, with the
conditions the NLP's rows for every pair use (``compiler.terms.separation``,
``compiler.terms.far_pairs``), checked on the solved surface, in the
separation's metric (positions divided by its semi-axes a):

* the pairs up to K = ``MAX_CHORDS`` places apart: the chord
  c_k(s, t) = r(s + k delta, t) - r(s, t) for every s, exactly
  (``compiler.bernstein.surface_range`` of its squared norm);
* every pair further apart: the reach of each two adjacent segments and a plane
  between each two segments that do not touch, their directions and planes
  fitted to the surface (``far_pairs.guess``) on finer and finer pieces of t
  until they prove the separation or :data:`TRIES` is spent.  The bound is the
  least row: ``||(r(y) - r(x)) / a|| >= w . (r(y) - r(x)) / a >= (least reach
  row)`` for ``y - x >= (K + 1) delta`` in a union, and ``>= (least side row of
  j) + (least side row of i)`` across a plane (unit directions and normals).

The bound holds for the continuum of pairs (any s, s' that far apart), so for
the agents whatever N; it is 0 (nothing proven) where a fitted direction or
plane does not separate, e.g. a rod that folds back on itself.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.hull import Patches
from rodplan.compiler.rows import Origin
from rodplan.compiler.terms import far_pairs
from rodplan.compiler.terms.separation import MAX_CHORDS, chord_operator, chord_surface

TRIES = ((4, 1), (4, 4), (8, 2), (8, 8), (16, 4))
"""``(segments, pieces of t)`` tried in order for the far pairs' directions and planes,
until they prove the separation: shorter unions turn less, shorter pieces of t move
less."""

_ORIGIN = Origin("formation.separation", "continuum bound", None)


def chord_bound(r: np.ndarray, scales: np.ndarray, agents: int, gap: int,
                tol: float) -> tuple[float, float]:
    """``(lower, upper)`` of the smallest ``||c_gap / a||`` over every (s, t)."""
    chord = chord_surface(r, chord_operator(r.shape[0] - 1, agents, gap)) / scales
    found = bz.surface_range(bz.squared_norm_surface(chord), tol=tol)
    return (math.sqrt(max(found.min_lower, 0.0)), math.sqrt(max(found.min_upper, 0.0)))


def far_bound(r: np.ndarray, scales: np.ndarray, agents: int, chords: int) -> float:
    """A lower bound on ``||(r(y) - r(x)) / a||`` for every pair more than ``chords`` agents
    apart (0 when nothing is proven), the best over :data:`TRIES`."""
    best = 0.0
    surfaces = SimpleNamespace(r=[ca.DM(r[..., c]) for c in range(3)])
    for segments, count in TRIES:
        patches = Patches.grid(1, count)
        guessed = far_pairs.guess(r, scales, patches, segments)
        reach = guessed[far_pairs.REACH_BLOCK]
        rows = far_pairs.reach_rows(surfaces, scales, agents, chords,
                                    ca.DM(reach.reshape(reach.shape[0], -1)), patches, _ORIGIN,
                                    segments_count=segments)
        bound = float(np.min(np.array(ca.DM(rows[0].expr))))
        if far_pairs.PLANE_BLOCK in guessed:
            sides = np.array(ca.DM(far_pairs.plane_rows(
                surfaces, scales, ca.DM(guessed[far_pairs.PLANE_BLOCK]), patches,
                _ORIGIN, segments_count=segments)[0].expr)).reshape(-1)
            size = r.shape[0] * (r.shape[1] + 1)  # one side's control points
            pairs = sides.reshape(-1, 2, size).min(axis=2).sum(axis=1)  # (pairs x pieces,)
            bound = min(bound, float(pairs.min()))
        best = max(best, bound)
        if best >= 1.0:
            break
    return max(best, 0.0)


def continuum_separation(r: np.ndarray, scales: np.ndarray, agents: int,
                         tol: float) -> tuple[float, float, float]:
    """``(lower, chords_lower, far)``: a lower bound on the separation (in the separation's
    metric, 1 = the separation) of every pair of ``agents`` agents, its chords' part and
    its far pairs' part (``inf`` when the chords reach every pair)."""
    chords = min(MAX_CHORDS, agents - 1)
    lower = min(chord_bound(r, scales, agents, gap, tol)[0] for gap in range(1, chords + 1))
    far = far_bound(r, scales, agents, chords) if chords < agents - 1 else math.inf
    return min(lower, far), lower, far
