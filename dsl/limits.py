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

MAX_BOUNDED_POINTS = 400_000
"""Control points bounded per certified family: patches x (m + ks + 1) x (n + kt + 1)
at most this (degree (24, 24) elevated by 24 on 64 patches is below it)."""

MAX_HORIZON = 1e6
"""Horizons, time bounds and guesses: at most 10^6 s (11.6 days)."""

MAX_RATE = 1000.0
"""``--rate``: at most 1000 samples per second."""

MAX_SAMPLES = 50_000_000
"""Agents x sample times of one table (``agents.csv``, exports, recordings): at most 5 x 10^7."""

MAX_NAME_LENGTH = 100
"""``name`` (an output folder's name) and obstacle names: at most 100 characters."""

MAX_SWEEP_VARIANTS = 10_000
"""A sweep's variants: at most 10 000."""

MAX_WORKERS = 256
"""A sweep's local workers: at most 256."""


__all__ = ["MAX_AGENTS", "MAX_BOUNDED_POINTS", "MAX_DEGREE", "MAX_ELEVATED_DEGREE",
           "MAX_HORIZON", "MAX_NAME_LENGTH", "MAX_PATCHES", "MAX_RATE", "MAX_SAMPLES",
           "MAX_SPLIT", "MAX_SWEEP_VARIANTS", "MAX_WORKERS"]
