"""Everything the workbench draws in the 3-D scene, from a :class:`~workbench.app.session.Frame`.

One viser node per layer, created once and updated in place by assigning handle properties
(viser sends only what changed). Layers:

    /world/obstacles/<i>  extruded obstacles (draggable)       /world/people    moving people
    /robot                body + heading (half transparent)    /trail           driven path by speed
    /map/cells            wall and thickened cells of the scan  /map/utility     cost-to-go heatmap
    /scan/beams           laser beams to their endpoints
    /plan/candidates      admissible arcs, thin, by score       /plan/rejected   inadmissible, dimmed
    /plan/endpoints       a dot at the end of every arc         /plan/top        the best k, thicker
    /plan/turns           turn-in-place candidates (v = 0): an arrow around the robot per candidate
    /plan/chosen          the chosen arc                        /plan/inspected  the inspected arc
    /plan/path            shortest path in the utility          /plan/tube       PFEF's corridor
    /route                global route                          /compass         DEF3D's headings
    /goals/*              course goals, the current one draggable; /subgoal the intermediate goal
    /compare/*            each evaluator's choice, labelled at its arc (compare mode)
    /overlays/*           runs kept across Reset                /stall           the stall banner

Every planning layer is drawn above the robot's body, so the body never hides where arcs start.
The same code draws the simulator, a replayed log and a live robot (``draw_decision`` needs only
a Decision). The workbench's layers are a view of its :class:`Session`: drags and clicks call the
session's methods; what is shown (layers, camera, top k) is read from the frame.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import viser

from planner.evaluators import evaluator_info
from workbench.app.client_js import start_drag_preview
from workbench.app.coalesce import LatestWork
from workbench.app.colors import candidate_colours, dimmed, heatmap_rgb, speed_colours
from workbench.app.meshes import (
    ROBOT_BODY_HEIGHT_M,
    disk_outline,
    grid_image,
    load_robot_mesh,
    obstacle_mesh,
    prism,
    robot_body,
    seen_from_above,
)
from workbench.app.session import LAYER_DEFAULTS, Frame, Session, obstacle_reference

Z_GROUND = -0.02
Z_UTILITY = -0.01
Z_CELLS = 0.005
Z_PLAN = ROBOT_BODY_HEIGHT_M + 0.03
"""Height of the planning layers, metres: above the robot's body (seen from above)."""
UPSAMPLE = 2
HEATMAP_PERIOD_S = 0.5
"""While playing, the heatmap texture is re-sent at most this often: a browser decoding a new
texture every 100 ms (software WebGL) shows it blank half the time. Edits redraw it at once."""
CANDIDATE_PX = 1.5
"""Width of a candidate arc on screen, pixels (thin: 316 arcs stay apart at any zoom)."""
TOP_PX = 4.0
"""Width of the best k arcs on screen, pixels."""
ENDPOINT_M = 0.015
"""Diameter of the dot at the end of each arc, metres."""
TURN_GAP_M = 0.12
"""A turn-in-place arrow runs this far outside the robot's radius, metres."""
TURN_POINTS = 8
"""Points per turn-in-place arrow."""
ARROW_HEAD_M = 0.07
"""Length of an arrow head's barbs, metres."""
STANDING_MPS = 1e-6
"""Candidates slower than this (m/s) do not move: turning in place, drawn as an arrow."""
FOLLOW_HEIGHT_M = 3.0
"""Camera height when following starts, metres (the user may zoom from there)."""
FOLLOW_TILT = 0.03
"""The follow camera sits this fraction of its height behind the robot (a view straight down
has no "up" on screen): north up, or the robot's heading up in the robot frame."""
FOLLOW_MOVE_M = 0.01
"""The follow camera moves once the robot moved this far (metres) or turned 0.01 rad."""
# Colours of the layers (RGB); the panel's legend is built from these same constants.
GOAL_CURRENT = (255, 200, 0)
GOAL_VISITED = (60, 180, 75)
GOAL_PENDING = (160, 160, 110)
SUBGOAL = (255, 140, 0)
# Lines: each its own hue, none in the heatmap's or the candidates' palette.
CHOSEN = (230, 0, 160)
INSPECTED = (120, 255, 0)
PATH = (255, 255, 255)
ROUTE = (40, 90, 255)
TUBE = (255, 180, 60)
# The world and DEF3D's compass.
COMPASS = (230, 230, 230)
OBSTACLE_KNOWN = (110, 110, 125)
OBSTACLE_UNKNOWN = (200, 90, 90)
PEOPLE = (250, 120, 40)
EMPTY_SEGMENTS = np.zeros((0, 2, 3), dtype=np.float32)
ARC_SEGMENTS = 4
"""Segments per drawn candidate arc (its projected states are thinned to this many). Driving
four of the shipped scenes, four keep every arc within 8 mm of its curve (4 px with the follow camera);
three would be 23 mm, five cost a quarter more to draw."""
GROUND_CELL_M = 1.0
"""Spacing of the ground grid's lines, metres."""
GROUND_GREY = (205, 205, 205)
"""Colour of the ground grid's lines."""
GROUND_MARGIN_M = 2.0
"""The ground grid reaches this far beyond the world's bounds, metres."""
LINE_PX = {"route": 3.0, "trail": 2.5, "heading": 3.0, "overlay": 2.5}
"""Widths of the route, the trail, the robot's heading tick and kept runs, screen pixels. In
screen units a line is drawn once; in world units viser draws it twice (a core and a blended
antialiasing fringe), and a software renderer pays for every segment drawn."""
TRAIL_STEP_M = 0.05
"""The trail is drawn through a point per this much distance driven, metres: a robot standing
or turning on the spot adds segments of no length that cost as much to draw as long ones."""


def evaluator_colour(name: str) -> tuple[int, int, int]:
    """An evaluator's display colour from the registry (black for a name it does not know:
    a kept run of an evaluator that was unregistered since)."""
    try:
        return evaluator_info(name).colour_rgb
    except ValueError:
        return (0, 0, 0)


_NO_POINT = np.zeros((1, 3), np.float32)


def _yaw_wxyz(theta: float) -> tuple[float, float, float, float]:
    return (float(np.cos(theta / 2)), 0.0, 0.0, float(np.sin(theta / 2)))


def polyline_segments(xy: np.ndarray, z: float) -> np.ndarray:
    """(K-1, 2, 3) segments joining consecutive points of a (K, 2) polyline at height z."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        return EMPTY_SEGMENTS
    seg = np.stack([xy[:-1], xy[1:]], axis=1)
    return np.concatenate([seg, np.full((*seg.shape[:2], 1), z)], axis=2).astype(np.float32)


def ground_lines(bounds, cell_m: float = GROUND_CELL_M) -> np.ndarray:
    """(S, 2, 3) segments of a ground grid covering ``bounds`` (x_min, y_min, x_max, y_max,
    metres), its lines on whole multiples of ``cell_m``. Thin lines, not viser's grid: its plane
    runs a shader over every pixel it covers, a sixth of a frame in a software-rendered browser;
    and only over the world (plus :data:`GROUND_MARGIN_M`), not the whole view."""
    x0, y0, x1, y1 = bounds
    xs = cell_m * np.arange(np.floor(x0 / cell_m), np.ceil(x1 / cell_m) + 1)
    ys = cell_m * np.arange(np.floor(y0 / cell_m), np.ceil(y1 / cell_m) + 1)
    seg = np.zeros((len(xs) + len(ys), 2, 3), np.float32)
    seg[: len(xs), :, 0] = xs[:, None]
    seg[: len(xs), 0, 1], seg[: len(xs), 1, 1] = ys[0], ys[-1]
    seg[len(xs) :, :, 1] = ys[:, None]
    seg[len(xs) :, 0, 0], seg[len(xs) :, 1, 0] = xs[0], xs[-1]
    seg[:, :, 2] = Z_GROUND
    return seg


def spaced_points(xy: np.ndarray, step_m: float) -> np.ndarray:
    """Indices of a (K, 2) polyline's points, about ``step_m`` apart along it: the first point
    of each ``step_m`` of distance driven, and always the first and the last (the pose now). A
    stretch with no distance (standing, turning on the spot) keeps no point; a corner moves by
    less than ``step_m``."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if len(xy) <= 2:
        return np.arange(len(xy))
    along = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    bucket = np.floor(along / step_m)
    first = np.flatnonzero(np.diff(bucket, prepend=-1.0) > 0)
    return np.union1d(first, [len(xy) - 1])


def arc_states(t: int) -> np.ndarray:
    """Indices of the projected states an arc is drawn through, of its ``t``: at most
    ``ARC_SEGMENTS`` evenly spread, always the last one. Each drawn segment costs a software
    renderer as much as a long one; 316 arcs of every state were a third of a frame's time."""
    return np.unique(np.round(np.linspace(0, t - 1, min(t, ARC_SEGMENTS))).astype(int))


def arc_segment_count(t: int) -> int:
    """How many segments one arc of ``t`` projected states is drawn with."""
    return len(arc_states(t))


def _arcs(decision, rows: np.ndarray, z: float, *, thin: bool = True) -> np.ndarray:
    """(len(rows) * S, 2, 3): the arcs of candidates ``rows``, each from the robot through S of
    its T projected states (:func:`arc_states`; all T with ``thin=False``: one arc alone, as
    the chosen and the inspected ones, costs nothing to draw in full)."""
    c = decision.candidates
    rows = np.asarray(rows, dtype=int)
    t_all = c.x_m.shape[1]
    n, keep = len(rows), arc_states(t_all) if thin else np.arange(t_all)
    t = len(keep)
    if n == 0:
        return EMPTY_SEGMENTS
    xs = np.concatenate([np.full((n, 1), decision.pose[0]), c.x_m[rows][:, keep]], axis=1)
    ys = np.concatenate([np.full((n, 1), decision.pose[1]), c.y_m[rows][:, keep]], axis=1)
    start = np.stack([xs[:, :-1], ys[:, :-1]], axis=-1)
    end = np.stack([xs[:, 1:], ys[:, 1:]], axis=-1)
    seg = np.stack([start, end], axis=2).reshape(n * t, 2, 2)
    return np.concatenate([seg, np.full((n * t, 2, 1), z)], axis=2).astype(np.float32)


def turns_in_place(decision) -> np.ndarray:
    """(N,) bool: candidates that turn without moving (v = 0, w != 0, not the brake)."""
    c = decision.candidates
    return (np.abs(c.v_mps) < STANDING_MPS) & (np.abs(c.w_radps) > 1e-9) & ~c.is_brake


def turn_glyphs(decision, rows, radius_m: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """Arrows around the robot for turn-in-place candidates ``rows``: each an arc of radius
    ``radius_m`` from the robot's heading to the candidate's heading at the horizon, with a head.

    Returns segments (len(rows) * (TURN_POINTS + 1), 2, 3) and their tips (len(rows), 2).
    """
    c = decision.candidates
    rows = np.asarray(rows, dtype=int)
    if rows.size == 0:
        return EMPTY_SEGMENTS, np.zeros((0, 2))
    x0, y0, th0 = decision.pose
    end = c.theta_rad[rows, -1]
    frac = np.linspace(0.0, 1.0, TURN_POINTS)
    ang = th0 + (end - th0)[:, None] * frac[None]  # (R, P)
    px, py = x0 + radius_m * np.cos(ang), y0 + radius_m * np.sin(ang)
    pts = np.stack([px, py], axis=-1)
    arc = np.stack([pts[:, :-1], pts[:, 1:]], axis=2)  # (R, P-1, 2, 2)
    tip = pts[:, -1]
    # The head: two barbs back along the arc, on either side of it.
    spin = np.sign(end - th0)[:, None]
    back = np.stack([np.sin(end), -np.cos(end)], axis=-1) * spin  # tangent, against the turn
    out = np.stack([np.cos(end), np.sin(end)], axis=-1)
    barbs = []
    for side in (-1.0, 1.0):
        b = tip + ARROW_HEAD_M * (back + 0.6 * side * out)
        barbs.append(np.stack([tip, b], axis=1)[:, None])
    seg = np.concatenate([arc, *barbs], axis=1).reshape(-1, 2, 2)
    seg = np.concatenate([seg, np.full((*seg.shape[:2], 1), z)], axis=2).astype(np.float32)
    return seg, tip


def top_candidates(decision, k: int) -> np.ndarray:
    """Indices of the ``k`` best admissible candidates, best first."""
    finite = np.isfinite(decision.scores)
    order = np.argsort(-np.where(finite, decision.scores, -np.inf), kind="stable")
    return order[: min(k, int(finite.sum()))]


def candidate_layers(decision, *, top_k: int = 5, radius_m: float = 0.25) -> dict:
    """Geometry of every candidate for the 3-D view (one array per layer, plain numpy).

    Keys: ``admissible`` / ``rejected`` segments (S, 2, 3) and their per-vertex ``*_colours``
    (S, 2, 3) uint8 (admissible arcs by score, rejected ones dimmed), ``endpoints`` (N, 3) and
    ``endpoint_colours`` (N, 3) -- the arc's end, or a turn's arrow tip --, ``top`` segments of
    the best ``top_k`` and ``top_colours``, ``turns`` arrow segments and ``turn_colours``.
    """
    c = decision.candidates
    n, t = c.x_m.shape[0], arc_segment_count(c.x_m.shape[1])
    colours = candidate_colours(decision.scores)
    ok = np.isfinite(decision.scores)
    turning = turns_in_place(decision)
    moving = ~turning
    glyph_r = radius_m + TURN_GAP_M
    out = {}
    for key, rows in (
        ("admissible", np.flatnonzero(ok & moving)),
        ("rejected", np.flatnonzero(~ok & moving)),
    ):
        out[key] = _arcs(decision, rows, Z_PLAN - (0.004 if key == "rejected" else 0.0))
        out[key + "_colours"] = np.repeat(colours[rows], 2 * t, axis=0).reshape(-1, 2, 3)
    turn_rows = np.flatnonzero(turning)
    seg, tips = turn_glyphs(decision, turn_rows, glyph_r, Z_PLAN)
    out["turns"] = seg
    out["turns_colours"] = np.repeat(colours[turn_rows], 2 * (TURN_POINTS + 1), axis=0).reshape(
        -1, 2, 3
    )
    ends = np.column_stack([c.x_m[:, -1], c.y_m[:, -1]])
    ends[turn_rows] = tips
    out["endpoints"] = np.column_stack([ends, np.full(n, Z_PLAN + 0.002)]).astype(np.float32)
    out["endpoint_colours"] = colours
    best = top_candidates(decision, top_k)
    best_moving = best[moving[best]]
    top_turn, _ = turn_glyphs(decision, best[turning[best]], glyph_r, Z_PLAN + 0.004)
    out["top"] = np.concatenate([_arcs(decision, best_moving, Z_PLAN + 0.004), top_turn])
    out["top_colours"] = np.concatenate(
        [
            np.repeat(colours[best_moving], 2 * t, axis=0).reshape(-1, 2, 3),
            np.repeat(colours[best[turning[best]]], 2 * (TURN_POINTS + 1), axis=0).reshape(
                -1, 2, 3
            ),
        ]
    )
    return out


def candidate_segments(decision) -> tuple[np.ndarray, np.ndarray]:
    """All candidate arcs as segments (N * T, 2, 3) and their colours (N * T, 2, 3)."""
    n = decision.candidates.n
    points = _arcs(decision, np.arange(n), Z_PLAN)
    t = arc_segment_count(decision.candidates.x_m.shape[1])
    colours = np.repeat(candidate_colours(decision.scores), 2 * t, axis=0).reshape(n * t, 2, 3)
    return points, colours


def arc_segments(decision, index: int, z: float = Z_PLAN + 0.01, *, radius_m: float = 0.25):
    """Segments of candidate ``index``: its arc, or its arrow when it turns in place."""
    if turns_in_place(decision)[index]:
        return turn_glyphs(decision, [index], radius_m + TURN_GAP_M, z)[0]
    return _arcs(decision, [index], z, thin=False)


def arc_end(decision, index: int, *, radius_m: float = 0.25) -> tuple[float, float]:
    """Where candidate ``index`` ends on screen: its last state, or its arrow's tip."""
    if index < 0:
        return (float(decision.pose[0]), float(decision.pose[1]))
    if turns_in_place(decision)[index]:
        tip = turn_glyphs(decision, [index], radius_m + TURN_GAP_M, Z_PLAN)[1][0]
        return (float(tip[0]), float(tip[1]))
    c = decision.candidates
    return (float(c.x_m[index, -1]), float(c.y_m[index, -1]))


def tube_outline(path_xy: np.ndarray, half_width_m: float, z: float) -> np.ndarray:
    """Segments of the outline of the corridor within ``half_width_m`` of a (M, 2) polyline:
    both offset sides (by the vertex normals) and a half circle round each end."""
    p = np.asarray(path_xy, dtype=float).reshape(-1, 2)
    if len(p) < 2:
        return EMPTY_SEGMENTS
    d = np.diff(p, axis=0)
    d /= np.maximum(np.hypot(*d.T), 1e-12)[:, None]
    tangent = np.vstack([d[:1], d[:-1] + d[1:], d[-1:]])
    tangent /= np.maximum(np.hypot(*tangent.T), 1e-12)[:, None]
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    parts = [
        polyline_segments(p + half_width_m * normal, z),
        polyline_segments(p - half_width_m * normal, z),
    ]
    for end, sign in ((0, -1.0), (-1, 1.0)):
        base = np.arctan2(normal[end, 1], normal[end, 0])
        ang = base - sign * np.linspace(0.0, np.pi, 13)
        parts.append(
            polyline_segments(
                p[end] + half_width_m * np.column_stack([np.cos(ang), np.sin(ang)]), z
            )
        )
    return np.concatenate(parts)


def map_cells(decision) -> tuple[np.ndarray, np.ndarray]:
    """Point positions (M, 3) and colours of wall (dark) and thickened (light) cells."""
    m = decision.local_map
    iy, ix = np.nonzero(m.thickened)
    x, y = m.spec.cells_to_world(iy, ix)
    pts = np.column_stack([x, y, np.full(x.size, Z_CELLS)]).astype(np.float32)
    colours = np.where(
        m.wall[iy, ix][:, None], np.array([[30, 30, 30]]), np.array([[190, 170, 150]])
    ).astype(np.uint8)
    return pts, colours


def utility_layer(
    decision, *, heading_rad: float | None = None
) -> tuple[np.ndarray, float, float] | None:
    """The heatmap image of the decision's cost-to-go (for def3d: the layer closest to the
    robot's heading, or to ``heading_rad``), with its finite (lo, hi) for the legend."""
    u = decision.utility
    if u is None:
        return None
    cost = u.cost_to_go
    if cost.ndim == 3:
        cost = cost[def3d_layer(cost.shape[0], decision.pose[2], heading_rad)]
    return heatmap_rgb(cost, upsample=UPSAMPLE)


def def3d_layer(k: int, robot_heading_rad: float, heading_rad: float | None = None) -> int:
    """Which of DEF3D's ``k`` heading layers is shown: the one nearest ``heading_rad``, or the
    robot's heading when that is None (layer j holds heading j * 2 pi / k)."""
    heading = robot_heading_rad if heading_rad is None else heading_rad
    return int(np.rint(heading / (2 * np.pi / k))) % k


def view_bounds(world, pose, goals) -> tuple[float, float, float, float]:
    """What the camera must show: the static world, the robot and every goal."""
    pts = np.vstack([np.asarray(pose[:2], float)[None], np.asarray(goals, float).reshape(-1, 2)])
    x0, y0, x1, y1 = world.bounds()
    if (x0, y0, x1, y1) == (0.0, 0.0, 0.0, 0.0):  # an empty world
        x0, y0 = pts.min(axis=0)
        x1, y1 = pts.max(axis=0)
    lo = np.minimum([x0, y0], pts.min(axis=0))
    hi = np.maximum([x1, y1], pts.max(axis=0))
    return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


class Layers:
    """The 3-D scene of one viser server.

    ``session``: the workbench's; drags and clicks on obstacles and the goal then call its
    methods through ``guard`` (a wrapper that turns a failure into a notification). Replay and
    the robot bridge pass none and draw with :meth:`draw_robot` / :meth:`draw_decision`.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        *,
        session: Session | None = None,
        guard: Callable | None = None,
    ):
        self.server = server
        self.scene = server.scene
        self.session = session
        self._guard = guard or (lambda func: func)
        self._obstacle_handles: list[viser.MeshHandle | None] = []
        self._drags: dict[str, np.ndarray] = {}
        """Scene-node name -> grab offset of the drags in progress."""
        self.edits: LatestWork | None = None
        """Runs the drags' re-plans off viser's event loop (made with the first draggable)."""
        self._obstacle_signature: tuple = ()
        self._obstacle_placed: dict[int, tuple[float, float, float]] = {}
        """Obstacle index -> the position last sent for its node."""
        self._world_bounds: tuple[float, float, float, float] | None = None
        self.visible: dict[str, bool] = dict(LAYER_DEFAULTS)
        self.def3d_heading_rad: float | None = None
        self.dim_heatmap = False
        self.top_k = 5
        self.radius_m = 0.25
        self._heatmap_sent = -1e9
        self._live = False
        self._paused_heatmap = False
        """Whether the last draw not live sent the heatmap (so it is current until playing)."""
        self.legend = (0.0, 0.0)
        self._camera_epoch = -1
        self._camera_mode = "free"
        self._followed: dict[int, tuple[float, float, float, float]] = {}
        """Client id -> the robot pose (x, y, theta) its follow camera was last placed for, and
        the camera's height then."""
        s = self.scene
        # No shadows and no environment map: a top-down map gains nothing from them, and a
        # software-rendered page spent a third of every frame on the shadow maps and a fifth on
        # image-based lighting (the lights alone shade the obstacles).
        s.configure_default_lights(enabled=True, cast_shadow=False)
        s.configure_environment_map(None)
        self.grid: viser.LineSegmentsHandle = s.add_line_segments(
            "/ground",
            ground_lines((-20.0, -20.0, 20.0, 20.0)),
            GROUND_GREY,
            thickness=1.0,
            thickness_units="screen",
        )
        self.utility: viser.ImageHandle = s.add_image(
            "/map/utility",
            np.zeros((4, 4, 3), np.uint8),
            10.0,
            10.0,
            position=(0, 0, Z_UTILITY),
            visible=False,
        )
        self.cells: viser.PointCloudHandle = s.add_point_cloud(
            "/map/cells",
            _NO_POINT,
            np.zeros((1, 3), np.uint8),
            point_size=0.05,
            precision="float32",
            point_shape="square",
        )
        self.beams: viser.LineSegmentsHandle = s.add_line_segments(
            "/scan/beams", EMPTY_SEGMENTS, (255, 80, 80), thickness=0.005, visible=False
        )
        self.endpoints: viser.PointCloudHandle = s.add_point_cloud(
            "/scan/endpoints",
            _NO_POINT,
            (220, 30, 30),
            point_size=0.03,
            precision="float32",
            point_shape="circle",
        )

        def screen_lines(name, colour, px) -> viser.LineSegmentsHandle:
            return s.add_line_segments(
                name, EMPTY_SEGMENTS, colour, thickness=px, thickness_units="screen"
            )

        self.rejected = screen_lines("/plan/rejected", (95, 95, 95), 1.0)
        self.candidates = screen_lines("/plan/candidates", (0, 0, 0), CANDIDATE_PX)
        self.turns = screen_lines("/plan/turns", (0, 0, 0), CANDIDATE_PX)
        self.top = screen_lines("/plan/top", (0, 0, 0), TOP_PX)
        self.arc_ends: viser.PointCloudHandle = s.add_point_cloud(
            "/plan/endpoints",
            _NO_POINT,
            np.zeros((1, 3), np.uint8),
            point_size=ENDPOINT_M,
            precision="float32",
            point_shape="circle",
        )
        # The chosen and inspected arcs are wide lines drawn under the thin candidates, so the
        # candidates stay visible on top of them.
        self.chosen = screen_lines("/plan/chosen", CHOSEN, 6.0)
        self.inspected = screen_lines("/plan/inspected", INSPECTED, 6.0)
        self.path = screen_lines("/plan/path", PATH, 3.0)
        self.tube = screen_lines("/plan/tube", TUBE, 2.0)
        self.compass = screen_lines("/compass", COMPASS, 1.5)
        self.compass_shown = screen_lines("/compass_shown", GOAL_CURRENT, 4.0)
        self.compass_label: viser.LabelHandle = s.add_label(
            "/compass_label", "", position=(0, 0, Z_PLAN), visible=False
        )
        self.route = screen_lines("/route", ROUTE, LINE_PX["route"])
        self.trail = screen_lines("/trail", (0, 0, 0), LINE_PX["trail"])
        self.subgoal: viser.IcosphereHandle = s.add_icosphere(
            "/subgoal", radius=0.12, color=SUBGOAL, position=(0, 0, 0.12), subdivisions=1
        )  # 80 faces, not 320: round enough at 12 cm
        self.stall_label: viser.LabelHandle = s.add_label(
            "/stall", "", position=(0, 0, 0.6), visible=False, font_screen_scale=1.3
        )
        self.people: viser.BatchedMeshHandle | None = None
        self._people_count = -1
        self.robot: viser.MeshHandle | None = None
        self.heading: viser.LineSegmentsHandle | None = None
        self._robot_key: tuple[float, str] | None = None
        """(radius_m, mesh file) the robot node was built for."""
        self.goal_handles: list[viser.MeshHandle] = []
        self._goal_signature: tuple = ()
        self.compare_nodes: dict[str, viser.LineSegmentsHandle] = {}
        self.compare_labels: dict[str, viser.LabelHandle] = {}
        self.compare_leaders: viser.LineSegmentsHandle = screen_lines(
            "/compare_leaders", (40, 40, 40), 1.0
        )
        self.overlay_nodes: list[tuple[viser.LineSegmentsHandle, viser.LabelHandle]] = []
        self._overlay_signature: tuple = ()

    # ------------------------------------------------------------------------------------
    def frame_camera(self, bounds, *, clients: bool = False) -> None:
        """Place the camera high above the world's middle with a narrow field of view, which
        gives a near top-down view (viser has no orthographic camera): for tabs opened from now
        on, and with ``clients`` also for every open tab."""
        x0, y0, x1, y1 = bounds  # (x_min, y_min, x_max, y_max) of what must be in view
        span = max(x1 - x0, y1 - y0, 10.0)
        # Aim right of the middle: the panel covers the right third of the page.
        cx, cy = (x0 + x1) / 2 + 0.22 * span, (y0 + y1) / 2
        fov = np.deg2rad(30.0)
        height = 0.6 * span / np.tan(fov / 2)
        position, look_at = (cx, cy - 0.08 * height, height), (cx, cy, 0.0)
        cam = self.server.initial_camera
        cam.position = position
        cam.look_at = look_at
        cam.up = (0.0, 0.0, 1.0)
        cam.fov = fov
        if clients:
            for client in self.server.get_clients().values():
                with client.atomic():  # position first: setting it moves look_at along
                    client.camera.up_direction = (0.0, 0.0, 1.0)
                    client.camera.position = position
                    client.camera.look_at = look_at
        m = GROUND_MARGIN_M
        self.grid.points = ground_lines((x0 - m, y0 - m, x1 + m, y1 + m))

    def _apply_camera(self, frame: Frame) -> None:
        """Frame the world when the session asks (scene change, "Frame all"), follow the robot
        in the follow modes."""
        view = frame.view
        if view.camera_epoch != self._camera_epoch:
            first = self._camera_epoch < 0
            self._camera_epoch = view.camera_epoch
            self._world_bounds = view_bounds(frame.world, frame.pose, frame.goals)
            self.frame_camera(self._world_bounds, clients=not first)
        if view.camera != self._camera_mode:
            self._camera_mode = view.camera
            self._followed = {}
        if view.camera == "free":
            return
        x, y, th = frame.pose
        robot_frame = view.camera == "follow_robot_frame"
        for client in self.server.get_clients().values():
            last = self._followed.get(client.client_id)
            height = FOLLOW_HEIGHT_M
            if last is not None:
                moved = np.hypot(x - last[0], y - last[1])
                turned = abs(np.angle(np.exp(1j * (th - last[2])))) if robot_frame else 0.0
                if moved < FOLLOW_MOVE_M and turned < 0.01:
                    continue
                # The user's zoom: the tab's own camera distance, once the tab has caught up
                # with the last placement (before that it reports where it was).
                cam = client.camera
                height = last[3]
                if np.allclose(np.asarray(cam.look_at)[:2], last[:2], atol=1e-3):
                    height = float(np.linalg.norm(np.subtract(cam.position, cam.look_at)))
            back = (np.cos(th), np.sin(th)) if robot_frame else (0.0, 1.0)
            tilt = FOLLOW_TILT * height
            with client.atomic():  # position first: setting it moves look_at along
                client.camera.up_direction = (0.0, 0.0, 1.0)
                client.camera.position = (x - tilt * back[0], y - tilt * back[1], height)
                client.camera.look_at = (x, y, 0.0)
            self._followed[client.client_id] = (x, y, th, height)

    # ------------------------------------------------------------------------------------
    def draw(self, frame: Frame) -> None:
        """Bring every layer up to date with ``frame`` (heatmap throttled while playing)."""
        view = frame.view
        self.visible.update(dict(view.layers))
        self.def3d_heading_rad = view.def3d_heading_rad
        self.dim_heatmap = view.dim_heatmap
        self.top_k = view.top_k
        self.radius_m = frame.model.radius_m
        self._draw_world(frame)
        self._draw_robot(frame)
        self._draw_goals(frame)
        self._draw_trail(frame)
        self._draw_overlays(frame)
        self._draw_stall(frame)
        if frame.decision is not None:
            self.draw_decision(
                frame.decision,
                inspect_index=frame.inspect_index,
                live=frame.playing,
                pfef_half_width_m=frame.config.pfef_max_distance_m,
            )
        else:
            self._hide_decision()
        self._draw_compare(frame)
        self._apply_camera(frame)

    def _hide_decision(self) -> None:
        for handle in (self.candidates, self.rejected, self.turns, self.top, self.chosen):
            handle.points = EMPTY_SEGMENTS
        for handle in (self.inspected, self.path, self.tube, self.compass, self.compass_shown):
            handle.points = EMPTY_SEGMENTS
        self.arc_ends.visible = False
        self.compass_label.visible = False

    def draw_decision(
        self,
        decision,
        *,
        inspect_index: int = -1,
        live: bool = False,
        pfef_half_width_m: float | None = None,
    ) -> None:
        """The planner's layers for one Decision (also used by log replay and the robot bridge).

        ``live``: called from the running loop, so the heatmap may be throttled.
        ``pfef_half_width_m``: PFEF's corridor half-width to draw round the path (pfef only).
        """
        vis = self.visible
        now = time.perf_counter()
        if live and not self._live and self._paused_heatmap:
            # Playing starts: the heatmap shown (a paused state's, never throttled) is current
            # until now, so the first steps need none and the page draws them without waiting
            # for a texture to decode; the throttle runs from here.
            self._heatmap_sent = now
        self._live = live
        throttled = live and vis["utility"] and now - self._heatmap_sent < HEATMAP_PERIOD_S
        layer = None
        if vis["utility"] and not throttled:
            layer = utility_layer(decision, heading_rad=self.def3d_heading_rad)
        if throttled:
            pass
        elif layer is not None:
            self._heatmap_sent = now
            rgb, lo, hi = layer
            spec = decision.utility.spec
            self.utility.image = dimmed(rgb) if self.dim_heatmap else rgb
            size = spec.n_cells * spec.cell_m
            self.utility.render_width = size
            self.utility.render_height = size
            self.utility.position = (spec.centre_xy_m[0], spec.centre_xy_m[1], Z_UTILITY)
            self.utility.visible = True
            self.legend = (lo, hi)
        else:
            self.utility.visible = False
            self.legend = (np.nan, np.nan)
        if not live:
            self._paused_heatmap = layer is not None
        if vis["map"]:
            pts, colours = map_cells(decision)
            if len(pts) == 0:
                pts, colours = _NO_POINT, np.zeros((1, 3), np.uint8)
            self.cells.points = pts
            self.cells.colors = colours
            self.cells.point_size = float(decision.local_map.spec.cell_m)
        self.cells.visible = vis["map"]
        ends = decision.local_map.endpoints_xy_m
        if len(ends):
            self.endpoints.points = np.column_stack([ends, np.full(len(ends), 0.04)]).astype(
                np.float32
            )
        self.endpoints.visible = vis["map"] and len(ends) > 0
        if vis["beams"] and len(ends):
            x, y = decision.pose[0], decision.pose[1]
            seg = np.zeros((len(ends), 2, 3), np.float32)
            seg[:, 0, :2] = (x, y)
            seg[:, 1, :2] = ends
            seg[:, :, 2] = 0.04
            self.beams.points = seg
        self.beams.visible = vis["beams"] and len(ends) > 0
        self._draw_candidates(decision, vis["candidates"])
        self.chosen.points = (
            arc_segments(decision, decision.chosen, Z_PLAN - 0.01, radius_m=self.radius_m)
            if decision.chosen >= 0
            else EMPTY_SEGMENTS
        )
        n = decision.candidates.n
        self.inspected.points = (
            arc_segments(decision, inspect_index, Z_PLAN - 0.008, radius_m=self.radius_m)
            if 0 <= inspect_index < n
            else EMPTY_SEGMENTS
        )
        self.path.points = (
            polyline_segments(decision.path_xy, Z_PLAN + 0.005) if vis["path"] else EMPTY_SEGMENTS
        )
        tube = decision.evaluator == "pfef" and pfef_half_width_m is not None and vis["path"]
        self.tube.points = (
            tube_outline(decision.path_xy, pfef_half_width_m, Z_PLAN - 0.006)
            if tube
            else EMPTY_SEGMENTS
        )
        self._draw_compass(decision)

    def _draw_candidates(self, decision, shown: bool) -> None:
        if not shown:
            for handle in (self.candidates, self.rejected, self.turns, self.top):
                handle.points = EMPTY_SEGMENTS
            self.arc_ends.visible = False
            return
        geo = candidate_layers(decision, top_k=self.top_k, radius_m=self.radius_m)
        for handle, key in (
            (self.candidates, "admissible"),
            (self.rejected, "rejected"),
            (self.turns, "turns"),
            (self.top, "top"),
        ):
            handle.points = geo[key]
            if len(geo[key]):
                handle.colors = geo[key + "_colours"]
        self.arc_ends.points = geo["endpoints"]
        self.arc_ends.colors = geo["endpoint_colours"]
        self.arc_ends.visible = True

    def _draw_compass(self, decision) -> None:
        """DEF3D: a spoke per heading layer round the robot, the one shown in the heatmap
        highlighted and labelled (the heatmap is a slice of a 3-D cost-to-go)."""
        u = decision.utility
        if u is None or u.cost_to_go.ndim != 3:
            self.compass.points = EMPTY_SEGMENTS
            self.compass_shown.points = EMPTY_SEGMENTS
            self.compass_label.visible = False
            return
        k = u.cost_to_go.shape[0]
        x, y, th = decision.pose
        r0, r1 = self.radius_m + 0.35, self.radius_m + 0.6
        ang = 2 * np.pi * np.arange(k) / k
        spokes = np.zeros((k, 2, 3), np.float32)
        spokes[:, 0, :2] = np.column_stack([x + r0 * np.cos(ang), y + r0 * np.sin(ang)])
        spokes[:, 1, :2] = np.column_stack([x + r1 * np.cos(ang), y + r1 * np.sin(ang)])
        spokes[:, :, 2] = Z_PLAN
        ring = np.linspace(0, 2 * np.pi, 49)
        circle = polyline_segments(
            np.column_stack([x + r0 * np.cos(ring), y + r0 * np.sin(ring)]), Z_PLAN
        )
        self.compass.points = np.concatenate([spokes, circle])
        j = def3d_layer(k, th, self.def3d_heading_rad)
        self.compass_shown.points = spokes[j : j + 1]
        deg = round(float(np.rad2deg(ang[j]))) % 360
        self.compass_label.text = f"heatmap: heading {deg} deg"
        self.compass_label.position = (
            float(x + (r1 + 0.1) * np.cos(ang[j])),
            float(y + (r1 + 0.1) * np.sin(ang[j])),
            Z_PLAN,
        )
        self.compass_label.visible = True

    # ------------------------------------------------------------------------------------
    def _draw_world(self, frame: Frame) -> None:
        obstacles = frame.world.obstacles
        signature = tuple(type(o).__name__ + str(getattr(o, "known", True)) for o in obstacles)
        if signature != self._obstacle_signature:
            self._rebuild_obstacles(obstacles)
            self._obstacle_signature = signature
        placed = self._obstacle_placed
        for k, (handle, obstacle) in enumerate(zip(self._obstacle_handles, obstacles, strict=True)):
            if handle is not None and self._dragging(handle):
                placed.pop(k, None)  # the drag moves the node: send the outcome afterwards
            elif handle is not None:
                ref = obstacle_reference(obstacle)
                position = (float(ref[0]), float(ref[1]), 0.0)
                # Compared here, not by viser: its check of every node took 5 ms a frame.
                if placed.get(k) != position:
                    handle.position = position
                    placed[k] = position
        # People: one batched mesh, rebuilt only when the count changes.
        n = len(frame.people_xy)
        if n != self._people_count:
            if self.people is not None:
                self.people.remove()
                self.people = None
            if n:
                v, f = prism(disk_outline(1.0), 1.0)
                self.people = self.scene.add_batched_meshes_simple(
                    "/world/people",
                    v,
                    f,
                    batched_wxyzs=np.tile([1.0, 0, 0, 0], (n, 1)),
                    batched_positions=np.zeros((n, 3)),
                    batched_scales=np.ones((n, 3)),
                    batched_colors=PEOPLE,
                )
            self._people_count = n
        if n:
            self.people.batched_positions = np.column_stack([frame.people_xy, np.zeros(n)])
            self.people.batched_scales = np.column_stack(
                [frame.people_radius, frame.people_radius, np.full(n, 1.7)]
            )

    def _rebuild_obstacles(self, obstacles) -> None:
        self._obstacle_placed = {}
        for h in self._obstacle_handles:
            if h is not None:
                h.remove()
        self._obstacle_handles = []
        for i, obstacle in enumerate(obstacles):
            mesh = obstacle_mesh(obstacle)
            if mesh is not None:
                mesh = seen_from_above(mesh)
            if mesh is None:  # an occupancy grid: an image on the ground, not draggable
                ny, nx = obstacle.occupied.shape
                ref = obstacle_reference(obstacle)
                img = np.repeat(np.repeat(grid_image(obstacle), 2, 0), 2, 1)
                h = self.scene.add_image(
                    f"/world/obstacles/{i}",
                    img,
                    nx * obstacle.cell_m,
                    ny * obstacle.cell_m,
                    position=(ref[0], ref[1], -0.015),
                )
                self._obstacle_handles.append(None)
                h.visible = True
                continue
            colour = OBSTACLE_KNOWN if obstacle.known else OBSTACLE_UNKNOWN
            ref = obstacle_reference(obstacle)
            h = self.scene.add_mesh_simple(
                f"/world/obstacles/{i}",
                mesh[0],
                mesh[1],
                color=colour,
                position=(ref[0], ref[1], 0.0),
                flat_shading=True,
            )
            self._bind_obstacle(h, i)
            self._obstacle_handles.append(h)

    def _make_draggable(self, handle, on_move) -> None:
        """Let the user drag ``handle`` over the ground; ``on_move(xy, phase, client)`` follows.

        The node follows the pointer at once in the dragging page (keeping the offset at which
        it was grabbed, :func:`~workbench.app.client_js.start_drag_preview`) and in the other
        pages with each update; ``on_move`` re-plans on the edit worker, for the newest position
        only (:class:`~workbench.app.coalesce.LatestWork`). ``async``: drag phases then arrive
        in order (start, update..., end), and nothing slow runs in viser's event loop, which
        carries every page's messages.
        """
        name = handle.name
        if self.edits is None:
            self.edits = LatestWork()

        @handle.on_drag("left")
        async def _(event) -> None:
            if event.phase == "start":
                grab = np.asarray(handle.position[:2]) - np.asarray(event.start_position[:2])
                self._drags[name] = grab
                start_drag_preview(event.client, name, grab)
            grab = self._drags.get(name, np.zeros(2))
            target = np.asarray(event.end_position[:2]) + grab
            handle.position = (float(target[0]), float(target[1]), 0.0)
            xy, phase, client = (float(target[0]), float(target[1])), event.phase, event.client

            def job() -> None:
                on_move(xy, phase, client)
                if phase == "end":  # after the edit: a redraw before it would jump back
                    self._drags.pop(name, None)

            self.edits.submit(name, job, keep=phase != "update")

    def _dragging(self, handle) -> bool:
        return handle.name in self._drags

    def _bind_obstacle(self, handle, index: int) -> None:
        def moved(xy, phase, client) -> None:
            self.obstacle_dragged(index, xy, phase, client)

        self._make_draggable(handle, moved)

        @handle.on_click
        async def _(event) -> None:
            if self.session is not None:
                self._guard(lambda e: self.session.select_obstacle(index))(event)

    # --- what a drag does (the workbench's session) -----------------------------------------
    def obstacle_dragged(self, index: int, xy, phase: str, client) -> None:
        """Obstacle ``index`` dragged to ``xy`` (``phase`` start / update / end): the local
        plan follows at once, the global route when the drag ends; the obstacle is selected."""
        if self.session is None or not on_ground(xy):
            return
        session = self.session

        def move(event) -> None:
            session.move_obstacle_to(index, xy, replan_route=phase == "end")
            if phase == "start":
                session.select_obstacle(index)

        self._guard(move)(ClientEvent(client))

    def goal_dragged(self, xy, phase: str, client) -> None:
        """The current goal dragged to ``xy``: re-planned at once."""
        if self.session is None or not on_ground(xy):
            return
        self._guard(lambda e: self.session.set_goal(xy))(ClientEvent(client))

    # ------------------------------------------------------------------------------------
    def bind_ground_clicks(self) -> None:
        """Click the ground: the goal goes there; shift+click: inspect the candidate ending
        nearest; ctrl/cmd+click: add a box there (selected)."""
        session = self.session

        def add_box(xy) -> None:
            session.select_obstacle(session.add_obstacle(xy, kind="box"))

        actions = {None: session.set_goal, "shift": session.inspect_nearest, "cmd/ctrl": add_box}
        for modifier, action in actions.items():
            self._bind_click(modifier, action)

    def _bind_click(self, modifier, action) -> None:
        kwargs = {} if modifier is None else {"modifier": modifier}

        @self.scene.on_click(**kwargs)
        def _(event) -> None:
            xy = ground_point(event.ray_origin, event.ray_direction)
            if xy is not None:
                self._guard(lambda e: action(xy))(event)

    def _draw_robot(self, frame: Frame) -> None:
        self.draw_robot(frame.pose, frame.model.radius_m, mesh_path=frame.robot_mesh)
        if frame.subgoal_xy is not None:
            self.subgoal.position = (frame.subgoal_xy[0], frame.subgoal_xy[1], 0.12)
            self.subgoal.visible = True
        else:
            self.subgoal.visible = False
        self.route.points = (
            polyline_segments(frame.route_xy, 0.02) if self.visible["route"] else EMPTY_SEGMENTS
        )

    def draw_robot(self, pose, radius_m: float, *, mesh_path: str = "") -> None:
        """The robot (a body on two wheels of ``radius_m``, or the model in ``mesh_path``) and
        its heading tick at ``pose``. Half transparent: the arcs start under it."""
        key = (radius_m, mesh_path)
        self.radius_m = radius_m
        if self.robot is None or self._robot_key != key:
            if self.robot is not None:
                self.robot.remove()
                self.heading.remove()
            v, f = load_robot_mesh(mesh_path) if mesh_path else robot_body(radius_m)
            self.robot = self.scene.add_mesh_simple(
                "/robot", v, f, color=(40, 160, 220), opacity=ROBOT_OPACITY
            )
            self.heading = self.scene.add_line_segments(
                "/robot/heading",
                np.array([[[0, 0, Z_PLAN - 0.02], [radius_m, 0, Z_PLAN - 0.02]]], np.float32),
                (255, 255, 255),
                thickness=LINE_PX["heading"],
                thickness_units="screen",
            )
            self._robot_key = key
        x, y, th = pose
        self.robot.position = (x, y, 0.0)
        self.robot.wxyz = _yaw_wxyz(th)

    def _draw_goals(self, frame: Frame) -> None:
        """Goals of the course: reached ones green, the current one gold (draggable), the
        ones still to come pale."""
        signature = (len(frame.goals), frame.task_index)
        if signature != self._goal_signature:
            for h in self.goal_handles:
                h.remove()
            self.goal_handles = []
            v, f = prism(disk_outline(0.15, 16), 0.6)
            for k, _ in enumerate(frame.goals):
                current = k == frame.task_index
                colour = goal_colour(k, frame.task_index)
                h = self.scene.add_mesh_simple(
                    f"/goals/{k}", v, f, color=colour, opacity=None if current else 0.6
                )
                if current:
                    self._make_draggable(
                        h, lambda xy, phase, client: self.goal_dragged(xy, phase, client)
                    )
                self.goal_handles.append(h)
            self._goal_signature = signature
        for h, (gx, gy) in zip(self.goal_handles, frame.goals, strict=True):
            if not self._dragging(h):
                h.position = (gx, gy, 0.0)

    def _draw_trail(self, frame: Frame) -> None:
        if not self.visible["trail"] or len(frame.trail_xy) < 2:
            self.trail.points = EMPTY_SEGMENTS
            return
        keep = spaced_points(frame.trail_xy, TRAIL_STEP_M)
        seg = polyline_segments(frame.trail_xy[keep], 0.015)
        colours = speed_colours(frame.trail_speed[keep][1:], frame.model.v_max_mps)
        self.trail.points = seg
        self.trail.colors = np.repeat(colours[:, None, :], 2, axis=1)

    def _draw_overlays(self, frame: Frame) -> None:
        """Runs kept across Reset: each trail in its evaluator's colour, labelled at its end."""
        signature = tuple(o.label for o in frame.overlays)
        if signature == self._overlay_signature:
            return
        for line, label in self.overlay_nodes:
            line.remove()
            label.remove()
        self.overlay_nodes = []
        for k, run in enumerate(frame.overlays):
            colour = evaluator_colour(run.evaluator)
            line = self.scene.add_line_segments(
                f"/overlays/{k}",
                polyline_segments(run.xy, 0.012),
                colour,
                thickness=LINE_PX["overlay"],
                thickness_units="screen",
            )
            end = run.xy[-1]
            label = self.scene.add_label(
                f"/overlays/{k}_label", run.label, position=(end[0], end[1], 0.3)
            )
            self.overlay_nodes.append((line, label))
        self._overlay_signature = signature

    def _draw_stall(self, frame: Frame) -> None:
        """A label over the robot while it stalls (the panel says why)."""
        st = frame.stall
        if st is None:
            self.stall_label.visible = False
            return
        what = "turning on the spot" if st.turning else "standing"
        self.stall_label.text = f"STALLED {st.duration_s:.0f} s: {what}"
        self.stall_label.position = (frame.pose[0], frame.pose[1], 0.6)
        self.stall_label.visible = True

    def _draw_compare(self, frame: Frame) -> None:
        """Each evaluator's choice in its colour; one label per distinct command, anchored at
        the end of its arc (or of its turn arrow) by a leader line. Evaluators that chose the
        same command share a label ("all agree" when every one did)."""
        decisions = frame.compare or {}
        for name in list(self.compare_nodes):
            if name not in decisions:
                self.compare_nodes.pop(name).remove()
        groups = compare_groups(decisions)
        for name in list(self.compare_labels):
            if name not in {g[0] for g in groups}:
                self.compare_labels.pop(name).remove()
        leaders = []
        for k, (name, d) in enumerate(decisions.items()):
            colour = evaluator_info(name).colour_rgb
            # Thicker for the first ones: arcs of equal choices stay visible round each other.
            seg = (
                arc_segments(
                    d, d.chosen, Z_PLAN + 0.03 + 0.002 * k, radius_m=self.radius_m + 0.05 * k
                )
                if d.chosen >= 0
                else EMPTY_SEGMENTS
            )
            if name not in self.compare_nodes:
                self.compare_nodes[name] = self.scene.add_line_segments(
                    f"/compare/{name}", seg, colour, thickness=0.05 - 0.007 * k
                )
            self.compare_nodes[name].points = seg
        x, y = frame.pose[0], frame.pose[1]
        for key, names, text in groups:
            d = decisions[names[0]]
            end = np.asarray(arc_end(d, d.chosen, radius_m=self.radius_m))
            out = end - (x, y)
            dist = np.hypot(*out)
            out = out / dist if dist > 1e-6 else np.array([0.0, 1.0])
            anchor = end + LABEL_OFFSET_M * out
            if key not in self.compare_labels:
                self.compare_labels[key] = self.scene.add_label(
                    f"/compare/label_{len(self.compare_labels)}_{key}",
                    text,
                    position=(0, 0, 0.4),
                    anchor="center-center",
                )
            label = self.compare_labels[key]
            label.text = text
            label.position = (float(anchor[0]), float(anchor[1]), Z_PLAN + 0.05)
            leaders.append([[end[0], end[1], Z_PLAN + 0.05], [anchor[0], anchor[1], Z_PLAN + 0.05]])
        self.compare_leaders.points = np.asarray(leaders, np.float32) if leaders else EMPTY_SEGMENTS


ROBOT_OPACITY = 0.5
"""The robot's body lets the arcs under it show through."""
LABEL_OFFSET_M = 0.6
"""A compare label sits this far beyond its arc's end, away from the robot, metres."""


def goal_colour(k: int, task_index: int) -> tuple[int, int, int]:
    """Goal ``k`` of a course whose current task is ``task_index``: visited, current, pending."""
    if k < task_index:
        return GOAL_VISITED
    return GOAL_CURRENT if k == task_index else GOAL_PENDING


def compare_groups(decisions: dict) -> list[tuple[str, tuple[str, ...], str]]:
    """Evaluators grouped by the command they chose: ``(key, names, label text)`` per distinct
    command, in the order of the first name. Same command = same (v, w) to the millimetre."""
    groups: dict[tuple, list[str]] = {}
    for name, d in decisions.items():
        groups.setdefault((round(d.v_mps, 3), round(d.w_radps, 3)), []).append(name)
    out = []
    everyone = len(groups) == 1 and len(decisions) > 1
    for (v, w), names in groups.items():
        who = "all agree" if everyone else ", ".join(names)
        what = "turn in place" if abs(v) < STANDING_MPS and abs(w) > 1e-9 else f"v {v:.2f}"
        text = f"{who}: {what}, w {w:+.2f}"
        out.append((names[0], tuple(names), text))
    return out


class ClientEvent:
    """A stand-in event carrying only the client (for callbacks invoked from drags)."""

    def __init__(self, client) -> None:
        self.client = client


MAX_GROUND_M = 1e5
"""Clicks and drags farther than this from the origin are ignored, metres (no world is so big)."""


def on_ground(xy) -> bool:
    """Whether ``xy`` is two finite numbers within ``MAX_GROUND_M`` of the origin."""
    try:
        x, y = (float(c) for c in xy)
    except (TypeError, ValueError):
        return False
    return bool(np.isfinite(x) and np.isfinite(y) and np.hypot(x, y) <= MAX_GROUND_M)


def ground_point(origin, direction) -> tuple[float, float] | None:
    """Where a click ray meets the ground plane z = 0 (None if it never does, or the ray is not
    three finite numbers each, or the point is farther than ``MAX_GROUND_M``)."""
    try:
        o = np.asarray(origin, dtype=float).reshape(3)
        d = np.asarray(direction, dtype=float).reshape(3)
    except (TypeError, ValueError):
        return None
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))) or abs(d[2]) < 1e-9:
        return None
    t = -o[2] / d[2]
    if t <= 0:
        return None
    p = o + t * d
    xy = (float(p[0]), float(p[1]))
    return xy if on_ground(xy) else None
