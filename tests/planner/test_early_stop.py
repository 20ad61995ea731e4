"""The compiled solver stopped once the cells a cycle looks up are final, and finished later.

A solve with ``final_cells`` returns as soon as every one of those cells (every heading of
each) is final; reading ``cost_to_go`` or ``next_node`` then finishes it. Against the same
solve run through, on random maps, goals, penalties and sets of cells:

- before finishing, the costs and successors of those cells are already the final ones, and
  so is the path from a start among them;
- after finishing, both arrays are the run-through's bit for bit (successors included: the
  finished solve replays exactly the events of the uninterrupted one), from any thread.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from planner.config import PlannerConfig
from planner.controller import LocalPlanner
from planner.evaluators.base import get_evaluator
from planner.grid import GridSpec, LocalMap, wall_distance
from planner.interpolation import sample_cost, sample_cost_3d, stencil_cells
from planner.utility import (
    cost_to_go_2d,
    cost_to_go_3d,
    cost_to_go_clearance,
    extract_path,
    solver_info,
)
from tests.planner.segment_world import box, cast

pytestmark = pytest.mark.skipif(
    solver_info()["numba"] is None, reason="numba is not installed (the fast extra)"
)

SETTINGS = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
CELL_M = 0.1


def random_map(seed: int, n: int) -> LocalMap:
    """An n x n map of 0.1 m cells with random blobs of walls, thickened by 0.15 m."""
    rng = np.random.default_rng(seed)
    wall = rng.random((n, n)) < rng.uniform(0.0, 0.08)
    spec = GridSpec.centred((0.0, 0.0), size_m=n * CELL_M, cell_m=CELL_M)
    radius = 0.15
    if not wall.any():
        return LocalMap(
            spec,
            wall,
            np.full((n, n), np.inf),
            wall.copy(),
            np.full((n, n), np.inf),
            radius,
            0.0,
            np.zeros((0, 2)),
        )
    distance = wall_distance(wall, CELL_M)
    thickened = wall | (distance < radius)
    return LocalMap(
        spec, wall, distance, thickened, distance - radius, radius, 0.0, np.zeros((0, 2))
    )


def solve(kind: str, lmap: LocalMap, goal, cells):
    if kind == "2d":
        return cost_to_go_2d(lmap, goal, solver="numba", final_cells=cells)
    if kind == "clearance":
        return cost_to_go_clearance(lmap, goal, solver="numba", final_cells=cells)
    return cost_to_go_3d(lmap, goal, k=int(kind[2:]), solver="numba", final_cells=cells)


def around_centre(n: int, reach_cells: int, rng) -> np.ndarray:
    """(n, n) bool: a random share of the cells within ``reach_cells`` of the centre, always
    with the centre's own cell (where a robot would stand)."""
    iy, ix = np.indices((n, n))
    c = n // 2
    near = (np.abs(iy - c) <= reach_cells) & (np.abs(ix - c) <= reach_cells)
    cells = near & (rng.random((n, n)) < rng.uniform(0.05, 1.0))
    cells[c, c] = True
    return cells


@SETTINGS
@given(
    seed=st.integers(0, 2**31 - 1),
    n=st.integers(8, 60),
    kind=st.sampled_from(["2d", "clearance", "3d4", "3d8", "3d16"]),
    reach_cells=st.integers(0, 30),
    goal_outside=st.booleans(),
)
def test_an_early_stop_is_final_in_its_box_and_finishes_to_the_same_bits(
    seed, n, kind, reach_cells, goal_outside
):
    lmap = random_map(seed, n)
    rng = np.random.default_rng(seed + 1)
    half = lmap.spec.half_size_m
    if goal_outside:
        goal = (half + rng.uniform(0.1, 4.0), rng.uniform(-half - 2, half + 2))
    else:
        goal = tuple(rng.uniform(-half, half, 2))
    box_cells = around_centre(n, reach_cells, rng)
    full = solve(kind, lmap, goal, None)
    early = solve(kind, lmap, goal, box_cells)
    assert full.final_cells is None
    layers = early._cost.reshape(-1, n, n)
    full_layers = full.cost_to_go.reshape(-1, n, n)
    assert_array_equal(layers[:, box_cells], full_layers[:, box_cells])
    nodes = np.flatnonzero(np.broadcast_to(box_cells, layers.shape).reshape(-1))
    assert_array_equal(early._next[nodes], full.next_node[nodes])
    # The path from the robot (the centre) needs no finishing and is the run-through's.
    heading = float(rng.uniform(-np.pi, np.pi))
    path_before = extract_path(early, (0.0, 0.0), start_heading_rad=heading)
    assert_array_equal(path_before, extract_path(full, (0.0, 0.0), start_heading_rad=heading))
    # Reading the whole field finishes the solve: the same bits, successors included.
    assert_array_equal(early.cost_to_go, full.cost_to_go)
    assert_array_equal(early.next_node, full.next_node)
    assert early._unfinished is None or early._unfinished.finished


def test_a_stopped_solve_really_stops_early_and_finishes_once_from_many_threads():
    lmap = random_map(3, 100)
    goal = (4.0, 0.5)
    full = cost_to_go_3d(lmap, goal, k=8, solver="numba")
    early = cost_to_go_3d(
        lmap, goal, k=8, solver="numba", final_cells=around_centre(100, 5, np.random.default_rng(0))
    )
    assert early._unfinished is not None and not early._unfinished.finished
    # Far from the box, some reachable cells are not final yet.
    assert np.isfinite(full.cost_to_go).sum() > np.isfinite(early._cost).sum()
    results = []
    threads = [
        threading.Thread(target=lambda: results.append(early.cost_to_go.copy())) for _ in range(4)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        assert_array_equal(r, full.cost_to_go)
    assert_array_equal(early.next_node, full.next_node)
    assert early._unfinished.finished


def test_cost_for_finishes_only_for_cells_that_are_not_final():
    lmap = random_map(5, 80)
    cells = around_centre(80, 6, np.random.default_rng(2))
    early = cost_to_go_2d(lmap, (3.5, -0.5), solver="numba", final_cells=cells)
    assert early._unfinished is not None
    early.cost_for(cells)
    early.cost_for(cells & (np.random.default_rng(3).random(cells.shape) < 0.5))  # a subset
    assert not early._unfinished.finished
    more = cells.copy()
    more[0, 0] = True
    early.cost_for(more)
    assert early._unfinished.finished


@pytest.mark.parametrize("evaluator", ["def2d", "pfef", "dcef", "def3d"])
@pytest.mark.parametrize("fill_near_walls", [False, True])
def test_a_cycle_decides_the_same_as_with_the_utility_solved_in_full(evaluator, fill_near_walls):
    # A room with boxes; the robot starts close to one (its lookups touch thickened cells).
    segments = np.vstack(
        [box(-4, -4, 4, 4), box(0.5, -0.4, 0.9, 0.4), box(1.5, 0.6, 2.0, 1.6), box(-2, -1, -1, 1)]
    )
    cfg = PlannerConfig(fill_near_walls=fill_near_walls)
    stopped = 0
    for pose in [(0.0, 0.0, 0.1), (0.1, -0.2, -0.5), (1.2, 0.0, 1.2)]:
        scan = cast(segments, pose)
        args = (scan, pose, (0.3, 0.1), (3.0, 0.2))
        planner = LocalPlanner(config=cfg, evaluator=evaluator)
        ctx, batch = planner._shared_cycle(*args)
        assert ctx.lookup_cells is not None
        early = planner._decide(get_evaluator(evaluator), evaluator, ctx, batch)
        stopped += not early.utility._unfinished.finished if early.utility._unfinished else 0
        ctx.state_offsets = None  # unknown states: the utility is solved in full first
        ctx.cache.clear()
        full = planner._decide(get_evaluator(evaluator), evaluator, ctx, batch)
        assert full.utility.final_cells is None
        assert_array_equal(early.scores, full.scores)
        assert early.command == full.command
        assert_array_equal(early.path_xy, full.path_xy)
        assert_array_equal(early.utility.cost_to_go, full.utility.cost_to_go)
    assert stopped > 0  # the cycle did decide from a solve stopped early


def test_a_stopped_utility_pickles_and_copies_finished():
    import copy
    import pickle

    lmap = random_map(11, 90)
    full = cost_to_go_2d(lmap, (-3.0, 2.0), solver="numba")
    for clone in (
        lambda u: pickle.loads(pickle.dumps(u)),
        copy.deepcopy,
    ):
        cells = around_centre(90, 4, np.random.default_rng(4))
        early = cost_to_go_2d(lmap, (-3.0, 2.0), solver="numba", final_cells=cells)
        assert early._unfinished is not None and not early._unfinished.finished
        other = clone(early)
        assert other.final_cells is None and other._unfinished is None
        assert_array_equal(other.cost_to_go, full.cost_to_go)
        assert_array_equal(other.next_node, full.next_node)
        assert_array_equal(early.cost_to_go, full.cost_to_go)


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), n_points=st.integers(0, 300), k=st.sampled_from([4, 8]))
def test_stencil_cells_are_every_cell_a_lookup_reads(seed, n_points, k):
    rng = np.random.default_rng(seed)
    lmap = random_map(seed, 40)
    half = lmap.spec.half_size_m
    dx = rng.uniform(-half - 0.3, half + 0.3, n_points)
    dy = rng.uniform(-half - 0.3, half + 0.3, n_points)
    theta = rng.uniform(-7, 7, n_points)
    cells = stencil_cells(lmap, dx, dy)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("LAP_SOLVER", "scipy")
        assert_array_equal(stencil_cells(lmap, dx, dy), cells)  # the numpy path's cells
    # Whatever lies outside the cells cannot change a lookup at the points or at the centre.
    grid = rng.uniform(0, 10, (k, 40, 40))
    grid[:, rng.random((40, 40)) < 0.2] = np.inf
    garbage = np.where(cells, grid, rng.uniform(-100, 100, grid.shape))
    px, py, pt = np.append(dx, 0.0), np.append(dy, 0.0), np.append(theta, 0.3)
    assert_array_equal(sample_cost(garbage[0], lmap, px, py), sample_cost(grid[0], lmap, px, py))
    assert_array_equal(
        sample_cost_3d(garbage, lmap, px, py, pt), sample_cost_3d(grid, lmap, px, py, pt)
    )
