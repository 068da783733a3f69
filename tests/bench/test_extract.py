"""``bench/extract.py``: the implementations compared side by side compute the same poses."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "bench"
if str(BENCH) not in sys.path:
    sys.path.insert(0, str(BENCH))

import extract  # noqa: E402
from harness import stream_agents, stream_positions  # noqa: E402

from rodplan.compiler import rotations  # noqa: E402
from rodplan.solvers.sampling import SAMPLE_FIELDS, SAMPLE_WIDTHS  # noqa: E402


@pytest.fixture
def turning(case1_solved):
    """Case 1's solution with an attitude that turns (Case 1's own stays level)."""
    solution, _ = case1_solved
    rng = np.random.default_rng(11)
    theta = rng.uniform(-1.0, 1.0, size=solution.fields["theta"].shape)
    return dataclasses.replace(solution, fields={**solution.fields, "theta": theta})


@pytest.mark.parametrize("previous", [extract.first, extract.previous])
def test_the_previous_implementations_compute_what_solution_agents_does(turning, previous):
    times = np.linspace(0.0, turning.horizon, 9)
    now = turning.agents(25, times)
    before = previous(turning, 25, times)
    for name in ("position", "velocity", "body_rate"):
        np.testing.assert_allclose(before[name], now[name], rtol=0, atol=1e-12)
    dot = np.abs(np.sum(before["quaternion"] * now["quaternion"], axis=-1))
    np.testing.assert_allclose(dot, 1.0, rtol=0, atol=1e-12)


def test_libm_trigonometry_is_put_back_after_an_error():
    fast = rotations.cos_sin

    def fails() -> None:
        with extract.libm_trigonometry():
            assert rotations.cos_sin is not fast
            raise ZeroDivisionError

    with pytest.raises(ZeroDivisionError):
        fails()
    assert rotations.cos_sin is fast


def test_streaming_visits_every_agent_once_through_the_same_buffers():
    calls = []

    def agents(count, times, which, out):
        calls.append((count, which, {name: (array.shape, array.base is not None)
                                     for name, array in out.items()}))
        bases.update(id(array.base) for array in out.values())

    bases: set[int] = set()
    made = stream_agents(SimpleNamespace(agents=agents), 1003, np.arange(7.0), batch_samples=700)
    assert made == 1003 * 7
    covered = [i for _, which, _ in calls for i in range(which.start, which.stop)]
    assert covered == list(range(1003))
    assert all(count == 1003 for count, _, _ in calls)
    assert len(bases) == len(SAMPLE_FIELDS)  # one buffer per array, reused by every batch
    size = calls[-1][1].stop - calls[-1][1].start
    assert calls[-1][2] == {name: ((size, 7, SAMPLE_WIDTHS[name]), True) for name in SAMPLE_FIELDS}


def test_positions_only_cover_every_agent(turning, monkeypatch):
    seen = []
    original = type(turning).sample

    def sample(self, name, s, t):
        seen.extend(np.atleast_1d(s).tolist())
        return original(self, name, s, t)

    monkeypatch.setattr(type(turning), "sample", sample)
    assert stream_positions(turning, 23, np.linspace(0.0, turning.horizon, 4),
                            batch_samples=30) == 23 * 4
    np.testing.assert_array_equal(seen, turning.agent_positions(23))


def test_streaming_a_real_solution_leaves_its_last_batch_in_the_buffers(turning, monkeypatch):
    times = np.linspace(0.0, turning.horizon, 5)
    written = []
    original = type(turning).agents

    def agents(self, count, at, which=None, out=None):
        result = original(self, count, at, which=which, out=out)
        written.append((which, {name: result[name].copy() for name in SAMPLE_FIELDS}))
        return result

    monkeypatch.setattr(type(turning), "agents", agents)
    assert stream_agents(turning, 103, times, batch_samples=100) == 103 * 5
    whole = original(turning, 103, times)
    for which, batch in written:
        for name in SAMPLE_FIELDS:
            np.testing.assert_allclose(batch[name], whole[name][which], rtol=0, atol=1e-14)
    assert [which.start for which, _ in written] == list(range(0, 103, 20))
