"""``LocalPlanner.step``: one cycle of local action planning, and its ``Decision``.

    scan + pose + velocity + goal
      -> LocalMap (walls of this scan only, thickened by the robot)           stage "map"
      -> dynamic window of (v, w), arcs projected as one batch                stage "window"
      -> admissibility: free over the horizon and able to stop before walls   stage "admissibility"
      -> utility (Dijkstra, shared between evaluators of the same cycle)      stage "utility"
      -> the evaluator's scores; the best admissible command                  stage "score"

The simulator, the browser workbench, log replay and the robot bridge all call this, so what the
user sees is what the robot does. The planner never raises on range values: NaN, inf, negative or
huge ranges are "no return". With nothing safe to do it brakes and says why in ``reason``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planner import evaluators as _evaluators  # registers the evaluators
from planner.config import PlannerConfig
from planner.dynamics import (
    RobotModel,
    TrajectoryBatch,
    braking_command,
    dynamic_window,
    first_blocked_distance,
    rollout,
)
from planner.evaluators.base import (
    CycleContext,
    evaluator_info,
    evaluator_names,
    get_evaluator,
)
from planner.grid import LocalMap, Scan, validate_pose
from planner.interpolation import sample_cost, sample_cost_3d
from planner.monitor import CirclingMonitor, RateMonitor
from planner.utility import Utility, extract_path, one_solver_per_cycle

__all__ = ["Decision", "LocalPlanner", "PlannerConfig", "Status"]

del _evaluators


class Status:
    """The values of ``Decision.status``."""

    MOVING = "moving"
    GOAL_REACHED = "goal_reached"
    GOAL_UNREACHABLE = "goal_unreachable"
    BRAKING = "braking"


def stopping_room_m(v_mps, model: RobotModel):
    """Arc length (metres, shape of ``v_mps``) a command needs to be safe: it is held for one
    planning cycle (``model.control_period_s``: the next command cannot act sooner) and the
    robot then brakes at ``brake_mps2``: ``|v| T + v^2 / (2 b)``.

    Fox et al.'s admissible velocities, ``v <= sqrt(2 d b)``, brake at once; that holds when a
    cycle is short against the horizon. With the paper's 1 s per DEF3D cycle it is not: at
    1 m/s the robot drives 1 m under the command before it can brake 0.5 m more, so an arc
    free for the 1 s horizon alone is not enough."""
    if isinstance(v_mps, float):  # one speed: the same arithmetic on a Python float
        v = abs(v_mps)
        return v * model.control_period_s + v * v / (2.0 * model.brake_mps2)
    v = np.abs(np.asarray(v_mps, dtype=float))
    return v * model.control_period_s + v**2 / (2.0 * model.brake_mps2)


_NOT_CLOSER_M = 1e-9
"""Inside the margin an arc may come this much closer to a wall than the robot is (metres):
float slack so that an arc along the robot's current distance is not rejected."""


@dataclass(frozen=True)
class Decision:
    """One cycle's command and everything needed to explain it. Plain data (arrays + floats)."""

    v_mps: float
    """Commanded translational velocity."""
    w_radps: float
    """Commanded rotational velocity."""
    status: str
    """One of :class:`Status`."""
    reason: str
    """Why, in words (empty when simply moving)."""
    evaluator: str
    pose: tuple[float, float, float]
    velocity: tuple[float, float]
    goal_xy: tuple[float, float]
    goal_distance_m: float
    candidates: TrajectoryBatch
    """All candidate commands with their projected states."""
    admissible: np.ndarray
    """(N,) bool."""
    blocked_distance_m: np.ndarray
    """(N,) arc length to the first thickened cell (inf if none within the admissibility
    lookahead: the horizon's travel or the stopping distance at v_max, whichever is longer)."""
    scores: np.ndarray
    """(N,) the evaluator's score; -inf for inadmissible or rejected candidates."""
    terms: dict[str, np.ndarray]
    """Per-term breakdown of the scores, (N,) each."""
    chosen: int
    """Index of the chosen candidate, -1 when braking without one."""
    local_map: LocalMap
    utility: Utility | None
    """The cost-to-go the evaluator used (None for dwa)."""
    path_xy: np.ndarray
    """(M, 2) shortest path from the robot in the evaluator's utility (empty for dwa)."""
    timings_ms: dict[str, float] = field(default_factory=dict)
    """Milliseconds per stage and "total"."""
    n_tied: int = 1
    """How many candidates share the best score (the tie rule of :func:`choose` picked one)."""

    @property
    def command(self) -> tuple[float, float]:
        return (self.v_mps, self.w_radps)


class LocalPlanner:
    """The planner: a robot model, a configuration and an evaluator chosen by name."""

    def __init__(
        self,
        model: RobotModel | None = None,
        config: PlannerConfig | None = None,
        evaluator: str = "dcef",
    ):
        self.model = model if model is not None else RobotModel.pioneer2dx()
        self.config = config if config is not None else PlannerConfig()
        get_evaluator(evaluator)  # fail early on an unknown name
        self.evaluator = evaluator
        # Checks across calls of step (planner.monitor): the call rate, circling near a goal
        # beyond the local map.
        self._rate = RateMonitor(self.model.control_period_s)
        self._circling = CirclingMonitor(self.model.control_period_s)

    @staticmethod
    def evaluator_names() -> tuple[str, ...]:
        return evaluator_names()

    def step(self, scan: Scan, pose, velocity, goal) -> Decision:
        """Plan one cycle with this planner's evaluator.

        ``scan`` in the robot frame, ``pose`` = (x_m, y_m, theta_rad) and ``goal`` = (x_m, y_m)
        in the world frame, ``velocity`` = the measured (v_mps, w_radps). Call it every
        ``model.control_period_s``: a rate far from that warns once (``ControlRateWarning``).
        """
        decision = self.compare(scan, pose, velocity, goal, (self.evaluator,))[self.evaluator]
        self._rate.observe(scan.stamp_s)
        return self._circling.annotate(decision)

    def compare(self, scan: Scan, pose, velocity, goal, names=None) -> dict[str, Decision]:
        """Plan one cycle with several evaluators; map, window and utilities are computed once."""
        names = tuple(names) if names is not None else evaluator_names()
        evaluators = {name: get_evaluator(name) for name in names}
        t_start = time.perf_counter()
        with one_solver_per_cycle():
            ctx, batch = self._shared_cycle(scan, pose, velocity, goal)
            shared_ms = 1e3 * (time.perf_counter() - t_start)
            base_timings = dict(ctx.timings_ms)
            out = {}
            for name, ev in evaluators.items():
                ctx.timings_ms = dict(base_timings)
                t0 = time.perf_counter()
                out[name] = self._decide(ev, name, ctx, batch)
                out[name].timings_ms["total"] = shared_ms + 1e3 * (time.perf_counter() - t0)
        return out

    # ------------------------------------------------------------------------------------
    def _shared_cycle(
        self, scan: Scan, pose, velocity, goal
    ) -> tuple[CycleContext, TrajectoryBatch]:
        model, cfg = self.model, self.config
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        if not isinstance(scan, Scan):
            raise ValueError(f"scan must be a planner.grid.Scan, got {type(scan).__name__}")
        pose = validate_pose(pose)
        v0, w0 = _validate_pair(velocity, "velocity (v, w)")
        goal = _validate_pair(goal, "goal (x, y)")
        lmap = LocalMap.from_scan(
            scan,
            pose,
            robot_radius_m=model.radius_m,
            margin_m=cfg.margin_m,
            size_m=cfg.map_size_m,
            cell_m=cfg.cell_m,
        )
        t1 = time.perf_counter()
        timings["map"] = 1e3 * (t1 - t0)

        v, w, is_brake = dynamic_window(model, v0, w0, n_v=cfg.n_v, n_w=cfg.n_w)
        batch = rollout(
            pose,
            v,
            w,
            horizon_s=cfg.horizon_s,
            n_states=cfg.n_states,
            is_brake=is_brake,
            braking_from=(v0, w0, model),
        )
        t2 = time.perf_counter()
        timings["window"] = 1e3 * (t2 - t1)

        # Arcs keep radius + the safety margin from every wall point. Starting inside that (a
        # person stepped close): arcs may not get any closer than
        # the robot already is, so it can still move away, and never closer than touching. The
        # robot's distance is measured to the scan's wall points, not read off its cell: the
        # robot sits on a cell corner, so its cell's centre is half a cell off in +x and +y.
        safe_m = model.radius_m + cfg.admissibility_margin_m
        d0 = float(lmap.point_distance(0.0, 0.0, below_m=safe_m))
        threshold = min(safe_m, max(d0 - _NOT_CLOSER_M, model.radius_m))
        # Far enough to decide admissibility (horizon travel, hold-then-brake distance); DWA
        # looks further for its distance term and computes that itself (evaluators/dwa.py).
        lookahead = max(model.v_max_mps * cfg.horizon_s, stopping_room_m(model.v_max_mps, model))
        blocked = first_blocked_distance(
            lmap,
            pose[2],
            v,
            w,
            lookahead_m=lookahead + cfg.collision_step_m,
            step_m=cfg.collision_step_m,
            threshold_m=threshold,
        )
        admissible = (blocked >= v * cfg.horizon_s) & (blocked >= stopping_room_m(v, model))
        admissible |= is_brake  # braking is always possible
        timings["admissibility"] = 1e3 * (time.perf_counter() - t2)
        ctx = CycleContext(
            lmap=lmap,
            pose=pose,
            velocity=(v0, w0),
            goal_xy=goal,
            model=model,
            config=cfg,
            blocked_distance_m=blocked,
            admissible=admissible,
            collision_threshold_m=threshold,
            robot_wall_distance_m=d0,
            timings_ms=timings,
            # Where this cycle's lookups fall: a compiled solve may stop once they are final.
            state_offsets=(batch.dx_m, batch.dy_m),
        )
        return ctx, batch

    def _decide(self, ev, name: str, ctx: CycleContext, batch: TrajectoryBatch) -> Decision:
        pose, goal = ctx.pose, ctx.goal_xy
        goal_distance = float(np.hypot(goal[0] - pose[0], goal[1] - pose[1]))
        ev.prepare(ctx)
        t0 = time.perf_counter()
        result = ev.score(batch, ctx)
        total = np.asarray(result.total, dtype=float)
        scores = np.where(ctx.admissible & np.isfinite(total), total, -np.inf)
        ctx.timings_ms["score"] = 1e3 * (time.perf_counter() - t0)

        utility = _utility_for(name, ctx)
        path = np.zeros((0, 2))
        robot_cost = 0.0
        if utility is not None:
            path = ctx.cached(
                ("path", id(utility)),
                lambda: extract_path(utility, pose[:2], start_heading_rad=pose[2]),
                stage="path",
            )
            grid = ctx.lookup_grid(utility, at_states=True)  # the robot's pose: a state
            if utility.kind == "3d":
                robot_cost = float(
                    sample_cost_3d(grid, ctx.lmap, np.zeros(1), np.zeros(1), np.full(1, pose[2]))[0]
                )
            else:
                robot_cost = float(sample_cost(grid, ctx.lmap, np.zeros(1), np.zeros(1))[0])

        chosen, n_tied = choose(scores, batch, lambda: _aim_rad(path, pose, goal))
        notes = []
        if utility is not None and utility.goal.moved_m > 0:
            notes.append(f"goal moved {utility.goal.moved_m:.2f} m out of the thickened walls")
        if utility is not None and not utility.goal.in_map:
            notes.append("goal outside the local map: planning to its straight-line projection")

        if goal_distance <= ctx.config.goal_tolerance_m:
            status, reason, cmd = (
                Status.GOAL_REACHED,
                f"within {ctx.config.goal_tolerance_m:.2f} m of the goal",
                (0.0, 0.0),
            )
        elif utility is not None and not np.isfinite(robot_cost):
            status = Status.GOAL_UNREACHABLE
            reason = (
                "no path to the goal in the local map (walls of this scan close it off); braking"
            )
            cmd = braking_command(*ctx.velocity, ctx.model)
        elif chosen < 0:
            status, cmd = Status.BRAKING, braking_command(*ctx.velocity, ctx.model)
            n_adm = int(ctx.admissible.sum()) - 1
            if n_adm <= 0:
                reason = "no admissible command: every candidate arc runs into the thickened walls; braking"
            else:
                reason = f"{n_adm} admissible candidates but none rated by {name}; braking"
        else:
            status = Status.MOVING
            cmd = (float(batch.v_mps[chosen]), float(batch.w_radps[chosen]))
            reason = ""
            if batch.is_brake[chosen]:
                status, reason = Status.BRAKING, f"{name} rates stopping best"
                cmd = braking_command(*ctx.velocity, ctx.model)
        if notes:
            reason = "; ".join([reason, *notes]) if reason else "; ".join(notes)
        return Decision(
            v_mps=cmd[0],
            w_radps=cmd[1],
            status=status,
            reason=reason,
            evaluator=name,
            pose=pose,
            velocity=ctx.velocity,
            goal_xy=goal,
            goal_distance_m=goal_distance,
            candidates=batch,
            admissible=ctx.admissible,
            blocked_distance_m=ctx.blocked_distance_m,
            scores=scores,
            terms={k: np.asarray(v) for k, v in result.terms.items()},
            chosen=chosen,
            n_tied=n_tied,
            local_map=ctx.lmap,
            utility=utility,
            path_xy=path,
            timings_ms=dict(ctx.timings_ms),
        )


TIE_RELATIVE = 1e-12
"""Scores this close (relative to the best) tie: e.g. every turn in place under a 2-D utility,
whose position -- all a 2-D utility sees -- does not move."""
AIM_AHEAD_M = 0.5
"""The robot aims at the point this far along its shortest path (metres) when breaking ties."""


def choose(
    scores: np.ndarray, batch: TrajectoryBatch, aim: Callable[[], float | None]
) -> tuple[int, int]:
    """``(index, n_tied)``: the best-scored candidate and how many share its score.

    The paper is silent on ties. A 2-D utility rates every turn in place the same, since the
    position does not move; taking the first of them would always turn the same way, often the
    long way round. Ties go to the candidate whose projected heading points closest to the
    direction ``aim()`` gives (radians: the shortest path's, else the goal's; called only when
    candidates tie), then to the faster one; ``aim()`` None takes the first of them.
    ``(-1, 0)`` when no candidate is rated.
    """
    finite = np.isfinite(scores)
    best = float(scores.max()) if scores.size else -np.inf
    if not math.isfinite(best):  # NaN, +inf or nothing rated: the maximum of the finite ones
        if not finite.any():
            return -1, 0
        best = float(scores[finite].max())
    tied = np.flatnonzero(finite & (scores >= best - TIE_RELATIVE * max(1.0, abs(best))))
    aim_rad = aim() if tied.size > 1 else None
    if aim_rad is None:
        return int(tied[0]), int(tied.size)
    error = np.abs(np.angle(np.exp(1j * (batch.theta_rad[tied, -1] - aim_rad))))
    order = np.lexsort((-batch.v_mps[tied], np.round(error, 9)))
    return int(tied[order[0]]), int(tied.size)


def _aim_rad(path: np.ndarray, pose, goal) -> float:
    """Direction (world, radians) from the robot to the point ``AIM_AHEAD_M`` along its path,
    or to the goal without a path."""
    x, y = pose[0], pose[1]
    if len(path) >= 2:
        offsets = path - (x, y)
        reach = np.hypot(offsets[:, 0], offsets[:, 1])
        ahead = np.flatnonzero(reach >= AIM_AHEAD_M)
        target = path[ahead[0]] if ahead.size else path[-1]
    else:
        target = np.asarray(goal, dtype=float)
    return float(np.arctan2(target[1] - y, target[0] - x))


def _utility_for(name: str, ctx: CycleContext) -> Utility | None:
    kind = evaluator_info(name).utility
    if kind == "2d":
        return ctx.utility_2d()
    if kind == "clearance":
        return ctx.utility_clearance()
    if kind == "3d":
        return ctx.utility_3d()
    return None


def _validate_pair(value, what: str) -> tuple[float, float]:
    if type(value) is tuple and len(value) == 2:  # the usual case, without numpy's call costs
        a, b = value
        if isinstance(a, float) and isinstance(b, float) and math.isfinite(a + b):
            return float(a), float(b)
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} must be two numbers, got {value!r}") from exc
    if arr.size != 2 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{what} must be two finite numbers, got {value!r}")
    return float(arr[0]), float(arr[1])
