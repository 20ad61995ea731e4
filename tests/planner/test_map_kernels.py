"""The compiled kernels (planner.map_kernels, arc_kernels, lookup_kernels) against numpy/scipy.

Every kernel claims the same bits as its counterpart: scipy's exact distance transform, the
KD-tree distances near the thickening threshold and to arbitrary points, the seen layer, the
first blocked sample of every arc, the projected arcs and the cost-to-go lookups. On random scans (any beam count and field of view, NaN / inf
/ short readings, any pose) and random wall masks (full of equidistant ties) both paths must
agree exactly, not to a tolerance.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal
from scipy import ndimage

from planner.dynamics import RobotModel, dynamic_window, first_blocked_distance, rollout
from planner.evaluators.base import sample_cost, sample_cost_3d
from planner.evaluators.pfef import distance_to_polyline
from planner.grid import LocalMap, Scan, wall_distance
from planner.utility import cost_to_go_2d, cost_to_go_3d, extract_path, solver_info

pytestmark = pytest.mark.skipif(
    solver_info()["numba"] is None, reason="numba is not installed (the fast extra)"
)

SETTINGS = settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True
)
RADIUS_M = 0.25


@st.composite
def scans(draw) -> tuple[Scan, tuple[float, float, float]]:
    """A random scan and pose: walls at random ranges, gaps, invalid readings."""
    n = draw(st.integers(1, 400))
    fov = draw(st.sampled_from([np.pi, 1.5 * np.pi, 2.0 * np.pi - 1e-3]))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    ranges = rng.uniform(0.05, 9.0, n)
    # Smooth stretches (walls) and jumps, plus invalid readings of every kind.
    ranges = np.where(rng.random(n) < 0.5, np.repeat(ranges[::7], 7)[:n], ranges)
    bad = rng.random(n)
    ranges[bad < 0.05] = np.nan
    ranges[(bad >= 0.05) & (bad < 0.1)] = np.inf
    ranges[(bad >= 0.1) & (bad < 0.12)] = 8.0  # at range_max: a miss
    scan = Scan.uniform(
        ranges,
        angle_min_rad=-0.5 * fov,
        angle_increment_rad=fov / max(n - 1, 1),
        range_max_m=8.0,
        range_min_m=0.1,
    )
    pose = (rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-4, 4))
    return scan, pose


def both_maps(scan, pose) -> tuple[LocalMap, LocalMap]:
    """The map of ``scan`` built by the numpy/scipy path and by the compiled one."""
    maps = []
    for solver in ("scipy", "numba"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("LAP_SOLVER", solver)
            lmap = LocalMap.from_scan(scan, pose, robot_radius_m=RADIUS_M, margin_m=0.1)
            lmap.seen  # noqa: B018 -- computed (and cached) under this solver
        maps.append(lmap)
    return maps[0], maps[1]


@SETTINGS
@given(data=st.data())
def test_distance_transform_is_scipys_bit_for_bit(data):
    n = data.draw(st.integers(1, 60))
    m = data.draw(st.integers(1, 60))
    density = data.draw(st.sampled_from([0.002, 0.02, 0.2, 0.7]))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    wall = rng.random((n, m)) < density
    wall[rng.integers(n), rng.integers(m)] = True
    expected = ndimage.distance_transform_edt(~wall, sampling=0.1)
    assert_array_equal(wall_distance(wall, 0.1, solver="numba"), expected)
    assert_array_equal(wall_distance(wall, 0.1, solver="scipy"), expected)


@SETTINGS
@given(case=scans())
def test_maps_are_the_same_bits_in_both_paths(case):
    scan, pose = case
    ref, fast = both_maps(scan, pose)
    for layer in ("wall", "distance_m", "thickened", "clearance_m", "seen"):
        assert_array_equal(getattr(fast, layer), getattr(ref, layer), err_msg=layer)
    for points in ("endpoints_xy_m", "wall_points_m"):
        assert_array_equal(getattr(fast, points), getattr(ref, points), err_msg=points)
        assert getattr(fast, points).shape == getattr(ref, points).shape


@SETTINGS
@given(case=scans(), data=st.data())
def test_point_distances_and_blocked_arcs_are_the_same_in_both_paths(case, data):
    scan, pose = case
    ref, fast = both_maps(scan, pose)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    dx, dy = rng.uniform(-5.5, 5.5, (2, 300))  # some outside the 10 m map
    below = data.draw(st.sampled_from([0.0, 0.3, 0.35, 1.0, 4.0]))
    assert_array_equal(
        fast.point_distance(dx, dy, below_m=below, solver="numba"),
        ref.point_distance(dx, dy, below_m=below, solver="scipy"),
    )
    v = np.append(rng.uniform(-0.2, 0.8, 60), 0.0)
    w = np.append(rng.uniform(-2.0, 2.0, 60), 0.5)
    step = data.draw(st.sampled_from([0.02, 0.05]))
    threshold = data.draw(st.sampled_from([0.0, 0.25, 0.35]))
    got, expected = (
        first_blocked_distance(
            lmap, pose[2], v, w, lookahead_m=3.0, step_m=step, threshold_m=threshold, solver=s
        )
        for lmap, s in ((fast, "numba"), (ref, "scipy"))
    )
    assert_array_equal(got, expected)


@SETTINGS
@given(data=st.data())
def test_rollouts_are_the_same_bits_in_both_paths(data):
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    model = RobotModel.pioneer2dx()
    v0, w0 = rng.uniform(-0.1, 0.8), rng.uniform(-2.0, 2.0)
    pose = (rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-10, 10))
    v, w, is_brake = dynamic_window(model, v0, w0, n_v=data.draw(st.integers(1, 9)), n_w=7)
    w[: v.size // 3] = 0.0  # straight arcs: sinc's zero argument
    batches = []
    for solver in ("scipy", "numba"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("LAP_SOLVER", solver)
            batches.append(
                rollout(
                    pose,
                    v,
                    w,
                    horizon_s=1.0,
                    n_states=10,
                    is_brake=is_brake,
                    braking_from=(v0, w0, model),
                )
            )
    for field in dataclasses.fields(batches[0]):
        assert_array_equal(
            getattr(batches[1], field.name), getattr(batches[0], field.name), err_msg=field.name
        )


@SETTINGS
@given(case=scans(), data=st.data())
def test_cost_lookups_are_the_same_bits_in_both_paths(case, data):
    scan, pose = case
    ref, _ = both_maps(scan, pose)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    k = data.draw(st.sampled_from([4, 8, 16]))
    grid3 = np.where(rng.random((k, 100, 100)) < 0.2, np.inf, rng.uniform(0, 20, (k, 100, 100)))
    grid3[:, ref.thickened] = np.inf
    dx, dy = rng.uniform(-5.3, 5.3, (2, 500))  # some beyond the edge cells
    dx[:50] = np.round(dx[:50], 1)  # on cell boundaries and centres
    theta = np.append(rng.uniform(-20, 20, 490), 2 * np.pi * np.arange(10) / 10)
    got = {}
    for solver in ("scipy", "numba"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("LAP_SOLVER", solver)
            got[solver] = (
                sample_cost(grid3[0], ref, dx, dy),
                sample_cost(grid3[0], ref, dx.reshape(50, 10), dy.reshape(50, 10)),
                sample_cost_3d(grid3, ref, dx, dy, theta),
            )
    assert np.isfinite(got["scipy"][0]).any() and np.isinf(got["scipy"][0]).any()
    for a, b in zip(got["numba"], got["scipy"], strict=True):
        assert_array_equal(a, b)


@SETTINGS
@given(case=scans(), data=st.data())
def test_paths_and_path_distances_are_the_same_in_both_paths(case, data):
    scan, pose = case
    ref, _ = both_maps(scan, pose)
    rng = np.random.default_rng(data.draw(st.integers(0, 2**31 - 1)))
    goal = (pose[0] + rng.uniform(-8, 8), pose[1] + rng.uniform(-8, 8))
    k = data.draw(st.sampled_from([4, 8]))
    utilities = [cost_to_go_2d(ref, goal), cost_to_go_3d(ref, goal, k=k)]
    starts = [(pose[0] + x, pose[1] + y) for x, y in rng.uniform(-4, 4, (5, 2))]
    headings = rng.uniform(-4, 4, 5)
    px, py = rng.uniform(-6, 6, (2, 200)) + np.array(pose[:2])[:, None]
    got = {}
    for solver in ("scipy", "numba"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("LAP_SOLVER", solver)
            paths = [
                extract_path(u, start, start_heading_rad=heading if i else None)
                for i, u in enumerate(utilities)
                for start, heading in zip(starts, headings, strict=True)
            ]
            got[solver] = paths + [distance_to_polyline(px, py, p) for p in paths if len(p) > 1]
    assert any(len(p) > 2 for p in got["scipy"])
    for a, b in zip(got["numba"], got["scipy"], strict=True):
        assert_array_equal(a, b)


@SETTINGS
@given(data=st.data())
def test_dynamic_windows_are_the_same_bits_in_both_paths(data):
    model = RobotModel(
        v_min_mps=data.draw(st.sampled_from([0.0, -0.3])),
        v_max_mps=data.draw(st.floats(0.05, 3.0)),
        w_max_radps=data.draw(st.floats(0.05, 4.0)),
        acc_v_mps2=data.draw(st.floats(1e-6, 5.0)),
        acc_w_radps2=data.draw(st.floats(1e-6, 8.0)),
    )
    v0 = data.draw(st.one_of(st.floats(-5.0, 5.0), st.just(np.nan), st.just(np.inf)))
    w0 = data.draw(st.one_of(st.floats(-5.0, 5.0), st.just(np.nan)))
    n_v, n_w = data.draw(st.integers(1, 20)), data.draw(st.integers(1, 25))
    windows = []
    for solver in ("scipy", "numba"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("LAP_SOLVER", solver)
            windows.append(dynamic_window(model, v0, w0, n_v=n_v, n_w=n_w))
    for a, b in zip(*windows, strict=True):
        assert_array_equal(b, a)
        assert b.dtype == a.dtype and b.shape == a.shape


@SETTINGS
@given(
    case=scans(),
    a=st.sampled_from([0.0, 1.0, 10.0, 37.5]),
    theta=st.sampled_from([0.0, 0.3, 0.6, 2.0]),
    unseen=st.sampled_from([1.0, 1.5, 4.0]),
    with_clearance=st.booleans(),
)
def test_move_penalty_is_the_same_bits_in_both_paths(case, a, theta, unseen, with_clearance):
    """DCEF's clearance penalty plus the unseen penalty, and their largest value, compiled
    against numpy (walls at every distance, inf where the scan has none, cells seen or not)."""
    from planner.utility import move_penalty

    lmap, _ = both_maps(*case)
    clearance = (a, theta) if with_clearance else None
    numpy_pen, numpy_max = move_penalty(lmap, unseen, clearance, solver="scipy")
    fast_pen, fast_max = move_penalty(lmap, unseen, clearance, solver="numba")
    if numpy_pen is None:
        assert fast_pen is None and unseen == 1.0 and clearance is None
        return
    assert_array_equal(fast_pen, numpy_pen)
    assert fast_max == numpy_max == numpy_pen.max()
    assert np.signbit(fast_pen).sum() == np.signbit(numpy_pen).sum() == 0  # no -0.0 either


@SETTINGS
@given(
    case=scans(),
    heading=st.sampled_from(
        [0.0, -0.0, np.pi, -np.pi, 2 * np.pi, -2 * np.pi, 2 * np.pi - 1e-15, 1e-300, 57.3, -1e3]
    ),
    cells=st.sampled_from([(100, 0.1), (37, 0.07), (8, 0.5)]),
)
def test_seen_layer_at_any_heading(case, heading, cells):
    """The compiled seen layer walks the cells in bearing order; the bearing relative to the
    robot wraps round once or twice in that order wherever the heading puts it (exactly at
    the cells' bearings, multiples of 2 pi away, far outside one turn)."""
    scan, pose = case
    pose = (pose[0], pose[1], heading)
    n, cell_m = cells
    maps = []
    for solver in ("scipy", "numba"):
        with pytest.MonkeyPatch.context() as mp:
            mp.setenv("LAP_SOLVER", solver)
            lmap = LocalMap.from_scan(
                scan, pose, robot_radius_m=RADIUS_M, margin_m=0.1, size_m=n * cell_m, cell_m=cell_m
            )
            maps.append(lmap.seen)
    assert_array_equal(maps[1], maps[0])
