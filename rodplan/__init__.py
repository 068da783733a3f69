"""rodplan: plan certified-safe motion for a whole formation as one Cosserat rod.

The formation is the centreline ``r(s, t)`` and attitude ``R(s, t)`` of a rod;
agent ``i`` is the point ``s_i``.  Every field is a bivariate Bernstein surface,
so the optimisation problem does not grow with the number of agents.

The pipeline lives in three packages that this app composes:
``dsl`` (scenario language), ``compiler`` (Bernstein math and transcription)
and ``solvers`` (NLP backends, solutions, certificates).
"""

from rodplan._version import __version__

__all__ = ["__version__"]
