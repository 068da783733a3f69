"""Pre-solve checks: the facts that prove a scenario infeasible, with positions."""

from __future__ import annotations

import pytest

from rodplan.dsl import ScenarioError, check, check_or_raise, loads_scenario

BASE = """
formations:
  initial:
    line: {start: [0, 0, 0], end: [0, 0, 0.24]}
  final:
%(final)s
bounds:
  strain: [0.7, 2.25]
  bending: 1.55
  speed: 0.35
  angular_rate: 2.5
%(extra)s
"""
LINE = "    line: {start: [1, 0, 0], end: [1, 0, 0.24]}"
ELLIPSE = """    ellipse:
      center: [0.1, 0.1, 0.1]
      semi_axes: [0.2, 0.1]
      axes: [[0.53, 0.26, 0.80], [0.45, -0.89, 0]]
      angles: [0, pi/2]"""


def run(final: str = LINE, extra: str = ""):
    scenario = loads_scenario(BASE % {"final": final, "extra": extra}, filename="c.yaml")
    return check(scenario)


def messages(diagnostics, severity="error"):
    return [d.render() for d in diagnostics if d.severity == severity]


def test_a_plain_move_is_clean():
    assert run() == []


def test_paper_ellipse_by_arc_length_passes_and_notes_the_axes():
    diagnostics = run(ELLIPSE)
    assert messages(diagnostics) == []
    assert messages(diagnostics, "note") == [
        "c.yaml:9:13: note: formations.final.ellipse.axes: the axes were normalized and u2 "
        "orthogonalized against u1 (found |u1 . u2| = 0.00716 after normalization)"
    ]


def test_uniform_ellipse_violates_nu_min_near_theta_zero():
    (error,) = messages(run(ELLIPSE + "\n    parameterization: uniform"))
    assert "strain is below nu_min = 0.7 for s in [0, 0.03372] m" in error
    assert "found strain 0.6545" in error
    assert error.startswith("c.yaml:7:7: formations.final.ellipse:")


def test_soft_fit_turns_bound_violations_into_warnings():
    diagnostics = run(ELLIPSE + "\n    parameterization: uniform\n    fit: soft")
    assert messages(diagnostics) == []
    assert len(messages(diagnostics, "warning")) == 1


def test_strain_above_nu_max():
    (error,) = messages(run("    line: {start: [1, 0, 0], end: [1, 0, 0.6]}"))
    assert "strain is above nu_max = 2.25" in error
    assert "found strain 2.5" in error


def test_obstacles_meeting_the_start_and_the_target():
    extra = (
        "obstacles:\n  - sphere: {center: [0, 0, 0.1], radius: 0.01}\n"
        "  - box: {center: [1, 0, 0.1], size: [0.1, 0.1, 0.1]}\n"
        "  - sphere: {center: [0.5, 0, 0.1], radius: 0.1}\n"
    )
    errors = messages(run(extra=extra))
    assert len(errors) == 2
    assert errors[0].startswith("c.yaml:13:5: obstacles[0]: the initial formation meets sphere")
    assert errors[1].startswith(
        "c.yaml:14:5: obstacles[1]: the final formation lies partly inside box"
    )


def test_a_moving_obstacle_is_checked_where_it_is_at_each_end():
    """At t = 0 where ``center`` says; at T = 4 s, 0.5 m further along its velocity; with a
    free horizon the final check is left to the certificate."""
    onto_the_final = ("time: {horizon: 4}\nobstacles:\n  - sphere: {center: [0.5, 0, 0.1], "
                      "radius: 0.05, velocity: [0.125, 0, 0]}\n")
    (error,) = messages(run(extra=onto_the_final))
    assert error.startswith("c.yaml:14:5: obstacles[0]: the final formation lies partly inside "
                            "sphere")
    away = onto_the_final.replace("[0.125, 0, 0]", "[0, 0.125, 0]")
    assert messages(run(extra=away)) == []
    free = onto_the_final.replace("time: {horizon: 4}", "time: {horizon: free}")
    assert messages(run(extra=free)) == []
    from_the_start = ("obstacles:\n  - sphere: {center: [0, 0, 0.1], radius: 0.01, "
                      "velocity: [1, 0, 0]}\n")
    (error,) = messages(run(extra=from_the_start))
    assert "the initial formation meets sphere" in error


def test_margin_counts():
    extra = "margin: 0.2\nobstacles:\n  - sphere: {center: [0.5, 0, 0.1], radius: 0.35}\n"
    assert len(messages(run(extra=extra))) == 2
    extra = extra.replace("radius: 0.35}", "radius: 0.35, }\n    margin: 0.1")
    assert messages(run(extra=extra)) == []


def test_time_checks():
    errors = messages(run(extra="time: {horizon: 2}"))
    assert errors == [
        "c.yaml:12:17: time.horizon: the horizon is too short: the point at s = 0 m must travel "
        "1 m, which takes at least 2.857 s at bounds.speed = 0.35 m/s "
        "(found 2 s, expected at least 2.857 s)"
    ]
    assert messages(run(extra="time: {horizon: 3}")) == []
    errors = messages(run(extra="time: {bounds: [5, 1]}"))
    assert errors == [
        "c.yaml:12:16: time.bounds: t_min is greater than t_max "
        "(found [5, 1], expected t_min <= t_max)"
    ]
    assert "the guess is outside time.bounds" in messages(run(extra="time: {guess: 2000}"))[0]
    assert "t_max is too short" in messages(run(extra="time: {bounds: [0.1, 1]}"))[0]
    assert messages(run(extra="time: {horizon: 3, guess: 1}"), "warning")


def test_inverted_strain_bounds():
    text = (BASE % {"final": LINE, "extra": ""}).replace("[0.7, 2.25]", "[2.25, 0.7]")
    errors = messages(check(loads_scenario(text, filename="c.yaml")))
    assert errors == [
        "c.yaml:8:11: bounds.strain: nu_min is greater than nu_max "
        "(found [2.25, 0.7], expected nu_min <= nu_max)"
    ]


def test_tangent_attitude_checks():
    vertical = BASE % {"final": LINE, "extra": ""}
    vertical = vertical.replace("end: [0, 0, 0.24]}", "end: [0, 0, 0.24]}\n    attitude: tangent")
    (error,) = messages(check(loads_scenario(vertical, filename="c.yaml")))
    assert "'up' is parallel to the tangent for s in [0, 0.24] m" in error
    arc = (
        "    arc: {center: [1, 0, 0], radius: 0.05, normal: [0, 0, 1], start_angle: 0,\n"
        "          end_angle: 0.24/0.05}\n    attitude: tangent"
    )
    (error,) = messages(run(arc))
    assert "bends faster than bounds.bending" in error
    assert "found norm(h) up to 20 rad/m" in error


def test_exact_fit_needs_a_representable_curve():
    assert messages(run(LINE + "\n    fit: exact")) == []
    (error,) = messages(run(ELLIPSE + "\n    fit: exact"))
    assert "an ellipse is not a polynomial curve" in error
    bezier = "    bezier: [[1, 0, 0], [1, 0.1, 0.1], [1, 0, 0.2]]\n    fit: exact"
    (error,) = messages(run(bezier))
    assert "use parameterization: uniform" in error
    assert messages(run(bezier + "\n    parameterization: uniform")) == []
    high = "    bezier: [" + ", ".join(f"[1, {k % 2 * 0.01}, {k * 0.03}]" for k in range(9)) + "]"
    (error,) = messages(run(high + "\n    fit: exact\n    parameterization: uniform"))
    assert "degree 8 needs degree m >= 8" in error


def test_euler_pitch_beyond_the_bound():
    final = LINE + "\n    attitude: {euler: [0, 85deg, 0]}"
    (error,) = messages(run(final))
    assert "formations.final.attitude.euler[1]: the pitch is beyond bounds.pitch" in error


def test_solver_checks(tmp_path):
    import json

    from rodplan.dsl import load_scenario

    path = tmp_path / "s.yaml"
    path.write_text(BASE % {"final": LINE, "extra": "solver: {name: ipot}"})
    with pytest.raises(ScenarioError, match="did you mean 'ipopt'"):
        load_scenario(path)
    path.write_text(BASE % {"final": LINE, "extra": "solver: {initial_guess: old.json}"})
    diagnostics = check(load_scenario(path))
    assert "solver.initial_guess: the solution file cannot be used: no such file" in \
        messages(diagnostics)[0]
    (tmp_path / "old.json").write_text("{}")
    assert "has no 'fields' object" in messages(check(load_scenario(path)))[0]
    field = [[[0.0, 0.0, 0.0]] * 2] * 2
    (tmp_path / "old.json").write_text(json.dumps(
        {"fields": dict.fromkeys(("r", "theta", "l", "h", "v", "w"), field), "horizon": 1.0}))
    assert messages(check(load_scenario(path))) == []


def test_check_or_raise():
    with pytest.raises(ScenarioError):
        check_or_raise(
            loads_scenario(BASE % {"final": LINE, "extra": "time: {horizon: 1}"}, filename="c.yaml")
        )
    assert (
        check_or_raise(loads_scenario(BASE % {"final": LINE, "extra": ""}, filename="c.yaml")) == []
    )

