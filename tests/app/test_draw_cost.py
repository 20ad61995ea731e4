"""What the 3-D view draws to keep a software-rendered frame cheap, and that it still shows what
it should: the trail thinned by distance, the ground grid over the world only."""

import numpy as np
import pytest

from workbench.app.layers import GROUND_CELL_M, ground_lines, spaced_points


def _random_walk(rng, n: int) -> np.ndarray:
    steps = rng.normal(0.0, 0.03, (n, 2)) * (rng.random((n, 1)) < 0.7)  # some standing still
    return np.cumsum(steps, axis=0)


@pytest.mark.parametrize("seed", range(5))
def test_the_trail_keeps_a_point_per_step_of_distance(seed):
    rng = np.random.default_rng(seed)
    xy = _random_walk(rng, 400)
    step = 0.05
    keep = spaced_points(xy, step)
    assert keep[0] == 0 and keep[-1] == len(xy) - 1
    assert np.all(np.diff(keep) > 0)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    # At most one point per step of distance driven (and the last)...
    assert len(keep) <= along[-1] / step + 2
    # Between two kept points the robot drove at most about one step (no gap in the trail)...
    gaps = np.diff(along[keep])
    assert np.all(gaps[:-1] <= step + np.diff(along).max() + 1e-12)
    # ... so every dropped point lies within a step of the drawn polyline's points.
    dropped = np.setdiff1d(np.arange(len(xy)), keep)
    d = np.hypot(*(xy[dropped][:, None] - xy[keep][None]).transpose(2, 0, 1)).min(axis=1)
    assert np.all(d <= step + np.diff(along).max() + 1e-12)


def test_standing_or_turning_on_the_spot_adds_no_trail_point():
    xy = np.vstack([np.zeros((30, 2)), [[0.2, 0.0]], np.full((30, 2), 0.2) * [1, 0]])
    keep = spaced_points(xy, 0.05)
    assert list(keep) == [0, 30, 60]
    # Metamorphic: the same path sampled twice as densely keeps as many points.
    line = np.column_stack([np.linspace(0, 1, 101), np.zeros(101)])
    dense = np.column_stack([np.linspace(0, 1, 201), np.zeros(201)])
    assert abs(len(spaced_points(line, 0.05)) - len(spaced_points(dense, 0.05))) <= 1


@pytest.mark.parametrize("bounds", [(0.0, 0.0, 20.0, 12.0), (-3.2, 4.1, 7.7, 5.0), (1, 1, 1, 1)])
def test_the_ground_grid_covers_its_bounds_on_whole_cells_and_no_more(bounds):
    seg = ground_lines(bounds)
    x0, y0, x1, y1 = bounds
    xs, ys = seg[..., 0], seg[..., 1]
    assert xs.min() <= x0 and xs.max() >= x1 and ys.min() <= y0 and ys.max() >= y1
    assert xs.min() > x0 - GROUND_CELL_M and xs.max() < x1 + GROUND_CELL_M
    assert ys.min() > y0 - GROUND_CELL_M and ys.max() < y1 + GROUND_CELL_M
    vertical = seg[:, 0, 0] == seg[:, 1, 0]
    for k in (0, 1):  # every line on a whole multiple of the cell
        pos = seg[vertical, 0, 0] if k == 0 else seg[~vertical, 0, 1]
        assert np.allclose(pos / GROUND_CELL_M, np.round(pos / GROUND_CELL_M))


def test_the_heatmap_is_current_when_paused_and_at_most_a_period_old_while_playing(tmp_path):
    """Paused, every redraw shows the cost-to-go of the state shown; playing, the texture is
    re-sent at most every HEATMAP_PERIOD_S, counted from Play (the paused state's heatmap is
    current then: the first steps send none, so the page need not wait for a texture)."""
    import time

    from workbench.app.layers import HEATMAP_PERIOD_S, utility_layer
    from workbench.app.server import Workbench

    wb = Workbench("office", port=0, out=tmp_path)
    try:
        s, lay = wb.session, wb.layers
        current = lambda: utility_layer(s.decision, heading_rad=lay.def3d_heading_rad)[0]  # noqa: E731
        sent = []
        handle_cls = type(lay.utility)
        image_prop = handle_cls.image

        def record(handle, value):
            sent.append(s.sim.t_s)
            image_prop.fset(handle, value)

        handle_cls.image = property(image_prop.fget, record)
        try:
            s.step()  # paused: redrawn with its own heatmap
            assert np.array_equal(lay.utility.image, current()) and len(sent) == 1
            time.sleep(HEATMAP_PERIOD_S)  # paused a while
            t_play = time.perf_counter()
            s.set_playing(True)
            while time.perf_counter() - t_play < 0.8 * HEATMAP_PERIOD_S:
                s.play_step()
            assert len(sent) == 1, "a step right after Play re-sent the heatmap"
            time.sleep(max(0.0, HEATMAP_PERIOD_S - (time.perf_counter() - t_play)))
            s.play_step()
            assert len(sent) == 2 and np.array_equal(lay.utility.image, current())
            s.play_step()
            assert len(sent) == 2  # within the period again
            s.set_playing(False)  # paused: the state shown gets its heatmap at once
            assert len(sent) == 3 and np.array_equal(lay.utility.image, current())
            # Paused without a heatmap shown, Play has none to count from: the layer switched
            # on while playing shows the heatmap at once (as a view drawn live from its start).
            s.set_layer("utility", False)
            time.sleep(HEATMAP_PERIOD_S)
            s.set_playing(True)
            s.set_layer("utility", True)
            assert len(sent) == 4 and np.array_equal(lay.utility.image, current())
        finally:
            handle_cls.image = image_prop
    finally:
        wb.stop()
