"""Sampling every agent: block by block against direct evaluation of the surfaces."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rodplan.compiler import bernstein as bz
from rodplan.compiler import rotations
from rodplan.dsl import geometry
from rodplan.solvers import sampling
from rodplan.solvers.sampling import SAMPLE_FIELDS, SAMPLE_WIDTHS, sample_agents

LENGTH, HORIZON = 3.0, 7.0


@pytest.fixture
def fields():
    rng = np.random.default_rng(8)
    return {"r": rng.normal(size=(5, 6, 3)), "theta": rng.uniform(-2.0, 2.0, size=(5, 6, 3))}


def direct(fields, agents, times):
    """The same quantities from whole-grid evaluation and the rotation matrix."""
    s = np.linspace(0.0, 1.0, agents)
    tau = np.asarray(times) / HORIZON

    def at(surface):
        return bz.evaluate_surface(surface, s, tau)

    theta = at(fields["theta"])
    theta_t = at(bz.derivative_surface(fields["theta"], 1)) / HORIZON
    rate = rotations.apply(rotations.rate_entries(theta[..., 0], theta[..., 1]),
                           [theta_t[..., k] for k in range(3)])
    return {
        "s": s * LENGTH,
        "position": at(fields["r"]),
        "velocity": at(bz.derivative_surface(fields["r"], 1)) / HORIZON,
        "quaternion": rotations.quaternion_from_matrix(geometry.euler_to_matrix(theta)),
        "body_rate": np.stack(rate, axis=-1),
    }


def assert_same_poses(found, expected):
    np.testing.assert_allclose(found["s"], expected["s"], rtol=0, atol=1e-15)
    for name in ("position", "velocity", "body_rate"):
        np.testing.assert_allclose(found[name], expected[name], rtol=0, atol=1e-12)
    # a quaternion and its negative are the same attitude
    dot = np.abs(np.sum(found["quaternion"] * expected["quaternion"], axis=-1))
    np.testing.assert_allclose(dot, 1.0, rtol=0, atol=1e-12)
    assert np.all(found["quaternion"][..., 3] >= 0)


@pytest.mark.parametrize(("agents", "count"), [(2, 1), (7, 13), (1000, 37), (3, 20_000)])
def test_every_agent_at_every_time_matches_direct_evaluation(fields, agents, count):
    # (1000, 37) spans several blocks; (3, 20 000) has more times than a block holds
    times = np.linspace(0.0, HORIZON, count)
    found = sample_agents(fields, LENGTH, HORIZON, agents, times)
    assert {name: found[name].shape for name in SAMPLE_FIELDS} == {
        "position": (agents, count, 3), "quaternion": (agents, count, 4),
        "velocity": (agents, count, 3), "body_rate": (agents, count, 3)}
    assert_same_poses(found, direct(fields, agents, times))


def test_streaming_batches_of_agents_through_one_buffer_gives_the_same_numbers(fields):
    agents, times = 1001, np.linspace(0.0, HORIZON, 11)
    whole = sample_agents(fields, LENGTH, HORIZON, agents, times)
    batch = 64
    buffers = {name: np.empty((batch, times.size, whole[name].shape[-1]))
               for name in SAMPLE_FIELDS}
    for start in range(0, agents, batch):
        which = slice(start, min(start + batch, agents))
        size = which.stop - which.start
        part = sample_agents(fields, LENGTH, HORIZON, agents, times, which=which,
                             out={name: buffers[name][:size] for name in SAMPLE_FIELDS})
        np.testing.assert_array_equal(part["s"], whole["s"][which])
        for name in SAMPLE_FIELDS:
            assert np.shares_memory(part[name], buffers[name])
            np.testing.assert_allclose(part[name], whole[name][which], rtol=0, atol=1e-14)


def test_a_strided_selection_of_agents(fields):
    times = np.array([0.0, 2.5, HORIZON])
    whole = sample_agents(fields, LENGTH, HORIZON, 50, times)
    every_seventh = sample_agents(fields, LENGTH, HORIZON, 50, times, which=slice(3, None, 7))
    np.testing.assert_array_equal(every_seventh["s"], whole["s"][3::7])
    for name in SAMPLE_FIELDS:
        np.testing.assert_allclose(every_seventh[name], whole[name][3::7], rtol=0, atol=1e-14)


def test_the_block_size_does_not_change_the_result(fields, monkeypatch):
    times = np.linspace(0.0, HORIZON, 9)
    reference = sample_agents(fields, LENGTH, HORIZON, 300, times)
    monkeypatch.setattr(sampling, "BLOCK", 10)
    small = sample_agents(fields, LENGTH, HORIZON, 300, times)
    for name in SAMPLE_FIELDS:  # BLAS may round differently for other sizes
        np.testing.assert_allclose(small[name], reference[name], rtol=0, atol=1e-14)


def test_solution_agents_passes_the_selection_and_the_buffers_on(case1_solved, fields):
    solution, _ = case1_solved
    solution = dataclasses.replace(solution, fields=fields, length=LENGTH, horizon=HORIZON,
                                   degree=(4, 5))
    times = np.linspace(0.0, HORIZON, 6)
    out = {name: np.empty((5, 6, width)) for name, width in SAMPLE_WIDTHS.items()}
    part = solution.agents(40, times, which=slice(10, 15), out=out)
    whole = direct(fields, 40, times)
    for name in SAMPLE_FIELDS:
        assert part[name] is out[name]
    assert_same_poses(part, {name: values[10:15] for name, values in whole.items()})


def test_bad_outputs_selections_and_fields_are_refused(fields):
    out = {name: np.empty((4, 2, 3)) for name in SAMPLE_FIELDS}
    with pytest.raises(ValueError, match=r"out\['quaternion'\]: expected float64 \(4, 2, 4\), "
                                         r"found float64 \(4, 2, 3\)"):
        sample_agents(fields, LENGTH, HORIZON, 4, [0.0, 1.0], out=out)
    shared = np.empty((4, 2, 3))
    out = {name: np.empty((4, 2, width)) for name, width in SAMPLE_WIDTHS.items()}
    out["position"] = out["velocity"] = shared
    with pytest.raises(ValueError, match=r"out\['position'\] and out\['velocity'\] share memory"):
        sample_agents(fields, LENGTH, HORIZON, 4, [0.0, 1.0], out=out)
    with pytest.raises(TypeError, match="which: expected a slice of the agents, found 3"):
        sample_agents(fields, LENGTH, HORIZON, 4, [0.0], which=3)
    with pytest.raises(ValueError, match="r and theta must have the same degrees"):
        sample_agents({**fields, "theta": fields["theta"][:, :3]}, LENGTH, HORIZON, 4, [0.0])
    with pytest.raises(ValueError, match="at least 2 agents"):
        sample_agents(fields, LENGTH, HORIZON, 1, [0.0])
