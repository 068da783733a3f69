"""Sheets (issue 18) end to end: plan, certify, sample, record and write one output set.

``plan_sheet`` composes the pure steps: ``compiler.sheet.compile_sheet`` ->
``solvers.backends.solve`` -> the volumes r and theta and horizon T ->
``solvers.sheet_certificate.certify_sheet``.  ``write_sheet_set`` stages the agents'
table, ``recording.rrd`` and ``solution.json`` (``rodplan.sheet/2``, with the
scenario, so that the plan can be re-certified wherever the file goes) and
commits them as one unit (``rodplan.outputs``), as ``rodplan solve`` does for rods.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from rodplan.compiler.sheet import SheetNLP, compile_sheet
from rodplan.dsl import geometry
from rodplan.dsl.sheet import SheetScenario
from rodplan.solvers.backends import RawResult, SolveOptions, SolverCache, WarmStart, backend
from rodplan.solvers.sheet_certificate import SheetCertificate, certify_sheet
from rodplan.solvers.sheet_solution import SHEET_FORMAT, SheetSolution, agents_of

RECORDED_TIMES = 41
"""Frames of the sheet's mesh in a recording."""

MESH_SIDE = 21
"""Vertices along each side of the recorded mesh."""

ARROW = 0.05
"""The length of each agent's d3 arrow in a recording, as a fraction of the scene's size."""


@dataclass(frozen=True)
class SheetPlan:
    """One solved (or not) sheet: the volumes' control points, T, and what proves it."""

    scenario: SheetScenario
    nlp: SheetNLP
    raw: RawResult
    r: np.ndarray
    theta: np.ndarray
    horizon: float
    certificate: SheetCertificate | None
    build_seconds: float
    certify_seconds: float
    rounds: tuple[dict[str, Any], ...] = ()
    """Each solve: the obstacles' ``growth``, ``status``, ``iterations``, ``setup_seconds``
    and ``solve_seconds``."""

    @property
    def status(self) -> str:
        """``solved`` only when the solver converged at the obstacles' full size and the
        certificate holds."""
        if self.raw.status != "solved":
            return self.raw.status
        if self.rounds and self.rounds[-1]["growth"] != 1.0:
            return "not_converged"
        return "solved" if self.certificate is not None and self.certificate.certified \
            else "failed"

    @property
    def setup_seconds(self) -> float:
        """CasADi's derivative setup over every round (one solver serves them all)."""
        return sum(r["setup_seconds"] for r in self.rounds) if self.rounds \
            else self.raw.setup_seconds

    @property
    def solve_seconds(self) -> float:
        """IPOPT's time over every round."""
        return sum(r["solve_seconds"] for r in self.rounds) if self.rounds \
            else self.raw.solve_seconds

    @property
    def solution(self) -> SheetSolution:
        """The plan as a :class:`~solvers.sheet_solution.SheetSolution` (sampling, exports)."""
        return SheetSolution(r=self.r, theta=self.theta, horizon=self.horizon,
                             size=self.scenario.size, **agents_of(self.scenario),
                             status=self.status, objective=self.raw.objective,
                             iterations=self.raw.iterations)

    def positions(self, s1: np.ndarray, s2: np.ndarray, t: np.ndarray) -> np.ndarray:
        """r on the grid s1 x s2 x t (metres and seconds): ``(len s1, len s2, len t, 3)``."""
        return self.solution.sample(s1, s2, t)

    def agents(self, t: np.ndarray) -> np.ndarray:
        """Every agent's position at times ``t``: ``(N, len t, 3)``, agent k as exported."""
        return self.solution.frames(self.scenario.formation.agent_places(), t)["position"]


GROWTH = (0.05, 0.3, 0.55, 0.8, 1.0)
"""The obstacles' sizes (fractions, about their centres) of the continuation: the start
blends the edges straight through the obstacles, so each solve starts from the last, the
obstacles growing until they are whole."""


def crosses(nlp: SheetNLP, x: np.ndarray) -> bool:
    """Whether ``x`` violates an obstacle's rows (by more than 1e-6) at full size."""
    g = nlp.g_at(x)
    violation = np.maximum(nlp.lbg - g, g - nlp.ubg)
    return any(block.key.startswith("obstacles") and
               violation[block.start:block.stop].max(initial=0.0) > 1e-6
               for block in nlp.blocks)


def plan_sheet(scenario: SheetScenario, options: SolveOptions | None = None) -> SheetPlan:
    """Compile, solve and certify a sheet scenario (a failure is a status, not an error).

    When the start crosses an obstacle, the obstacles grow from small to whole
    (:data:`GROWTH`), each solve warm-started from the one before's primal-dual point with
    the same solver (their sizes are parameters of the NLP); the rounds are in
    :attr:`SheetPlan.rounds`.
    ``solver.max_time`` bounds all of them together.
    """
    options = options or SolveOptions(max_iter=scenario.solver.max_iter,
                                      max_time=scenario.solver.max_time,
                                      tol=scenario.solver.tol,
                                      options=dict(scenario.solver.options))
    start = time.perf_counter()
    nlp = compile_sheet(scenario)
    build = time.perf_counter() - start
    levels = GROWTH if crosses(nlp, nlp.x0) else (1.0,)
    cache = SolverCache()
    rounds: list[dict[str, Any]] = []
    # every round, the first included (from zero multipliers), with IPOPT's warm-start
    # options: one solver (one derivative setup) serves them all; measured on
    # sheet_dome.yaml, 25 iterations and 1.2 s in all, against 40 and 2.2 s with a cold
    # first round and a second solver for the warm ones
    x, raw = nlp.x0, None
    warm = WarmStart(lam_x=np.zeros(nlp.variables), lam_g=np.zeros(nlp.constraints))
    began = time.perf_counter()
    for level in levels:
        left = None if options.max_time is None else \
            options.max_time - (time.perf_counter() - began)
        if rounds and left is not None and left <= 0:
            break
        staged = replace(nlp, p0=np.full(nlp.p0.shape, level), x0=x)
        raw = backend(scenario.solver.name).solve(
            staged, replace(options, max_time=left, warm=warm), cache)
        rounds.append({"growth": level, "status": raw.status, "iterations": raw.iterations,
                       "setup_seconds": raw.setup_seconds, "solve_seconds": raw.solve_seconds})
        if raw.status != "solved" and level < 1.0:
            break
        x, warm = raw.x, WarmStart.of(raw)
    r, theta, horizon = nlp.r_values(raw.x), nlp.theta_values(raw.x), nlp.horizon_of(raw.x)
    start = time.perf_counter()
    whole = rounds[-1]["growth"] == 1.0
    finite = np.all(np.isfinite(r)) and np.all(np.isfinite(theta))
    certificate = certify_sheet(scenario, r, theta, horizon) if finite and whole else None
    return SheetPlan(scenario, nlp, raw, r, theta, horizon, certificate, build,
                     time.perf_counter() - start, tuple(rounds))


def document(plan: SheetPlan) -> dict[str, Any]:
    """The ``solution.json`` of a sheet (every number finite, no pickle)."""
    raw = plan.raw
    return {
        "format": SHEET_FORMAT,
        "name": plan.scenario.name,
        "scenario": plan.scenario.model_dump(mode="json"),
        "status": plan.status,
        "solver": {"backend": raw.backend, "return_status": raw.return_status,
                   "iterations": raw.iterations, "objective": raw.objective,
                   "build_seconds": plan.build_seconds, "setup_seconds": plan.setup_seconds,
                   "solve_seconds": plan.solve_seconds,
                   "certify_seconds": plan.certify_seconds, "rounds": list(plan.rounds)},
        "problem": {"variables": plan.nlp.variables, "constraints": plan.nlp.constraints,
                    "rows_by_key": plan.nlp.rows_by_key()},
        "size": list(plan.scenario.size),
        "agents": list(plan.scenario.formation.sheet.agents)
        if plan.scenario.formation.sheet.is_grid else None,
        "places": None if plan.scenario.formation.sheet.is_grid
        else [list(place) for place in plan.scenario.formation.sheet.places],
        "degree": list(plan.nlp.degree),
        "horizon": plan.horizon,
        "r": plan.r.tolist(),
        "theta": plan.theta.tolist(),
        "diagnosis": [] if plan.raw.status == "solved" or not np.all(np.isfinite(plan.raw.x))
        else plan.nlp.most_violated(plan.raw.x),
        "certificate": None if plan.certificate is None else {
            "certified": plan.certificate.certified, "findings": plan.certificate.table()},
    }


def summary_lines(plan: SheetPlan) -> list[str]:
    """What ``rodplan solve`` prints of a sheet."""
    raw = plan.raw
    lines = [
        f"status: {plan.status} ({raw.backend}: {raw.return_status})",
        f"sheet: {plan.scenario.formation.sheet.describe_agents()}, volume of degrees "
        f"{tuple(plan.nlp.degree)}, {plan.nlp.variables} variables, "
        f"{plan.nlp.constraints} rows",
        f"horizon: {plan.horizon:.6g} s",
        f"cost: {raw.objective:.6g}",
        f"iterations: {raw.iterations}" + (
            "" if len(plan.rounds) < 2 else " (the obstacles grown in rounds: " + ", ".join(
                f"{r['growth']:g} {r['status']} {r['iterations']}" for r in plan.rounds) + ")"),
        f"build: {plan.build_seconds:.3f} s, solver setup (derivatives): "
        f"{plan.setup_seconds:.3f} s, solve: {plan.solve_seconds:.3f} s, certificate: "
        f"{plan.certify_seconds:.3f} s",
    ]
    if plan.raw.status != "solved" and np.all(np.isfinite(plan.raw.x)):
        worst = plan.nlp.most_violated(plan.raw.x)
        if worst:
            lines.append("most violated constraints:")
        for item in worst:
            where = ", ".join(f"{axis}={value:.4g}" for axis, value in
                              zip(("s1", "s2", "t"), item["where"], strict=True))
            lines.append(f"  {item['position'] or '-'}: {item['key']}: {item['label']} "
                         f"violated by {item['violation']:.3g} at {where}")
    if plan.certificate is not None:
        verdict = "certified" if plan.certificate.certified else "FAILS"
        whose = "" if raw.status == "solved" else " of the solver's last iterate, not a plan"
        lines.append(f"certificate{whose} ({verdict}; proven on the continuum of (s1, s2, "
                     "t)):")
        for finding in plan.certificate.findings:
            relation = "<=" if finding.kind == "max" else ">="
            where = ", ".join(f"{axis}={value:.3g}" for axis, value in
                              zip(("s1", "s2", "t"), finding.where, strict=True))
            lines.append(f"  {finding.key:<20} {finding.label:<32} {finding.value:.6g} "
                         f"{relation} {finding.limit:.6g}  ratio {finding.ratio:.3f} at "
                         f"{where}{'' if finding.holds else '  FAILS'}")
    return lines


def bound_ratios(solution: SheetSolution, scenario: SheetScenario, s1: np.ndarray,
                 s2: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
    """Every bound's ratio on the grid s1 x s2 x t, each ``(len s1, len s2, len t)`` and at
    most 1 where the bound holds (as the rods' recorded series): ``speed``, ``stretch``
    (the larger of |r_si| / hi and lo / |r_si|), ``bending`` (the material lines' true
    curvature over the bound), ``shear`` and ``angular_rate`` (|J(theta) theta_t| over
    the bound) when bounded, ``pitch`` (|pitch| over ``bounds.pitch``), and
    ``clearance/<i>`` (the margin over the distance to obstacle i)."""

    bounds = scenario.bounds
    lo, hi = bounds.stretch
    out = {"speed": np.linalg.norm(solution.sample(s1, s2, t, (0, 0, 1)), axis=-1)
           / bounds.speed}
    firsts, stretch, bending = [], [], []
    for axis in (0, 1):
        first = solution.sample(s1, s2, t, (1, 0, 0) if axis == 0 else (0, 1, 0))
        second = solution.sample(s1, s2, t, (2, 0, 0) if axis == 0 else (0, 2, 0))
        size = np.maximum(np.linalg.norm(first, axis=-1), 1e-12)
        firsts.append(first)
        stretch.append(np.maximum(size / hi, lo / size))
        bending.append(np.linalg.norm(np.cross(first, second), axis=-1) / size**3
                       / bounds.bending)
    out["stretch"] = np.maximum(*stretch)
    out["bending"] = np.maximum(*bending)
    if bounds.shear is not None:
        out["shear"] = np.abs(np.sum(firsts[0] * firsts[1], axis=-1)) / max(bounds.shear,
                                                                              1e-12)
    out["pitch"] = np.abs(solution.sample(s1, s2, t, name="theta")[..., 1]) / bounds.pitch
    if bounds.angular_rate is not None:
        places = np.stack(np.meshgrid(s1, s2, indexing="ij"), axis=-1).reshape(-1, 2)
        omega = np.linalg.norm(solution.frames(places, t)["body_rate"], axis=-1)
        out["angular_rate"] = omega.reshape(len(s1), len(s2), len(t)) / bounds.angular_rate
    points = solution.sample(s1, s2, t)
    times = np.broadcast_to(np.asarray(t, float), points.shape[:3])
    for index, obstacle in enumerate(scenario.obstacles):
        seen = geometry.relative_points(obstacle.shape, points.reshape(-1, 3),
                                        times.reshape(-1))
        distance = geometry.obstacle_distance(obstacle.shape, seen).reshape(points.shape[:3])
        margin = scenario.obstacle_margin(obstacle)
        out[f"clearance/{index}"] = np.where(distance > 0, margin / np.maximum(distance, 1e-12),
                                             np.inf) if margin > 0 else \
            np.where(distance >= 0, 0.0, np.inf)
    return out


def record_sheet(solution: SheetSolution, scenario: SheetScenario, path: Path) -> Path:
    """A rerun recording: the sheet as a mesh over time coloured by its largest bound ratio
    (above 1 red), every agent with its attitude's d3 as an arrow, the obstacles (moving
    ones on the timeline), and each
    bound's largest ratio over the sheet at every time (``bounds/<name>``,
    :func:`bound_ratios`: at most 1 holds)."""
    import rerun as rr

    from rodplan.recording import (
        TIMELINE,
        colour_map,
        grid_triangles,
        log_translation,
        obstacle_archetype,
        write_recording,
    )

    l1, l2 = scenario.size
    s1, s2 = np.linspace(0.0, l1, MESH_SIDE), np.linspace(0.0, l2, MESH_SIDE)
    times = np.linspace(0.0, solution.horizon, RECORDED_TIMES)
    triangles = grid_triangles(MESH_SIDE, MESH_SIDE)
    mesh = solution.sample(s1, s2, times)
    series = bound_ratios(solution, scenario, s1, s2, times)
    ratios = np.maximum.reduce([value for key, value in series.items()
                                if not key.startswith("clearance")])
    poses = solution.frames(scenario.formation.agent_places(), times)
    agents, facing = poses["position"], poses["frame"][..., 2]  # each agent's d3, (N, t, 3)
    centre = mesh[:, :, 0].reshape(-1, 3).mean(axis=0)
    extent = float(np.ptp(mesh.reshape(-1, 3), axis=0).max()) or 1.0

    def log(rec) -> None:
        for index, obstacle in enumerate(scenario.obstacles):
            rec.log(f"world/obstacles/{index}",
                    obstacle_archetype(obstacle.shape, centre, extent), static=True)
            log_translation(rec, f"world/obstacles/{index}", obstacle.shape, times)
        for k, t in enumerate(times):
            rec.set_time(TIMELINE, duration=float(t))
            rec.log("world/sheet", rr.Mesh3D(
                vertex_positions=mesh[:, :, k].reshape(-1, 3), triangle_indices=triangles,
                vertex_colors=colour_map(ratios[:, :, k].reshape(-1))))
            rec.log("world/agents", rr.Points3D(agents[:, k], radii=0.01))
            rec.log("world/agents/d3", rr.Arrows3D(origins=agents[:, k],
                                                   vectors=ARROW * extent * facing[:, k]))
            for name, values in series.items():
                worst = float(values[:, :, k].max())
                rec.log(f"bounds/{name}", rr.Scalars(worst if np.isfinite(worst) else 1e3))

    return write_recording(path, f"sheet-{scenario.name}", log)


def write_sheet_set(outputs, plan: SheetPlan, rate: float = 20.0,
                    record: bool = True) -> tuple[list[Path], list[str]]:
    """Stage and commit one sheet's output set into ``outputs`` (a locked
    :class:`rodplan.outputs.Outputs`): the agents' table when solved (the rods' columns,
    ``agents.parquet`` above ``PARQUET_ROWS`` rows, none beyond the sample limit), the
    recording unless not ``record``, ``solution.json`` last with the others' sizes and
    hashes.  Returns the paths written and notes (what was not written, and why)."""
    from rodplan.outputs import write_table
    from rodplan.solvers.solution_file import write_solution

    names, notes = [], []
    if plan.status == "solved":  # the rods' table: agent k = i N2 + j, its s is s1
        names, notes = write_table(outputs, plan.solution, plan.solution.agent_count, rate)
    if record:
        record_sheet(plan.solution, plan.scenario, outputs.path("recording.rrd"))
        names.append("recording.rrd")
    write_solution(outputs.path("solution.json"),
                   {**document(plan), "files": outputs.manifest(names)})
    return outputs.commit(), notes


def sheet_solve_into(scenario: SheetScenario, folder: Path, *, rate: float = 20.0,
                     record: bool = True) -> tuple[SheetPlan, list[Path], list[str]]:
    """What ``rodplan solve`` does for a sheet: check, open (and lock) the folder before
    any work, plan, and write the set as one unit.  Raises ``ScenarioError`` for a
    scenario ``rodplan.api.check`` refuses, ``rodplan.api.NotSaved`` when the files cannot be
    written and ``rodplan.api.Stopped`` after SIGINT or SIGTERM (the folder is then as it
    was, or holds this run's whole set)."""
    from rodplan.api import check, writing_run
    from rodplan.dsl import ScenarioError

    errors = [d for d in check(scenario) if d.is_error]
    if errors:
        raise ScenarioError(errors)
    with writing_run(folder) as (outputs, flag, _):
        planned = plan_sheet(scenario)
        if flag["interrupted"]:
            raise KeyboardInterrupt
        written, notes = write_sheet_set(outputs, planned, rate, record)
    return planned, written, notes
