"""The workbench's GUI panel: run controls, parameters, candidate inspection, compare, editing.

A view of the :class:`~workbench.app.session.Session`: every control calls one of the session's
methods, and :meth:`Panels.sync` redraws the panel from a :class:`Frame` (the session's listener
calls it after every change). The panel keeps no state of its own.

Every callback goes through :meth:`Feedback.guarded`: a failure shows a notification, stops the
simulated robot and leaves the server running. Setting a handle's ``value`` from Python runs its
callback synchronously, which is how the unit tests drive the panel without a browser.

A browser can send any value for any control (viser checks neither ranges nor options, and lets
a client change a slider's ``max``), so callbacks check values against the ranges and options
built here (:func:`_in_range`, :func:`_offered`), never against the handle's. Saves and exports
take a file name and write into the workbench's output folder only.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable
from typing import Protocol

import numpy as np
import viser

from planner.controller import LocalPlanner
from workbench.app.feedback import Feedback
from workbench.app.inspect_md import candidate_markdown
from workbench.app.legend import legend_html
from workbench.app.outdir import OutputFolder, safe_default_name
from workbench.app.session import CAMERA_MODES, TOP_K_MAX, Frame, Session
from workbench.app.velocity_space import PICK_LABEL, velocity_space_svg
from workbench.scenes import list_scenes, scene_to_toml
from workbench.scenes.schema import rounded_scene
from workbench.sim.stalls import STALL_MIN_S, STOPPED_MPS, TURNING_RADPS

# Slider specs: label -> (parameter, min, max, step).
PAPER_SLIDERS = {
    "DCEF a (1/m)": ("clearance_a", 0.0, 30.0, 0.5),
    "DCEF theta (m)": ("clearance_theta_m", 0.0, 1.5, 0.05),
    "dt' horizon (s)": ("horizon_s", 0.2, 3.0, 0.1),
    "n projected states": ("n_states", 1, 20, 1),
    "DWA alpha (heading)": ("dwa_alpha", 0.0, 5.0, 0.1),
    "DWA beta (dist)": ("dwa_beta", 0.0, 2.0, 0.05),
    "DWA gamma (vel)": ("dwa_gamma", 0.0, 2.0, 0.05),
    "DEF3D turn cost (m)": ("turn_cost_m", 0.0, 2.0, 0.05),
    "PFEF max distance (m)": ("pfef_max_distance_m", 0.1, 2.0, 0.05),
}
ROBOT_SLIDERS = {
    "v max (m/s)": ("v_max_mps", 0.1, 2.0, 0.05),
    "w max (rad/s)": ("w_max_radps", 0.2, 3.0, 0.05),
}
SEARCH_SLIDERS = {
    "v samples": ("n_v", 3, 41, 1),
    "w samples": ("n_w", 3, 61, 1),
    "map size (m)": ("map_size_m", 4.0, 20.0, 1.0),
    "cell (m)": ("cell_m", 0.05, 0.3, 0.01),
    "wall margin (m)": ("margin_m", 0.0, 0.4, 0.01),
}
HISTORY_KEYS = ("t_s", "v_mps", "w_radps", "clearance_m", "cycle_ms")
SPEED_SLIDER = (0.25, 8.0, 0.25)
"""Simulation speed slider: min, max, step (times real time)."""
K_OPTIONS = ("4", "8", "16")
HEADING_OPTIONS = ("robot heading", "0 deg", "90 deg", "180 deg", "270 deg")
CAMERA_LABELS = dict(
    zip(("free", "follow robot", "follow robot (robot frame)"), CAMERA_MODES, strict=True)
)
"""The camera dropdown's choices and the session's camera modes they stand for."""
FILE_STEMS = {"save_path": ("-edited", ".toml"), "html_path": ("-run", ".html")}
"""The save and export boxes' default names: the scene's name + stem + suffix."""
VSPACE_PERIOD_S = 0.5
"""While playing, the panel's heavy parts -- the velocity-space plot (a few tens of kB), the
time plots (their whole history), the candidate's and the ranking's tables -- are re-sent at most
this often, seconds (paused or on an edit, at once). Each one the page takes in is work on the
thread that also draws the 3-D view; the status and the stall banner follow every step."""


class Recorder(Protocol):
    """What the panel's record button drives (the workbench's HTML recording)."""

    recording: object

    def start_recording(self) -> None: ...

    def stop_recording(self, name: str): ...


def _in_range(value, lo: float, hi: float, what: str) -> float:
    """``value`` as a float if finite and within ``[lo, hi]``; ``ValueError`` otherwise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: expected a number, got {value!r}"[:200]) from None
    if not (math.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{what}: {v!r} is outside {lo}..{hi}")
    return v


def _offered(value, options, what: str):
    """``value`` if it is one of ``options``; ``ValueError`` otherwise."""
    if value not in options:
        raise ValueError(f"{what}: {str(value)[:80]!r} is not one of the offered choices")
    return value


def _answering(func, answer):
    """``func`` (a guarded panel callback: it never raises, a failure having stopped the robot
    and been shown), then ``answer(event.client)``."""

    @functools.wraps(func)
    def wrapper(event=None, *args, **kwargs):
        try:
            return func(event, *args, **kwargs)
        finally:
            client = getattr(event, "client", None)
            if client is not None:
                answer(client)

    return wrapper


class Panels:
    """Builds the GUI on a viser server; a view of ``session`` (see the module docstring)."""

    def __init__(
        self,
        server: viser.ViserServer,
        session: Session,
        *,
        feedback: Feedback,
        out: OutputFolder,
        recorder: Recorder,
        answer: Callable[[object], None] | None = None,
    ) -> None:
        """``answer(client)``, when given, runs after each callback for the client whose input
        it was (the workbench tells that page its click has been answered)."""
        self.server = server
        self.session = session
        self.feedback = feedback
        self.out = out
        self.recorder = recorder
        self.guarded = (
            feedback.guarded
            if answer is None
            else (lambda func: _answering(feedback.guarded(func), answer))
        )
        self.notify = feedback.notify
        self._vspace_sent = -1e9
        gui = server.gui
        gui.configure_theme(show_share_button=False, control_width="large")
        tabs = gui.add_tab_group()
        with tabs.add_tab("Run"):
            self._build_run(gui)
        with tabs.add_tab("Tune"):
            self._build_tune(gui)
        with tabs.add_tab("Inspect"):
            self._build_inspect(gui)
        with tabs.add_tab("Compare"):
            self._build_compare(gui)
        with tabs.add_tab("Edit"):
            self._build_edit(gui)

    # ------------------------------------------------------------------------------------
    def _on(self, handle, func):
        handle.on_update(self.guarded(func))
        return handle

    def _build_run(self, gui) -> None:
        s = self.session
        self.description = gui.add_markdown(_description_md(s.scene.name, s.scene.description))
        # Scenes by name; the one given at start (a file or a map) is kept as an object, so
        # that no name from the browser is ever read as a path.
        self._scenes = {name: name for name in list_scenes()}
        if s.scene.name not in self._scenes:
            self._scenes = {s.scene.name: s.scene, **self._scenes}
        self.scene_dropdown = self._on(
            gui.add_dropdown("Scene", tuple(self._scenes), initial_value=s.scene.name),
            lambda e: s.load_scene(
                self._scenes[_offered(self.scene_dropdown.value, self._scenes, "Scene")]
            ),
        )
        self.evaluator_dropdown = self._on(
            gui.add_dropdown(
                "Evaluator", LocalPlanner.evaluator_names(), initial_value=s.evaluator
            ),
            lambda e: s.set_evaluator(self.evaluator_dropdown.value),
        )
        buttons = gui.add_button_group("Run", ("Play", "Pause", "Step", "Reset"))
        buttons.on_click(self.guarded(lambda e: s.run_button(buttons.value)))
        self.run_buttons = buttons
        self.speed = self._on(
            gui.add_slider("Speed (x real time)", *SPEED_SLIDER, 1.0),
            lambda e: s.set_speed(_in_range(self.speed.value, *SPEED_SLIDER[:2], "Speed")),
        )
        self.camera_dropdown = self._on(
            gui.add_dropdown("Camera", tuple(CAMERA_LABELS), initial_value="free"),
            lambda e: s.set_camera(
                CAMERA_LABELS[_offered(self.camera_dropdown.value, CAMERA_LABELS, "Camera")]
            ),
        )
        frame_all = gui.add_button("Frame all")
        frame_all.on_click(self.guarded(lambda e: s.frame_all()))
        self.banner = gui.add_markdown("")
        """The stall banner (empty while the robot gets on)."""
        self.status = gui.add_markdown("")
        self.vspace_md = gui.add_markdown(
            "**Velocity space** (hover a dot: the candidate; click: inspect it)"
        )
        self.vspace = gui.add_html(velocity_space_svg(None, s.model))
        self.pick = self._on(gui.add_text(PICK_LABEL, ""), lambda e: self._picked())
        empty = tuple(np.zeros(1) for _ in range(3))
        axes_x = {"x": {"time": False}}
        self.plot_vw = gui.add_uplot(
            empty,
            (
                {"label": "t (s)"},
                {"label": "v (m/s)", "stroke": "#1f77b4", "width": 2},
                {"label": "w (rad/s)", "stroke": "#d62728", "width": 2},
            ),
            title="Command",
            scales=axes_x,
            aspect=2.2,
        )
        self.plot_clear = gui.add_uplot(
            empty[:2],
            ({"label": "t (s)"}, {"label": "clearance (m)", "stroke": "#2ca02c", "width": 2}),
            title="Clearance",
            scales=axes_x,
            aspect=2.2,
        )
        self.plot_ms = gui.add_uplot(
            empty[:2],
            ({"label": "t (s)"}, {"label": "cycle (ms)", "stroke": "#9467bd", "width": 2}),
            title="Planner cycle time",
            scales=axes_x,
            aspect=2.2,
        )
        with gui.add_folder("Legend"):
            self.legend = gui.add_html("")

    def _picked(self) -> None:
        """A click in the velocity space (or a typed "v, w"): inspect the nearest candidate."""
        text = str(self.pick.value).strip()
        if not text:
            return
        parts = text.replace(";", ",").split(",")
        if len(parts) != 2:
            raise ValueError(f"{PICK_LABEL}: expected 'v, w', got {text[:40]!r}")
        v = _in_range(parts[0], -10.0, 10.0, "picked v")
        w = _in_range(parts[1], -20.0, 20.0, "picked w")
        self.session.inspect_command(v, w)

    def _build_tune(self, gui) -> None:
        s = self.session
        self.sliders = {}
        with gui.add_folder("Paper parameters"):
            for label, spec in PAPER_SLIDERS.items():
                self._param_slider(gui, label, *spec, getattr(s.config, spec[0]))
            self.k_dropdown = self._on(
                gui.add_dropdown(
                    "DEF3D orientations K",
                    K_OPTIONS,
                    initial_value=str(s.config.k_orientations),
                ),
                lambda e: s.set_param(
                    "k_orientations", int(_offered(self.k_dropdown.value, K_OPTIONS, "K"))
                ),
            )
            self.heading_dropdown = self._on(
                gui.add_dropdown(
                    "DEF3D layer shown", HEADING_OPTIONS, initial_value="robot heading"
                ),
                lambda e: s.set_def3d_heading(
                    _heading(_offered(self.heading_dropdown.value, HEADING_OPTIONS, "Layer"))
                ),
            )
        with gui.add_folder("Robot"):
            for label, spec in ROBOT_SLIDERS.items():
                self._param_slider(gui, label, *spec, getattr(s.model, spec[0]))
        with gui.add_folder("Search and map"):
            for label, spec in SEARCH_SLIDERS.items():
                self._param_slider(gui, label, *spec, getattr(s.config, spec[0]))

    def _param_slider(self, gui, label, name, lo, hi, step, value) -> None:
        handle = gui.add_slider(label, lo, hi, step, float(np.clip(value, lo, hi)))
        self.sliders[name] = handle
        self._on(
            handle,
            lambda e: self.session.set_param(name, _in_range(handle.value, lo, hi, label)),
        )

    def _build_inspect(self, gui) -> None:
        gui.add_markdown(
            "Pick a candidate to see why it scored as it did: the slider, a click in the velocity space (Run tab), or shift+click on the ground (the candidate whose arc ends nearest). The inspected arc is drawn green."
        )
        self.inspect_slider = self._on(
            gui.add_slider("Candidate #", -1, 400, 1, -1),
            lambda e: self.session.set_inspect(int(self.inspect_slider.value)),
        )
        row = gui.add_button_group("Jump to", ("chosen", "best rejected", "clear"))
        row.on_click(self.guarded(lambda e: self._inspect_jump(row.value, e)))
        self.inspect_md = gui.add_markdown("")
        self.ranking_md = gui.add_markdown("")

    def _inspect_jump(self, which: str, event=None) -> None:
        _offered(which, ("chosen", "best rejected", "clear"), "Jump to")
        index = self.session.inspect_jump(which)
        if which == "best rejected" and index < 0:
            self.notify(
                "Nothing rejected",
                "Every candidate of this cycle is admissible.",
                client=getattr(event, "client", None),
            )

    def inspect_nearest(self, xy) -> None:
        """Select the candidate whose projected end lies nearest to ``xy`` (shift+click)."""
        self.session.inspect_nearest(xy)

    def _build_compare(self, gui) -> None:
        s = self.session
        gui.add_markdown(
            "Every evaluator decides on the same frame (same scan, map and window); each one's chosen arc is drawn in its colour, labelled at its end (evaluators that chose the same command share a label; a turn in place is an arrow round the robot). Scores of different evaluators are on different scales; compare commands, not numbers."
        )
        self.compare_box = self._on(
            gui.add_checkbox("Compare all evaluators", False),
            lambda e: s.set_compare(self.compare_box.value),
        )
        self.compare_md = gui.add_markdown("")
        gui.add_markdown(
            "**Runs side by side**: with this on, Reset keeps the run so far as a trail in its evaluator's colour; switch the evaluator and play again (e.g. DWA then DCEF in the U-trap)."
        )
        self.keep_box = self._on(
            gui.add_checkbox("Keep runs across Reset", False),
            lambda e: s.set_keep_runs(self.keep_box.value),
        )
        clear = gui.add_button("Clear kept runs")
        clear.on_click(self.guarded(lambda e: s.clear_overlays()))
        self.runs_md = gui.add_markdown("")

    def _build_edit(self, gui) -> None:
        s = self.session
        gui.add_markdown(
            "Drag obstacles and the gold goal post. Click the ground to put the goal there; shift+click to inspect a candidate; ctrl/cmd+click to add a box there. Grey obstacles are on the robot's map (the global route knows them), salmon ones are not."
        )
        row = gui.add_button_group("Add obstacle ahead", ("circle", "box"))
        row.on_click(
            self.guarded(
                lambda e: s.add_obstacle_ahead(_offered(row.value, ("circle", "box"), "Add"))
            )
        )
        self.selected_md = gui.add_markdown("Selected obstacle: none (click one)")
        delete = gui.add_button("Delete selected obstacle")
        delete.on_click(self.guarded(lambda e: self._delete_selected()))
        with gui.add_folder("Layers"):
            self.layer_boxes = {}
            for name, on in s.view.layers:
                box = gui.add_checkbox(name, on)
                self.layer_boxes[name] = box
                box.on_update(self.guarded(functools.partial(self._toggle_layer, name)))
            self.dim_box = self._on(
                gui.add_checkbox("dim heatmap", False),
                lambda e: s.set_dim_heatmap(self.dim_box.value),
            )
            self.top_k = self._on(
                gui.add_slider("best k highlighted", 0, TOP_K_MAX, 1, s.view.top_k),
                lambda e: s.set_top_k(int(_in_range(self.top_k.value, 0, TOP_K_MAX, "top k"))),
            )
        with gui.add_folder("Save and export"):
            gui.add_markdown(
                f"Files are written to `{self.out.path}` (a file name only, no folders)."
            )
            self._named_for = s.scene.name
            self.save_path = gui.add_text(
                "Scene file", default_file_name(s.scene.name, "save_path")
            )
            save = gui.add_button("Save scene")
            save.on_click(self.guarded(lambda e: self._save(e)))
            self.html_path = gui.add_text("HTML file", default_file_name(s.scene.name, "html_path"))
            self.record_button = gui.add_button("Start recording")
            self.record_button.on_click(self.guarded(lambda e: self._toggle_recording(e)))
            self.save_md = gui.add_markdown("")

    def _name_files(self, scene_name: str) -> None:
        """After a scene switch, the save and export boxes default to the new scene's names (a
        name the user typed is kept)."""
        old = self._named_for
        if scene_name == old:
            return
        self._named_for = scene_name
        for attr in FILE_STEMS:
            handle = getattr(self, attr)
            if str(handle.value).strip() in ("", default_file_name(old, attr)):
                handle.value = default_file_name(scene_name, attr)

    def _toggle_layer(self, name, event=None) -> None:
        self.session.set_layer(name, bool(self.layer_boxes[name].value))

    def select_obstacle(self, index: int) -> None:
        self.session.select_obstacle(index)

    def _delete_selected(self) -> None:
        self.session.delete_selected_obstacle()

    def _save(self, event) -> None:
        """Save the edited scene as the file named in "Scene file", in the output folder, its
        coordinates rounded to millimetres."""
        text = scene_to_toml(rounded_scene(self.session.edited_scene()))
        path = self.out.write_text(self.save_path.value, text, ".toml")
        self.save_md.content = f"Saved scene to `{path}`"
        self.notify("Scene saved", str(path), client=getattr(event, "client", None))

    def _toggle_recording(self, event) -> None:
        rec = self.recorder
        if rec.recording is None:
            rec.start_recording()
            self.record_button.label = "Stop and export HTML"
            self.save_md.content = (
                "Recording in simulated time (pauses take none), the status, velocity space "
                "and plots beside the world... press again to export."
            )
        else:
            path = rec.stop_recording(self.html_path.value)
            self.record_button.label = "Start recording"
            self.save_md.content = f"Exported `{path}` (self-contained HTML)"
            self.notify("Recording exported", str(path), client=getattr(event, "client", None))

    # ------------------------------------------------------------------------------------
    def _set_silently(self, handle, value) -> None:
        """Show ``value`` in a control without running its callback (the state has it)."""
        if handle.value == value:
            return
        self.feedback.muted = True
        try:
            handle.value = value
        finally:
            self.feedback.muted = False

    def sync(self, frame: Frame, legend=(np.nan, np.nan)) -> None:
        """Redraw the panel from a frame; ``legend`` = the heatmap's (lo, hi) cost, metres."""
        d = frame.decision
        self.banner.content = stall_banner(frame)
        self.status.content = status_markdown(frame, legend)
        if frame.error:
            self.status.content += f"\n\n**Stopped after an error:** {frame.error}"
        now = time.perf_counter()
        heavy = not frame.playing or now - self._vspace_sent >= VSPACE_PERIOD_S
        if heavy:
            self._vspace_sent = now
            self.vspace.content = velocity_space_svg(
                d, frame.model, inspect_index=frame.inspect_index
            )
        h = frame.history
        if h["t_s"].size and heavy:
            self.plot_vw.data = (h["t_s"], h["v_mps"], h["w_radps"])
            self.plot_clear.data = (h["t_s"], h["clearance_m"])
            self.plot_ms.data = (h["t_s"], h["cycle_ms"])
        self.legend.content = legend_html(frame, legend)
        if d is not None:
            n = d.candidates.n
            if self.inspect_slider.max != n - 1:
                self.inspect_slider.max = n - 1
            if heavy:
                self.inspect_md.content = candidate_markdown(d, frame.inspect_index, frame.config)
                self.ranking_md.content = ranking_markdown(d)
        else:
            self.inspect_md.content = "No decision (the course is finished or has no goal)."
            self.ranking_md.content = ""
        self.compare_md.content = compare_markdown(frame.compare) if frame.compare else ""
        self.runs_md.content = (
            "Kept: " + ", ".join(o.label for o in frame.overlays) if frame.overlays else ""
        )
        obstacles = frame.world.obstacles
        k = frame.selected_obstacle
        if 0 <= k < len(obstacles):
            o = obstacles[k]
            where = "on the map" if getattr(o, "known", True) else "not on the map"
            self.selected_md.content = f"Selected obstacle: **#{k}** {type(o).__name__} ({where})"
        else:
            self.selected_md.content = "Selected obstacle: none (click one)"
        # The controls show the state (another tab, or the session itself, may have changed it).
        self.description.content = _description_md(frame.scene_name, frame.description)
        if frame.scene_name in self._scenes:
            self._set_silently(self.scene_dropdown, frame.scene_name)
        self._set_silently(self.evaluator_dropdown, frame.evaluator)
        self._name_files(frame.scene_name)
        camera = {mode: label for label, mode in CAMERA_LABELS.items()}[frame.view.camera]
        self._set_silently(self.camera_dropdown, camera)
        self._set_silently(self.inspect_slider, frame.inspect_index)
        self._set_silently(self.compare_box, frame.compare is not None)
        self._set_silently(self.keep_box, frame.view.keep_runs)
        self._set_silently(self.dim_box, frame.view.dim_heatmap)
        for name, on in frame.view.layers:
            self._set_silently(self.layer_boxes[name], on)


def default_file_name(scene_name: str, box: str) -> str:
    """The default file name of the panel's ``box`` ("save_path" or "html_path") for a scene."""
    stem, suffix = FILE_STEMS[box]
    return safe_default_name(f"{scene_name}{stem}", suffix)


def _heading(value: str) -> float | None:
    """The DEF3D layer dropdown's choice as a heading (None: the robot's own)."""
    return None if value == "robot heading" else float(np.deg2rad(float(value.split()[0])))


def _description_md(name: str, description: str) -> str:
    lines = description.strip().splitlines()
    head = lines[0] if lines else name
    rest = " ".join(line.strip() for line in lines[1:])
    return f"### {name}\n**{head}**\n\n{rest}"


def robot_state(frame: Frame) -> str:
    """What the robot is doing, in words, true at every moment: at the start, paused, moving,
    turning, standing, and after the episode ended."""
    t = frame.t_s
    if frame.status == "success":
        return f"**Goal reached** at t = {t:.1f} s ({frame.visited} of {len(frame.goals)} goals)"
    if frame.status == "collision":
        return f"**Collided** at t = {t:.1f} s"
    if frame.status == "timeout":
        return f"**Timed out** at t = {t:.1f} s"
    if not frame.playing:
        if t == 0.0:
            return "**Ready** at the start (t = 0 s): press Play or Step"
        return f"**Paused** at t = {t:.1f} s"
    v, w = frame.velocity
    if abs(v) >= STOPPED_MPS:
        what = f"driving at {v:.2f} m/s"
    elif abs(w) > TURNING_RADPS:
        what = f"turning on the spot at {w:+.2f} rad/s"
    else:
        what = "standing"
    return f"**Playing**, t = {t:.1f} s: {what}"


def stall_banner(frame: Frame) -> str:
    """The banner over the status while the robot stalls ("" otherwise)."""
    st = frame.stall
    if st is None:
        return ""
    what = f"turning on the spot at {st.w_radps:+.2f} rad/s" if st.turning else "standing"
    planner = f" The planner says: {st.reason}." if st.reason else ""
    return (
        f"### ⚠ Stalled since t = {st.since_s:.1f} s ({st.duration_s:.0f} s)\n"
        f"{what}, the goal not reached (stall: stopped {STALL_MIN_S:g} s or more). "
        f"**Why:** {st.cause_text} (`{st.cause}`).{planner}"
    )


def status_markdown(frame: Frame, legend=(np.nan, np.nan)) -> str:
    """The status panel: the robot's state, the planner's command and why, timing, ties."""
    d = frame.decision
    parts = [robot_state(frame)]
    if d is None:
        parts.append("No decision: the course is finished or has no goal.")
        return "\n\n".join(parts)
    if frame.status != "running":
        which = "Last decision"
    elif not frame.playing:
        which = "Next command (planned; applied when playing)"
    else:
        which = "Command"
    stages = ", ".join(f"{k} {v:.2f}" for k, v in d.timings_ms.items() if k != "total")
    parts += [
        f"**{which}** of `{d.evaluator}`: v = {d.v_mps:.2f} m/s, w = {d.w_radps:.2f} rad/s; "
        f"planner: {d.status}" + (f" ({d.reason})" if d.reason else ""),
        f"**Goal** {d.goal_distance_m:.2f} m away; admissible {int(d.admissible.sum())} of "
        f"{d.candidates.n} candidates",
        f"**Planner** {d.timings_ms.get('total', float('nan')):.2f} ms ({stages})",
    ]
    if d.n_tied > 1:
        parts.append(
            f"**{d.n_tied} candidates tied at the best score**; the tie rule took #{d.chosen} "
            "(heading closest to the shortest path, then the faster)"
        )
    return "\n\n".join(parts)


def ranking_markdown(d, k: int = 5) -> str:
    order = np.argsort(-np.where(np.isfinite(d.scores), d.scores, -np.inf))[:k]
    rows = ["**Top candidates**", "| # | v | w | score |", "|---|---|---|---|"]
    for i in order:
        if np.isfinite(d.scores[i]):
            rows.append(
                f"| {i} | {d.candidates.v_mps[i]:.2f} | {d.candidates.w_radps[i]:.2f} | {d.scores[i]:.3f} |"
            )
    return "\n".join(rows)


def compare_markdown(decisions) -> str:
    """Each evaluator's command; first line: whether they all agree."""
    from workbench.app.layers import compare_groups

    groups = compare_groups(decisions)
    if len(groups) == 1 and len(decisions) > 1:
        head = f"**All {len(decisions)} evaluators agree**: {groups[0][2].split(': ', 1)[1]}"
    else:
        head = f"**{len(groups)} different commands** from {len(decisions)} evaluators"
    rows = [
        head,
        "",
        "| evaluator | v (m/s) | w (rad/s) | score | status |",
        "|---|---|---|---|---|",
    ]
    for name, d in decisions.items():
        score = d.scores[d.chosen] if d.chosen >= 0 else float("nan")
        turn = " (turn in place)" if abs(d.v_mps) < 1e-6 and abs(d.w_radps) > 1e-9 else ""
        rows.append(
            f"| {name} | {d.v_mps:.2f} | {d.w_radps:.2f}{turn} | {score:.3f} | {d.status} |"
        )
    return "\n".join(rows)
