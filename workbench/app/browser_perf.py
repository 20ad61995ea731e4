"""``lap perf --browser``: responsiveness as the user sees it, in a real headless Chromium.

The workbench runs on its default scene; Debian's ``chromium`` (software WebGL, as on a machine
without a GPU) opens it through Playwright. Every figure runs from an input event in the page to
the first frame whose pixels changed where the user looks:

* **goal drag -> goal moved**: the pointer grabs the goal flag and jumps 150 px; from that
  ``pointermove`` to the first changed frame around the flag's new place.
* **goal drag -> new plan**: the same move, to the first changed frame around the robot (the
  cost-to-go, candidates and chosen arc re-planned for the new goal), the simulation paused.
* **Play -> moving**: from the click on Play to the first changed frame around the robot.
* **Pause -> still**: from the click on Pause to the last changed frame around the robot (no
  frame changes for ``QUIET_S`` after it; a frame changing later counts as not paused).

Last, paused, what one frame costs the page, layer by layer, and what the probe's read costs
(:mod:`workbench.app.frame_cost`).

While playing for ``PLAYING_S`` the page's robot node is also read on every animation frame:
**frame interval while playing** is the time between two poses shown (how often the page takes
in and draws a new state), **age of the pose shown** how long before it was shown the simulation
computed it (the page's and the server's clocks compared directly, on one machine).

Pixels are read in the page on every animation frame in which the page drew a new frame (a
frame not drawn cannot change them; between frames the probe costs nothing): the WebGL canvas
(viser draws with ``preserveDrawingBuffer``) copied into a small 2-D canvas, compared with the
frame before; timestamps are the page's own ``performance.now()``, as are the events'. Median and p90 over
``samples`` repetitions each, milliseconds.
"""

from __future__ import annotations

import itertools
import os
import shutil
import time

import numpy as np

from workbench.app.frame_cost import format_frame_costs, frame_costs

__all__ = [
    "ARGS",
    "CHROMIUM",
    "PROBE_JS",
    "browser_benchmark",
    "format_browser",
    "screen_position",
    "square_around",
]

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",  # root in a container
    "--use-angle=swiftshader",  # WebGL without a GPU
    "--enable-unsafe-swiftshader",
    "--disable-gpu",
    "--disable-background-networking",  # the machine's network is closed
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
"""Chromium flags for software WebGL, headless, offline."""
VIEWPORT = {"width": 1400, "height": 900}
REGION_PX = 140
"""Side of the square watched around the robot / the dragged goal, CSS pixels."""
CHANGED_PX = 12
"""A frame counts as changed when more pixels than this differ from the frame before."""
COLOUR_STEP = 40
"""Summed |dR| + |dG| + |dB| above which one pixel counts as different (0..765)."""
DRAG_JUMP_PX = (-150, 110)
"""How far the pointer jumps with the goal, CSS pixels (left and down: stays in the world)."""
QUIET_S = 2.0
"""After Pause, no changed frame for this long means the robot stopped, seconds."""
PLAYING_S = 5.0
"""How long the playing figures (frame interval, age of the pose shown) are taken, seconds."""
WAIT_S = 20.0
"""Longest wait for one effect before the sample counts as missed, seconds."""

PROBE_JS = """
(args) => {
  const [rects, colourStep, changedPx] = args;
  const m = window.__viserMutable;
  const gl = m.canvas.current ?? m.canvas;
  const scratch = document.createElement('canvas');
  const ctx = scratch.getContext('2d', {willReadFrequently: true});
  const probe = window.__lapProbe = {changes: {}, last: {}, moves: [], clicks: [], running: true};
  window.addEventListener('pointermove', (e) => probe.moves.push(e.timeStamp), true);
  window.addEventListener('click', (e) => probe.clicks.push(e.timeStamp), true);
  const grab = (x, y, w, h) => {
    const r = gl.getBoundingClientRect();
    const s = gl.width / r.width;
    scratch.width = w; scratch.height = h;
    ctx.drawImage(gl, (x - r.left) * s, (y - r.top) * s, w * s, h * s, 0, 0, w, h);
    return ctx.getImageData(0, 0, w, h).data;
  };
  // A frame the page did not draw cannot have changed pixels: read only after a new one
  // (three.js counts the frames it draws), so the probe costs nothing between frames.
  const info = window.__viserTestpoints && window.__viserTestpoints.rendererInfo;
  let drawn = -1;
  probe.reads = 0;
  probe.setRects = (rs) => {
    probe.rects = rs; probe.last = {}; drawn = -1;  // the next animation frame reads
    for (const n in rs) probe.changes[n] = probe.changes[n] ?? [];
  };
  probe.setRects(rects);
  const loop = (t) => {
    if (!probe.running) return;
    const frame = info ? info.render.frame : NaN;
    if (frame === drawn) { requestAnimationFrame(loop); return; }
    drawn = frame;
    probe.reads++;
    for (const n in probe.rects) {
      const d = grab(...probe.rects[n]);
      const b = probe.last[n];
      if (b !== undefined && b.length === d.length) {
        let k = 0;
        for (let i = 0; i < d.length; i += 4) {
          if (Math.abs(d[i] - b[i]) + Math.abs(d[i+1] - b[i+1]) + Math.abs(d[i+2] - b[i+2]) > colourStep) k++;
        }
        if (k > changedPx) probe.changes[n].push(t);
      }
      probe.last[n] = d;
    }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
}
"""


def square_around(xy, side: int = REGION_PX) -> list[int]:
    return [int(xy[0] - side / 2), int(xy[1] - side / 2), side, side]


def screen_position(page, name: str) -> tuple[float, float]:
    """Page pixel coordinates of a scene node's origin (projected with the live camera)."""
    return tuple(
        page.evaluate(
            """(n) => {
                const m = window.__viserMutable;
                const obj = m.nodeRefFromName[n];
                obj.updateWorldMatrix(true, false);
                const p = obj.position.clone();
                obj.parent.localToWorld(p);
                p.project(m.camera.current ?? m.camera);
                const c = m.canvas.current ?? m.canvas;
                const r = c.getBoundingClientRect();
                return [r.left + (p.x + 1) / 2 * r.width, r.top + (1 - p.y) / 2 * r.height];
            }""",
            name,
        )
    )


def _wait_js(page, expression: str, arg=None, timeout_s: float = 60.0) -> None:
    page.wait_for_function(expression, arg=arg, timeout=int(timeout_s * 1e3))


def open_workbench_page(browser, url: str):
    """A page on ``url`` with the scene's robot, goal and plan drawn."""
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(url)
    for name in ("/robot", "/goals/0", "/plan/candidates"):
        _wait_js(
            page,
            "(n) => window.__viserMutable && window.__viserMutable.nodeRefFromName[n] !== undefined",
            name,
        )
    return page


def _first_after(times, t0: float) -> float | None:
    later = [t for t in times if t > t0]
    return min(later) - t0 if later else None


def _changes(page, name: str) -> list[float]:
    return page.evaluate("(n) => window.__lapProbe.changes[n].slice()", name)


def _settle(page, name: str, quiet_s: float = 0.8, timeout_s: float = WAIT_S) -> None:
    """Wait until region ``name`` has not changed for ``quiet_s``."""
    t_end = time.time() + timeout_s
    while time.time() < t_end:
        now = page.evaluate("() => performance.now()")
        times = _changes(page, name)
        if not times or now - times[-1] > 1e3 * quiet_s:
            return
        time.sleep(0.1)


def _wait_change(page, name: str, t0: float) -> float | None:
    t_end = time.time() + WAIT_S
    while time.time() < t_end:
        dt = _first_after(_changes(page, name), t0)
        if dt is not None:
            return dt
        time.sleep(0.02)
    return None


def _drag_samples(page, wb, samples: int) -> tuple[list[float], list[float]]:
    """Goal drags while paused: ms to the goal moving on screen and to the new plan."""
    follow, plan = [], []
    robot = square_around(screen_position(page, "/robot"))
    for k in range(samples):
        gx, gy = screen_position(page, "/goals/0")
        sign = 1 if k % 2 == 0 else -1
        tx, ty = gx + sign * DRAG_JUMP_PX[0], gy + sign * DRAG_JUMP_PX[1]
        page.evaluate(
            "(r) => window.__lapProbe.setRects(r)",
            {"robot": robot, "goal": square_around((tx, ty))},
        )
        page.mouse.move(gx, gy)
        page.mouse.down()
        for step in range(1, 4):  # past viser's drag threshold: the drag starts
            page.mouse.move(gx + 3 * step * sign, gy)
            time.sleep(0.03)
        _settle(page, "robot")
        _settle(page, "goal")
        page.mouse.move(tx, ty)
        t0 = page.evaluate("() => window.__lapProbe.moves.at(-1)")
        follow.append(_wait_change(page, "goal", t0))
        plan.append(_wait_change(page, "robot", t0))
        page.mouse.up()
        _settle(page, "robot")
    return follow, plan


def _click_samples(page, wb, samples: int) -> tuple[list[float], list[float]]:
    """Play / Pause clicks: ms to the robot moving on screen, and to its last moving frame."""
    play_ms, pause_ms = [], []
    # Where the buttons are, found once: clicking by locator waits for two equal animation
    # frames first, which on a busy software renderer takes longer than the effect measured.
    play = _centre(page.get_by_role("button", name="Play", exact=True))
    pause = _centre(page.get_by_role("button", name="Pause", exact=True))
    for _ in range(samples):
        robot = square_around(screen_position(page, "/robot"), 2 * REGION_PX)
        page.evaluate("(r) => window.__lapProbe.setRects(r)", {"robot": robot})
        _settle(page, "robot")
        n_clicks = page.evaluate("() => window.__lapProbe.clicks.length")
        page.mouse.click(*play)
        _wait_js(page, "(n) => window.__lapProbe.clicks.length > n", n_clicks)
        t0 = page.evaluate("() => window.__lapProbe.clicks.at(-1)")
        play_ms.append(_wait_change(page, "robot", t0))
        time.sleep(1.5)  # driving
        n_clicks = page.evaluate("() => window.__lapProbe.clicks.length")
        page.mouse.click(*pause)
        _wait_js(page, "(n) => window.__lapProbe.clicks.length > n", n_clicks)
        t0 = page.evaluate("() => window.__lapProbe.clicks.at(-1)")
        time.sleep(QUIET_S + 1.0)
        now = page.evaluate("() => performance.now()")
        after = [t for t in _changes(page, "robot") if t > t0]
        still = not after or now - after[-1] >= 1e3 * QUIET_S
        pause_ms.append((after[-1] - t0 if after else 0.0) if still else None)
    return play_ms, pause_ms


_POSES_JS = """() => {
  const m = window.__viserMutable;
  const out = window.__lapPoses = [];
  let last = null;
  const loop = (t) => {
    if (out.stop) return;
    const o = m.nodeRefFromName['/robot'];
    if (o && (last === null || o.position.x !== last[0] || o.position.y !== last[1])) {
      last = [o.position.x, o.position.y];
      out.push([performance.timeOrigin + t, last[0], last[1]]);
    }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
}"""


def _playing_samples(page, wb) -> tuple[list[float], list[float]]:
    """Playing for ``PLAYING_S``: ms between two robot poses shown, and each shown pose's age."""
    computed: list[tuple[float, float, float]] = []  # wall time, x, y of each simulated pose
    session = wb.session

    def record() -> None:
        x, y = session.sim.state.pose[:2]
        computed.append((time.time(), float(x), float(y)))

    session.on_change(record)
    page.evaluate(_POSES_JS)
    wb.edit(session.set_playing, True)
    time.sleep(PLAYING_S)
    wb.edit(session.set_playing, False)
    shown = page.evaluate("() => { window.__lapPoses.stop = true; return window.__lapPoses; }")
    if not computed or len(shown) < 2:
        return [], []
    sim = np.array(computed)
    intervals, ages = [], []
    for (t0, *_), (t1, x, y) in itertools.pairwise(shown):
        d = np.hypot(sim[:, 1] - x, sim[:, 2] - y)
        k = int(np.argmin(d))
        if d[k] < 1e-4 and sim[k, 0] > sim[0, 0] + 0.5:  # after the first half second
            intervals.append(t1 - t0)
            ages.append(t1 - 1e3 * sim[k, 0])
    return intervals, ages


def _centre(locator) -> tuple[float, float]:
    box = locator.bounding_box(timeout=60_000)
    return (box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)


def _stats(ms: list) -> dict:
    got = np.array([m for m in ms if m is not None], dtype=float)
    out = {"n": len(ms), "missed": len(ms) - int(got.size)}
    if got.size:
        out.update(median=float(np.median(got)), p90=float(np.percentile(got, 90)))
    return out


def browser_benchmark(scene: str | None = None, *, samples: int = 8) -> dict:
    """Run the four measurements (module docstring) and return their statistics (ms)."""
    if not os.path.exists(CHROMIUM):
        raise SystemExit("lap perf --browser: needs Debian's chromium (apt-get install chromium)")
    from playwright.sync_api import sync_playwright

    from workbench.app.server import DEFAULT_SCENE, Workbench

    load_before = os.getloadavg()[0]
    wb = Workbench(scene or DEFAULT_SCENE, port=0).start()
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
            try:
                page = open_workbench_page(browser, wb.url)
                time.sleep(2.0)  # the first frames: textures, fonts
                page.evaluate(PROBE_JS, [{}, COLOUR_STEP, CHANGED_PX])
                follow, plan = _drag_samples(page, wb, samples)
                wb.edit(wb.session.reset)
                play, pause = _click_samples(page, wb, samples)
                wb.edit(wb.session.reset)
                interval, age = _playing_samples(page, wb)
                wb.edit(wb.session.reset)
                time.sleep(1.0)
                frames = frame_costs(page, wb.server)
            finally:
                browser.close()
    finally:
        wb.stop()
    return {
        "scene": scene or DEFAULT_SCENE,
        "load_average": [round(load_before, 1), round(os.getloadavg()[0], 1)],
        "cpus": os.cpu_count(),
        "goal_drag_to_goal_moved_ms": _stats(follow),
        "goal_drag_to_new_plan_ms": _stats(plan),
        "play_click_to_moving_ms": _stats(play),
        "pause_click_to_still_ms": _stats(pause),
        "playing_frame_interval_ms": _stats(interval),
        "playing_pose_age_ms": _stats(age),
        "frame_cost": frames,
    }


_ROWS = (
    ("goal drag -> goal moved on screen", "goal_drag_to_goal_moved_ms", None),
    ("goal drag -> new plan on screen", "goal_drag_to_new_plan_ms", 300),
    ("Play click -> robot moving on screen", "play_click_to_moving_ms", 200),
    ("Pause click -> robot still on screen", "pause_click_to_still_ms", 200),
    ("playing: interval between two robot poses shown", "playing_frame_interval_ms", None),
    ("playing: age of the robot pose shown", "playing_pose_age_ms", None),
)


def format_browser(result: dict) -> str:
    """The benchmark as a Markdown table."""
    lines = [
        f"browser ({result['scene']}, headless Chromium, software WebGL; {result['cpus']} CPUs, "
        f"load average {result['load_average'][0]} at start, {result['load_average'][1]} at end):",
        "",
        "| event -> changed pixels | median (ms) | p90 (ms) | target (ms) | missed |",
        "|---|---:|---:|---:|---:|",
    ]
    for label, key, target in _ROWS:
        s = result[key]
        med = f"{s['median']:.0f}" if "median" in s else "-"
        p90 = f"{s['p90']:.0f}" if "p90" in s else "-"
        missed = f"{s['n']} poses" if key.startswith("playing") else f"{s['missed']} of {s['n']}"
        lines.append(f"| {label} | {med} | {p90} | {target or '-'} | {missed} |")
    if "frame_cost" in result:
        lines += ["", format_frame_costs(result["frame_cost"])]
    return "\n".join(lines)
