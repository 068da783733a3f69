"""Hostile ``solver.options``: an allow-list per backend, each option of its type.

A scenario could name any IPOPT option, and IPOPT's ``output_file`` truncates
any file the user can write (``rodplan check`` called such a file valid and
``rodplan solve`` exited 0), ``option_file_name`` prints a file's first line,
``hsllib`` loads a library.  Now every option outside the allow-list, of the
wrong type or unknown is a :class:`~dsl.ScenarioError` at its key, in ``check``
and in ``solve`` alike, and the backends refuse anything else before CasADi
sees it.
"""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from typer.testing import CliRunner

from rodplan.cli import app
from rodplan.dsl import ScenarioError, check, load_scenario, loads_scenario
from rodplan.dsl.solver_options import (
    BLOCKSQP,
    IPOPT,
    OPTIONS,
    ORDERED,
    REFUSED,
    InvalidOptions,
    validate_options,
)

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
BASE = (Path(__file__).parent / "base_scenario.yaml").read_text(encoding="utf-8")
"""The smallest valid scenario, which each hostile input is added to."""


def scenario_file(folder: Path, solver: str, name: str = "s.yaml") -> Path:
    path = folder / name
    path.write_text(BASE + solver, encoding="utf-8")
    return path


def errors_of(text: str) -> list[str]:
    with pytest.raises(ScenarioError) as caught:
        loads_scenario(BASE + text, filename="o.yaml")
    return [d.render() for d in caught.value.diagnostics]


@pytest.mark.parametrize("command", ["check", "solve"])
def test_output_file_is_refused_and_the_file_is_untouched(tmp_path, command):
    victim = tmp_path / "notes.txt"
    victim.write_text("a user's notes\n")
    path = scenario_file(tmp_path, f"solver:\n  options:\n    output_file: {victim}\n")
    args = [command, str(path)] + (["--out", str(tmp_path / "out"), "--no-record"]
                                   if command == "solve" else [])
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert (f"{path}:7:5: solver.options.output_file: not allowed: it names a file"
            in result.output)
    assert victim.read_text() == "a user's notes\n"
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("option", "value", "message"), [
    ("output_file", "x.txt", "not allowed: it names a file"),
    ("option_file_name", "/etc/passwd", "not allowed: it names a file"),
    ("file_print_level", "5", "not allowed: it configures IPOPT's output file"),
    ("file_append", "yes", "not allowed: it configures IPOPT's output file"),
    ("hsllib", "libevil.so", "not allowed: it names a library to load"),
    ("pardisolib", "libevil.so", "not allowed: it names a library to load"),
    ("print_options_documentation", "yes", "not allowed: it prints IPOPT's documentation"),
    ("print_user_options", "yes", "not allowed: it prints IPOPT's documentation"),
    ("derivative_test", "first-order", "not allowed: the derivative checker"),
    ("derivative_test_print_all", "yes", "not allowed: the derivative checker"),
    ("ma57_pivtol", "0.1", "not allowed: it configures HSL's MA57"),
    ("spral_nemin", "8", "not allowed: it configures SPRAL"),
    ("mumps_mem_percent", "100000000", "not allowed: it sets how much memory MUMPS"),
    ("linear_solver", "ma57", "not an accepted value: every linear solver but MUMPS is a "
                              "library loaded at run time"),
    ("linear_solver", "pardiso", "not an accepted value: every linear solver but MUMPS"),
    ("linear_system_scaling", "mc19", "not an accepted value: 'mc19' is HSL's"),
    ("nlp_scaling_method", "equilibration-based", "not an accepted value: 'equilibration"),
    ("max_iter", "[1, 2]", "not an integer (found a list of 2 items, expected an integer"),
    ("max_iter", "2.5", "not an integer (found 2.5"),
    ("max_iter", "-1", "out of range (found -1, expected an integer >= 0"),
    ("max_iter", "1e12", "out of range"),
    ("tol", "0", "out of range (found 0, expected a number > 0)"),
    ("tol", "true", "not a number (found true"),
    ("tol", "{a: 1}", "not a number (found a mapping"),
    ("bound_frac", "0.6", "out of range (found 0.6, expected a number > 0 and <= 0.5)"),
    ("print_level", "13", "out of range (found 13, expected an integer >= 0 and <= 12)"),
    ("mu_strategy", "adaptve", "not an accepted value (found 'adaptve', expected one of "
                               "'monotone', 'adaptive'; did you mean 'adaptive'?)"),
    ("mu_strategy", "3", "not an accepted value (found 3"),
    ("warm_start_init_point", "true", "not an accepted value (found true, expected one of "
                                      "'yes', 'no')"),
    ("no_such_option", "1", "not an option rodplan passes to ipopt"),
    ("print_time", "false", "not an option rodplan passes to ipopt"),  # CasADi's, not IPOPT's
    ("jit", "true", "not an option rodplan passes to ipopt"),
    ("ipopt.output_file", "x.txt", "not allowed: it names a file"),
    ("nested", "{a: [1, 2]}", "not an option rodplan passes to ipopt"),
])
def test_a_refused_option_is_an_error_at_its_line(option, value, message):
    (line,) = errors_of(f"solver:\n  options:\n    {option}: {value}\n")
    assert line.startswith("o.yaml:7:"), line
    assert f"solver.options.{option}: {message}" in line, line


def test_an_unknown_option_at_its_key_with_a_suggestion():
    (line,) = errors_of("solver:\n  options: {mu_strateg: adaptive}\n")
    assert line == ("o.yaml:6:13: solver.options.mu_strateg: not an option rodplan passes to "
                    "ipopt (found 'adaptive', expected a numeric or algorithmic ipopt option "
                    "(the language reference lists them); did you mean 'mu_strategy'?)")


def test_every_refused_option_of_one_file_at_once():
    lines = errors_of("solver:\n  options:\n    output_file: a\n    max_iter: [1, 2]\n"
                      "    no_such_option: 1\n")
    assert [line.split(": ")[1] for line in lines] == [
        "solver.options.output_file", "solver.options.max_iter", "solver.options.no_such_option"]
    assert [line.split(":")[1] for line in lines] == ["7", "8", "9"]


def test_allowed_options_are_kept_typed_and_without_the_prefix():
    scenario = loads_scenario(BASE + "solver:\n  options:\n    ipopt.print_level: 0\n"
                              "    nlp_scaling_max_gradient: 10\n    mu_init: 1e-5\n"
                              "    mumps_pivot_order: '2 + 3'\n    warm_start_init_point: yes\n")
    assert scenario.solver.options == {"print_level": 0, "nlp_scaling_max_gradient": 10.0,
                                       "mu_init": 1e-5, "mumps_pivot_order": 5,
                                       "warm_start_init_point": "yes"}
    again = type(scenario).model_validate(scenario.model_dump(mode="json"))
    assert again.solver.options == scenario.solver.options
    (line,) = errors_of("solver:\n  options: {ipopt.print_level: 1, print_level: 2}\n")
    assert "solver.options.print_level: given twice (also as 'ipopt.print_level')" in line


def test_blocksqp_has_its_own_list():
    scenario = loads_scenario(BASE + "solver:\n  name: blocksqp\n  options: {hess_update: 1, "
                              "globalization: false, blocksqp.opttol: 1e-8}\n")
    assert scenario.solver.options == {"hess_update": 1, "globalization": False,
                                       "opttol": 1e-8}
    lines = errors_of("solver:\n  name: blocksqp\n  options: {mu_strategy: adaptive, "
                      "qpsol: nlpsol, linsol: ma27, globalization: 'no'}\n")
    assert "solver.options.mu_strategy: not an option rodplan passes to blocksqp" in lines[0]
    assert "solver.options.qpsol: not allowed: it names a solver plugin to load" in lines[1]
    assert "solver.options.linsol: not an accepted value" in lines[2]
    assert "solver.options.globalization: not an accepted value (found 'no', expected " \
           "true or false)" in lines[3]


def test_a_backend_changed_on_the_command_line_is_checked_against_its_own_list(tmp_path):
    path = scenario_file(tmp_path, "solver:\n  options: {mu_strategy: adaptive}\n")
    scenario = load_scenario(path)
    other = scenario.model_copy(update={"solver": scenario.solver.model_copy(
        update={"name": "blocksqp"})})
    (error,) = [d.render() for d in check(other) if d.is_error]
    assert error.startswith(f"{path}:6:26: solver.options.mu_strategy: not an option rodplan "
                            "passes to blocksqp")
    result = runner.invoke(app, ["solve", str(path), "--solver", "blocksqp", "--out",
                                 str(tmp_path / "out"), "--no-record"])
    assert result.exit_code == 2
    assert "solver.options.mu_strategy" in result.output
    unknown = scenario.model_copy(update={"solver": scenario.solver.model_copy(
        update={"name": "ipot"})})
    (error,) = [d.render() for d in check(unknown) if d.is_error]
    assert "solver.name: not a known backend" in error
    assert "did you mean 'ipopt'?" in error


def test_an_unknown_backend_is_an_error_in_check_as_in_solve(tmp_path):
    path = scenario_file(tmp_path, "solver: {name: someday}\n")
    for args in (["check", str(path)],
                 ["solve", str(path), "--out", str(tmp_path / "out"), "--no-record"]):
        result = runner.invoke(app, args)
        assert result.exit_code == 2, result.output
        assert f"{path}:5:16: solver.name: not an accepted value (found 'someday'" \
               in result.output


def test_the_backends_refuse_what_is_not_allowed_before_casadi_sees_it():
    from rodplan.compiler.compile import compile_scenario
    from rodplan.solvers.backends import Blocksqp, Ipopt, SolveOptions

    scenario = loads_scenario(BASE + "discretization: {degree: [2, 2]}\n", filename="b.yaml")
    nlp = compile_scenario(scenario)
    for backend in (Ipopt(), Blocksqp()):
        for options in ({"output_file": "x"}, {"max_iter": [1, 2]}, {"no_such_option": 1},
                        {"jit": True}, {"hsllib": "libx.so"}):
            with pytest.raises(InvalidOptions):
                backend.solve(nlp, SolveOptions(options=options))


def test_the_shipped_scenarios_and_the_readme_options_still_work():
    with_options = [path for path in sorted((ROOT / "scenarios").glob("*.yaml"))
                    if re.search(r"^\s*options:", path.read_text(), re.MULTILINE)]
    assert with_options  # bezier_fixed_horizon.yaml sets ipopt.print_level
    for path in with_options:
        scenario = load_scenario(path)
        assert validate_options(scenario.solver.name, scenario.solver.options)
    readme = (ROOT / "README.md").read_text()
    for name in ("nlp_scaling_max_gradient", "mu_strategy", "perturb_inc_fact_first",
                 "perturb_inc_fact", "print_timing_statistics"):
        if name in readme:
            assert name in IPOPT


def test_rodplans_own_ipopt_settings_are_on_the_list():
    from rodplan.solvers.backends import IPOPT_DEFAULTS, IPOPT_WARM

    assert validate_options("ipopt", {**IPOPT_DEFAULTS, **IPOPT_WARM})


def _values(option):
    """The ends of an option's range and its middle (words: every word)."""
    if option.kind == "word":
        return list(option.words)
    if option.kind == "flag":
        return [False, True]
    low = -1e12 if option.low is None else option.low
    high = 1e12 if option.high is None else option.high
    values = []
    for value in (low, high, (low + high) / 2):
        if option.kind == "int":
            value = int(np.ceil(value)) if value == low else int(np.floor(value))
        elif option.low_open and value == low:
            value += 1e-9
        elif option.high_open and value == high:
            value -= 1e-9
        values.append(value)
    return values


def test_every_allowed_ipopt_value_is_one_ipopt_takes(capfd):
    """IPOPT stops with Invalid_Option for an unknown option, a value of the wrong type or
    outside its range, or two options out of order: for every option of the list, the
    ends and the middle of its range (every word), each value the allow-list accepts is
    one IPOPT takes."""
    x = ca.SX.sym("x", 2)
    nlp = {"x": x, "f": (x[0] - 1) ** 2 + (x[1] - 2) ** 2, "g": x[0] + x[1]}
    ordered = {name for pair in ORDERED["ipopt"] for name in (pair[0], pair[2])}
    tried = 0
    for name, option in IPOPT.items():
        for value in _values(option) if name != "print_level" else [0, 1]:
            try:
                validate_options("ipopt", {name: value})
            except InvalidOptions:
                assert name in ordered, name  # out of order with IPOPT's default of the other
                continue
            settings = {"print_level": 0, "sb": "yes", "max_iter": 50, "max_wall_time": 5,
                        name: value}
            solver = ca.nlpsol("s", "ipopt", nlp, {"ipopt": settings, "print_time": False})
            solver(x0=[0, 0], lbg=-10, ubg=10)
            assert solver.stats()["return_status"] != "Invalid_Option", (name, value)
            tried += 1
    capfd.readouterr()
    assert tried > 400


def test_every_allowed_blocksqp_option_is_a_blocksqp_option_of_that_type():
    kinds = {"int": "OT_INT", "real": "OT_DOUBLE", "word": "OT_STRING", "flag": "OT_BOOL"}
    for name, option in BLOCKSQP.items():
        assert ca.nlpsol_option_type("blocksqp", name) == kinds[option.kind], name
    for name in REFUSED["blocksqp"]:
        assert name in ca.nlpsol_options("blocksqp")


def test_options_ipopt_requires_in_order_are_checked_in_order():
    (line,) = errors_of("solver:\n  options: {mumps_pivtolmax: 0}\n")
    assert "solver.options.mumps_pivtolmax: ipopt requires mumps_pivtol <= mumps_pivtolmax " \
           "(found mumps_pivtol 1e-06 (ipopt's default), mumps_pivtolmax 0, expected" in line
    (line,) = errors_of("solver:\n  options: {theta_min_fact: 1, theta_max_fact: 1}\n")
    assert "solver.options.theta_max_fact: ipopt requires theta_min_fact < theta_max_fact" in line
    assert loads_scenario(BASE + "solver: {options: {min_refinement_steps: 20, "
                          "max_refinement_steps: 20}}\n").solver.options


def test_the_language_reference_lists_every_option():
    from rodplan.dsl.solver_options import reference_tables

    reference = (ROOT / "docs" / "scenario-language.md").read_text()
    assert reference_tables() in reference  # regenerate the tables if this fails
    for low, _, high, _, strict in ORDERED["ipopt"]:
        assert f"`{low} {'<' if strict else '<='}" in reference.replace("\n", " ")
        assert high in reference
    for backend, table in OPTIONS.items():
        for name in table:
            assert f"`{name}`" in reference, (backend, name)
        for name in REFUSED.get(backend, {}):
            assert f"`{name}`" in reference or name.startswith("derivative_test"), name
