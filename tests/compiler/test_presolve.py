"""Pre-solve facts of the transcription: fixed edges whose bounded control points clash."""

from __future__ import annotations

from rodplan.compiler.presolve import edge_diagnostics


def test_the_paper_scale_helix_cannot_be_held_at_degree_6(load_case):
    (error,) = edge_diagnostics(load_case("paper_case2_helix"))
    text = error.render()
    assert error.path == ("formations", "final", "helix")
    assert (error.line, error.column) == (27, 7)
    assert "paper_case2_helix.yaml:27:7: formations.final.helix: with fit: project" in text
    assert "its own strain spans [0.7096, 3.752], so no split helps" in text
    # split: auto (the shipped default) is judged by the most pieces it would try
    assert "(elevate 0, split 32 along s, the most split: auto tries)" in text


def test_the_degree_12_helix_needs_three_pieces_along_s(load_case):
    unsplit = load_case("paper_case2_helix_deg12", split=(1, 1))
    (error,) = edge_diagnostics(unsplit)
    assert "discretization.split[0] = 3 would suffice" in error.render()
    assert "found end-point strain 1.08, strain control points up to 116" in error.render()
    assert error.is_error
    assert edge_diagnostics(load_case("paper_case2_helix_deg12")) == []  # ships with [3, 1]
    assert edge_diagnostics(load_case("paper_case2_helix_deg12", split=(2, 1))) != []


def test_feasible_edges_and_other_formulations_say_nothing(load_case):
    assert edge_diagnostics(load_case("paper_case1_ellipse")) == []
    assert edge_diagnostics(load_case("paper_case2_helix_10x")) == []
    assert edge_diagnostics(load_case("paper_case2_helix", formulation="paper")) == []


def test_a_tangent_attitude_beyond_the_certified_bending_rows_is_reported(load_case):
    course = load_case("obstacle_course")
    assert edge_diagnostics(course) == []
    steep = course.model_copy(update={"bounds": course.bounds.model_copy(
        update={"pitch": 60 * 3.141592653589793 / 180})})
    (error,) = edge_diagnostics(steep)
    assert error.path == ("formations", "final", "attitude")
    assert "the rows allow 2.928 = bending / sqrt(1 + sin(bounds.pitch)) = 4 / 1.366" in (
        error.render())
    assert "found norm(theta_s) up to 3.142 rad/m" in error.render()
