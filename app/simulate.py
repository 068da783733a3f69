"""A closed loop: fly a plan, move the obstacles, replan every ``dt``, record it all.

:func:`simulate` flies the scenario's first plan (:class:`rodplan.planner.Planner`)
and, every ``replan_every`` seconds of mission time, replans from the rod's
state then (the plan's own state: the formation flies its plan exactly) with
the obstacles where they truly are.  The truth may differ from the scenario:
``disturb`` adds to each moving obstacle's velocity a random vector (normal,
``disturb`` m/s per axis, from ``seed``), which the planner learns at each
replan as a measurement of position and velocity.  A replan that fails keeps
the current plan.  The executed motion is the current plan's between replans.

:func:`record_simulation` writes one rerun recording: on the mission timeline
the executed rod and agents (``world/rod``, ``world/agents``), each obstacle
where it truly is, each plan when it is made (``world/plans/<k>``: its agents'
future paths), the replan times and iterations (``replan/seconds``,
``replan/iterations``) and the executed clearance of each obstacle
(``bounds/clearance/<obstacle>``); static: the target formations, each obstacle's
shape, and the replans as a table (``replan/table``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rodplan.compiler import bernstein as bz
from rodplan.dsl import Scenario, geometry
from rodplan.dsl.geometry import SHAPE_PLACES
from rodplan.planner import Planner, Replan
from rodplan.solvers.solution import Solution

MAX_REPLANS = 1000
"""The most replans one simulation makes (``horizon / replan_every`` is checked first)."""


@dataclass(frozen=True)
class Piece:
    """The executed motion from mission time ``start`` to ``stop``: ``plan`` from its own
    time ``offset`` on."""

    start: float
    stop: float
    plan: Solution
    offset: float


@dataclass(frozen=True)
class Simulation:
    """A closed loop's outcome: the replans in order, the executed pieces, the true
    obstacles (scenario data, at mission time 0) and the closest executed approach to
    each (m, against its margin)."""

    scenario: Scenario
    replans: tuple[Replan, ...]
    pieces: tuple[Piece, ...]
    obstacles: tuple[dict[str, Any], ...]
    clearance: tuple[float, ...]
    end: float

    @property
    def clear(self) -> bool:
        """Whether the executed motion kept every obstacle's margin (on a dense check)."""
        return all(value >= self.scenario.obstacle_margin(obstacle) - 1e-9
                   for value, obstacle in zip(self.clearance, self.scenario.obstacles,
                                              strict=True))

    def positions(self, times: np.ndarray, agents: int) -> np.ndarray:
        """The executed agents' positions at mission ``times``: ``(T, N, 3)``."""
        s = np.linspace(0.0, 1.0, agents)
        out = np.zeros((len(times), agents, 3))
        for k, t in enumerate(times):
            piece = self.piece_at(float(t))
            local = min(piece.offset + t - piece.start, piece.plan.horizon)
            out[k] = bz.evaluate_surface(piece.plan.fields["r"], s,
                                         np.array([local / piece.plan.horizon]))[:, 0]
        return out

    def piece_at(self, t: float) -> Piece:
        for piece in self.pieces:
            if t <= piece.stop:
                return piece
        return self.pieces[-1]


def true_obstacles(scenario: Scenario, disturb: float, seed: int) -> list[dict[str, Any]]:
    """The obstacles as they truly move: the scenario's, each moving one's velocity plus a
    normal random vector of ``disturb`` m/s per axis."""
    rng = np.random.default_rng(seed)
    out = []
    for item in scenario.model_dump(mode="json")["obstacles"]:
        for shape in SHAPE_PLACES:
            body = item.get(shape)
            moving = isinstance(body, dict) and (body.get("velocity") is not None
                                                 or body.get("acceleration") is not None)
            if moving and disturb > 0:
                body["velocity"] = (np.asarray(body.get("velocity") or (0.0, 0.0, 0.0)) +
                                    rng.normal(0.0, disturb, 3)).tolist()
        out.append(item)
    return out


def simulate(scenario: Scenario, replan_every: float, *, disturb: float = 0.0,
             seed: int = 0, planner: Planner | None = None) -> Simulation:
    """Fly ``scenario`` in a closed loop, replanning every ``replan_every`` seconds.

    Raises
    ------
    ValueError
        For ``replan_every`` not positive, more than :data:`MAX_REPLANS` replans, or a
        first plan that does not solve (there is nothing to fly).
    """
    if not (math.isfinite(replan_every) and replan_every > 0):
        raise ValueError(f"replan_every must be a positive number of seconds, "
                         f"got {replan_every}")
    planner = planner or Planner(scenario)
    if planner.current is None:
        raise ValueError("the first plan did not solve: "
                         f"{planner.first.solution.status}, nothing to fly")
    if planner.current.horizon / replan_every > MAX_REPLANS:
        raise ValueError(f"{planner.current.horizon / replan_every:.0f} replans over the first "
                         f"plan's {planner.current.horizon:.3g} s, more than {MAX_REPLANS}")
    truth = true_obstacles(scenario, disturb, seed)
    pieces: list[Piece] = []
    replans: list[Replan] = []
    now = planner.started  # a planner that has replanned already flies on from its plan
    while True:
        current, started = planner.current, planner.started
        end = started + current.horizon
        at = now + replan_every
        if at >= end - 1e-9 or len(replans) >= MAX_REPLANS:
            pieces.append(Piece(now, end, current, now - started))
            break
        replan = planner.replan(at, obstacles=truth)
        replans.append(replan)
        pieces.append(Piece(now, at, current, now - started))
        now = at
    simulation = Simulation(scenario, tuple(replans), tuple(pieces), tuple(truth), (), end)
    return _with_clearance(simulation)


def _with_clearance(simulation: Simulation, samples: int = 801) -> Simulation:
    """The closest executed approach to each true obstacle on a dense grid of (s, t)."""
    times = np.linspace(0.0, simulation.end, samples)
    points = simulation.positions(times, 101)  # (T, S, 3)
    out = []
    for item, obstacle in zip(simulation.obstacles, simulation.scenario.obstacles,
                              strict=True):
        shape = type(obstacle.shape).model_validate(item[obstacle.shape_key])
        seen = geometry.relative_points(shape, points, times[:, None])
        out.append(float(geometry.obstacle_distance(shape, seen.reshape(-1, 3)).min()))
    return Simulation(simulation.scenario, simulation.replans, simulation.pieces,
                      simulation.obstacles, tuple(out), simulation.end)


def replan_table(simulation: Simulation) -> list[str]:
    """The replans as lines: time, status, wall seconds, iterations, solves (2 or 3 when
    the fast warm attempt was polished or gave way to a cold solve, ``rodplan.planner``),
    setup."""
    lines = [f"{'#':>3} {'at (s)':>8} {'status':<14} {'seconds':>8} {'iterations':>10} "
             f"{'solves':>6} {'setup (s)':>9}"]
    for k, replan in enumerate(simulation.replans):
        lines.append(f"{k + 1:>3} {replan.at:>8.3f} {replan.status:<14} {replan.seconds:>8.3f} "
                     f"{replan.iterations:>10} {replan.attempts:>6} "
                     f"{replan.setup_seconds:>9.3f}")
    seconds = [replan.seconds for replan in simulation.replans]
    if seconds:
        lines.append(f"median {np.median(seconds):.3f} s, 95th percentile "
                     f"{np.percentile(seconds, 95):.3f} s, "
                     f"{sum(r.accepted for r in simulation.replans)} of {len(seconds)} "
                     f"accepted, {len(seconds) / simulation.end:.2f} replans per second")
    return lines


def record_simulation(simulation: Simulation, path: str | Path, *, agents: int | None = None,
                      rate: float = 20.0) -> Path:
    """Write the recording of a simulation (see the module docstring) atomically."""
    import rerun as rr

    from rodplan.recording import TIMELINE, hues, obstacle_names, write_recording

    scenario = simulation.scenario
    count = scenario.formation.agents if agents is None else int(agents)
    times = np.append(np.arange(0.0, simulation.end, 1.0 / rate), simulation.end)

    def log(rec: rr.RecordingStream) -> None:
        rec.send_recording_name(f"{scenario.name} (simulated)")
        index = [rr.TimeColumn(TIMELINE, duration=times)]
        positions = simulation.positions(times, count)
        rod = simulation.positions(times, 41)
        rec.log("world/agents", rr.Points3D.from_fields(colors=hues(np.linspace(0, 1, count))),
                static=True)
        rec.send_columns("world/agents", indexes=index,
                         columns=rr.Points3D.columns(positions=positions.reshape(-1, 3))
                         .partition(np.full(len(times), count)))
        rec.send_columns("world/rod", indexes=index,
                         columns=rr.LineStrips3D.columns(strips=list(rod)))
        length = scenario.length
        s = np.linspace(0.0, length, 101)
        for key in ("initial", "final"):
            curve = geometry.formation_points(getattr(scenario.formations, key), s, length)
            rec.log(f"world/formation/{key}", rr.LineStrips3D([curve]), static=True)
        for name, item, obstacle in zip(obstacle_names(scenario), simulation.obstacles,
                                        scenario.obstacles, strict=True):
            shape = type(obstacle.shape).model_validate(item[obstacle.shape_key])
            _log_true_obstacle(rec, f"world/obstacles/{name}", shape, times)
            seen = geometry.relative_points(shape, rod, times[:, None])
            clearance = geometry.obstacle_distance(shape, seen.reshape(-1, 3)).reshape(
                len(times), -1).min(axis=1)
            rec.send_columns(f"bounds/clearance/{name}", indexes=index,
                             columns=rr.Scalars.columns(scalars=clearance))
        for k, replan in enumerate(simulation.replans):
            rec.set_time(TIMELINE, duration=replan.at)
            rec.log("replan/seconds", rr.Scalars(replan.seconds))
            rec.log("replan/iterations", rr.Scalars(float(replan.iterations)))
            if replan.accepted:
                plan = replan.solution
                paths = bz.evaluate_surface(plan.fields["r"], np.linspace(0, 1, count),
                                            np.linspace(0.0, 1.0, 50))
                rec.log(f"world/plans/{k}", rr.LineStrips3D(list(paths)))
        rec.log("replan/table", rr.TextDocument("\n".join(replan_table(simulation)),
                                                media_type="text/plain"), static=True)

    return write_recording(path, f"simulate-{scenario.name}", log)


def _log_true_obstacle(rec: Any, entity: str, shape: Any, times: np.ndarray) -> None:
    from rodplan.recording import log_translation, obstacle_archetype

    rec.log(entity, obstacle_archetype(shape, np.zeros(3), 1.0), static=True)
    log_translation(rec, entity, shape, times)
