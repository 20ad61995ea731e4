"""The workbench session without any UI: stepping, edits re-plan at once, saving."""

import numpy as np
import pytest

from planner import ControlRateWarning
from workbench.app.session import Session
from workbench.scenes import load_scene


@pytest.fixture
def session():
    return Session("u_trap")


def test_starts_paused_with_a_decision(session):
    f = session.frame()
    assert not f.playing and f.decision is not None
    assert f.decision.candidates.n >= 316
    assert f.t_s == 0.0


def test_step_advances_time_and_records_history(session):
    for _ in range(5):
        session.step()
    f = session.frame()
    assert f.t_s == pytest.approx(5 * f.model.control_period_s)
    assert f.history["t_s"].size == 5
    assert f.trail_xy.shape == (5, 2)


def test_moving_the_goal_replans_while_paused(session):
    before = session.frame().decision
    x, y, _ = session.sim.state.pose
    session.set_goal((x, y + 3.0))  # straight to the robot's left
    after = session.frame().decision
    assert after.goal_xy != before.goal_xy
    assert not np.array_equal(after.scores, before.scores)
    assert session.frame().t_s == 0.0  # re-planned, not advanced


def test_a_drag_re_plans_many_times_a_second_without_a_control_rate_warning(session, recwarn):
    """Edits re-plan in place: not control steps, so the planner's rate check stays quiet (it
    printed a warning for every goal dragged at the start of a scene)."""
    x, y, _ = session.sim.state.pose
    for k in range(30):
        session.set_goal((x + 2.0 + 0.01 * k, y))
    assert not [w for w in recwarn if w.category is ControlRateWarning]
    # The same calls from a robot loop this fast do warn: the check is on.
    planner, scan = session.sim.planner, session.scan
    for _ in range(30):
        planner.step(scan, session.sim.state.pose, (0.0, 0.0), (x + 2.0, y))
    assert [w for w in recwarn if w.category is ControlRateWarning]


def test_dragging_an_obstacle_changes_the_world_and_the_map(session):
    before = session.frame()
    ends_before = before.decision.local_map.endpoints_xy_m.copy()
    index = len(before.world.obstacles) - 1
    session.add_obstacle((before.pose[0] + 1.0, before.pose[1]), kind="box")
    moved = session.frame()
    assert len(moved.world.obstacles) == index + 2
    assert not np.array_equal(moved.decision.local_map.endpoints_xy_m, ends_before)
    session.move_obstacle_to(index + 1, (moved.pose[0] + 2.0, moved.pose[1] + 2.0))
    ref = session.sim.world.obstacles[index + 1].center
    assert ref == pytest.approx((moved.pose[0] + 2.0, moved.pose[1] + 2.0))
    session.delete_obstacle(index + 1)
    assert len(session.sim.world.obstacles) == index + 1
    with pytest.raises(ValueError, match="no obstacle"):
        session.delete_obstacle(999)


def test_evaluator_and_parameters_switch_live(session):
    session.set_evaluator("def3d")
    assert session.frame().decision.evaluator == "def3d"
    assert session.frame().decision.utility.cost_to_go.ndim == 3
    session.set_param("k_orientations", 8)
    assert session.frame().decision.utility.cost_to_go.shape[0] == 8
    session.set_param("n_v", 7)
    session.set_param("n_w", 9)
    assert session.frame().decision.candidates.n == 7 * 9 + 1
    session.set_param("v_max_mps", 0.3)
    assert session.sim.model.v_max_mps == 0.3
    with pytest.raises(ValueError, match="unknown evaluator"):
        session.set_evaluator("nope")
    with pytest.raises(ValueError, match="unknown parameter"):
        session.set_param("warp_factor", 9)


def test_compare_mode_decides_with_every_evaluator_on_the_same_frame(session):
    session.set_compare(True)
    session.step()
    compare = session.frame().compare
    assert set(compare) == {"dwa", "def2d", "pfef", "dcef", "def3d"}
    maps = {id(d.local_map) for d in compare.values()}
    assert len(maps) == 1  # one map for all of them


def test_saved_scene_round_trips_with_edits(session, tmp_path):
    session.set_goal((7.0, 1.0))
    session.add_obstacle((2.0, -2.0), kind="circle", size_m=0.6)
    session.set_param("clearance_a", 4.0)
    path = session.save(tmp_path / "edited.toml")
    again = load_scene(path)
    assert again.goals[0] == pytest.approx((7.0, 1.0))
    assert dict(again.planner)["clearance_a"] == 4.0
    assert len(again.build_world().obstacles) == len(session.sim.world.obstacles)


def test_reset_goes_back_to_the_start_keeping_edits(session):
    session.set_goal((7.0, 1.0))
    for _ in range(3):
        session.step()
    session.reset()
    f = session.frame()
    assert f.t_s == 0.0
    assert f.goals[0] == pytest.approx((7.0, 1.0))
    assert f.pose == pytest.approx(load_scene("u_trap").start)


def test_no_step_follows_a_pause_however_the_threads_interleave(session):
    """The live loop steps through ``play_step``: whenever a Pause lands (from another thread,
    at a random moment of the loop's work), the simulated time it leaves is the time the
    paused workbench keeps."""
    import threading
    import time

    rng = np.random.default_rng(7)
    for _ in range(5):
        session.set_playing(True)
        stop = threading.Event()

        def loop(stop=stop) -> None:
            while not stop.is_set():
                session.play_step()

        worker = threading.Thread(target=loop)
        worker.start()
        time.sleep(float(rng.uniform(0.02, 0.2)))
        session.set_playing(False)
        t_paused = session.sim.t_s
        time.sleep(0.1)  # the loop keeps calling play_step
        stop.set()
        worker.join()
        assert session.sim.t_s == t_paused
    calls = []
    session.on_change(lambda: calls.append(session.revision))
    revision = session.revision
    assert session.play_step() is False
    assert session.revision == revision and calls == []  # not a change: nothing redraws
    session.reset()  # the loop may have driven the episode to its end
    session.set_playing(True)
    t0 = session.sim.t_s
    n = len(calls)
    assert session.play_step() is True
    assert len(calls) == n + 1  # a step is one change
    assert session.sim.t_s == pytest.approx(t0 + session.model.control_period_s)
