"""How the page draws, in a real headless Chromium: one frame per change, and each frame whole.

viser's page applies the messages that arrived at the start of its next frame, where new poses
are drawn at once but new geometry (React props) only a frame later; and every request for a
frame keeps it drawing for a further 250 ms. The workbench's page script
(``client_js.ONE_FRAME_PER_CHANGE_JS``) applies each batch between frames and draws one frame
per request. Both are checked here by what the page's renderer is given to draw."""

import time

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
# applied in the frame itself) and the trail's last point (geometry, applied through React).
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
    const r = m.nodeRefFromName['/robot'];
    out.push([performance.now(), r.position.x, r.position.y, trailEnd()]);
    return render.apply(this, args);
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


def test_a_change_shows_in_one_frame_and_its_texture_in_the_next(browser, wb):
    """Paused, one step of the simulation changes the robot, the plan and the heatmap. The page
    shows the robot and the plan together in one frame, the heatmap (a texture the page decodes
    on its own) in the next, and draws little more: no 250 ms run of frames per request (beyond
    these, viser's once-a-second frame and React follow-ups). Applied at the start of a
    frame, the plan would show a frame after the robot: three changed frames."""
    wb.start()
    page = _open(browser, wb)
    time.sleep(2.0)  # the page's first frames
    robot = square_around(screen_position(page, "/robot"), 400)
    page.evaluate(PROBE_JS, [{"robot": robot}, COLOUR_STEP, CHANGED_PX])
    for _ in range(3):
        t0 = page.evaluate("() => { window.__lapDrawn.length = 0; return performance.now(); }")
        wb.edit(wb.session.step)  # one step, paused: the robot moves a little
        time.sleep(1.5)
        drawn = page.evaluate("() => window.__lapDrawn.length")
        changed = [t for t in page.evaluate("() => window.__lapProbe.changes.robot") if t > t0]
        assert 1 <= len(changed) <= 2, f"one change showed in {len(changed)} frames"
        # A 250 ms run per request would draw several more (a frame takes 100-300 ms).
        assert drawn <= len(changed) + 3, f"{drawn} frames drawn for {len(changed)} changed"
    page.close()
