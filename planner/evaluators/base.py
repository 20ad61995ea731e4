"""The evaluator protocol, the per-cycle context and the registry by name.

An evaluator scores every candidate of a cycle in one call (Nav2 DWB's ``prepare`` /
``scoreTrajectory`` split, batched like MPPI's critics):

* ``prepare(ctx)`` does the shared work once per cycle (a cost-to-go); results go into
  ``ctx.cache`` so several evaluators on the same frame (compare mode) share them;
* ``score(batch, ctx) -> Scores``: ``total`` (N,) with higher = better and ``-inf`` = rejected,
  plus ``terms``, the per-term breakdown the UI shows for any candidate.

The controller applies admissibility afterwards; evaluators may reject more (PFEF does).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from planner.config import PlannerConfig
from planner.dynamics import RobotModel, TrajectoryBatch
from planner.grid import LocalMap, _kernels
from planner.interpolation import (
    escape_fill,
    escape_window,
    sample_cost,
    sample_cost_3d,
    stencil_cells,
)
from planner.utility import (
    Utility,
    cost_to_go_2d,
    cost_to_go_3d,
    cost_to_go_clearance,
    extract_path,
)

__all__ = [
    "UTILITY_KINDS",
    "CycleContext",
    "Evaluator",
    "EvaluatorInfo",
    "Scores",
    "evaluator_info",
    "evaluator_names",
    "get_evaluator",
    "register",
    "sample_cost",
    "sample_cost_3d",
    "unregister",
]


@dataclass(frozen=True)
class Scores:
    """An evaluator's verdict on all N candidates."""

    total: np.ndarray
    """(N,) higher is better; -inf rejects the candidate."""
    terms: dict[str, np.ndarray]
    """Named (N,) components of ``total`` (for explanation; units in the names)."""


@dataclass
class CycleContext:
    """Everything one planner cycle shares between evaluators."""

    lmap: LocalMap
    pose: tuple[float, float, float]
    """Robot pose (x_m, y_m, theta_rad) at the start of the cycle."""
    velocity: tuple[float, float]
    """Measured (v_mps, w_radps)."""
    goal_xy: tuple[float, float]
    model: RobotModel
    config: PlannerConfig
    blocked_distance_m: np.ndarray
    """(N,) arc length to the first thickened cell on each candidate's arc (inf if none)."""
    admissible: np.ndarray
    """(N,) bool."""
    collision_threshold_m: float = 0.0
    """Wall distance below which an arc point counts as blocked this cycle, metres."""
    robot_wall_distance_m: float = np.inf
    """Exact distance from the robot's centre to the nearest wall point of the scan, metres."""
    cache: dict = field(default_factory=dict)
    """Shared per-cycle results, keyed by what they are (e.g. ``("utility", "2d", factor)``:
    tuples, which hash faster than formatted strings)."""
    timings_ms: dict = field(default_factory=dict)
    state_offsets: tuple[np.ndarray, np.ndarray] | None = None
    """(dx, dy) metres from the map centre of every candidate's projected states (any shape),
    or None: unknown, and the utilities are solved over the whole map before they are
    returned (:attr:`state_cells`)."""

    @property
    def state_cells(self) -> np.ndarray | None:
        """(ny, nx) bool: every cell an interpolated lookup at a candidate's projected state or
        at the robot's pose reads (``planner.interpolation.stencil_cells``), or None (states
        unknown, or no compiled solver to stop early). Worked out when a utility first asks:
        DWA has none and never pays for it."""
        if self.state_offsets is None or _kernels(None) is None:
            return None
        return self.cached("state_cells", lambda: stencil_cells(self.lmap, *self.state_offsets))

    def cached(self, key, compute: Callable[[], object], *, stage: str | None = None):
        """``cache[key]``, computing it once; time it under ``stage`` if given."""
        if key not in self.cache:
            t0 = time.perf_counter()
            self.cache[key] = compute()
            if stage is not None:
                self.timings_ms[stage] = self.timings_ms.get(stage, 0.0) + 1e3 * (
                    time.perf_counter() - t0
                )
        return self.cache[key]

    # --- shared utilities ----------------------------------------------------------------
    @property
    def lookup_cells(self) -> np.ndarray | None:
        """(ny, nx) bool: the cells the cycle reads a cost-to-go at when it scores at the
        candidates' states (:meth:`lookup_grid` with ``at_states``): their interpolation
        stencils (:attr:`state_cells`) and, when the robot's surroundings are filled in, the
        escape fill's window; None when the states are unknown."""
        if self.state_cells is None:
            return None
        if not (self.config.fill_near_walls or self.robot_near_thickened):
            return self.state_cells
        return self.cached("lookup_cells", self._cells_with_escape_window)

    def _cells_with_escape_window(self) -> np.ndarray:
        cells = self.state_cells.copy()
        cells[escape_window(self.lmap, self._escape_within_m)] = True
        return cells

    @property
    def _escape_within_m(self) -> float:
        """The radius around the robot within which :func:`escape_fill` relaxes (metres)."""
        return self.model.v_max_mps * self.config.horizon_s + 3 * self.lmap.spec.cell_m

    def utility_2d(self) -> Utility:
        f = self.config.unseen_cost_factor
        return self.cached(
            ("utility", "2d", f),
            lambda: cost_to_go_2d(
                self.lmap, self.goal_xy, unseen_factor=f, final_cells=self.lookup_cells
            ),
            stage="utility",
        )

    def utility_clearance(self) -> Utility:
        c = self.config
        return self.cached(
            ("utility", "clearance", c.clearance_a, c.clearance_theta_m, c.unseen_cost_factor),
            lambda: cost_to_go_clearance(
                self.lmap,
                self.goal_xy,
                a=c.clearance_a,
                theta_m=c.clearance_theta_m,
                unseen_factor=c.unseen_cost_factor,
                final_cells=self.lookup_cells,
            ),
            stage="utility",
        )

    def utility_3d(self) -> Utility:
        c = self.config
        return self.cached(
            ("utility", "3d", c.k_orientations, c.turn_cost_m, c.unseen_cost_factor),
            lambda: cost_to_go_3d(
                self.lmap,
                self.goal_xy,
                k=c.k_orientations,
                turn_cost_m=c.turn_cost_m,
                unseen_factor=c.unseen_cost_factor,
                final_cells=self.lookup_cells,
            ),
            stage="utility",
        )

    def lookup_grid(self, utility: Utility, *, at_states: bool = False) -> np.ndarray:
        """The cost-to-go used for scoring.

        When the robot stands inside the margin, or next to thickened cells that its lookups
        would touch, those cells were never expanded; they are then filled in (see
        :func:`escape_fill`) so it sees the way out.

        ``at_states``: the caller reads it only at this cycle's candidate states and the
        robot's pose (interpolated), so a utility whose solve stopped once those cells were
        final (:attr:`lookup_cells`) is not finished first; elsewhere its values may still be
        tentative. Without it the grid is the whole, finished cost-to-go.
        """
        cells = self.lookup_cells if at_states else None
        cost = utility.cost_to_go if cells is None else utility.cost_for(cells)
        if not self.config.fill_near_walls and not self.robot_near_thickened:
            return cost
        return self.cached(
            ("lookup", id(utility), cells is not None),
            lambda: escape_fill(
                cost, self.lmap, self.config.escape_weight, within_m=self._escape_within_m
            ),
            stage="utility",
        )

    @property
    def robot_near_thickened(self) -> bool:
        """The robot is inside the margin, or a cell of its 3 x 3 neighbourhood is thickened."""
        return self.cached("robot_near_thickened", self._robot_near_thickened)

    def _robot_near_thickened(self) -> bool:
        if self.robot_wall_distance_m < self.lmap.threshold_m:
            return True  # within radius + margin of a wall point: its cells are thickened
        # Every cell an interpolation at the robot's position can touch (its nearest centre and
        # that centre's neighbours, whichever way the half-cell tie goes).
        iy, ix = (int(i) for i in self.lmap.spec.offsets_to_cells(0.0, 0.0))
        return bool(self.lmap.thickened[max(iy - 2, 0) : iy + 2, max(ix - 2, 0) : ix + 2].any())

    def path_2d(self) -> np.ndarray:
        """(M, 2) shortest path of the 2-D utility from the robot, world metres."""
        return self.cached(
            "path:2d", lambda: extract_path(self.utility_2d(), self.pose[:2]), stage="path"
        )


class Evaluator(Protocol):
    name: str

    def prepare(self, ctx: CycleContext) -> None: ...

    def score(self, batch: TrajectoryBatch, ctx: CycleContext) -> Scores: ...


UTILITY_KINDS = ("2d", "clearance", "3d")
"""The cost-to-go an evaluator may score with (:class:`CycleContext` ``utility_*``)."""


@dataclass(frozen=True)
class EvaluatorInfo:
    """What the registry knows of one evaluator: the only list of names, order, utility,
    parameters and display colour (the controller, the command line, the workbench's dropdown and
    its compare table all read it)."""

    name: str
    factory: type
    """Called with no arguments for a fresh evaluator (one per planner)."""
    order: int
    """Position in menus and tables (ascending; ties by name): the paper's order for its five."""
    utility: str | None
    """The cost-to-go it scores with, one of :data:`UTILITY_KINDS` (the controller returns and
    the workbench draws it), or ``None`` (DWA has none)."""
    colour_rgb: tuple[int, int, int]
    """Its colour wherever evaluators are drawn side by side, 0-255 per channel."""
    parameters: tuple[str, ...]
    """The :class:`~planner.config.PlannerConfig` fields only this evaluator reads (its tuning:
    set them like any other field, e.g. ``--planner dwa_alpha=1.0``)."""


_REGISTRY: dict[str, EvaluatorInfo] = {}
LAST = 1000
"""The default ``order``: a new evaluator is listed after the paper's, by name."""


def register(
    name: str,
    *,
    order: int = LAST,
    utility: str | None = None,
    colour_rgb: tuple[int, int, int] = (0, 0, 0),
    parameters: tuple[str, ...] = (),
):
    """Class decorator adding an evaluator under ``name`` with what the rest of the planner and
    the workbench need to know of it (:class:`EvaluatorInfo`); duplicates are refused."""
    if utility is not None and utility not in UTILITY_KINDS:
        raise ValueError(f"evaluator {name!r}: utility must be one of {UTILITY_KINDS} or None")
    colour = tuple(int(c) for c in colour_rgb)
    if len(colour) != 3 or not all(0 <= c <= 255 for c in colour):
        raise ValueError(f"evaluator {name!r}: colour_rgb must be three values in 0-255")
    fields = {f.name for f in dataclasses.fields(PlannerConfig)}
    unknown = [p for p in parameters if p not in fields]
    if unknown:
        raise ValueError(f"evaluator {name!r}: parameters {unknown} are not PlannerConfig fields")

    def deco(cls):
        if name in _REGISTRY:
            raise ValueError(f"evaluator {name!r} is already registered")
        cls.name = name
        _REGISTRY[name] = EvaluatorInfo(name, cls, order, utility, colour, tuple(parameters))
        return cls

    return deco


def unregister(name: str) -> None:
    """Remove an evaluator (an extension unloading, a test's toy); unknown names are ignored."""
    _REGISTRY.pop(name, None)


def evaluator_names() -> tuple[str, ...]:
    """The registered names, in their declared order (the paper's for its five), ties by name."""
    return tuple(sorted(_REGISTRY, key=lambda n: (_REGISTRY[n].order, n)))


def evaluator_info(name: str) -> EvaluatorInfo:
    """The registry entry of ``name``; an unknown name raises ``ValueError`` listing the valid ones."""
    if name not in _REGISTRY:
        raise ValueError(f"unknown evaluator {name!r}; valid: {', '.join(evaluator_names())}")
    return _REGISTRY[name]


def get_evaluator(name: str) -> Evaluator:
    """A fresh evaluator by name; an unknown name raises ``ValueError`` listing the valid ones."""
    return evaluator_info(name).factory()
