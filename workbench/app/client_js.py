"""Small scripts the workbench runs in a connected browser page (viser's ``RunJavascriptMessage``).

:func:`run_js` sends one script to one client; the scripts themselves are constants here, each a
self-contained ``(() => { ... })()`` that does nothing when what it looks for is missing, so a
different viser version loses the script's effect, not the page.

:data:`DRAG_PREVIEW_JS` (:func:`start_drag_preview`): viser draws what the server sends, so a
dragged object would wait for the server's answer and the page's next frames before it moves;
the script moves the node with the pointer in the page itself from the drag's start to the
pointer's release, while the server re-plans and then confirms the position.

:data:`TOAST_ONCE_JS` keeps viser's "Software WebGL rendering detected" notice to the first page
load of a browser: the page remembers (``localStorage``) that it has shown it and closes it on
every later load. Scripts go only to the live page's connection, never into an HTML export.

:data:`ONE_FRAME_PER_CHANGE_JS`: with software WebGL a frame takes 100-300 ms and the page's
thread waits for it, so every frame that shows nothing new holds up the next message and the next
click. viser's page (1.1) draws on demand, but (a) every request for a frame keeps drawing for a
further 250 ms, for changes that finish later, and (b) it applies the messages that arrived at the
start of the next frame, where the new poses are drawn at once but the new geometry (candidates,
trail, cells: React props) only in the frame after. The script makes a request draw one frame
(what finishes later, a texture or a React update, asks for its own; viser's once-a-second frame
catches anything else) and applies each batch of messages as it arrives, between frames, as
viser itself does for a hidden tab: the next frame then shows all of it. A batch that comes in
just before a frame starts is taken in by that frame, which then draws nothing (the page keeps
its last picture); the frame asked for after React's commit draws it whole, some 20 ms later
rather than a whole frame later. Two waits keep a change in one frame: a new image that moves
with the batch (the robot-centred heatmap, decoded by the page some tens of milliseconds later)
holds the frame until its texture is in; and after a click on the panel the page draws nothing
until the server has answered it (:func:`answer_click`, sent once the click's change is on its
way), so the states already sent before the click are not drawn first, a frame each.
"""

from __future__ import annotations

import json
import logging
import re
import threading

from viser._messages import RunJavascriptMessage

__all__ = [
    "CLICK_ANSWERED_JS",
    "CLICK_HOLD_MS",
    "DRAG_PREVIEW_JS",
    "NOTICE_TITLE",
    "ONE_FRAME_PER_CHANGE_JS",
    "TOAST_ONCE_JS",
    "answer_click",
    "page_setup",
    "run_js",
    "start_drag_preview",
]

LOG = logging.getLogger(__name__)


def _filled(template: str, **values) -> str:
    """``template`` with each placeholder ``$NAME`` replaced by ``values[NAME]`` (as str)."""
    for name, value in values.items():
        template = template.replace(f"${name}", str(value))
    left = re.findall(r"\$[A-Z_]+\b", template)
    if left:  # a placeholder left over would be a syntax error in the page
        raise ValueError(f"script placeholders not filled: {sorted(set(left))}")
    return template


TEXTURE_WAIT_MS = 250
"""Longest a frame waits for a new image's texture, milliseconds (the page decodes a 200 x 200
heatmap in a few; a busy page takes longer, and an image that never decodes must not freeze
the view)."""
TEXTURE_POLL_MS = 4
"""How often the page looks whether the texture has landed, milliseconds."""
CLICK_HOLD_MS = 150
"""After a click on the panel the page draws no frame until the server has answered it
(:func:`answer_click`), for this long at most, milliseconds: the answer (a few tens of
milliseconds away) is drawn in the next frame, not after one more frame of the states already
on their way (100-300 ms with software WebGL)."""
CLICK_CONTROLS = (
    'button, input, [role="button"], [role="checkbox"], [role="switch"], [role="radio"], '
    '[role="option"]'
)
"""What a click must land in to hold the page's frames (CSS selector): the panel's controls.
Not a label: a click on a checkbox's label clicks the checkbox too (which holds), and one on a
text field's or a slider's label only focuses it (nothing would answer it)."""
CLICK_NOT_CONTROLS = (
    '[role="tab"], [role="slider"], textarea, input:not([type]), input[type="text"], '
    'input[type="number"], input[type="search"]'
)
"""Where a click holds nothing although it is in a control: the server answers no tab switch;
a slider sends its value while the pointer drags it, so the click of its release is answered by
nothing (it would hold every drag's last frame for the whole CLICK_HOLD_MS); and a click into a
text field (or a dropdown's field, which opens its list) only focuses it."""
CLICK_ANSWERED_JS = "window.__lapClickAnswered && window.__lapClickAnswered();"
"""Tells a page that what its click changed has been sent (ends the hold of CLICK_HOLD_MS)."""

NOTICE_TITLE = "Software WebGL rendering detected"
"""The title of viser's notice (its client's BrowserWarning.tsx)."""
NOTICE_WAIT_MS = 15_000
"""How long a later load looks for the notice to close it, milliseconds (the page shows it once
it has created its WebGL context, which on a busy machine takes seconds)."""

TOAST_ONCE_JS = """
(() => {
  const key = 'lap.softwareWebglNoticeSeen';
  let seen = false;
  try { seen = localStorage.getItem(key) === '1'; localStorage.setItem(key, '1'); } catch (e) {}
  window.__lapNoticeSeen = seen;  // what a test can see: false on the first load
  if (!seen) return;
  const t0 = Date.now();
  const hide = () => {
    for (const el of document.querySelectorAll('[class*="Notification-root"]')) {
      if (el.textContent.includes($TITLE)) {
        const close = el.querySelector('button');
        if (close) close.click(); else el.remove();
        window.__lapNoticeHidden = true;
        return;
      }
    }
    if (Date.now() - t0 < $WAIT_MS) setTimeout(hide, 100);
  };
  hide();
})();
"""
TOAST_ONCE_JS = _filled(TOAST_ONCE_JS, TITLE=repr(NOTICE_TITLE), WAIT_MS=NOTICE_WAIT_MS)
"""Shows the software-WebGL notice on a browser's first load only (closes it on later loads)."""


ONE_FRAME_PER_CHANGE_JS = """
(() => {
  const m = window.__viserMutable;
  const root = m && m.scene && m.scene.__r3f && m.scene.__r3f.root;
  const state = root && typeof root.getState === 'function' && root.getState();
  const queue = m && m.messageQueue;
  if (!state || typeof state.invalidate !== 'function' || !Array.isArray(queue)) return;
  if (window.__lapOneFramePerChange) return;  // once per page
  const invalidate = state.invalidate;
  const now = () => performance.now();
  // What arrives waits here, out of the frame's reach, for a task of its own: after the batches
  // already waiting for the page's thread (a burst after a long frame is applied at once), it
  // applies them; a task after that (behind React's own, which commits the new geometry) asks
  // for the frame, which then draws the new poses and the new geometry together.
  const push = queue.push;
  const held = [];
  const apply = new MessageChannel();
  const draw = new MessageChannel();
  let applying = false, drawing = false;
  // A new image (the heatmap) is decoded by the page some tens of milliseconds after its batch
  // is applied. One that moves in the batch (the robot-centred heatmap once the robot moved)
  // is drawn with its own picture: the frame waits for its texture (WAIT_MS at most), as the
  // old picture at the new place would show the cost-to-go shifted against the walls. One that
  // stays in place (after a goal drag) changes a frame later; the rest shows at once.
  let waiting = null;  // {before: [[node name, its texture before]], t0}
  // A click on the panel (Pause, Step, a switch) is answered by the server within a few tens
  // of milliseconds: the frames that would show the states already on their way are not drawn
  // until the server says it has answered (answer_click) or for HOLD_MS at most, so the first
  // frame drawn after the click shows its answer.
  let holdUntil = 0;
  const holds = window.__lapHolds = [];  // [click ms, hold ms, 'answer' | 'timeout'] (tests)
  const textures = window.__lapTextureWaits = [];  // ms each texture wait took (tests)
  const keep = (list, item) => { list.push(item); if (list.length > 100) list.shift(); };
  const mayDraw = () => !applying && !drawing && waiting === null && now() >= holdUntil;

  const textureOf = (name) => {
    const node = m.nodeRefFromName[name];
    let map;
    if (node) node.traverse((o) => { if (map === undefined && o.material && 'map' in o.material) map = o.material.map; });
    return map;
  };
  const poll = () => {
    if (waiting === null) return;
    const ms = now() - waiting.t0;
    const landed = waiting.before.every(([name, old]) => textureOf(name) !== old);
    if (!landed && ms < $WAIT_MS) { setTimeout(poll, $POLL_MS); return; }
    keep(textures, Math.round(ms));
    waiting = null;
    if (mayDraw()) invalidate();
  };
  const take = () => {
    const batch = held.splice(0);
    const moved = new Set(batch.filter((x) => x.type === 'SetPositionMessage').map((x) => x.name));
    const images = batch.filter((x) => x.type === 'SceneNodeUpdateMessage' && x.updates && '_data' in x.updates && moved.has(x.name) && m.nodeRefFromName[x.name]);
    const before = images.map((x) => [x.name, textureOf(x.name)]);
    push.apply(queue, batch);
    if (before.length && waiting === null) {
      waiting = {before, t0: now()};
      setTimeout(poll, $POLL_MS);
    }
  };
  // Ask for the frame in a task of its own, behind React's commit of what was just applied.
  const drawSoon = () => { drawing = true; draw.port2.postMessage(0); };
  apply.port1.onmessage = () => {
    applying = false;
    take();
    if (m.getRenderRequestState === 'ready' && m.drainMessageQueue) m.drainMessageQueue();
    drawSoon();
  };
  draw.port1.onmessage = () => { drawing = false; if (mayDraw()) invalidate(); };
  queue.push = function (...items) {
    for (const item of items) held.push(item);
    if (!applying) { applying = true; apply.port2.postMessage(0); }
    return queue.length + held.length;
  };
  // One frame per request, not a 250 ms run of them; none while a batch is on its way in, its
  // image is decoded or a click waits for its answer.
  m.requestRender = () => { if (mayDraw()) invalidate(); };

  document.addEventListener('click', (e) => {
    const canvas = m.canvas;
    if (canvas && canvas.contains && canvas.contains(e.target)) return;  // the 3-D view's own
    // Only a control the server answers: not a tab, a folder, a text field being focused (a
    // dropdown opening) or the page's background.
    const target = e.target && e.target.closest ? e.target : null;
    if (!target || !target.closest($HELD_CONTROLS) || target.closest($FREE_CONTROLS)) return;
    const hold = [Math.round(now()), null, null];
    keep(holds, hold);
    holdUntil = now() + $HOLD_MS;
    setTimeout(() => {
      if (hold[2] !== null) return;
      hold[1] = Math.round(now() - hold[0]); hold[2] = 'timeout';
      if (holds[holds.length - 1] !== hold) return;  // a later click holds on
      holdUntil = 0;
      if (mayDraw()) invalidate();
    }, $HOLD_MS);
  }, true);
  // The server's answer to the clicks so far (one click may be two events, a label's and its
  // box's, answered once): it ends the hold.
  window.__lapClickAnswered = () => {
    for (const hold of holds) {
      if (hold[2] === null) { hold[1] = Math.round(now() - hold[0]); hold[2] = 'answer'; }
    }
    holdUntil = 0;
    drawSoon();
  };

  // A frame that starts while a batch is held (it came in just before the frame, its task
  // behind the frame) takes the batch in and draws nothing: the frame asked for after React's
  // commit draws it whole, a few milliseconds later instead of a frame later. A frame that
  // starts while an image is decoded or a click is answered draws nothing either: the page
  // keeps its last picture, and the end of the wait asks for the frame.
  let skip = false;
  const gl = state.gl;
  if (typeof state.internal.subscribe === 'function' && gl && typeof gl.render === 'function') {
    state.internal.subscribe({current: () => {
      if (held.length) { take(); skip = true; }
      if (waiting !== null || now() < holdUntil) skip = true;
    }}, -200000, root);  // before viser's own drain (-100000)
    const render = gl.render;
    gl.render = function (...args) {
      if (skip) { skip = false; return undefined; }
      return render.apply(this, args);
    };
  }
  window.__lapOneFramePerChange = true;  // what a test can see
})();
"""
ONE_FRAME_PER_CHANGE_JS = _filled(
    ONE_FRAME_PER_CHANGE_JS,
    WAIT_MS=TEXTURE_WAIT_MS,
    POLL_MS=TEXTURE_POLL_MS,
    HOLD_MS=CLICK_HOLD_MS,
    HELD_CONTROLS=json.dumps(CLICK_CONTROLS),
    FREE_CONTROLS=json.dumps(CLICK_NOT_CONTROLS),
)
"""One frame per change, with all of the change in it (module docstring)."""


DRAG_PREVIEW_JS = """
(() => {
  const m = window.__viserMutable;
  const obj = m && m.nodeRefFromName[$NAME];
  if (!obj || !obj.parent) return;
  window.__lapDragPreview = {node: $NAME, moves: 0};  // what a test can see
  const grab = $GRAB;
  const canvas = () => (m.canvas && m.canvas.current) || m.canvas;
  const camera = () => (m.camera && m.camera.current) || m.camera;
  const V = obj.position.constructor;
  const move = (e) => {
    const r = canvas().getBoundingClientRect();
    const x = ((e.clientX - r.left) / r.width) * 2 - 1;
    const y = 1 - ((e.clientY - r.top) / r.height) * 2;
    const cam = camera();
    const near = new V(x, y, -1).unproject(cam);
    const far = new V(x, y, 1).unproject(cam);
    obj.parent.updateWorldMatrix(true, false);
    obj.parent.worldToLocal(near);  // into the parent's (viser's, z up) frame
    obj.parent.worldToLocal(far);
    const dz = far.z - near.z;
    if (Math.abs(dz) < 1e-9) return;
    const t = -near.z / dz;  // where the pointer's ray meets the ground z = 0
    if (!(t >= 0)) return;
    obj.position.x = near.x + t * (far.x - near.x) + grab[0];
    obj.position.y = near.y + t * (far.y - near.y) + grab[1];
    window.__lapDragPreview.moves += 1;
    if (m.requestRender) m.requestRender();
  };
  const stop = () => {
    window.removeEventListener('pointermove', move, true);
    window.removeEventListener('pointerup', stop, true);
  };
  window.addEventListener('pointermove', move, true);
  window.addEventListener('pointerup', stop, true);
})();
"""
"""Makes node $NAME follow the pointer over the ground (keeping the grab offset $GRAB, metres)."""


def run_js(client, source: str) -> bool:
    """Queue ``source`` to run once in ``client``'s page; False when the client cannot take it."""
    connection = getattr(client, "_websock_connection", None)
    if connection is None:
        return False
    try:
        connection.queue_message(RunJavascriptMessage(source=source))
    except Exception as exc:  # a closing connection: nothing to run the script in
        LOG.debug("could not send a script to a client: %s", exc)
        return False
    return True


def page_setup(client) -> None:
    """A connect hook: the software-WebGL notice on ``client``'s browser's first load only
    (:data:`TOAST_ONCE_JS`), one frame per change (:data:`ONE_FRAME_PER_CHANGE_JS`).

    The scripts go with the page's first camera report: one sent with the connection itself
    arrives before the page handles scripts (and before its 3-D view exists), and is lost.
    """
    sent = threading.Event()

    def first_camera(_camera) -> None:
        if not sent.is_set():
            sent.set()
            run_js(client, TOAST_ONCE_JS)
            run_js(client, ONE_FRAME_PER_CHANGE_JS)

    client.camera.on_update(first_camera)


def answer_click(client) -> bool:
    """Tell ``client``'s page that its click has been answered: what the click changed is already
    on its way, so the page may draw (:data:`CLICK_HOLD_MS`)."""
    return run_js(client, CLICK_ANSWERED_JS)


def start_drag_preview(client, node_name: str, grab_xy) -> bool:
    """Let ``client``'s page move ``node_name`` with the pointer until the button is released."""
    grab = [float(grab_xy[0]), float(grab_xy[1])]
    source = _filled(DRAG_PREVIEW_JS, NAME=json.dumps(node_name), GRAB=json.dumps(grab))
    return run_js(client, source)
