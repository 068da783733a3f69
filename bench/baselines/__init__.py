"""Baselines that ``bench/scaling.py`` measures rodplan against (never imported by the product).

* :mod:`bench.baselines.per_agent`: the conventional per-agent Bernstein method
  (one polynomial per vehicle, separation for every pair), solved by the same
  IPOPT with exact derivatives;
* :mod:`bench.baselines.slsqp`: rodplan's own NLP handed to scipy's SLSQP with
  finite differences, the seed paper's fmincon-like setup.
"""
