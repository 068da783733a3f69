"""``solver.options``: the allow-list of backend options, each with its type.

A scenario file may come from anyone, and an NLP backend's options can do
more than tune it: IPOPT's ``output_file`` truncates any file the user can
write, ``option_file_name`` reads one, ``hsllib`` loads a library.  So only
numeric and algorithmic options are passed, each checked against its type
(an integer or a real number within a range, or one of listed words) before
anything runs; every other option is refused, naming why, with a suggestion
for a misspelled name.  The tables are :data:`OPTIONS` (per backend, as in
``solvers/backends.py``); :func:`validate_options` is what the scenario
models and the backends both call.

A name may carry the backend's prefix, as CasADi writes it
(``ipopt.print_level`` for ``print_level``); the canonical name is kept.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from pydantic_core import PydanticCustomError

from rodplan.dsl.types import closest, describe, to_integer, to_number

INT_MAX = 2**31 - 1
"""The largest integer a backend option takes (a C ``int``)."""


@dataclass(frozen=True)
class Option:
    """The type of one option: ``int``, ``real`` (within a range), ``word`` (one of
    ``words``) or ``flag`` (``true``/``false``)."""

    kind: Literal["int", "real", "word", "flag"]
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    words: tuple[str, ...] = ()

    def expected(self) -> str:
        """What a value must be, in words."""
        if self.kind == "word":
            return "one of " + ", ".join(f"'{word}'" for word in self.words)
        if self.kind == "flag":
            return "true or false"
        noun = "an integer" if self.kind == "int" else "a number"
        parts = []
        if self.low is not None:
            parts.append(f"{'>' if self.low_open else '>='} {_g(self.low)}")
        if self.high is not None:
            parts.append(f"{'<' if self.high_open else '<='} {_g(self.high)}")
        return f"{noun} {' and '.join(parts)}" if parts else noun

    def parse(self, value: Any) -> Any:
        """The value as the backend takes it (``int``, ``float``, ``str`` or ``bool``).

        Raises
        ------
        OptionError
            A value of the wrong type or outside the range.
        """
        if self.kind == "flag":
            if isinstance(value, bool):
                return value
            raise OptionError("not an accepted value", describe(value), self.expected())
        if self.kind == "word":
            if isinstance(value, str) and value in self.words:
                return value
            suggestion = closest(value, self.words) if isinstance(value, str) else None
            raise OptionError("not an accepted value", describe(value), self.expected(),
                              suggestion)
        try:
            number: float = to_integer(value) if self.kind == "int" else to_number(value)
        except PydanticCustomError:
            raise OptionError("not an integer" if self.kind == "int" else "not a number",
                              describe(value), self.expected()) from None
        low_ok = self.low is None or (number > self.low if self.low_open else number >= self.low)
        high_ok = self.high is None or (number < self.high if self.high_open
                                        else number <= self.high)
        if not (low_ok and high_ok):
            raise OptionError("out of range", describe(value), self.expected())
        return int(number) if self.kind == "int" else float(number)


class OptionError(ValueError):
    """An option refused: what is wrong, what was found and expected, a suggestion;
    ``at_name``: the name is wrong (else the value)."""

    def __init__(self, message: str, found: str | None = None, expected: str | None = None,
                 suggestion: str | None = None, *, at_name: bool = False) -> None:
        super().__init__(message)
        self.message = message
        self.found = found
        self.expected = expected
        self.suggestion = suggestion
        self.at_name = at_name


def _g(value: float) -> str:
    return str(int(value)) if float(value).is_integer() and abs(value) < 1e15 else f"{value:g}"


def integer(low: float | None = 0, high: float | None = INT_MAX) -> Option:
    """An integer option within ``[low, high]``."""
    return Option("int", low, high)


def real(low: float | None = None, high: float | None = None, *, low_open: bool = False,
         high_open: bool = False) -> Option:
    """A real option; ``low_open``/``high_open`` exclude the ends."""
    return Option("real", low, high, low_open, high_open)


def positive(high: float | None = None) -> Option:
    """A real option > 0 (and <= ``high``)."""
    return real(0.0, high, low_open=True)


def fraction(*, high_open: bool = True) -> Option:
    """A real option in (0, 1) (or (0, 1])."""
    return real(0.0, 1.0, low_open=True, high_open=high_open)


def words(*values: str) -> Option:
    """An option that takes one of ``values``."""
    return Option("word", words=values)


YES_NO = words("yes", "no")
FLAG = Option("flag")
NON_NEGATIVE = real(0.0)
POSITIVE = positive()
NORMS = words("1-norm", "2-norm-squared", "max-norm", "2-norm")

IPOPT: dict[str, Option] = {
    # termination (solver.max_iter, solver.max_time and solver.tol are the scenario's own)
    "tol": POSITIVE,
    "s_max": POSITIVE,
    "max_iter": integer(0),
    "max_wall_time": POSITIVE,
    "max_cpu_time": POSITIVE,
    "dual_inf_tol": POSITIVE,
    "constr_viol_tol": POSITIVE,
    "compl_inf_tol": POSITIVE,
    "acceptable_tol": POSITIVE,
    "acceptable_iter": integer(0),
    "acceptable_dual_inf_tol": POSITIVE,
    "acceptable_constr_viol_tol": POSITIVE,
    "acceptable_compl_inf_tol": POSITIVE,
    "acceptable_obj_change_tol": NON_NEGATIVE,
    "diverging_iterates_tol": POSITIVE,
    "mu_target": NON_NEGATIVE,
    # what IPOPT prints on the terminal (never to a file)
    "print_level": integer(0, 12),
    "print_frequency_iter": integer(1),
    "print_frequency_time": NON_NEGATIVE,
    "print_timing_statistics": YES_NO,
    "print_info_string": YES_NO,
    "inf_pr_output": words("internal", "original"),
    # the NLP
    "fixed_variable_treatment": words("make_parameter", "make_parameter_nodual",
                                      "make_constraint", "relax_bounds"),
    "dependency_detector": words("none", "mumps"),
    "dependency_detection_with_rhs": YES_NO,
    "kappa_d": NON_NEGATIVE,
    "bound_relax_factor": NON_NEGATIVE,
    "honor_original_bounds": YES_NO,
    "check_derivatives_for_naninf": YES_NO,
    "jacobian_approximation": words("exact", "finite-difference-values"),
    "gradient_approximation": words("exact", "finite-difference-values"),
    "findiff_perturbation": POSITIVE,
    # scaling ('equilibration-based' needs HSL's MC19, which is loaded at run time)
    "nlp_scaling_method": words("none", "gradient-based"),
    "obj_scaling_factor": real(),
    "nlp_scaling_max_gradient": POSITIVE,
    "nlp_scaling_obj_target_gradient": NON_NEGATIVE,
    "nlp_scaling_constr_target_gradient": NON_NEGATIVE,
    "nlp_scaling_min_value": NON_NEGATIVE,
    # initialization and warm start
    "bound_push": POSITIVE,
    "bound_frac": positive(0.5),
    "slack_bound_push": POSITIVE,
    "slack_bound_frac": positive(0.5),
    "constr_mult_init_max": NON_NEGATIVE,
    "bound_mult_init_val": POSITIVE,
    "bound_mult_init_method": words("constant", "mu-based"),
    "least_square_init_primal": YES_NO,
    "least_square_init_duals": YES_NO,
    "warm_start_init_point": YES_NO,
    "warm_start_bound_push": POSITIVE,
    "warm_start_bound_frac": positive(0.5),
    "warm_start_slack_bound_push": POSITIVE,
    "warm_start_slack_bound_frac": positive(0.5),
    "warm_start_mult_bound_push": POSITIVE,
    "warm_start_mult_init_max": real(),
    "warm_start_target_mu": real(),
    # the barrier parameter
    "mu_strategy": words("monotone", "adaptive"),
    "mu_oracle": words("probing", "loqo", "quality-function"),
    "fixed_mu_oracle": words("probing", "loqo", "quality-function", "average_compl"),
    "adaptive_mu_globalization": words("kkt-error", "obj-constr-filter", "never-monotone-mode"),
    "adaptive_mu_kkterror_red_iters": integer(0, 1000),
    "adaptive_mu_kkterror_red_fact": fraction(),
    "adaptive_mu_kkt_norm_type": NORMS,
    "adaptive_mu_monotone_init_factor": POSITIVE,
    "adaptive_mu_restore_previous_iterate": YES_NO,
    "filter_margin_fact": fraction(),
    "filter_max_margin": POSITIVE,
    "mu_init": POSITIVE,
    "mu_max_fact": POSITIVE,
    "mu_max": POSITIVE,
    "mu_min": POSITIVE,
    "barrier_tol_factor": POSITIVE,
    "mu_linear_decrease_factor": fraction(),
    "mu_superlinear_decrease_power": real(1.0, 2.0, low_open=True, high_open=True),
    "mu_allow_fast_monotone_decrease": YES_NO,
    "tau_min": fraction(),
    "sigma_max": POSITIVE,
    "sigma_min": NON_NEGATIVE,
    "quality_function_norm_type": NORMS,
    "quality_function_centrality": words("none", "log", "reciprocal", "cubed-reciprocal"),
    "quality_function_balancing_term": words("none", "cubic"),
    "quality_function_max_section_steps": integer(0, 100),
    "quality_function_section_sigma_tol": real(0.0, 1.0, high_open=True),
    "quality_function_section_qf_tol": real(0.0, 1.0, high_open=True),
    # the line search
    "line_search_method": words("filter", "cg-penalty", "penalty"),
    "alpha_red_factor": fraction(),
    "accept_every_trial_step": YES_NO,
    "accept_after_max_steps": integer(-1, 1000),
    "alpha_for_y": words("primal", "bound-mult", "min", "max", "full", "min-dual-infeas",
                         "safer-min-dual-infeas", "primal-and-full", "dual-and-full"),
    "alpha_for_y_tol": NON_NEGATIVE,
    "tiny_step_tol": NON_NEGATIVE,
    "tiny_step_y_tol": NON_NEGATIVE,
    "watchdog_shortened_iter_trigger": integer(0, 1000),
    "watchdog_trial_iter_max": integer(1, 1000),
    "theta_max_fact": POSITIVE,
    "theta_min_fact": POSITIVE,
    "eta_phi": real(0.0, 0.5, low_open=True, high_open=True),
    "delta": POSITIVE,
    "s_phi": real(1.0, low_open=True),
    "s_theta": real(1.0, low_open=True),
    "gamma_phi": fraction(),
    "gamma_theta": fraction(),
    "alpha_min_frac": fraction(),
    "max_soc": integer(0, 100),
    "kappa_soc": POSITIVE,
    "obj_max_inc": real(1.0, low_open=True),
    "max_filter_resets": integer(0, 1000),
    "filter_reset_trigger": integer(1, 1000),
    "corrector_type": words("none", "affine", "primal-dual"),
    "skip_corr_if_neg_curv": YES_NO,
    "skip_corr_in_monotone_mode": YES_NO,
    "corrector_compl_avrg_red_fact": POSITIVE,
    "soc_method": integer(0, 1),
    "nu_init": POSITIVE,
    "nu_inc": POSITIVE,
    "rho": fraction(),
    "kappa_sigma": POSITIVE,
    "recalc_y": YES_NO,
    "recalc_y_feas_tol": POSITIVE,
    "slack_move": NON_NEGATIVE,
    "constraint_violation_norm_type": words("1-norm", "2-norm", "max-norm"),
    # the linear solver: MUMPS only (every other one is a library loaded at run time)
    "linear_solver": words("mumps"),
    "linear_system_scaling": words("none", "slack-based"),
    "linear_scaling_on_demand": YES_NO,
    "mumps_pivtol": real(0.0, 1.0),
    "mumps_pivtolmax": real(0.0, 1.0),
    "mumps_permuting_scaling": integer(0, 7),
    "mumps_pivot_order": integer(0, 7),
    "mumps_scaling": integer(-2, 77),
    "mumps_dep_tol": real(),
    # the step
    "mehrotra_algorithm": YES_NO,
    "fast_step_computation": YES_NO,
    "min_refinement_steps": integer(0, 100),
    "max_refinement_steps": integer(0, 100),
    "residual_ratio_max": POSITIVE,
    "residual_ratio_singular": POSITIVE,
    "residual_improvement_factor": POSITIVE,
    "neg_curv_test_tol": NON_NEGATIVE,
    "neg_curv_test_reg": YES_NO,
    "max_hessian_perturbation": POSITIVE,
    "min_hessian_perturbation": NON_NEGATIVE,
    "perturb_inc_fact_first": real(1.0, low_open=True),
    "perturb_inc_fact": real(1.0, low_open=True),
    "perturb_dec_fact": fraction(),
    "first_hessian_perturbation": POSITIVE,
    "jacobian_regularization_value": NON_NEGATIVE,
    "jacobian_regularization_exponent": NON_NEGATIVE,
    "perturb_always_cd": YES_NO,
    # the restoration phase
    "expect_infeasible_problem": YES_NO,
    "expect_infeasible_problem_ctol": NON_NEGATIVE,
    "expect_infeasible_problem_ytol": POSITIVE,
    "start_with_resto": YES_NO,
    "soft_resto_pderror_reduction_factor": NON_NEGATIVE,
    "max_soft_resto_iters": integer(0),
    "required_infeasibility_reduction": real(0.0, 1.0, high_open=True),
    "max_resto_iter": integer(0),
    "evaluate_orig_obj_at_resto_trial": YES_NO,
    "resto_penalty_parameter": POSITIVE,
    "resto_proximity_weight": NON_NEGATIVE,
    "bound_mult_reset_threshold": NON_NEGATIVE,
    "constr_mult_reset_threshold": NON_NEGATIVE,
    "resto_failure_feasibility_threshold": NON_NEGATIVE,
    # the Hessian
    "hessian_approximation": words("exact", "limited-memory"),
    "hessian_approximation_space": words("nonlinear-variables", "all-variables"),
    "limited_memory_aug_solver": words("sherman-morrison", "extended"),
    "limited_memory_max_history": integer(0, 1000),
    "limited_memory_update_type": words("bfgs", "sr1"),
    "limited_memory_initialization": words("scalar1", "scalar2", "scalar3", "scalar4",
                                           "constant"),
    "limited_memory_init_val": POSITIVE,
    "limited_memory_init_val_max": POSITIVE,
    "limited_memory_init_val_min": POSITIVE,
    "limited_memory_max_skipping": integer(1, 1000),
    "limited_memory_special_for_resto": YES_NO,
}
"""IPOPT's numeric and algorithmic options rodplan passes (IPOPT 3.14, CasADi 3.8.2),
with the ranges IPOPT documents; counts that would make one iteration run away
(refinement steps, corrections, history) are capped."""

BLOCKSQP: dict[str, Option] = {
    "max_iter": integer(0),
    "opttol": POSITIVE,
    "nlinfeastol": POSITIVE,
    "max_it_qp": integer(1, 1_000_000),
    "max_time_qp": POSITIVE,
    "max_line_search": integer(1, 1000),
    "max_consec_reduced_steps": integer(0, 1_000_000),
    "max_consec_skipped_updates": integer(0, 1_000_000),
    "max_conv_qp": integer(0, 100),
    "max_soc_iter": integer(0, 100),
    "block_hess": integer(0, 2),
    "conv_strategy": integer(0, 2),
    "fallback_scaling": integer(0, 4),
    "fallback_update": integer(0, 2),
    "hess_damp": integer(0, 1),
    "hess_damp_fac": POSITIVE,
    "hess_lim_mem": integer(0, 1),
    "hess_memsize": integer(1, 1000),
    "hess_scaling": integer(0, 4),
    "hess_update": integer(0, 4),
    "which_second_derv": integer(0, 2),
    "ini_hess_diag": POSITIVE,
    "col_eps": NON_NEGATIVE,
    "col_tau1": NON_NEGATIVE,
    "col_tau2": NON_NEGATIVE,
    "delta": POSITIVE,
    "delta_h0": POSITIVE,
    "eps": POSITIVE,
    "eta": POSITIVE,
    "gamma_f": POSITIVE,
    "gamma_theta": POSITIVE,
    "kappa_f": POSITIVE,
    "kappa_minus": POSITIVE,
    "kappa_plus": POSITIVE,
    "kappa_plus_max": POSITIVE,
    "kappa_soc": POSITIVE,
    "rho": POSITIVE,
    "s_f": POSITIVE,
    "s_theta": POSITIVE,
    "theta_max": POSITIVE,
    "theta_min": POSITIVE,
    "zeta": POSITIVE,
    "obj_lo": real(),
    "obj_up": real(),
    "globalization": FLAG,
    "restore_feas": FLAG,
    "skip_first_globalization": FLAG,
    "qp_init": FLAG,
    "warmstart": FLAG,
    "print_header": FLAG,
    "print_iteration": FLAG,
    "print_maxit_reached": FLAG,
    "linsol": words("mumps"),
}
"""blockSQP's numeric and algorithmic options (CasADi 3.8.2's plugin)."""

OPTIONS: dict[str, dict[str, Option]] = {"ipopt": IPOPT, "blocksqp": BLOCKSQP}
"""The allowed options of every backend, by backend name (``solver.name``)."""

BACKENDS = tuple(OPTIONS)
"""The backends a scenario may name."""

_FILE = "it names a file, and a scenario may not make rodplan read or write files"
_LIBRARY = "it names a library to load, and a scenario may not make rodplan load code"
_PRINTS = "it prints IPOPT's documentation or settings, not an algorithmic option"
REFUSED: dict[str, dict[str, str]] = {
    "ipopt": {
        "output_file": _FILE,
        "option_file_name": _FILE,
        "file_print_level": "it configures IPOPT's output file, which rodplan never writes",
        "file_append": "it configures IPOPT's output file, which rodplan never writes",
        "hsllib": _LIBRARY,
        "pardisolib": _LIBRARY,
        "print_options_documentation": _PRINTS,
        "print_options_mode": _PRINTS,
        "print_advanced_options": _PRINTS,
        "print_user_options": _PRINTS,
        "derivative_test": "the derivative checker is a debugging aid, not an algorithmic "
                           "option",
        "mumps_mem_percent": "it sets how much memory MUMPS may take",
        "mumps_print_level": "MUMPS's own printing is not an algorithmic option",
        "warm_start_same_structure": "rodplan manages warm starts itself",
        "warm_start_entire_iterate": "rodplan manages warm starts itself",
        "skip_finalize_solution_call": "rodplan needs the solution IPOPT finalizes",
    },
    "blocksqp": {
        "qpsol": "it names a solver plugin to load",
        "qpsol_options": "it passes options to another solver unchecked",
        "schur": "the Schur complement step needs HSL's MA27, a library loaded at run time",
    },
}
"""Options the backend knows that are refused, with the reason."""

_PREFIXED: dict[str, dict[str, str]] = {
    "ipopt": {
        "derivative_test_": "the derivative checker is a debugging aid, not an algorithmic "
                            "option",
        "ma27_": "it configures HSL's MA27, a library loaded at run time (linear_solver is "
                 "mumps)",
        "ma57_": "it configures HSL's MA57, a library loaded at run time (linear_solver is "
                 "mumps)",
        "ma77_": "it configures HSL's MA77, a library loaded at run time (linear_solver is "
                 "mumps)",
        "ma86_": "it configures HSL's MA86, a library loaded at run time (linear_solver is "
                 "mumps)",
        "ma97_": "it configures HSL's MA97, a library loaded at run time (linear_solver is "
                 "mumps)",
        "pardiso_": "it configures Pardiso, a library loaded at run time (linear_solver is "
                    "mumps)",
        "spral_": "it configures SPRAL, which rodplan does not use (linear_solver is mumps)",
    },
}

_VALUE_REASONS: dict[tuple[str, str], str] = {
    ("ipopt", "linear_solver"): "every linear solver but MUMPS is a library loaded at run time",
    ("ipopt", "linear_system_scaling"): "'mc19' is HSL's, a library loaded at run time",
    ("ipopt", "nlp_scaling_method"): "'equilibration-based' needs HSL's MC19, a library "
                                     "loaded at run time, and 'user-scaling' has no scaling "
                                     "to use",
    ("blocksqp", "linsol"): "every linear solver but MUMPS is a library loaded at run time",
}


ORDERED: dict[str, tuple[tuple[str, float, str, float, bool], ...]] = {
    "ipopt": (
        ("theta_min_fact", 1e-4, "theta_max_fact", 1e4, True),
        ("mumps_pivtol", 1e-6, "mumps_pivtolmax", 0.1, False),
        ("min_refinement_steps", 1, "max_refinement_steps", 10, False),
        ("residual_ratio_max", 1e-10, "residual_ratio_singular", 1e-5, False),
    ),
}
"""Pairs of options IPOPT requires in order, ``(low, its default, high, its default,
strict)``: ``low < high`` (strict) or ``low <= high``; else IPOPT stops with
``Invalid_Option``, so they are checked here."""


def canonical(backend: str, name: str) -> str:
    """``name`` without the backend's prefix (``ipopt.print_level`` -> ``print_level``)."""
    prefix = f"{backend}."
    return name[len(prefix):] if name.startswith(prefix) else name


def refusal(backend: str, name: str) -> str | None:
    """Why a known option ``name`` (canonical) of ``backend`` is refused, if it is."""
    reason = REFUSED.get(backend, {}).get(name)
    if reason is not None:
        return reason
    for prefix, why in _PREFIXED.get(backend, {}).items():
        if name.startswith(prefix):
            return why
    return None


def check_option(backend: str, name: str, value: Any) -> tuple[str, Any]:
    """One option: its canonical name and its value as the backend takes it.

    Raises
    ------
    OptionError
        An option that is refused, unknown (with the closest allowed name) or
        of the wrong type.
    """
    table = OPTIONS.get(backend)
    if table is None:
        raise OptionError(f"options of an unknown backend {backend!r}", at_name=True,
                          expected="a solver.name of " + ", ".join(f"'{b}'" for b in BACKENDS))
    key = canonical(backend, name) if isinstance(name, str) else name
    if not isinstance(key, str):
        raise OptionError("an option name must be text", describe(key), at_name=True)
    option = table.get(key)
    if option is None:
        reason = refusal(backend, key)
        if reason is not None:
            raise OptionError(f"not allowed: {reason}", at_name=True,
                              expected=f"a numeric or algorithmic {backend} option")
        raise OptionError(f"not an option rodplan passes to {backend}", at_name=True,
                          expected=f"a numeric or algorithmic {backend} option (the language "
                                   "reference lists them)",
                          suggestion=closest(key, list(table)))
    try:
        return key, option.parse(value)
    except OptionError as error:
        reason = _VALUE_REASONS.get((backend, key))
        if reason is not None and error.message == "not an accepted value":
            error.message = f"not an accepted value: {reason}"
        raise


def validate_options(backend: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """Every option of ``options`` checked: canonical names -> backend values.

    Raises
    ------
    InvalidOptions
        With one :class:`OptionError` per refused option, by the name as given.
    """
    errors: dict[str, OptionError] = {}
    out: dict[str, Any] = {}
    seen: dict[str, str] = {}
    for name, value in options.items():
        try:
            key, parsed = check_option(backend, name, value)
        except OptionError as error:
            errors[name] = error
            continue
        if key in seen:
            errors[name] = OptionError(f"given twice (also as '{seen[key]}')", repr(name),
                                       "each option once", at_name=True)
            continue
        seen[key] = name
        out[key] = parsed
    for low, low_default, high, high_default, strict in ORDERED.get(backend, ()):
        if (low not in out and high not in out) or low in errors or high in errors:
            continue
        small, large = out.get(low, low_default), out.get(high, high_default)
        if small < large or (small == large and not strict):
            continue
        name = seen[high] if high in out else seen[low]
        relation = "<" if strict else "<="
        shown = [f"{key} {_g(value)}" + ("" if key in out else f" ({backend}'s default)")
                 for key, value in ((low, small), (high, large))]
        errors[name] = OptionError(f"{backend} requires {low} {relation} {high}",
                                   ", ".join(shown), f"{low} {relation} {high}")
    if errors:
        raise InvalidOptions(backend, errors)
    return out


class InvalidOptions(ValueError):
    """Options refused for a backend: ``errors`` maps each name as given to its error."""

    def __init__(self, backend: str, errors: dict[str, OptionError]) -> None:
        self.backend = backend
        self.errors = errors
        super().__init__("; ".join(f"{backend} option {name!r}: {error.message}"
                                   for name, error in errors.items()))


def json_schema(backend: str) -> dict[str, Any]:
    """The JSON Schema of ``solver.options`` for ``backend`` (for editors)."""
    properties: dict[str, Any] = {}
    for name, option in OPTIONS[backend].items():
        properties[name] = _option_schema(option)
    return {
        "type": "object",
        "description": f"numeric and algorithmic {backend} options (an allow-list)",
        "properties": properties,
        "patternProperties": {rf"^{backend}\.": {}},
        "additionalProperties": False,
    }


def reference_tables() -> str:
    """The allow-lists as the language reference shows them (Markdown: per backend, a
    table of types and the options of each type, in the order of :data:`OPTIONS`)."""
    titles = {"ipopt": "IPOPT (`name: ipopt`, the default)",
              "blocksqp": "blockSQP (`name: blocksqp`)"}
    parts = []
    for backend, table in OPTIONS.items():
        groups: dict[str, list[str]] = {}
        for name, option in table.items():
            kind = ("one of " + ", ".join(f"`{word}`" for word in option.words)
                    if option.kind == "word" else "`true` or `false`"
                    if option.kind == "flag" else option.expected().replace(str(INT_MAX),
                                                                            "2^31 - 1"))
            groups.setdefault(kind, []).append(name)
        rows = [f"| {kind} | " + ", ".join(f"`{name}`" for name in names) + " |"
                for kind, names in groups.items()]
        parts.append(f"{titles[backend]}:\n\n| type | options |\n| --- | --- |\n"
                     + "\n".join(rows) + "\n")
    return "\n".join(parts)


def _option_schema(option: Option) -> dict[str, Any]:
    if option.kind == "word":
        return {"enum": list(option.words)}
    if option.kind == "flag":
        return {"type": "boolean"}
    schema: dict[str, Any] = {"type": "integer" if option.kind == "int" else "number"}
    if option.low is not None and math.isfinite(option.low):
        schema["exclusiveMinimum" if option.low_open else "minimum"] = option.low
    if option.high is not None and math.isfinite(option.high):
        schema["exclusiveMaximum" if option.high_open else "maximum"] = option.high
    return {"anyOf": [schema, {"type": "string", "description": "a number expression"}]}


__all__ = ["BACKENDS", "BLOCKSQP", "IPOPT", "OPTIONS", "REFUSED", "InvalidOptions", "Option",
           "OptionError", "canonical", "check_option", "json_schema", "reference_tables",
           "refusal", "validate_options"]
