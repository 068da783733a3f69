"""``formation.separation`` for the pairs the chords do not reach, by rows that do not
grow with the number of agents.

The chords (:mod:`compiler.terms.separation`) keep the agents up to ``K`` places
apart at a distance (``K = min(MAX_CHORDS, N - 1)``).  Every other pair is at
least ``(K + 1) delta`` apart along the rod (``delta = s_f / (N - 1)``) and is
kept apart by one of two conditions on :data:`SEGMENTS` equal segments of the
rod (in the separation's metric, positions divided by its semi-axes ``a``, in
which the separation is 1):

*Reach*, for two points in the same or in adjacent segments (their union U is
an interval of s): a direction ``w(t)``, constant in s and linear in t on each
piece of t, with ``|w| <= 1`` and ``w(t) . d(r / a)/ds >= nu`` on U.  At each t,
``||(r(y) - r(x)) / a|| >= w . (r(y) - r(x)) / a >= nu (y - x)`` (w does not
depend on s, so the integral of ``w . r_s`` is ``w . (r(y) - r(x))``), and
``nu (K + 1) delta = 1`` separates every pair at least ``K + 1`` places apart.

*Planes*, for two points in segments i and j >= i + 2: a plane with normal
``n(t)`` (linear in t, ``|n| <= 1``) and offset ``b(t)`` (degree n + 1 in t)
with ``n . r / a >= b + 1/2`` on segment j and ``<= b - 1/2`` on segment i:
then ``||(r(y) - r(x)) / a|| >= n . (r(y) - r(x)) / a >= 1``.

Both hold for every (s, t) by the convex hull of products of Bernstein
surfaces (``w`` and ``n`` times r's restriction to the segment and the piece of
t), so the agents' pairs are kept apart at every t, whatever N.  The rows are
a MADER-like separating plane per pair of segments (MADER keeps its planes as
decision variables), and a cone of tangents per union: a rod that turns by
more than ``2 arccos(nu / ||r_s / a||)`` within half of it at some t, or that
folds so that two segments' hulls meet, needs more segments than
:data:`SEGMENTS` (the certificate still judges every pair).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable

import casadi as ca
import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.compiler.hull import Patches, greville
from rodplan.compiler.rows import Origin, Rows, grid_points, rows
from rodplan.compiler.surfaces import Surfaces

SEGMENTS = 4
"""Equal segments of the rod along s for the far pairs (three unions with a reach, three
pairs of segments with a plane)."""

REACH_BLOCK = "directions[formation.separation][reach]"
"""Layout block of the reach directions: ``(unions x pieces, 2, 3)``, ``w(t)``'s two
control points in t."""

PLANE_BLOCK = "planes[formation.separation]"
"""Layout block of the separating planes: ``(pairs x pieces, 6 + n + 2)``, the normal's
two control points in t, then the offset's n + 2."""


def segments(count: int = SEGMENTS) -> list[tuple[float, float]]:
    """The ``count`` segments along s, as fractions of s_f."""
    return [(i / count, (i + 1) / count) for i in range(count)]


def unions(count: int = SEGMENTS) -> list[tuple[float, float]]:
    """The intervals of s of two adjacent segments (the whole rod for fewer than 3)."""
    parts = segments(count)
    if len(parts) < 3:
        return [(0.0, 1.0)]
    return [(parts[i][0], parts[i + 1][1]) for i in range(len(parts) - 1)]


def plane_pairs(count: int = SEGMENTS) -> list[tuple[int, int]]:
    """The pairs of segments ``(i, j)``, ``j >= i + 2``, that a plane separates."""
    return [(i, j) for i in range(count) for j in range(i + 2, count)]


def pieces(patches: Patches) -> list[tuple[float, float]]:
    """The pieces of t: between consecutive t breaks of the patches."""
    breaks = sorted({t for rectangle in patches.rectangles for t in rectangle[2:]})
    return list(itertools.pairwise(breaks))


def shapes(patches: Patches, n: int) -> dict[str, tuple[int, ...]]:
    """The layout blocks of the far pairs (see :data:`REACH_BLOCK`, :data:`PLANE_BLOCK`)."""
    count = len(pieces(patches))
    out: dict[str, tuple[int, ...]] = {REACH_BLOCK: (len(unions()) * count, 2, 3)}
    if plane_pairs():
        out[PLANE_BLOCK] = (len(plane_pairs()) * count, 6 + n + 2)
    return out


def reach(agents: int, chords: int) -> float:
    """``nu`` of the reach rows, per unit of s as a fraction of s_f: ``(N - 1) / (K + 1)``."""
    return (agents - 1) / (chords + 1)


Lift = Callable[[ca.SX], ca.SX] | None
"""``Lifting.lift`` bound to an origin (auxiliary variables defined equal to an
expression), or ``None`` to keep expressions inline."""


def _restricted(r, s_range, t_range, scales, lift: Lift = None) -> list:
    """r's components restricted to ``s_range x t_range`` (lifted, with a ``lift``), divided
    by the semi-axes."""
    m, n = bz._surface_degrees(r[0])
    s_op, t_op = bz.restriction_matrix(m, *s_range), bz.restriction_matrix(n, *t_range)
    parts = [bz.transform_surface(r[c], s_op, t_op) for c in range(3)]
    if lift is not None:
        parts = [lift(part) for part in parts]
    return [parts[c] / scales[c] for c in range(3)]


def _linear_in_t(block: ca.SX, row: int) -> list[ca.SX]:
    """The three ``(1, 2)`` component matrices of a field linear in t (entries
    ``[row, j 3 + c]``)."""
    return [ca.horzcat(block[row, c], block[row, 3 + c]) for c in range(3)]


def reach_rows(surfaces: Surfaces, scales, agents: int, chords: int, directions: ca.SX,
               patches: Patches, origin: Origin, lift: Lift = None,
               segments_count: int = SEGMENTS) -> list[Rows]:
    """``w(t) . d(r / a)/ds >= nu`` on each union and piece of t, and ``|w| <= 1``.

    With a ``lift``, each restriction of r is a block of auxiliary variables, so
    each row couples two directions with a few of them (inline, every row
    would couple a column of r's control points and the KKT system fills in).
    ``segments_count``: the segments (the certificate tries more than the NLP's)."""
    nu = reach(agents, chords)
    count = len(pieces(patches))
    products, points, units, centres = [], [], [], []
    for u, (s0, s1) in enumerate(unions(segments_count)):
        for p, (t0, t1) in enumerate(pieces(patches)):
            row = u * count + p
            tangent = [bz.derivative_surface(c, 0) for c in
                       _restricted(surfaces.r, (s0, s1), (t0, t1), scales, lift)]
            w = _linear_in_t(directions, row)
            product = sum(bz.product_surface(w[c], tangent[c]) for c in range(3))
            # d/ds of the restriction is (s1 - s0) times d/ds on [0, 1]
            products.append(ca.vec(product) / (nu * (s1 - s0)))
            size = product.shape
            points.append(grid_points(greville(size[0] - 1, s0, s1),
                                      greville(size[1] - 1, t0, t1)))
            units.append(ca.vertcat(ca.sumsqr(ca.vertcat(*[w[c][0] for c in range(3)])),
                                    ca.sumsqr(ca.vertcat(*[w[c][1] for c in range(3)]))))
            centres.append([[(s0 + s1) / 2, t0], [(s0 + s1) / 2, t1]])
    unit = Origin(origin.key, f"{origin.label}: unit directions", origin.position)
    return [rows(ca.vertcat(*products), 1.0, np.inf, origin, np.concatenate(points)),
            rows(ca.vertcat(*units), -np.inf, 1.0, unit, np.concatenate(centres))]


def plane_rows(surfaces: Surfaces, scales, planes: ca.SX, patches: Patches,
               origin: Origin, lift: Lift = None, segments_count: int = SEGMENTS) -> list[Rows]:
    """``n . r / a - b >= 1/2`` on segment j, ``b - n . r / a >= 1/2`` on segment i, for
    each pair of :func:`plane_pairs` and piece of t, and ``|n| <= 1`` (``lift`` as for
    :func:`reach_rows`; each segment's restriction is lifted once)."""
    parts = segments(segments_count)
    count = len(pieces(patches))
    restricted: dict[tuple[int, int], list] = {}
    sides, points, units, centres = [], [], [], []
    for q, (i, j) in enumerate(plane_pairs(segments_count)):
        for p, (t0, t1) in enumerate(pieces(patches)):
            row = q * count + p
            normal = _linear_in_t(planes, row)
            offset = planes[row, 6:]  # (1, n + 2): degree n + 1 in t
            for segment, sign in ((j, 1.0), (i, -1.0)):
                if (segment, p) not in restricted:
                    restricted[segment, p] = _restricted(surfaces.r, parts[segment], (t0, t1),
                                                         scales, lift)
                part = restricted[segment, p]
                side = sum(bz.product_surface(normal[c], part[c]) for c in range(3))
                along = ca.repmat(offset, side.shape[0], 1)
                sides.append(ca.vec(sign * (side - along)))
                points.append(grid_points(greville(side.shape[0] - 1, *parts[segment]),
                                          greville(side.shape[1] - 1, t0, t1)))
            units.append(ca.vertcat(ca.sumsqr(ca.vertcat(*[normal[c][0] for c in range(3)])),
                                    ca.sumsqr(ca.vertcat(*[normal[c][1] for c in range(3)]))))
            middle = (parts[i][1] + parts[j][0]) / 2
            centres.append([[middle, t0], [middle, t1]])
    unit = Origin(origin.key, f"{origin.label}: unit normals", origin.position)
    return [rows(ca.vertcat(*sides), 0.5, np.inf, origin, np.concatenate(points)),
            rows(ca.vertcat(*units), -np.inf, 1.0, unit, np.concatenate(centres))]


# ------------------------------------------------------------------ guesses


def _unit(vector: np.ndarray, fallback=(1.0, 0.0, 0.0)) -> np.ndarray:
    norm = float(np.linalg.norm(vector))
    return vector / norm if norm > 1e-12 else np.asarray(fallback, dtype=float)


def guess(r: np.ndarray, scales: np.ndarray, patches: Patches,
          segments_count: int = SEGMENTS) -> dict[str, np.ndarray]:
    """Reach directions and planes for a numeric r ``(m+1, n+1, 3)``.

    A reach direction is the mean unit tangent of its union at each end of the
    piece of t; a plane's normal points from segment i's centroid to segment
    j's, its offset halfway between the two segments' extreme control points.
    """
    scaled = r / scales
    n = r.shape[1] - 1
    tangent = bz.derivative_surface(scaled, 0)
    spans = pieces(patches)
    reach_out = np.zeros((len(unions(segments_count)) * len(spans), 2, 3))
    for u, (s0, s1) in enumerate(unions(segments_count)):
        for p, span in enumerate(spans):
            values = bz.evaluate_surface(tangent, np.linspace(s0, s1, 9), np.array(span))
            for end in range(2):
                along = values[:, end]
                norms = np.linalg.norm(along, axis=-1, keepdims=True)
                mean = (along / np.maximum(norms, 1e-12)).mean(axis=0)
                reach_out[u * len(spans) + p, end] = _unit(mean)
    out = {REACH_BLOCK: reach_out}
    if not plane_pairs(segments_count):
        return out
    parts = segments(segments_count)
    planes = np.zeros((len(plane_pairs(segments_count)) * len(spans), 6 + n + 2))
    components = [scaled[..., c] for c in range(3)]
    restricted: dict[tuple[int, int], list] = {}  # each segment's, once per piece of t

    def part(segment: int, p: int) -> list:
        if (segment, p) not in restricted:
            restricted[segment, p] = _restricted(components, parts[segment], spans[p],
                                                 np.ones(3))
        return restricted[segment, p]

    for q, (i, j) in enumerate(plane_pairs(segments_count)):
        for p in range(len(spans)):
            row = q * len(spans) + p
            near, far = part(i, p), part(j, p)
            normal = np.zeros((2, 3))
            for end, column in ((0, 0), (1, -1)):
                centroid_i = np.array([near[c][:, column].mean() for c in range(3)])
                centroid_j = np.array([far[c][:, column].mean() for c in range(3)])
                normal[end] = _unit(centroid_j - centroid_i)
            planes[row, :6] = normal.reshape(-1)
            field = [normal[:, c][None, :] for c in range(3)]
            low = sum(bz.product_surface(field[c], near[c]) for c in range(3)).max(axis=0)
            high = sum(bz.product_surface(field[c], far[c]) for c in range(3)).min(axis=0)
            planes[row, 6:] = (low + high) / 2
    out[PLANE_BLOCK] = planes
    return out
