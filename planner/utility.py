"""The navigation MDP solved by Dijkstra's algorithm (Belker & Schulz 2002, sections 3 and 4.2).

With a deterministic action model the optimal utility ``V*`` of the paper is the negative of a
shortest-path cost to the goal, so we compute the *cost-to-go* ``C = -V*`` with Dijkstra
(``scipy.sparse.csgraph.dijkstra``) and keep the convention: ``C >= 0``, ``0`` at the goal,
``inf`` for walls and unreachable cells. Three MDPs:

* **2-D, distance reward** (DEF2D): states are cells, actions move to one of the 8 neighbours
  and cost the Euclidean step (0.1 m or 0.1*sqrt(2) m at 10 cm cells). Thickened cells are never
  expanded; a diagonal move may not cut the corner of a thickened cell.
* **2-D, distance + clearance reward** (DCEF): moving into ``s'`` also costs for the missing
  clearance ``max(0, theta - clearance(s'))`` weighted by ``a`` -- the paper's ``a = 10``,
  ``theta = 60 cm``. The paper leaves two things open, and both matter in doors:

  - *What clearance is.* We take the distance from the cell to the nearest wall cell of the scan
    (the planner already treats the robot as a point in the thickened map). Measured from the
    robot's edge instead, a 1.2 m door would be short of clearance all the way across.
  - *The units.* Taken literally in centimetres (10 per 10 cm step, 10 per missing cm) a step
    with 30 cm too little clearance would cost 30 steps. We read ``a`` as a rate per metre of
    deficit: a move of length ``l`` costs ``l * (1 + a * deficit_m)``, so with ``a = 10`` travel
    costs double at 10 cm too little clearance and 7x touching a wall. Scaling by ``l`` keeps
    diagonal moves honest.

  Both choices keep doors affordable: with a one-scan map everything the laser has not seen is
  free, and an expensive door makes the plan detour through unseen space behind the robot, which
  then turns on the spot chasing a path that flips with every scan.
* **3-D, position + orientation** (DEF3D): ``K`` discrete headings (paper: 4; 8 and 16 supported);
  actions *forward* (one lattice step along the heading), *turn left* and *turn right* (one
  heading step). The paper costs 10 per forward step of 10 cm and 30 per quarter turn; we keep
  the ratio: forward costs its length in metres, a quarter turn costs ``turn_cost_m`` (0.3 m),
  a heading step ``turn_cost_m * 4 / K``.

Two solvers give the same cost-to-go (bitwise; see :mod:`planner.bucket_dijkstra`):

* ``"numba"`` (the ``fast`` extra, used when numba is installed): Dijkstra with a bucket queue,
  compiled, on the implicit grid and lattice -- each edge's cost is computed when it is relaxed.
* ``"scipy"`` (always available): the graphs are built with numpy; the sparsity structure
  depends on the grid size alone, so it is cached, and each cycle only fills in the edge weights
  (``inf`` for blocked edges) and runs ``scipy.sparse.csgraph.dijkstra`` over the transposed
  graph.

The compiled solver may stop once the cells a planning cycle reads are final
(``final_cells``, which :class:`planner.evaluators.base.CycleContext` passes); the returned
:class:`Utility` finishes the rest, to the same bits, when ``cost_to_go`` or ``next_node`` is
first read.

The environment variable ``LAP_SOLVER`` (``numba`` or ``scipy``) overrides the default; every
public function also takes ``solver=``. Both run Dijkstra once, backwards from the goal. One
extra *virtual goal* node makes all goal cases a single-source problem:

* goal inside the map: the virtual node connects to the goal cell at cost 0;
* goal outside the map: it connects to every free border cell at the straight-line distance from
  that cell's centre to the goal. The paper feeds goals 1-5 m ahead; users give far goals, and
  this is the honest projection: beyond the map nothing is known, so the best guess is straight.

A goal in a thickened cell moves to the nearest free cell; a goal that cannot be reached from the
robot is reported (``Utility.reachable``), never raised.
"""

from __future__ import annotations

import math
import os
from contextvars import ContextVar
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from planner.grid import GridSpec, LocalMap, _kernels

__all__ = [
    "SOLVERS",
    "Utility",
    "cost_to_go_2d",
    "cost_to_go_3d",
    "cost_to_go_clearance",
    "default_solver",
    "extract_path",
    "move_penalty",
    "resolve_goal",
    "solver_info",
    "unseen_penalty",
]

SOLVERS = ("numba", "scipy")
"""The names of the two solvers (see the module docstring)."""
SOLVER_ENV = "LAP_SOLVER"
"""Environment variable that picks the default solver."""

# The 8 neighbour offsets (dy, dx); the first four are orthogonal.
_OFFSETS_8 = np.array([(0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)])


@dataclass(frozen=True)
class Goal:
    """Where Dijkstra starts: the requested goal resolved against the local map."""

    requested_xy_m: tuple[float, float]
    """The goal as given, world metres."""
    in_map: bool
    """The requested goal lies inside the map."""
    cell: tuple[int, int] | None
    """``(iy, ix)`` of the goal cell when in the map (after moving it out of a wall)."""
    moved_m: float
    """How far the goal was moved to the nearest free cell (0 if it was free)."""
    free_exists: bool
    """False when the map has no free cell at all."""


@dataclass(frozen=True)
class Utility:
    """A solved MDP: the cost-to-go of every state and the policy as predecessors.

    The compiled solver may return before the whole map is solved: once the cells one
    planning cycle looks up (``final_cells``) are final, the rest is finished on the first read
    of :attr:`cost_to_go` or :attr:`next_node` -- the same values to the bit as a solve run
    through, only later (see :mod:`planner.bucket_dijkstra`).
    """

    _cost: np.ndarray
    """:attr:`cost_to_go`, possibly not finished yet (final at ``final_cells``)."""
    _next: np.ndarray
    """:attr:`next_node`, possibly not finished yet."""
    goal: Goal
    kind: str
    """"2d", "clearance" or "3d"."""
    spec: GridSpec
    blocked: np.ndarray
    """(ny, nx) bool: the thickened cells, never expanded."""
    headings_rad: np.ndarray | None = None
    """(K,) heading of each 3-D layer, radians; None for 2-D."""
    solver: str = "scipy"
    """Which solver computed it (one of :data:`SOLVERS`)."""
    final_cells: np.ndarray | None = field(default=None, repr=False)
    """(ny, nx) bool: cells whose cost-to-go and successors (every heading) are final even
    before the solve is finished, and so are those of the cells on their optimal paths;
    None: every cell (the solve is finished)."""
    _unfinished: object = field(default=None, repr=False, compare=False)
    """The stopped solve (``planner.bucket_dijkstra.Unfinished``) or None."""

    @property
    def cost_to_go(self) -> np.ndarray:
        """(ny, nx) for 2-D or (K, ny, nx) for 3-D, metres of equivalent path; inf =
        wall/unreachable."""
        self.finish()
        return self._cost

    @property
    def next_node(self) -> np.ndarray:
        """(n_nodes,) the successor of each node on its optimal path (-1: none or the goal
        itself); node index = ``k * ny * nx + iy * nx + ix``; the virtual goal node is
        ``n_nodes``."""
        self.finish()
        return self._next

    def finish(self) -> None:
        """Solve the rest of the map now, if the solver stopped early (idempotent)."""
        if self._unfinished is not None:
            self._unfinished.finish()

    def cost_for(self, cells: np.ndarray) -> np.ndarray:
        """:attr:`cost_to_go`, valid at ``cells`` ((ny, nx) bool), without finishing the solve
        when those cells are final already (elsewhere its values may still be tentative)."""
        final = self.final_cells
        if final is None or cells is final or bool(final[cells].all()):
            return self._cost
        return self.cost_to_go

    def is_final_at(self, iy: int, ix: int) -> bool:
        """The cost-to-go and successors of cell ``(iy, ix)`` (every heading) are final."""
        return self.final_cells is None or bool(self.final_cells[iy, ix])

    @property
    def n_cells(self) -> int:
        return self.spec.n_cells * self.spec.n_cells

    def __getstate__(self) -> dict:
        """Pickled (a worker process, a deep copy) finished: the stopped solve stays here."""
        self.finish()
        return {**self.__dict__, "_unfinished": None, "final_cells": None}


# --------------------------------------------------------------------------------------------
# Solver choice
# --------------------------------------------------------------------------------------------
_compiled = None
"""planner.bucket_dijkstra once imported (importing numba takes ~0.3 s: only when needed)."""
_compiled_error: str | None = None
"""Why the compiled solver cannot be imported, once that was tried and failed."""


def _compiled_module():
    """planner.bucket_dijkstra, or None when numba is missing or broken (reason kept)."""
    global _compiled, _compiled_error
    if _compiled is None and _compiled_error is None:
        try:
            from planner import bucket_dijkstra
        except ImportError as exc:  # numba not installed, or not for this numpy
            _compiled_error = f"{type(exc).__name__}: {exc}"
        else:
            _compiled = bucket_dijkstra
    return _compiled


def default_solver() -> str:
    """``$LAP_SOLVER`` if set, else ``"numba"`` when numba imports, else ``"scipy"``; inside
    :func:`one_solver_per_cycle`, the choice made on entering it.

    Raises ``ValueError`` for an unknown name, or ``"numba"`` asked for but not importable.
    """
    fixed = _cycle_solver.get()
    if fixed is not None:
        return fixed
    raw = os.environ.get(SOLVER_ENV, "")
    key = (raw, _compiled_module())
    if _default_memo[0] == key:  # asked several times a cycle: decided once per setting
        return _default_memo[1]
    wanted = raw.strip().lower()
    if wanted:
        solver = _checked_solver(wanted, f"${SOLVER_ENV}")
    else:
        solver = "numba" if _compiled_module() is not None else "scipy"
    _default_memo[:] = [key, solver]
    return solver


_cycle_solver: ContextVar[str | None] = ContextVar("planner_cycle_solver", default=None)
"""The solver of the planner cycle running in this thread (None outside a cycle)."""


class one_solver_per_cycle:
    """Decide the solver once for what runs inside (one planner cycle): every stage asks
    :func:`default_solver` a dozen times a cycle, and reading the environment each time cost
    some 30 microseconds a cycle. Per thread (a context variable), nestable. A class, not a
    generator: entering and leaving cost a microsecond, not several."""

    __slots__ = ("_token",)

    def __enter__(self):
        self._token = _cycle_solver.set(default_solver())

    def __exit__(self, *exc):
        _cycle_solver.reset(self._token)


_default_memo: list = [None, None]
"""[($LAP_SOLVER, the compiled module), the solver they gave] of the last
:func:`default_solver` call that did not raise."""


def solver_info() -> dict:
    """What :func:`default_solver` picks and why: ``{"solver", "numba", "reason"}``."""
    solver = default_solver()
    module = _compiled_module()
    if os.environ.get(SOLVER_ENV, "").strip():
        reason = f"${SOLVER_ENV}={os.environ[SOLVER_ENV].strip()}"
    elif module is not None:
        reason = "numba is installed"
    else:
        reason = f"numba unavailable ({_compiled_error})"
    version = getattr(module.numba, "__version__", None) if module is not None else None
    return {"solver": solver, "numba": version, "reason": reason}


def _checked_solver(name: str | None, what: str = "solver") -> str:
    if name is None:
        return default_solver()
    if name not in SOLVERS:
        raise ValueError(f"{what} must be one of {', '.join(SOLVERS)}, got {name!r}")
    if name == "numba" and _compiled_module() is None:
        raise ValueError(
            f"{what} = 'numba' but numba cannot be imported ({_compiled_error}); "
            "install the fast extra: pip install '.[fast]'"
        )
    return name


# --------------------------------------------------------------------------------------------
# Goal handling
# --------------------------------------------------------------------------------------------
def resolve_goal(lmap: LocalMap, goal_xy) -> Goal:
    """Locate the goal in the map; a goal in a thickened cell moves to the nearest free cell."""
    gx, gy = float(goal_xy[0]), float(goal_xy[1])
    if not (np.isfinite(gx) and np.isfinite(gy)):
        raise ValueError(f"goal must be two finite numbers, got {goal_xy!r}")
    spec = lmap.spec
    iy, ix = spec.world_to_cell(gx, gy)
    inside = 0 <= iy < spec.n_cells and 0 <= ix < spec.n_cells
    if inside and not lmap.thickened[iy, ix]:  # the common case first: no pass over the map
        return Goal((gx, gy), True, (iy, ix), 0.0, True)
    if lmap.thickened.all():
        return Goal((gx, gy), False, None, 0.0, False)
    if not inside:
        return Goal((gx, gy), False, None, 0.0, True)
    free = ~lmap.thickened
    # The free cell whose centre is nearest to the goal point itself. Measured from the goal's
    # cell centre instead, lattice distances tie often and the tie would be broken by scan
    # order, so rotating or mirroring the world would move the goal somewhere else.
    # Offsets from the map centre, not world coordinates: a world far from the origin must not
    # round these distances (and so their ties) differently from the same scene near it.
    fy, fx = np.nonzero(free)
    dx, dy = spec.cell_centres_offsets(fy, fx)
    d = np.hypot(dx - (gx - spec.centre_xy_m[0]), dy - (gy - spec.centre_xy_m[1]))
    best = int(np.argmin(d))
    return Goal((gx, gy), True, (int(fy[best]), int(fx[best])), float(d[best]), True)


def _virtual_goal_weights(
    spec: GridSpec, goal: Goal, free: np.ndarray
) -> tuple[np.ndarray, tuple[float, float] | None]:
    """(ny*nx,) cost of the edge "cell -> virtual goal" (inf where there is no such edge), and
    (smallest, largest) of those costs (None: no edge)."""
    w = np.full(spec.shape, np.inf)
    if goal.cell is not None:
        w[goal.cell] = 0.0
        return w.reshape(-1), (0.0, 0.0)
    if goal.free_exists:
        border = np.zeros(spec.shape, dtype=bool)
        border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
        border &= free
        iy, ix = np.nonzero(border)
        dx, dy = spec.cell_centres_offsets(iy, ix)  # from the centre, as in resolve_goal
        gx, gy = goal.requested_xy_m
        costs = np.hypot(dx - (gx - spec.centre_xy_m[0]), dy - (gy - spec.centre_xy_m[1]))
        w[iy, ix] = costs
        if costs.size:
            return w.reshape(-1), (float(costs.min()), float(costs.max()))
    return w.reshape(-1), None


# --------------------------------------------------------------------------------------------
# 2-D graphs
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Graph2D:
    """CSR structure with exactly 8 entries per cell row (one per direction) + a virtual row.

    Entry ``(row r, direction k)`` is the transposed edge of the move ``r + offset_k -> r``;
    directions that leave the grid point back at ``r`` itself and always get weight ``inf``.
    The fixed width lets each cycle compute the weights with array slicing, no gathers.
    """

    indptr: np.ndarray
    indices: np.ndarray


@lru_cache(maxsize=8)
def _graph_2d(n: int) -> _Graph2D:
    iy, ix = np.divmod(np.arange(n * n), n)
    cols = np.empty((n * n, 8), dtype=np.int32)
    for k, (dy, dx) in enumerate(_OFFSETS_8):  # 8 directions, not a loop over cells
        sy, sx = iy + dy, ix + dx
        ok = (sy >= 0) & (sy < n) & (sx >= 0) & (sx < n)
        cols[:, k] = np.where(ok, sy * n + sx, iy * n + ix)
    n_nodes = n * n
    indptr = np.concatenate([np.arange(0, 8 * n_nodes + 1, 8), [8 * n_nodes + n_nodes]])
    indices = np.concatenate([cols.reshape(-1), np.arange(n_nodes, dtype=np.int32)])
    return _Graph2D(indptr=indptr.astype(np.int32), indices=indices.astype(np.int32))


def _edge_weights_2d(free: np.ndarray, cell_m: float, penalty: np.ndarray | None) -> np.ndarray:
    """(ny * nx * 8,) weights of the transposed 8-connected moves into every cell.

    A move is passable when source and target are free and, for a diagonal, both corner cells
    too (no cutting the corner of a thickened cell). ``penalty`` (ny, nx, dimensionless)
    multiplies the cost of moves *into* a cell by ``1 + penalty`` (DCEF).
    """
    n = free.shape[0]
    fp = np.zeros((n + 2, n + 2), dtype=bool)
    fp[1:-1, 1:-1] = free
    out = np.empty((n, n, 8))
    for k, (dy, dx) in enumerate(_OFFSETS_8):
        src = fp[1 + dy : 1 + dy + n, 1 + dx : 1 + dx + n]
        corner_a = fp[1 + dy : 1 + dy + n, 1 : 1 + n]
        corner_b = fp[1 : 1 + n, 1 + dx : 1 + dx + n]
        step = float(np.hypot(dy, dx))
        cost = step * cell_m if penalty is None else step * cell_m * (1.0 + penalty)
        out[:, :, k] = np.where(free & src & corner_a & corner_b, cost, np.inf)
    return out.reshape(-1)


def _solve(indptr, indices, data, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    graph = sparse.csr_matrix((data, indices, indptr), shape=(n_nodes + 1, n_nodes + 1))
    dist, pred = dijkstra(graph, directed=True, indices=n_nodes, return_predecessors=True)
    # Predecessor in the transposed graph = successor on the path to the goal.
    pred = np.where(pred == n_nodes, -1, pred)
    pred[pred < 0] = -1
    return dist[:n_nodes], pred[:n_nodes]


def _grid_step_costs(cell_m: float) -> np.ndarray:
    """(8,) metres of a move along each of ``_OFFSETS_8``, as ``_edge_weights_2d`` computes it."""
    return np.array(_grid_step_tuple(cell_m))


@lru_cache(maxsize=8)
def _grid_step_tuple(cell_m: float) -> tuple[float, ...]:
    return tuple(float(np.hypot(dy, dx)) * cell_m for dy, dx in _OFFSETS_8)


def _cost_to_go_2d_weighted(
    lmap: LocalMap,
    goal_xy,
    penalty: tuple[np.ndarray | None, float],
    kind: str,
    solver: str,
    final_cells: np.ndarray | None = None,
) -> Utility:
    """``penalty``: (per cell or None, its largest value), from :func:`move_penalty`."""
    spec = lmap.spec
    n = spec.n_cells
    blocked = lmap.thickened
    free = ~blocked
    goal = resolve_goal(lmap, goal_xy)
    seed, seed_range = _virtual_goal_weights(spec, goal, free)
    per_cell, largest = penalty
    solved = None
    unfinished = None
    if solver == "numba":
        step_m = _grid_step_costs(spec.cell_m)
        solved = _compiled_module().solve_grid(
            free, step_m, per_cell, seed, final_cells, penalty_max=largest, seed_range=seed_range
        )
        if solved is not None:
            solved, unfinished = solved[:2], solved[2]
    if solved is None:  # scipy asked for, or costs unfit for buckets
        solver = "scipy"
        g = _graph_2d(n)
        data = np.concatenate([_edge_weights_2d(free, spec.cell_m, per_cell), seed])
        solved = _solve(g.indptr, g.indices, data, n * n)
    dist, nxt = solved
    # A view: finishing the solve fills it in place. Neither solver enters a thickened cell
    # (no move into one, no seed in one), so those stay inf.
    dist = dist.reshape(spec.shape)
    final = None if unfinished is None else final_cells
    return Utility(dist, nxt, goal, kind, spec, blocked, None, solver, final, unfinished)


def unseen_penalty(lmap: LocalMap, unseen_factor: float) -> np.ndarray | None:
    """(ny, nx) extra cost per metre (dimensionless) of moving into cells the scan has not
    seen: ``unseen_factor - 1`` there, 0 elsewhere; None when the factor is 1 (the paper's map,
    in which everything but the walls is free alike)."""
    _check_unseen_factor(unseen_factor)
    if unseen_factor == 1.0:
        return None
    # (f - 1) * 1.0 where unseen and (f - 1) * 0.0 = +0.0 where seen, in one pass.
    return np.where(lmap.seen, 0.0, unseen_factor - 1.0)


def _check_unseen_factor(unseen_factor: float) -> None:
    if not (np.isfinite(unseen_factor) and unseen_factor >= 1.0):
        raise ValueError(f"unseen cost factor must be >= 1, got {unseen_factor!r}")


def move_penalty(
    lmap: LocalMap,
    unseen_factor: float,
    clearance: tuple[float, float] | None = None,
    solver: str | None = None,
) -> tuple[np.ndarray | None, float]:
    """(penalty (ny, nx) dimensionless or None, its largest value): a move into a cell costs
    ``1 + penalty`` times its length. ``clearance`` = (a per metre, theta_m): DCEF's
    ``a * max(0, theta - clearance)``; plus :func:`unseen_penalty`. None when neither applies.
    The compiled path computes the same bits in one pass, its largest value on the way."""
    _check_unseen_factor(unseen_factor)
    seen = lmap.seen if unseen_factor != 1.0 else None
    if clearance is None and seen is None:
        return None, 0.0
    if _checked_solver(solver) == "numba":
        return _compiled_module().move_penalty(
            lmap.distance_m, seen, clearance, unseen_factor - 1.0
        )
    penalty = unseen_penalty(lmap, unseen_factor)
    if clearance is not None:
        a, theta_m = clearance
        capped = np.minimum(lmap.distance_m, theta_m)  # inf-safe; centre-to-wall distance
        near = a * np.maximum(0.0, theta_m - capped)  # (ny, nx), dimensionless
        penalty = near if penalty is None else near + penalty
    return penalty, float(penalty.max())


def cost_to_go_2d(
    lmap: LocalMap,
    goal_xy,
    *,
    unseen_factor: float = 1.0,
    solver: str | None = None,
    final_cells: np.ndarray | None = None,
) -> Utility:
    """DEF2D's utility: 8-connected shortest distance (metres) to the goal around thickened walls.

    ``unseen_factor``: a move into a cell the scan has not seen costs this many times its
    length (1: the paper's map; see :func:`unseen_penalty`). ``solver``: one of
    :data:`SOLVERS`, default :func:`default_solver`.
    ``final_cells`` ((ny, nx) bool): return as soon as these cells are final, the rest solved
    on first access to the result's ``cost_to_go`` / ``next_node`` (compiled solver only;
    None: solve it all now).
    """
    solver = _checked_solver(solver)
    penalty = move_penalty(lmap, unseen_factor, solver=solver)
    return _cost_to_go_2d_weighted(lmap, goal_xy, penalty, "2d", solver, final_cells)


def cost_to_go_clearance(
    lmap: LocalMap,
    goal_xy,
    *,
    a: float = 10.0,
    theta_m: float = 0.6,
    unseen_factor: float = 1.0,
    solver: str | None = None,
    final_cells: np.ndarray | None = None,
) -> Utility:
    """DCEF's utility: path length weighted by ``1 + a * max(0, theta_m - clearance)`` (metres).

    ``a`` is in 1/m (the paper's 10); ``theta_m`` is the clearance (cell to nearest wall cell)
    above which the robot "has enough clearance" (the paper's 60 cm). See the module docstring.
    ``unseen_factor`` adds ``unseen_factor - 1`` to the weight of unseen cells.
    ``final_cells`` ((ny, nx) bool): return as soon as these cells are final, the rest solved
    on first access to the result's ``cost_to_go`` / ``next_node`` (compiled solver only;
    None: solve it all now).
    """
    if not (np.isfinite(a) and a >= 0 and np.isfinite(theta_m) and theta_m >= 0):
        raise ValueError(f"clearance reward needs a >= 0 and theta_m >= 0, got {a=} {theta_m=}")
    solver = _checked_solver(solver)
    penalty = move_penalty(lmap, unseen_factor, (a, theta_m), solver)
    return _cost_to_go_2d_weighted(lmap, goal_xy, penalty, "clearance", solver, final_cells)


# --------------------------------------------------------------------------------------------
# 3-D graph
# --------------------------------------------------------------------------------------------
def heading_offsets(k: int) -> np.ndarray:
    """(K, 2) lattice step ``(dy, dx)`` of a forward move for each of ``K`` headings.

    K = 4: the 4 axis steps; K = 8: adds the diagonals; K = 16: adds the (1, 2) "knight" steps,
    whose directions are 26.6 deg off the axes -- the closest lattice steps to 22.5 deg.
    """
    if k not in (4, 8, 16):
        raise ValueError(f"DEF3D supports K = 4, 8 or 16 orientations, got {k}")
    # Candidate lattice steps: primitive (dy, dx) with |dy|, |dx| <= 2; each heading takes the
    # step whose direction is closest to it (exact for K = 4 and 8).
    cand = np.array([(dy, dx) for dy in range(-2, 3) for dx in range(-2, 3) if np.gcd(dy, dx) == 1])
    cand_angle = np.arctan2(cand[:, 0], cand[:, 1])
    angles = 2.0 * np.pi * np.arange(k) / k
    diff = np.abs(np.angle(np.exp(1j * (angles[:, None] - cand_angle[None, :]))))
    return cand[np.argmin(diff, axis=1)].astype(np.int64)


@dataclass(frozen=True)
class _Graph3D:
    indptr: np.ndarray
    indices: np.ndarray
    fwd_cells: (
        np.ndarray
    )  # (n_fwd, 4) cells that must be free for a forward move (src, dst, 2 swept)
    fwd_len_cells: np.ndarray
    order: np.ndarray  # permutation from construction order to CSR order
    fwd_dst: np.ndarray  # (n_fwd,) the cell a forward move lands on
    n_fwd: int
    n_real: int


def _swept_offsets(dy: int, dx: int) -> np.ndarray:
    """(4, 2) cells (relative to the source) a forward lattice step passes through.

    The segment between the two cell centres is sampled finely; points on a cell boundary count
    for both cells (a diagonal step needs both corner cells free). Padded to 4 with the target.
    """
    t = np.linspace(0.0, 1.0, 81)[:, None]
    pts = t * np.array([dy, dx], dtype=float)
    cells = set()
    for eps in ((1e-6, 1e-6), (1e-6, -1e-6), (-1e-6, 1e-6), (-1e-6, -1e-6)):
        for c in np.floor(pts + 0.5 + np.array(eps)).astype(int):
            cells.add((int(c[0]), int(c[1])))
    cells = sorted(cells, key=lambda c: (abs(c[0]) + abs(c[1]), c))
    if len(cells) > 4:
        raise AssertionError(f"step {(dy, dx)} sweeps {len(cells)} cells")
    cells += [(dy, dx)] * (4 - len(cells))
    return np.array(cells)


@lru_cache(maxsize=8)
def _graph_3d(n: int, k: int) -> _Graph3D:
    n_cells = n * n
    iy, ix = np.divmod(np.arange(n_cells), n)
    steps = heading_offsets(k)
    rows, cols, swept = [], [], []
    lengths = []
    for h, (dy, dx) in enumerate(steps):  # K iterations over headings, not over cells
        sy, sx = iy - dy, ix - dx  # a forward move from (sy, sx) lands on (iy, ix)
        rel = _swept_offsets(int(dy), int(dx))
        cy = sy[:, None] + rel[None, :, 0]
        cx = sx[:, None] + rel[None, :, 1]
        ok = ((cy >= 0) & (cy < n) & (cx >= 0) & (cx < n)).all(axis=1)
        rows.append(h * n_cells + (iy * n + ix)[ok])
        cols.append(h * n_cells + (sy * n + sx)[ok])
        swept.append((cy * n + cx)[ok])
        lengths.append(np.full(int(ok.sum()), np.hypot(dy, dx)))
    f_rows = np.concatenate(rows)
    f_cols = np.concatenate(cols)
    fwd_cells = np.concatenate(swept)
    fwd_len = np.concatenate(lengths)
    # Turns: (h, c) -> (h +- 1, c); transposed entry row = (h +- 1, c), col = (h, c).
    h_idx, c_idx = np.divmod(np.arange(k * n_cells), n_cells)
    t_rows = np.concatenate(
        [((h_idx + 1) % k) * n_cells + c_idx, ((h_idx - 1) % k) * n_cells + c_idx]
    )
    t_cols = np.concatenate([np.arange(k * n_cells)] * 2)
    all_rows = np.concatenate([f_rows, t_rows])
    all_cols = np.concatenate([f_cols, t_cols])
    order = np.lexsort((all_cols, all_rows))
    n_nodes = k * n_cells
    counts = np.bincount(all_rows, minlength=n_nodes)
    indptr = np.concatenate([[0], np.cumsum(counts), [all_rows.size + n_nodes]])
    indices = np.concatenate([all_cols[order], np.arange(n_nodes)])
    return _Graph3D(
        indptr=indptr.astype(np.int32),
        indices=indices.astype(np.int32),
        fwd_cells=fwd_cells,
        fwd_len_cells=fwd_len,
        order=order,
        fwd_dst=f_rows % n_cells,
        n_fwd=f_rows.size,
        n_real=all_rows.size,
    )


@lru_cache(maxsize=4)
def _lattice_moves(k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps (K, 2), swept cells (K, 4, 2), step lengths in cells (K,)) of the K headings."""
    steps = heading_offsets(k)
    swept = np.stack([_swept_offsets(int(dy), int(dx)) for dy, dx in steps])
    return steps, swept, np.hypot(steps[:, 0], steps[:, 1]).astype(float)


def cost_to_go_3d(
    lmap: LocalMap,
    goal_xy,
    *,
    k: int = 4,
    turn_cost_m: float = 0.3,
    unseen_factor: float = 1.0,
    solver: str | None = None,
    final_cells: np.ndarray | None = None,
) -> Utility:
    """DEF3D's utility over (heading, cell): forward steps cost metres, turns ``turn_cost_m``.

    ``turn_cost_m`` is the cost of a quarter turn (the paper: 30 against 10 per 10 cm forward
    step, i.e. 0.3 m); a heading step of ``2 pi / K`` costs ``turn_cost_m * 4 / K``. The goal is
    reached in any heading. Layer ``h`` of the result is heading ``2 pi h / K`` (0 = +x).
    A forward step into a cell the scan has not seen costs ``unseen_factor`` times its length.
    ``final_cells`` ((ny, nx) bool): return as soon as every heading of these cells is final,
    the rest solved on first access to the result's ``cost_to_go`` / ``next_node`` (compiled
    solver only; None: solve it all now).
    """
    if not (np.isfinite(turn_cost_m) and turn_cost_m >= 0):
        raise ValueError(f"turn cost must be >= 0, got {turn_cost_m!r}")
    heading_offsets(k)  # validates k
    solver = _checked_solver(solver)
    spec = lmap.spec
    n = spec.n_cells
    blocked = lmap.thickened
    free = ~blocked
    goal = resolve_goal(lmap, goal_xy)
    seed, seed_range = _virtual_goal_weights(spec, goal, free)
    turn_step_m = turn_cost_m * 4.0 / k
    solved = None
    unfinished = None
    penalty, largest = move_penalty(lmap, unseen_factor, solver=solver)
    if solver == "numba":
        steps, swept, length_cells = _lattice_moves(k)
        forward_m = length_cells * spec.cell_m  # as the scipy path's fwd_cost
        solved = _compiled_module().solve_lattice(
            free, steps, swept, forward_m, turn_step_m, seed, penalty, final_cells,
            penalty_max=largest, seed_range=seed_range,
        )  # fmt: skip
        if solved is not None:
            solved, unfinished = solved[:2], solved[2]
    if solved is None:  # scipy asked for, or costs unfit for buckets (a turn cost of 0)
        solver = "scipy"
        solved = _lattice_scipy(free.reshape(-1), seed, n, k, spec.cell_m, turn_step_m, penalty)
    # A view: finishing the solve fills it in place; thickened cells stay inf (as in 2-D).
    dist = solved[0].reshape(k, n, n)
    headings = 2.0 * np.pi * np.arange(k) / k
    final = None if unfinished is None else final_cells
    return Utility(dist, solved[1], goal, "3d", spec, blocked, headings, solver, final, unfinished)


def _lattice_scipy(
    free: np.ndarray,
    seed: np.ndarray,
    n: int,
    k: int,
    cell_m: float,
    turn_step_m: float,
    penalty: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(dist (K*n*n,), successor (K*n*n,)) on the lattice by scipy; ``free`` (n*n,) bool;
    ``penalty`` (n, n) or None multiplies a forward move into a cell by ``1 + penalty``."""
    g = _graph_3d(n, k)
    n_cells = n * n
    fwd_ok = free[g.fwd_cells].all(axis=1)
    fwd_cost = np.where(fwd_ok, g.fwd_len_cells * cell_m, np.inf)
    if penalty is not None:
        fwd_cost = fwd_cost * (1.0 + penalty.reshape(-1)[g.fwd_dst])
    turn_cost = np.full(g.n_real - g.n_fwd, turn_step_m)
    # Turning in place is allowed only where the robot may stand.
    cell_of_turn = np.tile(np.arange(k * n_cells) % n_cells, 2)
    turn_cost = np.where(free[cell_of_turn], turn_cost, np.inf)
    data_unsorted = np.concatenate([fwd_cost, turn_cost])
    data = np.concatenate([data_unsorted[g.order], np.tile(seed, k)])
    return _solve(g.indptr, g.indices, data, k * n_cells)


# --------------------------------------------------------------------------------------------
# Paths
# --------------------------------------------------------------------------------------------
def extract_path(
    utility: Utility, start_xy, *, start_heading_rad: float | None = None
) -> np.ndarray:
    """(M, 2) world positions of the cell centres on the optimal path from ``start_xy``.

    Follows the policy (successor nodes) from the start cell until the goal; empty when the start
    is outside the map or the goal is unreachable from it. A start inside the thickened zone
    joins the policy at the nearest expanded cell. For a 3-D utility the path starts in the
    layer closest to ``start_heading_rad`` and consecutive duplicate cells (turns) are merged.
    The walk visits at most every node once: its length is the path's, not the map's.
    """
    spec = utility.spec
    if math.isfinite(start_xy[0]) and math.isfinite(start_xy[1]):
        iy, ix = spec.world_to_cell(start_xy[0], start_xy[1])
    else:
        iy, ix = (int(i) for i in spec.world_to_cells(start_xy[0], start_xy[1]))
    if not (0 <= iy < spec.n_cells and 0 <= ix < spec.n_cells):
        return np.zeros((0, 2))
    n_cells = utility.n_cells
    node = iy * spec.n_cells + ix
    # A start whose cell is final already (an unfinished solve's needed cells) needs no
    # more: the path from an expanded cell runs through cells settled before it, final too.
    cost = utility._cost if utility.is_final_at(iy, ix) else utility.cost_to_go
    if cost.ndim == 3:
        k = cost.shape[0]
        if start_heading_rad is None:
            layer = int(np.argmin(cost[:, iy, ix]))
        else:
            layer = int(np.rint(start_heading_rad / (2 * np.pi / k))) % k
        node += layer * n_cells
    flat_cost = cost.reshape(-1)
    next_node = utility._next
    if not np.isfinite(flat_cost[node]):  # not expanded: the nearest expanded cell, anywhere
        flat_cost, next_node = utility.cost_to_go.reshape(-1), utility.next_node
    prefix = []
    if not np.isfinite(flat_cost[node]) and not utility.blocked[iy, ix]:
        return np.zeros((0, 2))  # free but cut off from the goal
    if not np.isfinite(flat_cost[node]):
        # The start is inside the thickened zone (never expanded): the path begins at the
        # robot and joins the policy at the nearest expanded cell of the same layer.
        layer_base = node - node % n_cells
        finite = np.flatnonzero(np.isfinite(flat_cost[layer_base : layer_base + n_cells]))
        if finite.size == 0:
            return np.zeros((0, 2))
        fy, fx = np.divmod(finite, spec.n_cells)
        nearest = int(np.argmin((fy - iy) ** 2 + (fx - ix) ** 2))
        node = layer_base + int(finite[nearest])
        prefix = [(float(start_xy[0]), float(start_xy[1]))]
    if _kernels(None) is not None:  # the same walk and centres, compiled
        from planner.lookup_kernels import policy_path

        path = policy_path(next_node, node, spec)
    else:
        cells = [node % n_cells]
        for _ in range(flat_cost.size):
            node = int(next_node[node])
            if node < 0:
                break
            cell = node % n_cells
            if cell != cells[-1]:
                cells.append(cell)
        cy, cx = np.divmod(np.asarray(cells), spec.n_cells)
        wx, wy = spec.cells_to_world(cy, cx)
        path = np.stack([wx, wy], axis=1)
    return np.concatenate([np.array(prefix).reshape(-1, 2), path]) if prefix else path
