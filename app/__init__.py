"""rodplan: plan certified-safe motion for a whole formation as one Cosserat rod.

The formation is the centreline ``r(s, t)`` and attitude ``R(s, t)`` of a rod;
agent ``i`` is the point ``s_i``.  Every field is a bivariate Bernstein surface,
so the optimisation problem does not grow with the number of agents.

The Python API (:mod:`rodplan.api`, every name below importable from
``rodplan``)::

    scenario = rodplan.load("scenarios/paper_case1_ellipse.yaml")  # or scenario({...})
    result = rodplan.plan(scenario, degree=(4, 4))
    rodplan.sample(result.solution, agents=10, times=[0.0, 1.0])

The pipeline lives in three packages that this app composes:
``dsl`` (scenario language), ``compiler`` (Bernstein math and transcription)
and ``solvers`` (NLP backends, solutions, certificates).  They are imported on
first use, so the command line starts fast.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from rodplan._version import __version__

API = ("NotSaved", "Plan", "Planner", "Replan", "Saved", "State", "Stopped", "check", "export",
       "load", "loads", "plan", "read", "record", "sample", "save", "scenario", "solve_into",
       "verify", "with_overrides")
"""The names of :mod:`rodplan.api` offered here."""

ERRORS = {"ScenarioError": "rodplan.dsl", "SolutionFileError": "rodplan.solvers.solution_file",
          "PlanRefused": "rodplan.trusted"}
"""The exceptions a caller may catch: a scenario's mistakes, a malformed solution file,
and a plan whose recomputed certificate fails."""

if TYPE_CHECKING:
    from rodplan.api import (
        NotSaved,
        Plan,
        Planner,
        Replan,
        Saved,
        State,
        Stopped,
        check,
        export,
        load,
        loads,
        plan,
        read,
        record,
        sample,
        save,
        scenario,
        solve_into,
        verify,
        with_overrides,
    )
    from rodplan.dsl import ScenarioError
    from rodplan.solvers.solution_file import SolutionFileError
    from rodplan.trusted import PlanRefused


def __getattr__(name: str):
    import importlib

    if name in API:
        value = getattr(importlib.import_module("rodplan.api"), name)
    elif name in ERRORS:
        value = getattr(importlib.import_module(ERRORS[name]), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


__all__ = ["NotSaved", "Plan", "PlanRefused", "Planner", "Replan", "Saved", "ScenarioError",
           "SolutionFileError", "State", "Stopped", "__version__", "check", "export", "load",
           "loads", "plan", "read", "record", "sample", "save", "scenario", "solve_into",
           "verify", "with_overrides"]
