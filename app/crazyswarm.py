"""A plan as Crazyswarm trajectories: one polynomial table per agent, and the start positions.

The table is the one Crazyswarm2 reads (``crazyflie_py.uav_trajectory.Trajectory.loadcsv``,
and the firmware's ``uploadTrajectory``): a header line, then one row per piece,
``Duration, x^0 .. x^7, y^0 .. y^7, z^0 .. z^7, yaw^0 .. yaw^7``: the duration (s)
and the coefficients of the powers of the piece's own time ``tau`` in
``[0, Duration]``, 33 numbers.  The firmware holds at most :data:`MAX_PIECES`
pieces of degree :data:`DEGREE`.

Agent i's position is the Bernstein curve ``r(s_i, t)`` of the plan's degree n
in t, and its yaw the third Euler angle ``theta_3(s_i, t)``, a curve of the same
degree (R = Rz(yaw) Ry(pitch) Rx(roll), the firmware's yaw).  Roll and pitch
are not in the table: a quadrotor's follow from its acceleration.

* n <= 7: one piece per agent (or ``pieces`` equal ones), exact: each piece is
  the plan restricted to its time span (de Casteljau), elevated to degree 7 and
  written in the power basis of its own time (``compiler.bernstein``).
* n > 7: ``K`` equal pieces, each the degree-7 curve that keeps the plan's
  value, velocity and acceleration at both of its ends (so pieces join as
  smoothly as the plan) and is closest to it otherwise
  (:func:`compiler.bernstein.reduction_matrix`).  The deviation of each piece
  from the plan is bounded by the hull of the difference of their control
  points (the difference elevated to degree n), a proof, not a sample; the
  fewest pieces that keep it within ``tol`` (position, m) and ``yaw_tol``
  (rad) are used, at most ``max_pieces``, else :class:`TooManyPieces` says by
  how much the best one misses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import yaml

from rodplan.compiler import bernstein as bz
from rodplan.solvers.solution import Solution

DEGREE = 7
"""The firmware's polynomial degree."""
MAX_PIECES = 31
"""The pieces the Crazyflie's trajectory memory holds (4 KiB of 132-byte pieces)."""
CONTINUITY = 3
"""Derivatives kept at the ends of an approximating piece: value, velocity, acceleration."""
AXES = 4
"""x, y, z and yaw."""
ROW_NUMBERS = 1 + AXES * (DEGREE + 1)
"""The numbers of one piece's row: its duration and 8 coefficients per axis (33)."""
HEADER = "Duration," + ",".join(f"{axis}^{k}" for axis in ("x", "y", "z", "yaw")
                                for k in range(DEGREE + 1))
BATCH = 4096
"""Agents whose pieces are fitted at a time (bounds the memory for any N)."""


class TooManyPieces(ValueError):
    """No split into at most ``max_pieces`` pieces keeps the deviation within the tolerances."""


@dataclass(frozen=True)
class Pieces:
    """Every agent's pieces: ``coefficients[i, k, a, j]`` multiplies ``tau^j`` on axis ``a``
    (x, y, z, yaw) of piece ``k`` of agent ``i``; each piece lasts ``duration`` seconds.

    ``position_error`` (m) and ``yaw_error`` (rad) bound the deviation from the
    plan over every agent and time (0 when ``exact``)."""

    coefficients: np.ndarray
    duration: float
    position_error: float
    yaw_error: float
    exact: bool

    @property
    def count(self) -> int:
        return self.coefficients.shape[1]


def agent_curves(solution: Solution, agents: int, which: slice = slice(None)) -> np.ndarray:
    """Position and yaw of the agents ``which`` of ``agents`` as curves in ``u = t / T``:
    ``(n_which, n+1, 4)`` control points."""
    r = solution.agent_curves(agents, which)
    yaw = solution.agent_curves(agents, which, name="theta")[..., 2:]
    return np.concatenate([r, yaw], axis=-1)


def _fit(curves: np.ndarray, count: int) -> tuple[np.ndarray, float, float]:
    """Degree-7 Bernstein pieces ``(N, count, 8, 4)`` of ``curves`` ``(N, n+1, 4)`` on
    ``count`` equal spans, and the proved position and yaw deviations."""
    n = curves.shape[1] - 1
    split = np.einsum("pq,aqc->apc", bz.subdivision_matrix(n, count), curves)
    split = split.reshape(len(curves), count, n + 1, AXES)
    if n <= DEGREE:
        return np.einsum("pq,akqc->akpc", bz.elevation_matrix(n, DEGREE - n), split), 0.0, 0.0
    reduced = np.einsum("pq,akqc->akpc", bz.reduction_matrix(n, DEGREE, CONTINUITY), split)
    difference = np.einsum("pq,akqc->akpc", bz.elevation_matrix(DEGREE, n - DEGREE),
                           reduced) - split
    position = float(np.linalg.norm(difference[..., :3], axis=-1).max(initial=0.0))
    yaw = float(np.abs(difference[..., 3]).max(initial=0.0))
    return reduced, position, yaw


def fit_pieces(solution: Solution, agents: int, tol: float = 1e-4, yaw_tol: float = 1e-3,
               max_pieces: int = MAX_PIECES, pieces: int | None = None) -> Pieces:
    """The pieces of every agent (see the module docstring): ``pieces`` equal ones if given,
    else the fewest within ``tol`` and ``yaw_tol``.  Raises :class:`TooManyPieces`."""
    n = solution.degree[-1]
    counts = [pieces] if pieces is not None else range(1, max_pieces + 1)
    if n <= DEGREE and pieces is None:
        counts = [1]
    worst = (np.inf, np.inf)
    for count in counts:
        fits = [_fit(agent_curves(solution, agents, slice(start, start + BATCH)), count)
                for start in range(0, agents, BATCH)]
        worst = (max(fit[1] for fit in fits), max(fit[2] for fit in fits))
        if worst[0] <= tol and worst[1] <= yaw_tol:
            duration = solution.horizon / count
            power = bz.monomial_matrix(DEGREE) / duration ** np.arange(DEGREE + 1)[:, None]
            coefficients = np.concatenate([np.einsum("jp,akpc->akcj", power, fit[0])
                                           for fit in fits])
            return Pieces(coefficients, duration, *worst, exact=n <= DEGREE)
    raise TooManyPieces(
        f"degree {n} in t: {counts[-1]} piece{'s' if counts[-1] != 1 else ''} of degree "
        f"{DEGREE} deviate from the plan by up to {worst[0]:.3g} m and {worst[1]:.3g} rad of "
        f"yaw (tolerances {tol:g} m, {yaw_tol:g} rad): raise --tol / --yaw-tol or "
        f"--max-pieces (the firmware holds {MAX_PIECES})")


def table(pieces: Pieces, agent: int) -> str:
    """The CSV text of one agent: :data:`HEADER`, then one row of 33 numbers per piece."""
    rows = [HEADER]
    for piece in pieces.coefficients[agent]:
        numbers = [pieces.duration, *piece.reshape(-1)]
        rows.append(",".join(f"{value:.17g}" for value in numbers))
    return "\n".join(rows) + "\n"


def initial_positions(solution: Solution, agents: int, names: list[str]) -> str:
    """``crazyflies.yaml``-style ``robots`` entries with each agent's ``initial_position``."""
    points = agent_curves(solution, agents)[:, 0, :3]  # a curve starts at its first point
    robots = {name: {"initial_position": [float(value) for value in point]}
              for name, point in zip(names, points, strict=True)}
    note = ("# The start of each agent's trajectory (rodplan export --format crazyswarm): copy\n"
            "# each initial_position into your crazyflies.yaml. The trajectories are in world\n"
            "# coordinates: start them with relative=False.\n")
    return note + yaml.safe_dump({"robots": robots}, sort_keys=False, default_flow_style=None)


__all__ = ["DEGREE", "HEADER", "MAX_PIECES", "ROW_NUMBERS", "Pieces", "TooManyPieces",
           "agent_curves", "fit_pieces", "initial_positions", "table"]
