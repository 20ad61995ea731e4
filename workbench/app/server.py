"""``lap serve``: the viser server running the simulator live, and its drawing loop.

The simulation advances in a background thread at the robot's control rate (times the chosen
speed); every change from a browser tab -- a drag, a slider, a click -- re-plans at once and
redraws, also while paused. All tabs see and steer the same :class:`Session`.

Fail closed: only this server's own pages may connect (``access.AccessPolicy``: the websocket's
Origin and Host are checked; beyond loopback, ``allow_remote`` and a token are required), saves
and exports go into one output folder by file name (``outdir.OutputFolder``), and every value
from a browser is checked before it reaches the simulation (non-finite clicks and drags are
dropped; sliders and dropdowns only take the values they offer).
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from pathlib import Path

from workbench.app.access import GuardedViserServer, serving_policy, url_with_token
from workbench.app.client_js import answer_click, page_setup
from workbench.app.feedback import Feedback
from workbench.app.layers import MAX_GROUND_M, Layers, ground_point
from workbench.app.outdir import DEFAULT_OUT, OutputFolder
from workbench.app.panels import Panels
from workbench.app.recording import RunRecorder
from workbench.app.session import Session
from workbench.netargs import port_is_free

__all__ = [
    "MAX_GROUND_M",
    "Workbench",
    "free_port_from",
    "ground_point",
    "port_is_free",
    "serve",
]

DEFAULT_SCENE = "office"
SPEED_RANGE = (0.05, 100.0)
"""Simulation speeds the live loop accepts, times real time (a bad value cannot stall it)."""
PAUSED_POLL_S = 0.02
"""A paused loop looks for changes this often, seconds (a change wakes it at once)."""
PORT_SEARCH = 100
"""How many ports after a busy one ``serve`` tries before giving up."""


def free_port_from(host: str, port: int) -> int:
    """``port`` if it is free on ``host``, else the next free one (``ValueError`` if none is
    free among the next ``PORT_SEARCH``, or past 65535)."""
    for candidate in range(port, min(port + PORT_SEARCH, 65_536)):
        if port_is_free(host, candidate):
            return candidate
    raise ValueError(f"port {port} on {host} is busy and so are the {PORT_SEARCH - 1} after it")


class Workbench:
    """The wiring: a viser server, the shared :class:`Session` (the one owner of state), its two
    views -- the 3-D :class:`Layers` and the GUI :class:`Panels`, which call the session's
    methods -- and the loop that steps the simulation. Every change of the session redraws
    both views (:meth:`redraw`, a listener of the session)."""

    def __init__(
        self,
        scene=DEFAULT_SCENE,
        *,
        host: str = "127.0.0.1",
        port: int = 8080,
        evaluator: str | None = None,
        token: str | None = None,
        allow_remote: bool = False,
        out: str | Path = DEFAULT_OUT,
    ):
        policy = serving_policy(host, token, allow_remote=allow_remote)
        self.out = OutputFolder(out)
        """Where saves and exports go (by name, from the browser)."""
        self.session = Session(scene, evaluator=evaluator)
        self.server = GuardedViserServer(host=host, port=port, policy=policy, verbose=False)
        self.token = token
        self.host = host
        self._draw_lock = threading.Lock()
        self._drawn_revision = -1
        self.draw_ms: deque[float] = deque(maxlen=2000)
        """Server-side milliseconds per full redraw (all layers and the panel)."""
        self.late_cycles = 0
        """Control periods the live loop could not keep to real time."""
        self.recording: RunRecorder | None = None
        """The HTML recording in progress (None when not recording)."""
        self._answer_lock = threading.Lock()
        self._answers: list = []
        """Clients whose click is answered by the next redraw (:meth:`answer`)."""
        self.feedback = Feedback(self.server, self.session)
        self.layers = Layers(self.server, session=self.session, guard=self.feedback.guarded)
        self.layers.bind_ground_clicks()
        self.panels = Panels(
            self.server,
            self.session,
            feedback=self.feedback,
            out=self.out,
            recorder=self,
            answer=self.answer,
        )
        # Drags as the benchmarks drive them (the layers' own handlers).
        self._obstacle_dragged = self.layers.obstacle_dragged
        self._goal_dragged = self.layers.goal_dragged
        self.session.on_change(self.redraw)
        self.server.on_client_connect(page_setup)
        self.redraw()
        self._stop = threading.Event()
        self._changed = threading.Event()
        """Set by every change of the session: a paused loop wakes at once on Play."""
        self.session.on_change(self._changed.set)
        self._thread = threading.Thread(target=self._loop, name="workbench-loop", daemon=True)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        """The URL to open (with the token in it when one is needed)."""
        host = "localhost" if self.host in ("127.0.0.1", "0.0.0.0", "localhost") else self.host
        if ":" in host:
            host = f"[{host}]"
        return url_with_token(f"http://{host}:{self.port}", self.token)

    # ------------------------------------------------------------------------------------
    def start(self) -> Workbench:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        self.server.stop()

    def edit(self, func, *args, **kwargs):
        """Apply a change to the session (the session's listener redraws)."""
        return func(*args, **kwargs)

    def redraw(self) -> float:
        """Push every layer and the panel for the current state; returns the milliseconds.

        One batch (viser's ``atomic``): a page applies all of a state's changes in the same
        frame, so a new state costs it one frame, not one per part that happened to arrive."""
        with self._draw_lock:
            t0 = time.perf_counter()
            frame = self.session.frame()
            with self.server.atomic():
                self.layers.draw(frame)
                self.panels.sync(frame, self.layers.legend)
            self._drawn_revision = self.session.revision
            ms = 1e3 * (time.perf_counter() - t0)
            self.draw_ms.append(ms)
            if self.recording is not None:
                self.recording.record(frame, self.layers.legend)
        self._send_answers()
        return ms

    def _send_answers(self) -> None:
        with self._answer_lock:
            answers, self._answers = self._answers, []
        for client in answers:
            answer_click(client)

    def answer(self, client) -> None:
        """Tell ``client``'s page that its click has been answered, so it may draw (its page
        holds its frames for a moment after a click, ``client_js.CLICK_HOLD_MS``): at once, what
        the click changed having been drawn by then; while playing after the live loop's next
        redraw (a Play's answer is the robot's first step)."""
        if self.session.playing:
            with self._answer_lock:
                self._answers.append(client)
        else:
            answer_click(client)

    def load_scene(self, name) -> None:
        """Switch the session to another scene (every tab frames the new world)."""
        self.session.load_scene(name)

    # --- recording to a self-contained HTML file -------------------------------------------
    def start_recording(self) -> None:
        """Record from now on, in simulated time, with the panel's content beside the world
        (``recording.py``); live tabs see the mirrored panel too until the export."""
        with self._draw_lock:
            if self.recording is None:
                self.recording = RunRecorder(self.server, self.session.frame(), self.layers.legend)

    def stop_recording(self, name: str) -> Path:
        """Export the recording as one HTML file ``name`` in the output folder."""
        if self.recording is None:
            raise ValueError("not recording")
        self.out.check_name(name, ".html")  # a bad name keeps the recording going
        with self._draw_lock:
            html = self.recording.finish(self.session.frame(), self.layers.legend)
            self.recording = None
        return self.out.write_text(name, html, ".html")

    # --- the live loop -----------------------------------------------------------------------
    def _loop(self) -> None:
        next_t = time.perf_counter()
        while not self._stop.is_set():
            s = self.session
            if s.playing:
                speed = s.speed if math.isfinite(s.speed) else 1.0
                period = s.model.control_period_s / min(max(speed, SPEED_RANGE[0]), SPEED_RANGE[1])
                try:
                    s.play_step()  # its listener redraws; none once Pause has landed
                except Exception as exc:  # keep serving, stop the robot
                    s.stop_robot(f"{type(exc).__name__}: {exc}")
                    self.feedback.notify(
                        "Simulation error; the robot was stopped", str(exc), error=True
                    )
                next_t += period
                delay = next_t - time.perf_counter()
                if delay < 0:
                    self.late_cycles += 1
                    if delay < -1.0:  # far behind (e.g. a debugger): do not try to catch up
                        next_t = time.perf_counter()
                else:
                    time.sleep(delay)
            else:
                if s.revision != self._drawn_revision:
                    self.redraw()
                self._send_answers()  # clicks answered while it was still playing
                self._changed.wait(PAUSED_POLL_S)
                self._changed.clear()
                next_t = time.perf_counter()


def serve(
    scene=DEFAULT_SCENE,
    *,
    host: str = "127.0.0.1",
    port: int = 8080,
    evaluator: str | None = None,
    play: bool = True,
    token: str | None = None,
    allow_remote: bool = False,
    out: str | Path = DEFAULT_OUT,
) -> int:
    """Run the workbench until Ctrl-C. Prints the URL it really listens on (with the token)."""
    serving_policy(host, token, allow_remote=allow_remote)  # refuse before building anything
    OutputFolder(out)
    if port and not port_is_free(host, port):
        taken = port
        port = free_port_from(host, port)
        print(f"lap serve: port {taken} on {host} is busy; using {port}")
    wb = Workbench(
        scene,
        host=host,
        port=port,
        evaluator=evaluator,
        token=token,
        allow_remote=allow_remote,
        out=out,
    )
    if play:
        wb.session.set_playing(True)
    wb.start()
    print(f"lap serve: scene '{wb.session.scene.name}', evaluator {wb.session.evaluator}")
    print(f"lap serve: saves and exports go to {wb.out.path}")
    if token is not None:
        print("lap serve: the URL below carries the token; share it only with those who may drive")
    print(f"lap serve: open {wb.url}  (Ctrl-C to stop)", flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("\nlap serve: stopping")
    finally:
        wb.stop()
    return 0
