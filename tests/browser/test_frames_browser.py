"""How the page draws, in a real headless Chromium: one frame per change, and each frame whole.

viser's page applies the messages that arrived at the start of its next frame, where new poses
are drawn at once but new geometry (React props) only a frame later, and a new image (the
heatmap) whenever the page has decoded it; and every request for a frame keeps it drawing for a
further 250 ms. The workbench's page script (``client_js.ONE_FRAME_PER_CHANGE_JS``) applies
each batch between frames, waits for a new image's texture, draws one frame per request, and
after a click on the panel draws nothing until the server has answered it. All of it is checked
here by what the page's renderer really draws."""

import time

import numpy as np
import pytest

from tests.browser.conftest import screen_position, wait_for_node
from tests.browser.conftest import wait_until as _wait
from workbench.app.browser_perf import CHANGED_PX, COLOUR_STEP, PROBE_JS, square_around
from workbench.app.server import Workbench

pytestmark = pytest.mark.browser

SPLIT_AT_MOST = 0.6
"""Share of frames drawn while playing that may show the robot and its trail from different
steps (a batch landing just as a frame starts)."""

# Wraps the renderer's draw call: for every frame drawn, the robot node's position (a pose,
# applied in the frame itself) and the trail's last point (geometry, applied through React). A
# call the page script turns away (it draws nothing) does not count: three.js counts the frames
# it really drew.
RECORD_JS = """() => {
  const m = window.__viserMutable;
  const gl = m.scene.__r3f.root.getState().gl;
  const out = window.__lapDrawn = [];
  const trailEnd = () => {
    let end = null;
    m.nodeRefFromName['/trail'].traverse((o) => {
      const a = o.geometry && o.geometry.attributes && o.geometry.attributes.instanceEnd;
      if (a && a.count > 0 && end === null) end = [a.getX(a.count - 1), a.getY(a.count - 1)];
    });
    return end;
  };
  const render = gl.render;
  gl.render = function (...args) {
    const before = gl.info.render.frame;
    const result = render.apply(this, args);
    if (gl.info.render.frame !== before) {
      const r = m.nodeRefFromName['/robot'];
      out.push([performance.now(), r.position.x, r.position.y, trailEnd()]);
    }
    return result;
  };
}"""


@pytest.fixture
def wb():
    bench = Workbench("office", port=0)
    yield bench
    bench.stop()


def _open(browser, wb):
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.goto(wb.url)
    for node in ("/robot", "/trail", "/plan/candidates"):
        wait_for_node(page, node)
    page.wait_for_function("() => window.__lapOneFramePerChange === true", timeout=60_000)
    page.evaluate(RECORD_JS)
    return page


def test_every_frame_drawn_while_playing_shows_one_state_whole(browser, wb):
    """The robot (a pose) and the end of its trail (geometry) come from the same step: in a
    frame drawn they are at the same place. Applied at the start of a frame, the pose would be
    a step ahead of the trail in nearly every frame."""
    wb.start()
    page = _open(browser, wb)
    wb.session.set_playing(True)
    assert _wait(lambda: wb.session.sim.t_s > 1.0, 60.0)
    page.evaluate("() => { window.__lapDrawn.length = 0; }")
    time.sleep(4.0)
    wb.session.set_playing(False)
    drawn = page.evaluate("() => window.__lapDrawn.slice()")
    moving = [d for d in drawn if d[3] is not None]
    assert len(moving) >= 5, f"only {len(moving)} frames drawn in 4 s"
    apart = [abs(x - end[0]) + abs(y - end[1]) > 1e-4 for _, x, y, end in moving]
    # A batch that arrives just as a frame starts is still applied in that frame, as before.
    # Measured on this 2-core machine: 30-46% of the frames split with the page script, every
    # one of them (26 of 26, 28 of 28) without it; more than 60% means the script is not working.
    assert sum(apart) <= SPLIT_AT_MOST * len(moving), f"{sum(apart)} of {len(moving)} frames split"
    page.close()


def test_a_change_shows_in_one_frame_with_its_heatmap(browser, wb):
    """Paused, one step of the simulation moves the robot and changes the plan and the heatmap
    (an image centred on the robot, which the page decodes on its own some tens of milliseconds
    after its batch). The page shows all of it in one frame, and draws little more: no 250 ms
    run of frames per request (beyond this, viser's once-a-second frame and React follow-ups).
    Drawn without waiting for the texture, the heatmap would change in a second frame (its old
    picture at its new place first); applied at the start of a frame, the plan too."""
    from workbench.app.client_js import TEXTURE_WAIT_MS

    wb.start()
    page = _open(browser, wb)
    for _ in range(10):  # under way: every step moves the robot and its heatmap
        wb.edit(wb.session.step)
    time.sleep(2.0)  # the page's first frames
    robot = square_around(screen_position(page, "/robot"), 400)
    page.evaluate(PROBE_JS, [{"robot": robot}, COLOUR_STEP, CHANGED_PX])
    single = 0
    for _ in range(3):
        t0 = page.evaluate("() => { window.__lapDrawn.length = 0; return performance.now(); }")
        n_waits = page.evaluate("() => window.__lapTextureWaits.length")
        wb.edit(wb.session.step)  # one step, paused: the robot moves a little
        time.sleep(1.5)
        drawn = page.evaluate("() => window.__lapDrawn.length")
        changed = [t for t in page.evaluate("() => window.__lapProbe.changes.robot") if t > t0]
        waits = page.evaluate("(n) => window.__lapTextureWaits.slice(n)", n_waits)
        assert len(waits) == 1, f"the page waited {len(waits)} times for the new heatmap"
        if waits[0] < TEXTURE_WAIT_MS:  # the texture came in time (a busy page may not)
            assert len(changed) == 1, f"one change showed in {len(changed)} frames"
            single += 1
        assert 1 <= len(changed) <= 2, f"one change showed in {len(changed)} frames"
        # A 250 ms run per request would draw several more (a frame takes 100-300 ms).
        assert drawn <= len(changed) + 3, f"{drawn} frames drawn for {len(changed)} changed"
    assert single >= 1, "the heatmap never came within the wait"
    # A goal moved: the heatmap stays in place (the robot did not move), so the new plan is
    # drawn at once and the heatmap's new picture a frame later, without waiting for it. (The
    # first re-plan moves it: paused after a step, the decision shown is the one made before
    # the step, a control period behind the robot.)
    gx, gy = wb.session.sim.goals[wb.session.sim.task_index]
    wb.edit(wb.session.set_goal, (gx - 0.5, gy))
    time.sleep(1.5)
    n_waits = page.evaluate("() => window.__lapTextureWaits.length")
    before = wb.layers.utility.image.copy()
    wb.edit(wb.session.set_goal, (gx - 1.0, gy))
    time.sleep(1.5)
    assert not np.array_equal(before, wb.layers.utility.image)  # a new heatmap was sent
    assert page.evaluate("() => window.__lapTextureWaits.length") == n_waits
    page.close()


def test_a_click_on_pause_draws_where_the_robot_stopped_next(browser, wb):
    """Playing, states are on their way to the page when Pause is clicked. The page draws none
    of them after the click: its first frame after the click shows the robot where it stopped
    (the last frame drawn, seconds later), once the server has answered the click. Without the
    hold, the page would draw the steps already sent first, a frame (100-300 ms) each."""
    wb.start()
    page = _open(browser, wb)
    time.sleep(2.0)
    pause = page.get_by_role("button", name="Pause", exact=True).bounding_box()
    play = page.get_by_role("button", name="Play", exact=True).bounding_box()
    centre = lambda box: (box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)  # noqa: E731
    answered = 0
    for _ in range(3):
        page.mouse.click(*centre(play))
        assert _wait(lambda: wb.session.playing, 20.0)
        time.sleep(1.5)  # driving
        n_holds = page.evaluate("() => window.__lapHolds.length")
        page.evaluate("() => { window.__lapDrawn.length = 0; }")
        page.mouse.click(*centre(pause))
        assert _wait(lambda: not wb.session.playing, 20.0)
        time.sleep(1.5)
        holds = page.evaluate("(n) => window.__lapHolds.slice(n)", n_holds)
        assert len(holds) == 1 and holds[0][2] in ("answer", "timeout"), holds
        start, _, how = holds[0]
        drawn = [d for d in page.evaluate("() => window.__lapDrawn.slice()") if d[0] > start]
        assert drawn, "nothing drawn after Pause"
        if how == "answer":
            answered += 1
            first, last = drawn[0], drawn[-1]
            assert abs(first[1] - last[1]) + abs(first[2] - last[2]) < 1e-6, (
                f"the first frame after Pause showed the robot {first[1:3]}, it stopped at "
                f"{last[1:3]}"
            )
    assert answered >= 1, "the server never answered a click within the page's hold"
    # A click the server does not answer (a tab) holds nothing.
    n_holds = page.evaluate("() => window.__lapHolds.length")
    page.get_by_role("tab", name="Tune").click()
    page.get_by_role("tab", name="Run").click()
    assert page.evaluate("() => window.__lapHolds.length") == n_holds
    page.close()


def test_a_slider_released_holds_no_frames(browser, wb):
    """A slider sends its value as the pointer drags it; the click its release makes is answered
    by nothing, so it must hold no frames (it would freeze the view for the whole hold after
    every drag, the last re-plan's frame with it)."""
    wb.start()
    page = _open(browser, wb)
    page.get_by_role("tab", name="Tune").click()
    slider = page.get_by_role("slider").first
    before = {name: h.value for name, h in wb.panels.sliders.items()}
    n_holds = page.evaluate("() => window.__lapHolds.length")
    box = slider.bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    for k in range(1, 7):
        page.mouse.move(x + 12 * k, y)
        time.sleep(0.05)
    page.mouse.up()
    changed = lambda: any(h.value != before[n] for n, h in wb.panels.sliders.items())  # noqa: E731
    assert _wait(changed, 20.0), "the drag moved no slider"
    time.sleep(0.5)
    holds = page.evaluate("(n) => window.__lapHolds.slice(n)", n_holds)
    assert holds == [], f"a slider's release held the page's frames: {holds}"
    # A click on a button still holds (the check above is not vacuous).
    page.get_by_role("tab", name="Run").click()
    page.get_by_role("button", name="Step", exact=True).click()
    assert _wait(lambda: page.evaluate("(n) => window.__lapHolds.length > n", n_holds), 20.0)
    page.close()


def test_a_click_on_a_label_holds_as_its_control_does(browser, wb):
    """A click on a checkbox's label clicks the checkbox: one hold, not two (the label's own
    would wait for an answer that is the checkbox's). A click on a text field's or a slider's
    label only focuses it: nothing answers it, so it holds nothing."""
    wb.start()
    page = _open(browser, wb)
    page.get_by_role("tab", name="Edit").click()
    holds = lambda: page.evaluate("() => window.__lapHolds.length")  # noqa: E731
    for label in ("Scene file", "best k highlighted"):
        n = holds()
        page.locator("label", has_text=label).first.click()
        time.sleep(0.5)
        assert holds() == n, f"a click on the label {label!r} held the page's frames"
    shown = lambda: dict(wb.session.view.layers)["trail"]  # noqa: E731
    was = shown()
    n = holds()
    page.locator("label", has_text="trail").first.click()
    assert _wait(lambda: shown() != was, 20.0), "the label's click did not switch the layer"
    time.sleep(0.5)
    assert holds() == n + 1, f"one click on a checkbox's label held {holds() - n} times"
    page.close()
