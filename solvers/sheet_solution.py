"""A sheet's solution: the volumes r(s1, s2, t) and theta(s1, s2, t) by name, its status,
and sampling.

The agents' attitude is R(theta), theta the Z-Y-X Euler angles (a Bernstein volume like
r); its body rate is ``J(theta) theta_t`` (``compiler.rotations``), from the exact
t-derivative of the volume.  :class:`SheetSolution` also offers what the agents' exports
read of a rod's ``Solution`` (``agents``, ``agent_positions``, ``agent_curves``,
``horizon``, ``degree``), so every export format writes a sheet's agents too: agent
``k = i N2 + j`` sits at ``(s1, s2) = (i L1 / (N1 - 1), j L2 / (N2 - 1))`` (or agent k at
the k-th of ``formation.sheet.places``), and the ``s`` of those formats holds its s1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rodplan.compiler import volume as vol
from rodplan.compiler.bernstein import basis
from rodplan.compiler.rotations import quaternion_and_body_rate, rotation_entries


@dataclass(frozen=True)
class SheetSolution:
    """The control points ``r`` and ``theta`` (roll, pitch, yaw), each
    ``(m1+1, m2+1, n+1, 3)`` over ``s1 / L1``, ``s2 / L2`` and ``t / T``, with the sheet's
    size, agent grid and the solve's status."""

    r: np.ndarray
    theta: np.ndarray
    horizon: float
    size: tuple[float, float]
    grid: tuple[int, int] | None = None
    """The agents' grid [N1, N2] (``formation.sheet.agents``), unless ``given``."""
    given: np.ndarray | None = None
    """The agents' (s1, s2) one by one (``formation.sheet.places``), ``(N, 2)``."""
    status: str = "solved"
    objective: float = float("nan")
    iterations: int = 0

    @property
    def degree(self) -> tuple[int, int, int]:
        """(m1, m2, n); exports read the time degree as ``degree[-1]``."""
        return vol.degrees_of(self.r)

    @property
    def agent_count(self) -> int:
        """N1 N2, or the number of places."""
        return len(self.places())

    def places(self) -> np.ndarray:
        """Every agent's (s1, s2) in metres, ``(N, 2)``: the grid's (agent k = i N2 + j) or
        the given places."""
        from rodplan.dsl.sheet import sheet_places

        return sheet_places(self.size, self.grid, self.given)

    def sample(self, s1: Any, s2: Any, t: Any, derivative: tuple[int, int, int] = (0, 0, 0),
               name: str = "r"):
        """r (``name="theta"``: the Euler angles), or a partial derivative (orders along s1,
        s2, t), on the grid s1 x s2 x t (m, s): ``(len s1, len s2, len t, 3)``."""
        coefficients, factor = self.derivative(derivative, name)
        return factor * vol.evaluate_volume(
            coefficients, np.atleast_1d(s1) / self.size[0], np.atleast_1d(s2) / self.size[1],
            np.clip(np.atleast_1d(t) / self.horizon, 0.0, 1.0))

    def derivative(self, orders: tuple[int, int, int],
                   name: str = "r") -> tuple[np.ndarray, float]:
        """The control points of a partial derivative of r (or theta) over the unit cube
        (orders along s1, s2, t) and the factor that makes it one in metres and seconds."""
        coefficients, factor = self._field(name), 1.0
        scales = (self.size[0], self.size[1], self.horizon)
        for axis, order in enumerate(orders):
            for _ in range(order):
                coefficients = vol.derivative_volume(coefficients, axis)
                factor /= scales[axis]
        return coefficients, factor

    def _field(self, name: str) -> np.ndarray:
        if name not in ("r", "theta"):
            raise ValueError(f"a sheet has no field {name!r} (it has 'r' and 'theta')")
        return self.r if name == "r" else self.theta

    def _check(self, agents: int) -> None:
        if agents != self.agent_count:
            raise ValueError(f"a sheet has {self.agents_described()}, not {agents}")

    def agents_described(self) -> str:
        """``"10 x 10 = 100 agents"`` for a grid, ``"7 agents (places)"`` otherwise."""
        if self.given is None:
            return f"{self.grid[0]} x {self.grid[1]} = {self.agent_count} agents"
        return f"{self.agent_count} agents (places)"

    def agent_positions(self, agents: int) -> np.ndarray:
        """The s1 of each agent (what a rod's exports call ``s``)."""
        self._check(agents)
        return self.places()[:, 0]

    def _weights(self, which: slice | None) -> np.ndarray:
        return self._weights_at(self.places()[slice(None) if which is None else which])

    def agent_curves(self, agents: int, which: slice | None = None,
                     name: str = "r") -> np.ndarray:
        """Each agent's exact trajectory of ``r`` or ``theta`` (its Euler angles, whose yaw a
        Crazyswarm export flies): Bernstein control points in t / T, ``(N, n+1, 3)``."""
        self._check(agents)
        return np.einsum("aij,ijkc->akc", self._weights(which), self._field(name))

    def frames(self, places: np.ndarray, times: Any) -> dict[str, np.ndarray]:
        """Position, velocity, attitude ``R(theta)`` (columns d1, d2, d3), Euler angles,
        body rate ``J(theta) theta_t`` and world angular velocity ``R`` times it, of the
        points ``places`` ``(K, 2)`` at ``times``: arrays ``(K, len t, ...)``."""
        times = np.atleast_1d(np.asarray(times, dtype=float))
        tau = np.clip(times / self.horizon, 0.0, 1.0)

        def field(name: str, orders: tuple[int, int, int]) -> np.ndarray:
            coefficients, factor = self.derivative(orders, name)
            m1, m2, _ = vol.degrees_of(coefficients)
            w = self._weights_at(places, (m1, m2))
            curves = np.einsum("aij,ijkc->akc", w, coefficients)
            return factor * np.einsum("tk,akc->atc", basis(curves.shape[1] - 1, tau), curves)

        euler, rates = field("theta", (0, 0, 0)), field("theta", (0, 0, 1))
        quaternion, body = quaternion_and_body_rate(*(euler[..., k] for k in range(3)),
                                                    *(rates[..., k] for k in range(3)))
        entries = rotation_entries(*(euler[..., k] for k in range(3)))
        frame = np.stack([np.stack(row, axis=-1) for row in entries], axis=-2)
        body = np.stack(body, axis=-1)
        return {"position": field("r", (0, 0, 0)), "velocity": field("r", (0, 0, 1)),
                "euler": euler, "frame": frame, "quaternion": np.stack(quaternion, axis=-1),
                "body_rate": body, "omega": np.einsum("atij,atj->ati", frame, body)}

    def _weights_at(self, places: np.ndarray,
                    degrees: tuple[int, int] | None = None) -> np.ndarray:
        """``B_i(s1) B_j(s2)`` of each place ``(K, 2)``: ``(K, m1+1, m2+1)``."""
        m1, m2 = degrees if degrees is not None else self.degree[:2]
        b1 = basis(m1, places[:, 0] / self.size[0])
        b2 = basis(m2, places[:, 1] / self.size[1])
        return b1[:, :, None] * b2[:, None, :]

    def agents(self, agents: int, times: Any, which: slice | None = None,
               out: dict[str, np.ndarray] | None = None) -> dict[str, np.ndarray]:
        """What a rod's ``Solution.agents`` returns, for the agents of ``which``: ``s`` (their
        s1), ``position``, ``quaternion`` ([x, y, z, w] of R(theta)), ``velocity`` and
        ``body_rate`` (J(theta) theta_t, in the body's own axes)."""
        self._check(agents)
        places = self.places()[slice(None) if which is None else which]
        sampled = self.frames(places, times)
        result = {"s": places[:, 0]} | {key: sampled[key] for key in
                                        ("position", "quaternion", "velocity", "body_rate")}
        if out is not None:
            for key, value in result.items():
                if key in out:
                    out[key][...] = value
                    result[key] = out[key]
        return result


SHEET_FORMAT = "rodplan.sheet/2"
"""The ``format`` of a sheet's ``solution.json``."""


def sheet_solution_from(document: dict[str, Any], path: str):
    """A sheet document (untrusted) as ``(SheetSolution, SheetScenario)``, every part checked:
    the scenario validates as a sheet's, ``r`` is a finite volume of at most
    :data:`~dsl.sheet.MAX_SHEET_DEGREE` per axis within the coordinate limit, the horizon is
    finite and positive; ``r`` has the degrees of the scenario's ``discretization`` (whose
    limits are then the file's).  Raises :class:`~solvers.solution_file.SolutionFileError`."""
    from pydantic import ValidationError

    from rodplan.dsl.limits import MAX_COORDINATE, MAX_HORIZON
    from rodplan.dsl.sheet import SheetScenario
    from rodplan.solvers.solution_file import SolutionFileError

    def fail(key: str, message: str) -> SolutionFileError:
        return SolutionFileError(f"{path}: {key}: {message}")

    if document.get("format") != SHEET_FORMAT:
        raise fail("format", f"expected {SHEET_FORMAT!r}")
    stored = document.get("scenario")
    if not isinstance(stored, dict):
        raise fail("scenario", "missing or not an object")
    try:
        scenario = SheetScenario.model_validate(stored)
    except (ValidationError, TypeError, RecursionError) as error:
        first = error.errors()[0] if isinstance(error, ValidationError) else {}
        where = ".".join(str(part) for part in first.get("loc", ()))
        raise fail("scenario" + (f".{where}" if where else ""),
                   str(first.get("msg", type(error).__name__))[:160]) from None
    shape = (*(d + 1 for d in scenario.discretization.degree), 3)
    r = _volume_points(document.get("r"), shape, fail, "r")
    if not np.all(np.isfinite(r)) or np.abs(r).max() > MAX_COORDINATE:
        raise fail("r", f"expected finite coordinates of at most {MAX_COORDINATE:g} m")
    theta = _volume_points(document.get("theta"), shape, fail, "theta")
    if not np.all(np.isfinite(theta)) or np.abs(theta).max() > MAX_COORDINATE:
        raise fail("theta", f"expected finite angles of at most {MAX_COORDINATE:g} rad")
    horizon = document.get("horizon")
    if isinstance(horizon, bool) or not isinstance(horizon, int | float) \
            or not 0 < horizon <= MAX_HORIZON:
        raise fail("horizon", f"expected seconds in (0, {MAX_HORIZON:g}]")
    time = scenario.time
    low, high = time.bounds if time.is_free else (float(time.horizon),) * 2
    if not low * (1 - 1e-9) <= horizon <= high * (1 + 1e-9):
        raise fail("horizon", f"{horizon:g} s, expected the scenario's time: "
                              f"{'within' if time.is_free else 'equal to'} "
                              f"{[low, high] if time.is_free else low} s")
    status = document.get("status")
    if status not in ("solved", "failed", "infeasible", "not_converged"):
        raise fail("status", "not a status of a plan")
    solution = SheetSolution(r=r, theta=theta, horizon=float(horizon), size=scenario.size,
                             **agents_of(scenario), status=str(status))
    return solution, scenario


def agents_of(scenario) -> dict[str, Any]:
    """``grid`` or ``given`` of a :class:`SheetSolution` for a sheet scenario's agents."""
    sheet = scenario.formation.sheet
    if sheet.is_grid:
        return {"grid": tuple(sheet.agents)}
    return {"given": np.asarray(sheet.places, dtype=float)}


def _volume_points(value: Any, shape: tuple[int, ...], fail, name: str) -> np.ndarray:
    """Nested lists of exactly ``shape`` holding JSON numbers (not booleans), as floats."""
    from rodplan.solvers.solution_file import _is_number

    expected = f"expected control points of shape {shape} (the scenario's degrees)"

    def walk(node: Any, depth: int, where: str) -> None:
        if depth == len(shape):
            if not _is_number(node):
                raise fail(f"{name}{where}", f"{type(node).__name__}, expected a number")
            return
        if not isinstance(node, list) or len(node) != shape[depth]:
            found = f"{len(node)} items" if isinstance(node, list) else type(node).__name__
            raise fail(f"{name}{where}", f"{found}, {expected}")
        for index, item in enumerate(node):
            walk(item, depth + 1, f"{where}[{index}]")

    walk(value, 0, "")
    return np.array(value, dtype=float)
