"""The backend table: names, the unknown-name error, and the blockSQP cross-check."""

from __future__ import annotations

import numpy as np
import pytest

from compiler.compile import compile_scenario
from solvers.backends import BACKENDS, SolveOptions, UnknownBackend, backend, solve
from solvers.solution import invert


def test_every_backend_is_listed_under_its_name():
    assert list(BACKENDS) == ["ipopt", "blocksqp"]
    assert all(BACKENDS[name].name == name for name in BACKENDS)


def test_an_unknown_name_lists_the_available_backends():
    with pytest.raises(UnknownBackend, match="available: ipopt, blocksqp"):
        backend("snopt")


@pytest.mark.slow
def test_blocksqp_reaches_the_optimum_ipopt_finds_on_case1_at_degree_4(load_case, capfd):
    nlp = compile_scenario(load_case("paper_case1_ellipse", degree=(4, 4)))
    reference = solve(nlp, "ipopt", SolveOptions(tol=1e-10))
    raw = solve(nlp, "blocksqp", SolveOptions(max_iter=200))
    assert raw.status == "solved", raw.return_status
    assert 0 < raw.iterations < 200
    assert raw.objective == pytest.approx(reference.objective, rel=1e-6)
    ours, theirs = invert(nlp, raw).fields["r"], invert(nlp, reference).fields["r"]
    assert np.abs(ours - theirs).max() < 1e-4
    assert "qpOASES" not in capfd.readouterr().out
