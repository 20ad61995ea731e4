"""The GUI callbacks driven from Python (setting a handle's value runs its callback)."""

import numpy as np
import pytest

from workbench.app.client_js import CLICK_ANSWERED_JS
from workbench.app.layers import TURN_POINTS, arc_segment_count
from workbench.app.server import Workbench, ground_point, port_is_free
from workbench.scenes import load_scene


@pytest.fixture
def wb(tmp_path):
    bench = Workbench("u_trap", port=0, out=tmp_path / "out")
    yield bench
    bench.stop()


def tree(root):
    """Every path under ``root`` (files, folders and links), relative to it."""
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def test_evaluator_dropdown_switches_and_redraws_the_heatmap(wb):
    before = wb.layers.utility.image.copy()
    wb.panels.evaluator_dropdown.value = "def2d"
    assert wb.session.evaluator == "def2d"
    assert wb.session.decision.evaluator == "def2d"
    assert not np.array_equal(before, wb.layers.utility.image)
    wb.panels.evaluator_dropdown.value = "dwa"  # no utility: the heatmap is hidden
    assert wb.layers.utility.visible is False


def test_sliders_change_the_planner(wb):
    wb.panels.sliders["n_v"].value = 5
    wb.panels.sliders["n_w"].value = 7
    assert wb.session.decision.candidates.n == 5 * 7 + 1
    # Every candidate is drawn once: an arc (its states thinned), or a turn-in-place arrow.
    lay, t = wb.layers, arc_segment_count(wb.session.config.n_states)
    arcs = (lay.candidates.points.shape[0] + lay.rejected.points.shape[0]) / t
    arrows = lay.turns.points.shape[0] / (TURN_POINTS + 1)
    c = wb.session.decision.candidates
    assert arcs + arrows == 36 and arrows == ((c.v_mps == 0) & (c.w_radps != 0) & ~c.is_brake).sum()
    wb.panels.sliders["clearance_a"].value = 3.0
    assert wb.session.config.clearance_a == 3.0
    wb.panels.sliders["v_max_mps"].value = 0.3
    assert wb.session.model.v_max_mps == pytest.approx(0.3)


def test_run_buttons_step_and_reset(wb):
    wb.panels.run_buttons.value = "Step"
    assert wb.session.sim.t_s == pytest.approx(wb.session.model.control_period_s)
    wb.panels.run_buttons.value = "Play"
    assert wb.session.playing
    wb.panels.run_buttons.value = "Reset"
    assert wb.session.sim.t_s == 0.0 and not wb.session.playing


def test_inspect_shows_the_breakdown_of_a_candidate(wb):
    d = wb.session.decision
    wb.panels.inspect_slider.value = d.chosen
    md = wb.panels.inspect_md.content
    assert f"Candidate #{d.chosen}" in md and "(chosen)" in md
    for term in d.terms:
        assert term in md
    assert wb.layers.inspected.points.shape[0] == d.candidates.t_s.size


def test_compare_checkbox_draws_every_evaluator(wb):
    wb.panels.compare_box.value = True
    assert set(wb.layers.compare_nodes) == {"dwa", "def2d", "pfef", "dcef", "def3d"}
    assert "| dcef |" in wb.panels.compare_md.content
    wb.panels.compare_box.value = False
    assert wb.layers.compare_nodes == {}


def test_a_failing_callback_notifies_and_stops_the_robot(wb):
    wb.session.set_playing(True)
    wb.panels.selected_obstacle = -1
    wb.panels._delete_selected = wb.panels.guarded(lambda e=None: 1 / 0)
    wb.panels._delete_selected()
    assert wb.session.playing is False
    assert "ZeroDivisionError" in wb.session.error
    wb.redraw()  # still serving
    assert "Stopped after an error" in wb.panels.status.content


def test_save_and_export_write_names_into_the_output_folder(wb, tmp_path):
    out = tmp_path / "out"
    wb.panels.save_path.value = "scene"  # the suffix is added
    wb.panels._save(None)
    saved = out / "scene.toml"
    assert saved.read_text().startswith("#") and f"`{saved}`" in wb.panels.save_md.content
    assert load_scene(saved).goals == wb.session.edited_scene().goals
    wb.panels.html_path.value = "run.html"
    wb.panels._toggle_recording(None)
    for _ in range(3):
        wb.session.step()
        wb.redraw()
    wb.panels._toggle_recording(None)
    html = (out / "run.html").read_text()
    assert "__VISER_EMBED_DATA__" in html and len(html) > 10_000
    assert tree(tmp_path) == {"out", "out/scene.toml", "out/run.html"}


BAD_NAMES = [
    "../escape.toml",
    "../../escape.toml",
    "ABS/escape.toml",
    "sub/escape.toml",
    "sub\\escape.toml",
    "..",
    ".",
    ".hidden.toml",
    "",
    "   ",
    "a" * 200 + ".toml",
    "nul\x00.toml",
    "new\nline.toml",
    "~/escape.toml",
    "%2e%2e%2fescape.toml",
]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_a_path_instead_of_a_name_writes_nothing_anywhere(wb, tmp_path, monkeypatch, name):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    before = tree(tmp_path)
    name = name.replace("ABS", str(tmp_path))
    wb.session.set_playing(True)
    wb.panels.save_path.value = name
    wb.panels.guarded(wb.panels._save)(None)  # as the button's callback runs it
    assert wb.session.playing is False and wb.session.error  # refused, said so
    assert tree(tmp_path) == before
    wb.panels.html_path.value = name.replace(".toml", ".html")
    wb.panels._toggle_recording(None)
    wb.panels.guarded(wb.panels._toggle_recording)(None)
    assert wb.recording is not None  # a bad name does not lose the recording
    assert tree(tmp_path) == before
    assert not (tmp_path.parent / "escape.toml").exists()
    assert not (tmp_path.parent / "escape.html").exists()
    wb.recording = None


def test_a_symlink_in_the_output_folder_is_replaced_not_followed(wb, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (out / "u_trap-edited.toml").symlink_to(victim)
    (out / "u_trap-run.html").symlink_to(tmp_path / "created-by-export.html")
    wb.panels._save(None)  # the default names
    wb.panels._toggle_recording(None)
    wb.panels._toggle_recording(None)
    assert victim.read_text() == "precious"
    assert not (tmp_path / "created-by-export.html").exists()
    for name in ("u_trap-edited.toml", "u_trap-run.html"):
        assert not (out / name).is_symlink() and (out / name).stat().st_size > 100


def test_the_default_output_folder_is_lap_out_in_the_working_directory(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    bench = Workbench("u_trap", port=0)
    try:
        assert not (tmp_path / "lap-out").exists()  # created on the first save only
        bench.panels._save(None)
        assert tree(tmp_path) == {"lap-out", "lap-out/u_trap-edited.toml"}
    finally:
        bench.stop()


def test_an_output_folder_that_is_a_file_is_refused(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="not a folder"):
        Workbench("u_trap", port=0, out=tmp_path / "file")


def test_ground_point_and_port_check():
    assert ground_point((1.0, 2.0, 10.0), (0.0, 0.0, -1.0)) == pytest.approx((1.0, 2.0))
    assert ground_point((0, 0, 10.0), (1.0, 0.0, 0.0)) is None
    assert ground_point((0, 0, 10.0), (0.0, 0.0, 1.0)) is None


def test_busy_port_is_detected_and_viser_moves_on():
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        busy = s.getsockname()[1]
        assert not port_is_free("127.0.0.1", busy)
        bench = Workbench("u_trap", port=busy)
        try:
            assert bench.port != busy
        finally:
            bench.stop()


# The workbench answers a page's click once what it changed is on its way to that page.
#
# The page holds its frames for a moment after a click on the panel (``client_js.CLICK_HOLD_MS``)
# so that its next frame shows the click's answer rather than the states already on their way;
# the server's answer (``client_js.answer_click``) ends the hold. It must come after the redraw
# that carries the click's change, always (also when the callback fails), and only to the page
# that clicked.


class Page:
    """A client as the server's scripts reach it: what was queued for its page, and whether the
    session's state had been drawn when each script was queued."""

    def __init__(self, wb):
        self.wb = wb
        self.scripts: list[tuple[str, bool]] = []
        self._websock_connection = self

    def add_notification(self, *args, **kwargs) -> None:
        self.scripts.append(("notification", True))

    def queue_message(self, message) -> None:
        drawn = self.wb._drawn_revision == self.wb.session.revision
        self.scripts.append((message.source, drawn))

    @property
    def answers(self) -> list[bool]:
        return [drawn for source, drawn in self.scripts if source == CLICK_ANSWERED_JS]


class Click:
    def __init__(self, client):
        self.client = client


def test_a_paused_click_is_answered_at_once_after_its_redraw(wb):
    page, other = Page(wb), Page(wb)
    wb.panels.guarded(lambda e: wb.session.run_button("Step"))(Click(page))
    assert page.answers == [True]  # one answer, sent with the step already drawn
    assert other.answers == []


def test_play_is_answered_by_the_first_step_drawn(wb):
    """Playing, the answer waits for the live loop's next redraw: a Play's answer is the robot
    moving, not the panel saying "playing"."""
    page = Page(wb)
    t0 = wb.session.sim.t_s
    wb.panels.guarded(lambda e: wb.session.run_button("Play"))(Click(page))
    assert page.answers == []  # the loop is not running in this test: no step yet
    wb.session.play_step()  # the loop's step (its listener redraws)
    assert wb.session.sim.t_s > t0
    assert page.answers == [True]
    wb.redraw()
    assert page.answers == [True]  # answered once


def test_a_failing_callback_answers_after_the_robot_was_stopped(wb):
    page = Page(wb)
    wb.panels.guarded(lambda e: 1 / 0)(Click(page))
    assert "ZeroDivisionError" in wb.session.error
    assert page.answers == [True]  # the stopped state drawn before the answer
    assert page.scripts[-1][0] == CLICK_ANSWERED_JS  # after the notification too


def test_an_event_without_a_page_is_not_answered(wb):
    """Values set from Python (a test, a script) have no client: nothing to answer."""
    page = Page(wb)
    wb.panels.guarded(lambda e: wb.session.run_button("Step"))(Click(None))
    wb.panels.run_buttons.value = "Step"
    assert page.answers == []
