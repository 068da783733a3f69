"""The rows of ``formation.separation`` for the pairs beyond the chords: sound for any
surface, feasible for a straight rod, and the same for any number of agents."""

from __future__ import annotations

from types import SimpleNamespace

import casadi as ca
import numpy as np
import pytest

from rodplan.compiler import bernstein as bz
from rodplan.compiler.compile import compile_scenario
from rodplan.compiler.hull import Patches
from rodplan.compiler.rows import Origin
from rodplan.compiler.terms import far_pairs
from rodplan.compiler.terms.separation import MAX_CHORDS, separation_block
from rodplan.dsl.loader import validate_data

ORIGIN = Origin("formation.separation", "test", None)
PATCHES = (Patches(), Patches.grid(2, 2), Patches.grid(1, 3))


def rows_at(build, r: np.ndarray, block: np.ndarray, scales: np.ndarray, lift: bool):
    """The values of the rows ``build(surfaces, scales, block, lift)`` at a numeric r
    (``block`` as the layout holds it, its rows as ``Layout.entries`` gives them)."""
    m1, n1, _ = r.shape
    matrix = block.reshape(block.shape[0], -1)
    components = [ca.SX.sym(f"r{c}", m1, n1) for c in range(3)]
    symbols = ca.SX.sym("block", *matrix.shape)
    lifted: list[tuple[ca.SX, ca.SX]] = []

    def lift_(expr):
        symbol = ca.SX.sym(f"z{len(lifted)}", *expr.shape)
        lifted.append((symbol, expr))
        return symbol

    out = build(SimpleNamespace(r=components), scales, symbols, lift_ if lift else None)
    inputs = [ca.vec(c) for c in components] + [ca.vec(symbols)]
    values = [r[..., c].reshape(-1, order="F") for c in range(3)] + \
        [matrix.reshape(-1, order="F")]
    for symbol, expr in lifted:  # each lifted block at the value it is defined equal to
        values.append(np.asarray(ca.Function("z", inputs[:3], [ca.vec(expr)])(*values[:3])))
        inputs.append(ca.vec(symbol))
    return [np.asarray(ca.Function("g", inputs, [part.expr])(*values)).reshape(-1)
            for part in out]


def random_case(seed: int, m: int = 5, n: int = 4):
    rng = np.random.default_rng(seed)
    r = rng.normal(size=(m + 1, n + 1, 3))
    scales = rng.uniform(0.5, 2.0, size=3)
    return rng, r, scales


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("patches", PATCHES, ids=["whole", "2x2", "1x3"])
def test_a_plane_bounds_every_pair_of_its_segments_by_its_rows(seed, patches):
    """n(t) . (r(y, t) - r(x, t)) / a >= (least row of side j) + (least row of side i)
    for every x in segment i, y in segment j, t in the piece: the convex hull of the
    product surfaces, for any r, normal and offset (so rows >= 1/2 and |n| <= 1 give
    a distance of at least 1 in the separation's metric)."""
    rng, r, scales = random_case(seed)
    n = r.shape[1] - 1
    spans = far_pairs.pieces(patches)
    planes = rng.normal(size=(len(far_pairs.plane_pairs()) * len(spans), 6 + n + 2))
    for lift in (False, True):
        sides, units = rows_at(
            lambda s, a, b, lift_: far_pairs.plane_rows(s, a, b, patches, ORIGIN, lift_),
            r, planes, scales, lift)
        size = (r.shape[0]) * (n + 2)
        parts = far_pairs.segments()
        offset = 0
        for q, (i, j) in enumerate(far_pairs.plane_pairs()):
            for p, (t0, t1) in enumerate(spans):
                side_j, side_i = sides[offset:offset + size], sides[offset + size:offset + 2 * size]
                offset += 2 * size
                normal = planes[q * len(spans) + p, :6].reshape(2, 3)
                ts = np.linspace(0, 1, 7)
                x = parts[i][0] + (parts[i][1] - parts[i][0]) * np.linspace(0, 1, 6)
                y = parts[j][0] + (parts[j][1] - parts[j][0]) * np.linspace(0, 1, 6)
                t = t0 + (t1 - t0) * ts
                along = (1 - ts)[:, None] * normal[0] + ts[:, None] * normal[1]  # (T, 3)
                rx = bz.evaluate_surface(r, x, t) / scales  # (X, T, 3)
                ry = bz.evaluate_surface(r, y, t) / scales
                gap = np.einsum("tc,ytc->yt", along, ry)[:, None, :] - \
                    np.einsum("tc,xtc->xt", along, rx)[None, :, :]
                assert gap.min() >= side_j.min() + side_i.min() - 1e-9
                assert np.allclose(units[2 * (q * len(spans) + p):][:2],
                                   (normal ** 2).sum(axis=1))


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("patches", PATCHES, ids=["whole", "2x2", "1x3"])
def test_a_reach_bounds_the_pairs_of_its_union_by_its_rows(seed, patches):
    """w(t) . (r(y, t) - r(x, t)) / a >= (least row) nu (y - x) for x < y in the union:
    w does not depend on s, so the integral of w . r_s is w . (r(y) - r(x))."""
    rng, r, scales = random_case(seed)
    agents, chords = 30, 3
    nu = far_pairs.reach(agents, chords)
    spans = far_pairs.pieces(patches)
    directions = rng.normal(size=(len(far_pairs.unions()) * len(spans), 2, 3))
    for lift in (False, True):
        products, _ = rows_at(
            lambda s, a, b, lift_: far_pairs.reach_rows(s, a, agents, chords, b, patches,
                                                        ORIGIN, lift_),
            r, directions, scales, lift)
        size = (r.shape[0] - 1) * (r.shape[1] + 1)
        offset = 0
        for u, (s0, s1) in enumerate(far_pairs.unions()):
            for p, (t0, t1) in enumerate(spans):
                least = products[offset:offset + size].min()
                offset += size
                w = directions[u * len(spans) + p]
                ts = np.linspace(0, 1, 7)
                along = (1 - ts)[:, None] * w[0] + ts[:, None] * w[1]
                s = s0 + (s1 - s0) * np.linspace(0, 1, 9)
                values = np.einsum("tc,stc->st", along,
                                   bz.evaluate_surface(r, s, t0 + (t1 - t0) * ts) / scales)
                for a in range(len(s)):
                    for b in range(a + 1, len(s)):
                        bound = least * nu * (s[b] - s[a])
                        assert (values[b] - values[a]).min() >= bound - 1e-9


def straight(m: int, n: int, length: float = 1.0) -> np.ndarray:
    """A straight rod along x moving along y: ``(m+1, n+1, 3)``."""
    s, t = np.linspace(0, 1, m + 1), np.linspace(0, 1, n + 1)
    r = np.zeros((m + 1, n + 1, 3))
    r[..., 0] = length * s[:, None]
    r[..., 1] = t[None, :]
    return r


@pytest.mark.parametrize("patches", PATCHES, ids=["whole", "2x2", "1x3"])
def test_the_guess_for_a_straight_rod_satisfies_every_row(patches):
    """A 1 m rod of 30 agents (33 mm apart) and a separation of 20 mm: K + 1 = 5 places
    apart is 172 mm, and the rows hold at the guess."""
    m, n, agents = 6, 4, 30
    r = straight(m, n)
    scales = np.full(3, 0.02)
    guess = far_pairs.guess(r, scales, patches)
    products, units = rows_at(
        lambda s, a, b, lift_: far_pairs.reach_rows(s, a, agents, MAX_CHORDS, b, patches,
                                                    ORIGIN, lift_),
        r, guess[far_pairs.REACH_BLOCK], scales, False)
    assert products.min() >= 1.0
    assert units.max() <= 1.0 + 1e-12
    # tight: w . r_s / a = L / a everywhere, and the rows divide by nu per unit of s
    assert np.allclose(products, 1.0 / (0.02 * far_pairs.reach(agents, MAX_CHORDS)))
    sides, units = rows_at(
        lambda s, a, b, lift_: far_pairs.plane_rows(s, a, b, patches, ORIGIN, lift_),
        r, guess[far_pairs.PLANE_BLOCK], scales, False)
    assert sides.min() >= 0.5
    assert units.max() <= 1.0 + 1e-12


def separated(load_case, agents: int, separation=0.0001):
    scenario = load_case("paper_case1_ellipse", degree=(4, 4))
    data = scenario.model_dump(mode="json")
    data["formation"].update(agents=agents, separation=separation)
    return validate_data(data, scenario.source)


def test_every_pair_adds_the_far_rows_and_nothing_grows_with_the_agents(load_case):
    sizes = {}
    for agents in (10, 1000):
        nlp = compile_scenario(separated(load_case, agents), pairs="every")
        sizes[agents] = (nlp.variables, nlp.constraints)
        for gap in range(1, MAX_CHORDS + 1):
            assert separation_block(gap) in nlp.layout
        assert far_pairs.REACH_BLOCK in nlp.layout
        assert far_pairs.PLANE_BLOCK in nlp.layout
        families = nlp.rows_by_family()
        assert any("(segment planes)" in family for family in families)
        assert any("(reach)" in family for family in families)
    assert sizes[10] == sizes[1000]
    near = compile_scenario(separated(load_case, 10))
    assert far_pairs.REACH_BLOCK not in near.layout
    assert near.variables < sizes[10][0]


def test_few_agents_need_chords_only(load_case):
    """Five agents: the four chords reach every pair."""
    nlp = compile_scenario(separated(load_case, 5), pairs="every")
    assert [gap for gap in range(1, 6) if separation_block(gap) in nlp.layout] == [1, 2, 3, 4]
    assert far_pairs.REACH_BLOCK not in nlp.layout
