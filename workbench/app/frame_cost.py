"""What one frame of the 3-D view costs a software-rendered page, layer by layer (a part of
``lap perf --browser``).

In the page, the scene is drawn synchronously (viser's ``syncCanvasSize``: three.js renders
into the canvas at once) and one pixel read back, which waits until the renderer has finished:
that is the time a frame holds the page's thread with software WebGL. It is taken for the whole
scene, for an empty one (clearing and reading back the canvas) and for each group of layers
alone (the others hidden by the server, as the user's layer switches would), median of
``repeats`` draws each, with three.js's own counts of draw calls and triangles.

Also what the benchmark's probe costs: one read of a watched square of the canvas (it reads only
after the page drew a frame, so at most this much per frame drawn).
"""

from __future__ import annotations

import time

__all__ = ["LAYER_GROUPS", "format_frame_costs", "frame_costs"]

LAYER_GROUPS = {
    "obstacles and walls": ("/world/obstacles",),
    "ground grid": ("/ground",),
    "heatmap (cost-to-go)": ("/map/utility",),
    "scan cells and returns": ("/map/cells", "/scan"),
    "candidate fan (arcs, turns, dots, top k)": (
        "/plan/candidates",
        "/plan/rejected",
        "/plan/turns",
        "/plan/endpoints",
        "/plan/top",
    ),
    "chosen arc, path, tube": ("/plan/chosen", "/plan/inspected", "/plan/path", "/plan/tube"),
    "route and trail": ("/route", "/trail"),
    "robot, goals, subgoal": ("/robot", "/goals", "/subgoal"),
}
"""Scene-node name prefixes of each group whose cost is taken alone."""
SETTLE_S = 0.6
"""Wait after a visibility change before drawing, seconds (the page takes it in)."""

_DRAW_JS = """(n) => {
  const m = window.__viserMutable;
  const info = window.__viserTestpoints.rendererInfo;
  const c = m.canvas;
  const gl = c.getContext('webgl2') || c.getContext('webgl');
  const px = new Uint8Array(4);
  const d = [];
  for (let i = 0; i < n; i++) {
    const t0 = performance.now();
    m.syncCanvasSize(c.clientWidth, c.clientHeight);  // draws the scene now
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);  // waits for the renderer
    d.push(performance.now() - t0);
  }
  d.sort((a, b) => a - b);
  return {ms: d[Math.floor(d.length / 2)], calls: info.render.calls,
          triangles: info.render.triangles, points: info.render.points};
}"""

_PROBE_READ_JS = """([side, n]) => {
  const c = window.__viserMutable.canvas;
  const s = document.createElement('canvas');
  const ctx = s.getContext('2d', {willReadFrequently: true});
  s.width = side; s.height = side;
  const d = [];
  for (let i = 0; i < n; i++) {
    const t0 = performance.now();
    ctx.drawImage(c, 0, 0, side, side, 0, 0, side, side);
    ctx.getImageData(0, 0, side, side);
    d.push(performance.now() - t0);
  }
  d.sort((a, b) => a - b);
  return d[Math.floor(d.length / 2)];
}"""


def _handles(server) -> dict:
    handles = getattr(server.scene, "_handle_from_node_name", None)
    if not isinstance(handles, dict):
        raise RuntimeError("this viser version does not list its scene nodes")
    return handles


def _show_only(handles: dict, shown: dict, prefixes) -> None:
    """Show the nodes under ``prefixes`` (as they were in ``shown``) and their parents only."""
    keep = set()
    for name in handles:
        if any(name == p or name.startswith(p + "/") for p in prefixes) and shown[name]:
            parts = name.split("/")
            keep.update("/".join(parts[:k]) for k in range(2, len(parts) + 1))
    for name, handle in handles.items():
        handle.visible = name in keep


def frame_costs(page, server, *, repeats: int = 9, probe_side_px: int = 140) -> dict:
    """Frame cost (ms, median of ``repeats``) of the whole scene, of none, of each group alone
    (:data:`LAYER_GROUPS`), and one probe read of a ``probe_side_px`` square. The nodes' own
    visibility is restored afterwards."""
    handles = _handles(server)
    shown = {name: bool(h.visible) for name, h in handles.items()}
    out = {"all": page.evaluate(_DRAW_JS, repeats)}
    try:
        _show_only(handles, shown, ())
        time.sleep(SETTLE_S)
        out["nothing"] = page.evaluate(_DRAW_JS, repeats)
        out["layers"] = {}
        for label, prefixes in LAYER_GROUPS.items():
            _show_only(handles, shown, prefixes)
            time.sleep(SETTLE_S)
            out["layers"][label] = page.evaluate(_DRAW_JS, repeats)
    finally:
        for name, handle in handles.items():
            handle.visible = shown[name]
    out["probe_read_ms"] = page.evaluate(_PROBE_READ_JS, [probe_side_px, 20])
    return out


def format_frame_costs(costs: dict) -> str:
    """The frame costs as a Markdown table: each group alone, and what it adds to an empty
    scene."""
    base = costs["nothing"]["ms"]
    lines = [
        "| frame drawn (paused office) | ms | adds to empty | draw calls | triangles | points |",
        "|---|---:|---:|---:|---:|---:|",
    ]

    def row(label, c, added="-"):
        lines.append(
            f"| {label} | {c['ms']:.0f} | {added} | {c['calls']} | {c['triangles']} "
            f"| {c['points']} |"
        )

    row("whole scene", costs["all"], f"{costs['all']['ms'] - base:+.0f}")
    row("empty (clear and read back)", costs["nothing"])
    for label, c in costs["layers"].items():
        row(f"only {label}", c, f"{c['ms'] - base:+.0f}")
    lines.append("")
    lines.append(
        f"probe: one read of a watched square {costs['probe_read_ms']:.1f} ms "
        "(only after a frame drawn)"
    )
    return "\n".join(lines)
