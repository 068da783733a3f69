"""The largest problems and outputs rodplan accepts, checked before any work starts.

Every file is untrusted, so a number in it must not be able to make rodplan
run out of memory or time: ``formation.agents: 1e12``, ``degree: [1000, 1000]``
or ``--rate inf`` are refused with the limit they exceed, by ``rodplan check``
as by every command, in well under a second.  The limits are generous for
real formations (the paper's cases use degree 12 and 10 agents) and are stated
in the language reference.
"""

from __future__ import annotations

MAX_AGENTS = 1_000_000
"""``formation.agents`` and ``--agents``: at most a million agents."""

MAX_DEGREE = 24
"""``discretization.degree``: each of m and n at most 24 (the paper uses up to 12)."""

MAX_ELEVATED_DEGREE = 48
"""A degree after ``discretization.elevate``: m + ks and n + kt at most 48."""

MAX_SPLIT = 32
"""``discretization.split``: each of p and q at most 32."""

MAX_PATCHES = 256
"""``discretization.split``: p x q at most 256 patches."""

MAX_BOUNDED_POINTS = 20_000
"""Control points bounded per certified family: patches x (m + ks + 1) x (n + kt + 1)
at most this (``split: auto`` counts :data:`ADAPTIVE_PATCHES`).  ``rodplan check``
builds the NLP, so this bounds its time and memory (what the largest accepted problems
cost is in ``docs/scenario-language.md``, *Limits*); 400 000 (the first value) let 64
patches of degree 48 through, which took far too long and too much memory before the
check could answer (measured when this was chosen; see the git log of these lines)."""

ADAPTIVE_PATCHES = 16
"""The most patches ``split: auto`` refines to (``solvers.refine.MAX_PATCHES``): what
the size limits count for it."""

MAX_PROBLEM_POINTS = 100_000
"""Control points bounded by the whole problem: :data:`MAX_BOUNDED_POINTS`' count times
the bounded families (the four bounds, ``acceleration`` when given, one per obstacle, and
:data:`SEPARATION_FAMILIES` with a ``formation.separation``).
What ``rodplan check`` costs at this limit (degree (24, 24) on 8 x 4 patches with a
sphere; degree (12, 12) elevated by 2 on 4 x 4 patches with 23 spheres) is stated in
``docs/scenario-language.md``, *Limits*; a larger value was slower still (measured
when this was chosen; see the git log of these lines)."""

MAX_SEPARATED_AGENTS = 5_000
"""The most agents whose every pair the certificate compares one by one (and ``check``
compares on the formations); above, the certificate proves every pair by a continuum
bound (``solvers.separation_bound``) and ``check`` compares the pairs up to
:data:`MAX_SEPARATION_CHORDS` places apart."""

MAX_SEPARATION_CHORDS = 4
"""The chords of ``formation.separation`` given rows, at most 4 (``compiler.terms.separation``);
each is one more bounded family."""

SEPARATION_FAMILIES = MAX_SEPARATION_CHORDS + 2
"""The bounded families of a ``formation.separation`` at their most: its chords, and the
reach and the segment planes of the pairs further apart (``compiler.terms.far_pairs``)."""

MAX_OBSTACLES = 1000
"""``obstacles``: at most 1000 (each is checked against both formations, and each adds
a family of rows)."""

MAX_POLYTOPE_VERTICES = 32
"""A polytope's ``vertices``: at most 32 (its facets are found by trying every triple,
so the time grows with the cube of the count; measured when this was chosen, see the
git log of these lines)."""

MAX_BEZIER_POINTS = 100
"""A Bezier curve's control points: at most 100 (degree 99; the binomial coefficients of
a degree near 1000 overflow)."""

MIN_SIZE = 1e-6
"""Obstacle radii, semi-axes and box edges: at least 10^-6 m (the obstacle's frame scales
by their inverse; 10^-300 overflows it)."""

MAX_HORIZON = 1e6
"""Horizons, time bounds and guesses: at most 10^6 s (11.6 days)."""

MAX_COORDINATE = 1e6
"""Every point and direction of a scenario (obstacle centres, formation curves): each
coordinate at most 10^6 m in magnitude (certificates decide clearances to 10^-6 m)."""

MAX_RATE = 1000.0
"""``--rate``: at most 1000 samples per second."""

MAX_SAMPLES = 5_000_000
"""Agents x sample times of one table (``agents.csv``, exports, recordings): at most 5 x 10^6.

A table is built in memory (16 columns of float64, and its CSV text), so its memory
grows with the samples; this limit keeps it to what ``docs/scenario-language.md``,
*Limits*, states (measured when this was chosen; see the git log of these lines).
Writing tables in streamed batches, which would lift the limit, is not done yet."""

MAX_NAME_LENGTH = 100
"""``name`` (an output folder's name) and obstacle names: at most 100 characters (a
default name, from the file's stem, is cut to it)."""

MAX_SWEEP_VARIANTS = 10_000
"""A sweep's variants: at most 10 000."""

MAX_WORKERS = 256
"""A sweep's local workers: at most 256."""


__all__ = ["ADAPTIVE_PATCHES", "MAX_AGENTS", "MAX_BEZIER_POINTS", "MAX_BOUNDED_POINTS",
           "MAX_COORDINATE", "MAX_DEGREE", "MAX_ELEVATED_DEGREE", "MAX_HORIZON", "MAX_NAME_LENGTH",
           "MAX_OBSTACLES", "MAX_PATCHES", "MAX_POLYTOPE_VERTICES", "MAX_PROBLEM_POINTS",
           "MAX_RATE", "MAX_SAMPLES", "MAX_SEPARATED_AGENTS", "MAX_SEPARATION_CHORDS",
           "MAX_SPLIT", "MAX_SWEEP_VARIANTS", "MAX_WORKERS", "MIN_SIZE", "SEPARATION_FAMILIES"]
