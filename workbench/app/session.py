"""The workbench's shared state: one simulation, its settings and history, behind one lock.

The :class:`Session` is the one owner of state: the simulation, the planner's settings, and what
the user chose to see (layers, camera, the inspected candidate, the selected obstacle, the runs
kept for comparison). It changes only through its methods; each one bumps :attr:`revision` and,
once the lock is released, tells its listeners (:meth:`Session.on_change`), which redraw. The
panel and the 3-D layers are views: they call these methods and draw from :meth:`Session.frame`.

Every browser tab steers the same session. viser runs plain ``def`` callbacks on a thread pool,
concurrently and out of order, so every method that reads or changes state takes the session's
re-entrant lock. Drawing reads a :class:`Frame` snapshot taken under the lock, so a half-updated
state is never drawn.

Nothing here imports viser: the session is driven the same way by unit tests.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.config import PlannerConfig
from planner.controller import Decision, LocalPlanner
from planner.dynamics import RobotModel
from workbench.scenes import Scene, load_scene, save_scene
from workbench.sim.episode import Simulation
from workbench.sim.outcome import CLEARANCE_CAP_M
from workbench.sim.stalls import CAUSES, STALL_MIN_S, TURNING_RADPS
from workbench.sim.world import Box, Circle, World

__all__ = ["CAMERA_MODES", "Frame", "Overlay", "Session", "Stall", "View"]

# Parameters a user may change live: where they live and their valid range.
ROBOT_PARAMS = ("v_max_mps", "w_max_radps")
LAYER_DEFAULTS = {
    "utility": True,
    "map": True,
    "beams": False,
    "candidates": True,
    "path": True,
    "route": True,
    "trail": True,
}
"""The layers a user can switch, and whether each is on at the start."""
CAMERA_MODES = ("free", "follow", "follow_robot_frame")
"""free: the user's own view; follow: top-down centred on the robot, north up; follow_robot_frame:
centred on the robot with its heading pointing up the screen."""
TOP_K_MAX = 20
"""At most this many best candidates are highlighted."""
_KERNELS_WARM = False
"""Whether this process has planned once (see :meth:`Session._load`)."""
MAX_OVERLAYS = 6
"""Runs kept across Reset for comparison (the oldest goes first)."""


@dataclass(frozen=True)
class View:
    """What the user chose to see (shared by every tab, like the rest of the session)."""

    layers: tuple[tuple[str, bool], ...]
    """(layer name, shown) for each of :data:`LAYER_DEFAULTS`."""
    def3d_heading_rad: float | None = None
    """DEF3D's heatmap layer to show: None = the robot's heading."""
    dim_heatmap: bool = False
    """Draw the heatmap faded, so the candidates stand out."""
    camera: str = "free"
    """One of :data:`CAMERA_MODES`."""
    camera_epoch: int = 0
    """Increases whenever every tab's camera should frame the whole world again."""
    top_k: int = 5
    """The best k admissible candidates are highlighted."""
    keep_runs: bool = False
    """Reset keeps the finished run's trail as an overlay."""

    def shown(self, layer: str) -> bool:
        return dict(self.layers).get(layer, False)


@dataclass(frozen=True)
class Stall:
    """The robot standing or turning on the spot for :data:`STALL_MIN_S` or more, the goal not
    reached (the simulation's own stall watch; the same rule as the benches' stall reports)."""

    since_s: float
    """Simulated time the stall began, seconds."""
    duration_s: float
    turning: bool
    """Turning on the spot (faster than the watch's threshold) rather than standing."""
    w_radps: float
    """The latest command's rotational velocity."""
    cause: str
    """A key of :data:`workbench.sim.stalls.CAUSES`."""
    reason: str
    """The planner's own reason in the latest cycle ("" when it gave none)."""

    @property
    def cause_text(self) -> str:
        return CAUSES.get(self.cause, self.cause)


@dataclass(frozen=True)
class Overlay:
    """A finished run kept across Reset, drawn next to the current one."""

    label: str
    """E.g. "run 1: dwa"."""
    evaluator: str
    xy: np.ndarray
    """(K, 2) the run's trail, metres."""


@dataclass(frozen=True)
class Frame:
    """An immutable snapshot of everything the layers draw."""

    scene_name: str
    description: str
    t_s: float
    pose: tuple[float, float, float]
    velocity: tuple[float, float]
    model: RobotModel
    world: World
    people_xy: np.ndarray
    people_radius: np.ndarray
    goals: tuple[tuple[float, float], ...]
    task_index: int
    subgoal_xy: tuple[float, float] | None
    route_xy: np.ndarray
    """(R, 2) the global route on the known map (empty when none)."""
    scan_endpoints: np.ndarray
    """(M, 2) world positions of the latest scan's valid returns."""
    decision: Decision | None
    compare: dict[str, Decision] | None
    trail_xy: np.ndarray
    trail_speed: np.ndarray
    status: str
    """The episode's status: running / success / collision / timeout."""
    playing: bool
    evaluator: str
    inspect_index: int
    history: dict[str, np.ndarray]
    """Time series for the plots: t_s, v_mps, w_radps, clearance_m, cycle_ms."""
    error: str
    robot_mesh: str = ""
    """Mesh file drawn as the robot ("" for the built-in body)."""
    config: PlannerConfig = dataclasses.field(default_factory=PlannerConfig)
    view: View = dataclasses.field(default_factory=lambda: View(tuple(LAYER_DEFAULTS.items())))
    stall: Stall | None = None
    """The stall in progress (None when the robot moves, or stopped for less than 3 s)."""
    overlays: tuple[Overlay, ...] = ()
    selected_obstacle: int = -1
    speed: float = 1.0
    """Simulation speed, times real time."""
    visited: int = 0
    """How many goals of the course were reached (they are the first ``visited`` ones)."""


def _change(method, *, false_means_unchanged: bool = False):
    """A method that changes the session: runs under the lock, bumps :attr:`Session.revision`,
    and then, for the outermost such call only and with the lock released, tells the listeners
    (so one edit redraws once, and a slow redraw never holds up another tab's change).

    ``false_means_unchanged``: the method returns False when it changed nothing (then neither
    the revision nor the listeners hear of it; :func:`_maybe_change`)."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        changed = True
        with self.lock:
            self._depth += 1
            try:
                result = method(self, *args, **kwargs)
                changed = not (false_means_unchanged and result is False)
            finally:
                self._depth -= 1
                if changed:
                    self.revision += 1
                outermost = self._depth == 0
        if outermost and changed:
            for listener in tuple(self._listeners):
                listener()
        return result

    return wrapper


def _maybe_change(method):
    """:func:`_change` for a method that returns False when it changed nothing."""
    return _change(method, false_means_unchanged=True)


class Session:
    """The live simulation and what the user set, shared by all browser tabs."""

    def __init__(
        self, scene: Scene | str, *, evaluator: str | None = None, history_s: float = 30.0
    ):
        self.lock = threading.RLock()
        self._depth = 0
        self._listeners: list[Callable[[], None]] = []
        self.history_s = float(history_s)
        self.playing = False
        self.speed = 1.0
        self.compare_mode = False
        self.inspect_index = -1
        self.selected_obstacle = -1
        self.error = ""
        self.view = View(tuple(LAYER_DEFAULTS.items()))
        self.overlays: tuple[Overlay, ...] = ()
        self._runs = 0
        self.revision = 0
        """Increases on every change; the drawing loop redraws when it moves."""
        self._load(scene, evaluator)

    def on_change(self, listener: Callable[[], None]) -> None:
        """Call ``listener()`` after every change (outside the lock, on the changing thread)."""
        self._listeners.append(listener)

    # ------------------------------------------------------------------------------------
    # Scene lifecycle
    # ------------------------------------------------------------------------------------
    def _load(self, scene: Scene | str, evaluator: str | None) -> None:
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self.evaluator = evaluator or self.scene.evaluator
        self.config = self.scene.planner_config()
        self.model = self.scene.robot_model()
        self.sim = Simulation.from_scene(self.scene, evaluator=self.evaluator)
        self._install_planner()
        self._clear_history()
        global _KERNELS_WARM
        if not _KERNELS_WARM:
            # The first cycle of a process loads the compiled kernels (0.3-1 s): plan once to
            # warm them, so the panel's planner timings are those of a cycle, not of the load.
            self._plan_in_place()
            _KERNELS_WARM = True
        self._plan_in_place()

    @_change
    def load_scene(self, scene: Scene | str) -> None:
        """Switch to another scene (keeps the chosen evaluator); every tab frames the new world,
        the runs kept for comparison go (they were in another world)."""
        self.playing = False
        self._load(scene, self.evaluator)
        self.overlays = ()
        self.selected_obstacle = -1
        self.view = dataclasses.replace(self.view, camera_epoch=self.view.camera_epoch + 1)

    @_change
    def reset(self) -> None:
        """Back to the scene's start (edits of obstacles and goals are kept). With
        :attr:`View.keep_runs` the run so far stays drawn as an overlay."""
        if self.view.keep_runs and len(self.trail) >= 2:
            self._runs += 1
            run = Overlay(
                f"run {self._runs}: {self.evaluator}",
                self.evaluator,
                np.array(self.trail, dtype=float)[:, :2],
            )
            self.overlays = (*self.overlays, run)[-MAX_OVERLAYS:]
        self.playing = False
        world, goals = self.sim.world, self.sim.goals
        self.sim.reset()
        self.sim.set_world(world)
        self.sim.set_goals(goals)
        self._clear_history()
        self._plan_in_place()

    def _clear_history(self) -> None:
        n = int(self.history_s / self.model.control_period_s) + 1
        self.history = {
            k: deque(maxlen=n) for k in ("t_s", "v_mps", "w_radps", "clearance_m", "cycle_ms")
        }
        self.trail = deque(maxlen=5000)
        self.decision: Decision | None = None
        self.compare: dict[str, Decision] | None = None
        self.scan = None

    def _install_planner(self) -> None:
        # The robot's limits are live parameters too; the simulation tracks them from here on.
        self.sim.model = self.model
        self.sim.set_planner(
            LocalPlanner(self.model, self.config, evaluator=self.evaluator),
            evaluator=self.evaluator,
        )

    # ------------------------------------------------------------------------------------
    # Running
    # ------------------------------------------------------------------------------------
    @_maybe_change
    def play_step(self) -> bool:
        """One control period if playing, decided under the lock (the live loop's step): a Pause
        that lands while the loop is about to step wins, and no step follows it. Returns whether
        it stepped (when not, nothing changed: no redraw)."""
        if not self.playing:
            return False
        self.step()
        return True

    @_change
    def step(self) -> None:
        """One control period of the simulation (no-op when the episode has ended)."""
        if self.sim.done:
            self.playing = False
            return
        info = self.sim.step()
        self.scan, self.decision = info.scan, info.decision
        self.compare = self._compare_now() if self.compare_mode else None
        s = self.sim.state
        self.trail.append((s.x_m, s.y_m, s.v_mps))
        h = self.history
        h["t_s"].append(info.t_s)
        h["v_mps"].append(info.command[0])
        h["w_radps"].append(info.command[1])
        h["clearance_m"].append(min(info.min_clearance_m, CLEARANCE_CAP_M))
        h["cycle_ms"].append(float(info.decision.timings_ms.get("total", np.nan)))
        if self.sim.done:
            self.playing = False

    def _plan_in_place(self) -> None:
        """Re-plan at the current state without advancing time (edits while paused)."""
        sim = self.sim
        if sim.subgoal_xy is None:
            self.decision = None
            return
        # A separate noise stream: previews must not shift the episode's own random sequence.
        rng = np.random.default_rng([sim.seed, len(self.history["t_s"]), self.revision])
        self.scan = sim.laser.scan(
            sim.world, sim.state.pose, t_s=sim.t_s, rng=rng, people_clock=sim.people_clock()
        )
        # An edit's re-plan is not a control step (a drag re-plans many times a second): plan
        # the cycle without feeding the planner's checks across steps (its call rate, circling).
        planner = sim.planner
        self.decision = planner.compare(
            self.scan,
            sim.state.pose,
            sim.state.velocity,
            tuple(sim.subgoal_xy),
            (planner.evaluator,),
        )[planner.evaluator]
        self.compare = self._compare_now() if self.compare_mode else None

    def _compare_now(self) -> dict[str, Decision]:
        sim = self.sim
        if self.scan is None or sim.subgoal_xy is None:
            return {}
        return sim.planner.compare(
            self.scan, sim.state.pose, sim.state.velocity, tuple(sim.subgoal_xy)
        )

    @_change
    def replan(self) -> None:
        self._plan_in_place()

    # ------------------------------------------------------------------------------------
    # Edits (each re-plans at once)
    # ------------------------------------------------------------------------------------
    @_change
    def set_goal(self, xy) -> None:
        """Make ``xy`` the goal of the current task (a click on the ground, a dragged flag)."""
        x, y = (float(c) for c in xy)
        if not (np.isfinite(x) and np.isfinite(y)):
            raise ValueError(f"goal must be finite, got {xy!r}")
        goals = list(self.sim.goals)
        k = min(self.sim.task_index, len(goals) - 1)
        goals[k] = (x, y)
        if self.sim.done:
            self.sim.resume()
        self.sim.set_goals(goals, task_index=k)
        self._plan_in_place()

    @_change
    def move_obstacle_to(self, index: int, centre_xy, *, replan_route: bool = True) -> None:
        """Drag obstacle ``index`` so its reference point lands on ``centre_xy``.

        ``replan_route=False`` (during a drag) keeps the global route; the local planner sees
        the moved obstacle at once. The route follows when the drag ends.
        """
        ref = obstacle_reference(self.sim.world.obstacles[index])
        dx, dy = float(centre_xy[0]) - ref[0], float(centre_xy[1]) - ref[1]
        if abs(dx) < 1e-9 and abs(dy) < 1e-9:
            if replan_route:
                self.sim.replan()
                self._plan_in_place()
            return
        self.sim.move_obstacle(index, dx, dy, replan=replan_route)
        self._plan_in_place()

    @_change
    def add_obstacle(self, xy, *, kind: str = "circle", size_m: float = 0.4) -> int:
        """Add a box or circle at ``xy`` (unknown to the global map, like a surprise obstacle);
        returns its index."""
        x, y = (float(c) for c in xy)
        if kind == "circle":
            obstacle = Circle((x, y), size_m / 2, known=False)
        elif kind == "box":
            obstacle = Box((x, y), (size_m, size_m), known=False)
        else:
            raise ValueError(f"unknown obstacle kind {kind!r}; valid: box, circle")
        world = self.sim.world
        self.sim.set_world(world.with_obstacles((*world.obstacles, obstacle)))
        self._plan_in_place()
        return len(self.sim.world.obstacles) - 1

    @_change
    def add_obstacle_ahead(self, kind: str, distance_m: float = 1.5) -> int:
        """Add an obstacle ``distance_m`` ahead of the robot and select it; returns its index."""
        x, y, th = self.sim.state.pose
        xy = (x + distance_m * np.cos(th), y + distance_m * np.sin(th))
        index = self.add_obstacle(xy, kind=kind)
        self.select_obstacle(index)
        return index

    @_change
    def delete_obstacle(self, index: int) -> None:
        obstacles = list(self.sim.world.obstacles)
        if not 0 <= index < len(obstacles):
            raise ValueError(f"no obstacle {index}; there are {len(obstacles)}")
        del obstacles[index]
        self.sim.set_world(self.sim.world.with_obstacles(obstacles))
        self._plan_in_place()
        if self.selected_obstacle == index:
            self.selected_obstacle = -1
        elif self.selected_obstacle > index:
            self.selected_obstacle -= 1

    @_change
    def delete_selected_obstacle(self) -> None:
        if self.selected_obstacle < 0:
            raise ValueError("select an obstacle first (click it in the scene)")
        self.delete_obstacle(self.selected_obstacle)

    @_change
    def select_obstacle(self, index: int) -> None:
        """Select obstacle ``index`` for deleting (-1: none; out of range counts as none)."""
        index = int(index)
        self.selected_obstacle = index if 0 <= index < len(self.sim.world.obstacles) else -1

    @_change
    def set_evaluator(self, name: str) -> None:
        if name not in LocalPlanner.evaluator_names():
            raise ValueError(
                f"unknown evaluator {name!r}; valid: {', '.join(LocalPlanner.evaluator_names())}"
            )
        self.evaluator = name
        self._install_planner()
        self._plan_in_place()

    @_change
    def set_param(self, name: str, value) -> None:
        """Change a PlannerConfig field or a robot limit (``v_max_mps``, ``w_max_radps``)."""
        if name in ROBOT_PARAMS:
            self.model = dataclasses.replace(self.model, **{name: float(value)})
        elif name in PlannerConfig.field_names():
            current = getattr(self.config, name)
            value = round(float(value)) if isinstance(current, int) else float(value)
            self.config = dataclasses.replace(self.config, **{name: value})
        else:
            raise ValueError(f"unknown parameter {name!r}")
        self._install_planner()
        self._plan_in_place()

    @_change
    def set_compare(self, on: bool) -> None:
        self.compare_mode = bool(on)
        self.compare = self._compare_now() if on else None

    @_change
    def set_playing(self, on: bool) -> None:
        self.playing = bool(on) and not self.sim.done

    @_change
    def set_speed(self, speed: float) -> None:
        """Simulation speed, times real time (the caller checks the range it offers)."""
        speed = float(speed)
        if not (np.isfinite(speed) and speed > 0):
            raise ValueError(f"speed must be a positive number, got {speed!r}")
        self.speed = speed

    @_change
    def run_button(self, which: str) -> None:
        """The panel's Play / Pause / Step / Reset."""
        if which == "Play":
            self.set_playing(True)
        elif which == "Pause":
            self.set_playing(False)
        elif which == "Step":
            self.set_playing(False)
            self.step()
        elif which == "Reset":
            self.reset()
        else:
            raise ValueError(f"unknown run button {which!r}")

    @_change
    def set_inspect(self, index: int) -> None:
        self.inspect_index = int(index)

    @_change
    def inspect_jump(self, which: str) -> int:
        """Inspect the "chosen" candidate, the "best rejected" one (the inadmissible candidate
        that got farthest before it hit a wall; -1 when every candidate is admissible), or
        "clear" the selection. Returns the index now inspected."""
        d = self.decision
        index = -1
        if d is not None and which == "chosen":
            index = d.chosen
        elif d is not None and which == "best rejected":
            rejected = np.flatnonzero(~d.admissible)
            if rejected.size:
                index = int(rejected[np.argmax(d.blocked_distance_m[rejected])])
        self.inspect_index = int(index)
        return self.inspect_index

    @_change
    def inspect_nearest(self, xy) -> int:
        """Inspect the candidate whose projected end lies nearest to ``xy`` (shift+click)."""
        d = self.decision
        if d is None:
            return -1
        c = d.candidates
        self.inspect_index = int(np.argmin(np.hypot(c.x_m[:, -1] - xy[0], c.y_m[:, -1] - xy[1])))
        return self.inspect_index

    @_change
    def inspect_command(self, v_mps: float, w_radps: float) -> int:
        """Inspect the candidate nearest to the command (v, w) (a click in the velocity space);
        distances in units of each axis's sampling step."""
        d = self.decision
        if d is None:
            return -1
        c = d.candidates
        dv = max(float(np.ptp(c.v_mps)), 1e-9) / max(self.config.n_v - 1, 1)
        dw = max(float(np.ptp(c.w_radps)), 1e-9) / max(self.config.n_w - 1, 1)
        gap = np.hypot((c.v_mps - v_mps) / dv, (c.w_radps - w_radps) / dw)
        self.inspect_index = int(np.argmin(gap))
        return self.inspect_index

    # --- what the user sees -------------------------------------------------------------
    @_change
    def set_layer(self, name: str, on: bool) -> None:
        layers = dict(self.view.layers)
        if name not in layers:
            raise ValueError(f"unknown layer {name!r}; valid: {', '.join(layers)}")
        layers[name] = bool(on)
        self.view = dataclasses.replace(self.view, layers=tuple(layers.items()))

    @_change
    def set_def3d_heading(self, heading_rad: float | None) -> None:
        """DEF3D's heatmap layer: the one of ``heading_rad``, or None for the robot's heading."""
        value = None if heading_rad is None else float(heading_rad)
        self.view = dataclasses.replace(self.view, def3d_heading_rad=value)

    @_change
    def set_dim_heatmap(self, on: bool) -> None:
        self.view = dataclasses.replace(self.view, dim_heatmap=bool(on))

    @_change
    def set_top_k(self, k: int) -> None:
        k = int(k)
        if not 0 <= k <= TOP_K_MAX:
            raise ValueError(f"top k: {k} is outside 0..{TOP_K_MAX}")
        self.view = dataclasses.replace(self.view, top_k=k)

    @_change
    def set_camera(self, mode: str) -> None:
        if mode not in CAMERA_MODES:
            raise ValueError(f"unknown camera mode {mode!r}; valid: {', '.join(CAMERA_MODES)}")
        self.view = dataclasses.replace(self.view, camera=mode)

    @_change
    def frame_all(self) -> None:
        """Every tab's camera shows the whole world again (and stops following)."""
        self.view = dataclasses.replace(
            self.view, camera="free", camera_epoch=self.view.camera_epoch + 1
        )

    @_change
    def set_keep_runs(self, on: bool) -> None:
        self.view = dataclasses.replace(self.view, keep_runs=bool(on))

    @_change
    def clear_overlays(self) -> None:
        self.overlays = ()

    @_change
    def stop_robot(self, message: str) -> None:
        """After a failure: pause, zero the robot's velocity, keep the message for the panel."""
        self.playing = False
        s = self.sim.state
        self.sim.set_pose((s.x_m, s.y_m, s.theta_rad))
        self.error = message

    # ------------------------------------------------------------------------------------
    # Saving
    # ------------------------------------------------------------------------------------
    def edited_scene(self) -> Scene:
        """The scene as it is now: moved/added obstacles, current goals, current settings."""
        with self.lock:
            changed = tuple(
                (f.name, getattr(self.config, f.name))
                for f in dataclasses.fields(PlannerConfig)
                if getattr(self.config, f.name) != f.default
            )
            robot = dict(self.scene.robot_overrides)
            preset = RobotModel.preset(self.scene.robot_preset)
            for name in ROBOT_PARAMS:
                if getattr(self.model, name) != getattr(preset, name):
                    robot[name] = getattr(self.model, name)
            return dataclasses.replace(
                self.scene,
                obstacles=tuple(self.sim.world.obstacles),
                goals=tuple(self.sim.goals),
                planner=changed,
                robot_overrides=tuple(robot.items()),
                evaluator=self.evaluator,
            )

    def save(self, path) -> Path:
        return save_scene(self.edited_scene(), Path(path))

    # ------------------------------------------------------------------------------------
    def frame(self) -> Frame:
        """A consistent snapshot for drawing."""
        with self.lock:
            sim = self.sim
            people = sim.people()
            present = people.present
            route = sim.route.points_m if sim.route is not None else np.zeros((0, 2))
            endpoints = np.zeros((0, 2))
            if self.decision is not None:
                endpoints = self.decision.local_map.endpoints_xy_m
            trail = np.array(self.trail, dtype=float).reshape(-1, 3)
            return Frame(
                scene_name=self.scene.name,
                description=self.scene.description,
                t_s=float(sim.t_s),
                pose=sim.state.pose,
                velocity=sim.state.velocity,
                model=self.model,
                world=sim.world,
                people_xy=people.xy_m[present],
                people_radius=people.radius_m[present],
                goals=tuple(sim.goals),
                task_index=int(sim.task_index),
                subgoal_xy=None if sim.subgoal_xy is None else tuple(map(float, sim.subgoal_xy)),
                route_xy=np.asarray(route, dtype=float).reshape(-1, 2),
                scan_endpoints=endpoints,
                decision=self.decision,
                compare=self.compare,
                trail_xy=trail[:, :2],
                trail_speed=trail[:, 2],
                status=sim.status,
                playing=self.playing,
                evaluator=self.evaluator,
                inspect_index=self.inspect_index,
                history={k: np.array(v, dtype=float) for k, v in self.history.items()},
                error=self.error,
                robot_mesh=self.scene.robot_mesh,
                config=self.config,
                view=self.view,
                stall=self._stall(),
                overlays=self.overlays,
                selected_obstacle=self.selected_obstacle,
                speed=self.speed,
                visited=min(int(sim.task_index), len(sim.goals)),
            )

    def _stall(self) -> Stall | None:
        """The stall in progress, once it has lasted :data:`STALL_MIN_S` (None otherwise)."""
        sim = self.sim
        current = sim.stall_watch.current
        if current is None or sim.done:
            return None
        duration = float(sim.t_s) - current.start_s
        if duration + 1e-9 < STALL_MIN_S:
            return None
        w = float(self.history["w_radps"][-1]) if self.history["w_radps"] else 0.0
        reason = self.decision.reason if self.decision is not None else current.reason
        return Stall(
            since_s=current.start_s,
            duration_s=duration,
            turning=abs(w) > TURNING_RADPS,
            w_radps=w,
            cause=current.cause,
            reason=str(reason),
        )


def obstacle_reference(obstacle) -> tuple[float, float]:
    """The point a drag handle sits on: the centre of a box/circle, the mean of a polyline."""
    if hasattr(obstacle, "center"):
        return (float(obstacle.center[0]), float(obstacle.center[1]))
    if hasattr(obstacle, "points"):
        p = np.asarray(obstacle.points, dtype=float)
        return (float(p[:, 0].mean()), float(p[:, 1].mean()))
    if hasattr(obstacle, "a"):
        return (0.5 * (obstacle.a[0] + obstacle.b[0]), 0.5 * (obstacle.a[1] + obstacle.b[1]))
    if hasattr(obstacle, "occupied"):
        ny, nx = obstacle.occupied.shape
        return (
            obstacle.origin_xy_m[0] + 0.5 * nx * obstacle.cell_m,
            obstacle.origin_xy_m[1] + 0.5 * ny * obstacle.cell_m,
        )
    raise ValueError(f"cannot locate obstacle {obstacle!r}")
