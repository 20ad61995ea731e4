"""The local grid map built from the latest range scan (Belker & Schulz 2002, section 4.2).

Conventions fixed here and used everywhere else:

* The map is a square, axis-aligned with the world frame and centred on the robot. It is not
  snapped to a global lattice: cell boundaries move with the robot, so the planner's answer is
  invariant under translating scan, pose and goal together.
* Arrays are indexed ``[iy, ix]``; row 0 is the -Y edge, column 0 the -X edge.
* Positions are converted to cells from their *offset to the map centre* (metres), which keeps the
  arithmetic independent of where in the world the robot is. Use :meth:`GridSpec.offsets_to_cells`
  and :meth:`GridSpec.cell_centres_offsets` (or the world wrappers); nothing else converts by hand.

Map layers (all ``(ny, nx)``):

* ``wall``: a beam endpoint lies in the cell (paper: "each cell that contains a sensor reading is
  marked as a wall cell").
* ``distance_m``: Euclidean distance from the cell centre to the nearest wall-cell centre (``inf``
  without walls), computed by an exact Euclidean distance transform; within half a cell diagonal
  of the thickening threshold it is the exact distance to the nearest wall point instead, so that
* ``thickened``: the wall cells and every cell with ``distance_m < robot radius + margin`` -- the
  walls grown by the robot so the robot can be planned for as a point -- holds exactly: a free
  cell's centre is at least radius + margin from everything the scan hit. The margin absorbs the half-cell discretisation and the
  projection error of the circular-arc model (paper section 4.1).
* ``clearance_m``: ``distance_m - robot radius``, the free space between the robot's edge and the
  nearest wall if the robot stood in the cell (DCEF's clearance reward uses ``distance_m``; see
  planner.utility).

The grid is for planning; safety is decided on the scan itself. :meth:`LocalMap.point_distance`
gives the exact distance from any point to the nearest wall point of the scan (a beam endpoint),
which the admissibility check and the "robot inside the margin" rule use. A cell-centre distance
is off by up to a cell diagonal (7 cm at 10 cm cells), and since the robot always sits on a cell
corner, reading its own cell would misjudge walls on the +x/+y side as closer and walls on the
-x/-y side as farther than they are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

__all__ = ["GridSpec", "LocalMap", "Scan"]


@dataclass(frozen=True)
class GridSpec:
    """Geometry of a square grid centred on a world point."""

    centre_xy_m: tuple[float, float]
    """World position of the map centre (the robot), metres."""
    cell_m: float
    """Edge length of one square cell, metres."""
    n_cells: int
    """Cells per side; the map covers ``n_cells * cell_m`` metres in x and in y."""

    @classmethod
    def centred(cls, centre_xy_m, *, size_m: float = 10.0, cell_m: float = 0.1) -> GridSpec:
        if not (math.isfinite(size_m) and math.isfinite(cell_m) and size_m > 0 and cell_m > 0):
            raise ValueError(f"map size and cell must be positive, got {size_m=} {cell_m=}")
        n = round(size_m / cell_m)
        if n < 3:
            raise ValueError(f"map of {size_m} m at {cell_m} m cells has fewer than 3 cells a side")
        cx, cy = float(centre_xy_m[0]), float(centre_xy_m[1])
        if not (math.isfinite(cx) and math.isfinite(cy)):
            raise ValueError(f"map centre must be finite, got {centre_xy_m!r}")
        return cls((cx, cy), float(cell_m), int(n))

    @property
    def shape(self) -> tuple[int, int]:
        """``(ny, nx)``."""
        return (self.n_cells, self.n_cells)

    @property
    def half_size_m(self) -> float:
        return 0.5 * self.n_cells * self.cell_m

    @property
    def origin_xy_m(self) -> tuple[float, float]:
        """World position of the outer corner of cell ``[0, 0]`` (the map's -X/-Y corner)."""
        h = self.half_size_m
        return (self.centre_xy_m[0] - h, self.centre_xy_m[1] - h)

    # --- offsets (metres from the centre) <-> cells -------------------------------------------
    def offsets_to_fractional(self, dx, dy) -> tuple[np.ndarray, np.ndarray]:
        """Continuous cell coordinates ``(fy, fx)`` in which cell centres are integers."""
        h = self.half_size_m
        fx = (np.asarray(dx, dtype=float) + h) / self.cell_m - 0.5
        fy = (np.asarray(dy, dtype=float) + h) / self.cell_m - 0.5
        return fy, fx

    def offsets_to_cells(self, dx, dy) -> tuple[np.ndarray, np.ndarray]:
        """Integer ``(iy, ix)`` of the cells holding the offsets (may be out of bounds)."""
        h = self.half_size_m
        ix = np.floor((np.asarray(dx, dtype=float) + h) / self.cell_m).astype(np.int64)
        iy = np.floor((np.asarray(dy, dtype=float) + h) / self.cell_m).astype(np.int64)
        return iy, ix

    def cell_centres_offsets(self, iy, ix) -> tuple[np.ndarray, np.ndarray]:
        """Offsets ``(dx, dy)`` from the map centre of the given cells' centres, metres."""
        h = self.half_size_m
        dx = (np.asarray(ix, dtype=float) + 0.5) * self.cell_m - h
        dy = (np.asarray(iy, dtype=float) + 0.5) * self.cell_m - h
        return dx, dy

    def in_bounds(self, iy, ix) -> np.ndarray:
        iy = np.asarray(iy)
        ix = np.asarray(ix)
        return (iy >= 0) & (iy < self.n_cells) & (ix >= 0) & (ix < self.n_cells)

    # --- world wrappers ----------------------------------------------------------------------
    def world_to_cells(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        return self.offsets_to_cells(
            np.asarray(x, dtype=float) - self.centre_xy_m[0],
            np.asarray(y, dtype=float) - self.centre_xy_m[1],
        )

    def world_to_cell(self, x: float, y: float) -> tuple[int, int]:
        """:meth:`world_to_cells` of one finite point as Python ints: the same arithmetic on
        Python floats, without numpy's per-call cost (the planner asks it a few times a
        cycle)."""
        h = 0.5 * self.n_cells * self.cell_m  # half_size_m
        ix = math.floor(((float(x) - self.centre_xy_m[0]) + h) / self.cell_m)
        iy = math.floor(((float(y) - self.centre_xy_m[1]) + h) / self.cell_m)
        return iy, ix

    def cells_to_world(self, iy, ix) -> tuple[np.ndarray, np.ndarray]:
        dx, dy = self.cell_centres_offsets(iy, ix)
        return dx + self.centre_xy_m[0], dy + self.centre_xy_m[1]


@dataclass(frozen=True)
class Scan:
    """One planar range scan in the robot frame, with the sensor's range limits.

    The beams are taken to start at the robot centre (the pose the planner is given); a laser
    mounted elsewhere is moved there by :meth:`from_ros` (``laser_pose``). The limits are the
    sensor's own and have no default: simulators and ROS drivers report a beam that hit nothing
    as ``range_max`` (ROS: values outside ``[range_min, range_max]`` are invalid), so a wrong
    limit turns every miss into a wall.
    """

    ranges_m: np.ndarray
    """(B,) measured ranges, metres, kept as measured; "no return" is NaN, inf, <= 0,
    ``< range_min_m`` or ``>= range_max_m`` (see :meth:`valid_mask`)."""
    angles_rad: np.ndarray
    """(B,) beam angles in the robot frame, radians, 0 = straight ahead, counter-clockwise."""
    range_max_m: float
    """The sensor's maximum range, metres; readings at or beyond it are "no return" (a miss).
    ``inf`` only for a sensor that reports misses as inf/NaN and states no limit."""
    stamp_s: float = 0.0
    """Acquisition time, seconds (any epoch). :meth:`planner.LocalPlanner.step` uses the
    stamps to check the control rate (the wall clock when they do not advance)."""
    range_min_m: float = 0.0
    """The sensor's minimum range, metres; readings below it are "no return" (0: none)."""

    @classmethod
    def uniform(
        cls,
        ranges_m,
        *,
        angle_min_rad: float,
        angle_increment_rad: float,
        range_max_m: float,
        range_min_m: float = 0.0,
        stamp_s: float = 0.0,
    ) -> Scan:
        """A scan with evenly spaced beams (the LaserScan / SICK convention)."""
        r = np.asarray(ranges_m, dtype=float).reshape(-1)
        angles = angle_min_rad + angle_increment_rad * np.arange(r.size)
        return cls(r, angles, float(range_max_m), float(stamp_s), float(range_min_m))

    @classmethod
    def from_ros(cls, msg, *, laser_pose=(0.0, 0.0, 0.0)) -> Scan:
        """The scan of a ``sensor_msgs/LaserScan``-like message.

        ``msg``: any object with the LaserScan fields as attributes (a ROS 1 or ROS 2 message,
        a ``rosbags`` message, a simulator's own) or a dict of them (rosbridge JSON): ``ranges``,
        ``angle_min``, ``angle_increment``, ``range_min``, ``range_max`` and optionally
        ``header.stamp`` (``sec``/``nanosec`` or ``secs``/``nsecs``). ``None`` ranges (how
        rosbridge sends inf/NaN) are misses. The limits are the message's; readings outside them
        are "no return".

        ``laser_pose``: the laser's pose in the robot frame, ``(x_m, y_m, yaw_rad)`` (ROS: the
        ``base_link`` -> laser transform). Returns are moved to the robot centre exactly; the
        limits grow by the offset, so every valid return stays valid and no miss becomes one.

        Raises ``ValueError`` (one line, naming the field) for a malformed message.
        """
        try:
            raw = _field(msg, "ranges")
            ranges = np.array([np.inf if r is None else r for r in raw], dtype=float).reshape(-1)
        except (KeyError, AttributeError, TypeError, ValueError) as exc:
            raise ValueError(f"LaserScan ranges must be a list of numbers: {exc}") from exc
        angle_min = _number(msg, "angle_min")
        increment = _number(msg, "angle_increment")
        range_max = _number(msg, "range_max")
        range_min = _number(msg, "range_min", default=0.0)
        stamp = _ros_stamp_s(msg)
        scan = cls.uniform(
            ranges,
            angle_min_rad=angle_min,
            angle_increment_rad=increment,
            range_max_m=range_max,
            range_min_m=range_min,
            stamp_s=stamp,
        ).validated()
        return scan._moved_to_robot_centre(laser_pose)

    def valid_mask(self) -> np.ndarray:
        """(B,) bool: beams that hit something within the sensor's limits."""
        r = np.asarray(self.ranges_m, dtype=float)
        with np.errstate(invalid="ignore"):
            return np.isfinite(r) & (r > 0.0) & (r >= self.range_min_m) & (r < self.range_max_m)

    def validated(self) -> Scan:
        """The scan with arrays coerced to float; raises ``ValueError`` on malformed input."""
        try:
            r = np.asarray(self.ranges_m, dtype=float).reshape(-1)
            a = np.asarray(self.angles_rad, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"scan ranges and angles must be numeric arrays: {exc}") from exc
        if r.size == 0:
            raise ValueError("empty scan: no beams")
        if r.shape != a.shape:
            raise ValueError(f"scan has {r.size} ranges but {a.size} angles")
        if not np.isfinite(a).all():
            raise ValueError("scan beam angles must all be finite")
        try:
            rmax, rmin = float(self.range_max_m), float(self.range_min_m)
            stamp = float(self.stamp_s)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"scan range limits and stamp must be numbers: {exc}") from exc
        if not (rmax > 0):  # NaN fails too
            raise ValueError(f"scan range_max_m must be positive, got {self.range_max_m!r}")
        if not (math.isfinite(rmin) and 0.0 <= rmin < rmax):
            raise ValueError(
                f"scan range_min_m must be >= 0 and below range_max_m ({rmax:g}), "
                f"got {self.range_min_m!r}"
            )
        if not math.isfinite(stamp):
            raise ValueError(f"scan stamp_s must be finite, got {self.stamp_s!r}")
        same = r is self.ranges_m and a is self.angles_rad
        if same and (rmax, stamp, rmin) == (self.range_max_m, self.stamp_s, self.range_min_m):
            return self  # already valid as it is: no new object
        return Scan(r, a, rmax, stamp, rmin)

    def _moved_to_robot_centre(self, laser_pose) -> Scan:
        """This (validated) scan, taken by a laser at ``laser_pose`` in the robot frame,
        re-expressed as ranges and angles about the robot centre."""
        try:
            lx, ly, lyaw = (float(v) for v in laser_pose)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"laser_pose must be (x_m, y_m, yaw_rad), got {laser_pose!r}") from exc
        if not all(np.isfinite((lx, ly, lyaw))):
            raise ValueError(f"laser_pose must be finite, got {laser_pose!r}")
        offset = float(np.hypot(lx, ly))
        beam = self.angles_rad + lyaw
        if offset == 0.0:
            return Scan(self.ranges_m, beam, self.range_max_m, self.stamp_s, self.range_min_m)
        valid = self.valid_mask()
        r = self.ranges_m
        # A miss stays a miss (inf: seen up to the range); an unusable reading stays unusable.
        with np.errstate(invalid="ignore"):
            ex, ey = lx + r * np.cos(beam), ly + r * np.sin(beam)
            miss = np.isposinf(r) | (r >= self.range_max_m)
        rest = np.where(miss, np.inf, np.nan)
        ranges = np.where(valid, np.hypot(ex, ey), rest)
        angles = np.where(valid, np.arctan2(ey, ex), beam)
        # |offset + r u| lies within r +- offset: the widened limits keep every return valid.
        return Scan(
            ranges,
            angles,
            self.range_max_m + offset,
            self.stamp_s,
            max(0.0, self.range_min_m - offset),
        )


def _field(msg, name: str):
    """``msg[name]`` for a dict, ``msg.name`` otherwise (``KeyError``/``AttributeError``)."""
    return msg[name] if isinstance(msg, dict) else getattr(msg, name)


def _number(msg, name: str, *, default: float | None = None) -> float:
    try:
        value = _field(msg, name)
    except (KeyError, AttributeError):
        if default is None:
            raise ValueError(f"LaserScan has no {name!r} field") from None
        return default
    if value is None and default is not None:
        return default
    if isinstance(value, bool):
        raise ValueError(f"LaserScan {name} must be a number, got {value!r}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"LaserScan {name} must be a number, got {value!r}") from None
    if not np.isfinite(number):
        raise ValueError(f"LaserScan {name} must be finite, got {value!r}")
    return number


def _ros_stamp_s(msg) -> float:
    """Seconds of ``msg.header.stamp`` (ROS 2 ``sec``/``nanosec``, ROS 1 ``secs``/``nsecs``);
    0.0 without a header."""
    try:
        stamp = _field(_field(msg, "header"), "stamp")
    except (KeyError, AttributeError, TypeError):
        return 0.0
    for secs, nsecs in (("sec", "nanosec"), ("secs", "nsecs")):
        try:
            whole = _field(stamp, secs)
        except (KeyError, AttributeError, TypeError):
            continue
        try:
            frac = _field(stamp, nsecs)
        except (KeyError, AttributeError, TypeError):
            frac = 0
        try:
            value = float(whole) + 1e-9 * float(frac)
        except (TypeError, ValueError):
            break
        if np.isfinite(value):
            return value
        break
    raise ValueError(f"LaserScan header.stamp is not a ROS stamp: {stamp!r}")


def validate_pose(pose) -> tuple[float, float, float]:
    """``(x_m, y_m, theta_rad)`` as floats; raises ``ValueError`` unless three finite numbers."""
    if type(pose) is tuple and len(pose) == 3:  # the usual case, without numpy's call costs
        x, y, th = pose
        if isinstance(x, float) and isinstance(y, float) and isinstance(th, float):
            if math.isfinite(x) and math.isfinite(y) and math.isfinite(th):
                return float(x), float(y), float(th)
    try:
        p = np.asarray(pose, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"pose must be (x, y, theta), got {pose!r}") from exc
    if p.size != 3 or not np.all(np.isfinite(p)):
        raise ValueError(f"pose must be three finite numbers (x, y, theta), got {pose!r}")
    return float(p[0]), float(p[1]), float(p[2])


@dataclass(frozen=True)
class LocalMap:
    """The occupancy grid of one scan, with its thickening and clearance layers."""

    spec: GridSpec
    wall: np.ndarray
    """(ny, nx) bool: a beam endpoint lies in the cell."""
    distance_m: np.ndarray
    """(ny, nx) float: distance from the cell centre to the nearest wall-cell centre (inf: none);
    exact (to the nearest wall point) within half a cell diagonal of ``threshold_m``."""
    thickened: np.ndarray
    """(ny, nx) bool: ``distance_m < robot_radius_m + margin_m`` (walls grown by the robot)."""
    clearance_m: np.ndarray
    """(ny, nx) float: ``distance_m - robot_radius_m``, the robot's edge-to-wall gap."""
    robot_radius_m: float
    margin_m: float
    endpoints_xy_m: np.ndarray
    """(M, 2) world positions of the valid beam endpoints (for display)."""
    wall_points_m: np.ndarray | None = None
    """(W, 2) offsets from the map centre of the beam endpoints inside the map, metres: the
    wall points that :meth:`point_distance` measures to (None: taken from ``endpoints_xy_m``)."""
    scan: Scan | None = None
    """The (validated) scan the map was built from, robot frame (None: not kept)."""
    heading_rad: float = 0.0
    """The robot's heading when the scan was taken, radians (world frame)."""

    @property
    def threshold_m(self) -> float:
        """Distance to a wall below which a robot centre collides (radius + margin)."""
        return self.robot_radius_m + self.margin_m

    @classmethod
    def from_scan(
        cls,
        scan: Scan,
        pose,
        *,
        robot_radius_m: float,
        margin_m: float = 0.1,
        size_m: float = 10.0,
        cell_m: float = 0.1,
        solver: str | None = None,
    ) -> LocalMap:
        """Build the map of ``scan`` taken at ``pose`` = (x, y, theta).

        ``solver``: ``"numba"`` runs the compiled kernels (:mod:`planner.map_kernels`),
        ``"scipy"`` the numpy/scipy code; both give the same map, bit for bit. Default:
        :func:`planner.utility.default_solver`.

        Raises ``ValueError`` for malformed input (length mismatch, empty scan, non-finite pose);
        a scan without any valid return gives a map without walls.
        """
        scan = scan.validated()
        x, y, th = validate_pose(pose)
        if not (np.isfinite(robot_radius_m) and robot_radius_m >= 0):
            raise ValueError(f"robot radius must be >= 0, got {robot_radius_m!r}")
        if not (np.isfinite(margin_m) and margin_m >= 0):
            raise ValueError(f"margin must be >= 0, got {margin_m!r}")
        spec = GridSpec.centred((x, y), size_m=size_m, cell_m=cell_m)
        kernels = _kernels(solver)
        threshold = robot_radius_m + margin_m
        if kernels is not None:  # the same layers in one compiled call
            endpoints, wall_points, wall, distance, thickened, clearance = kernels.map_layers(
                scan, (x, y, th), spec.n_cells, spec.cell_m, robot_radius_m, threshold
            )
            tree = None
        else:
            valid = scan.valid_mask()
            r = scan.ranges_m[valid]
            a = scan.angles_rad[valid] + th
            # Offsets from the robot computed directly: independent of the robot's position.
            dx = r * np.cos(a)
            dy = r * np.sin(a)
            iy, ix = spec.offsets_to_cells(dx, dy)
            inside = spec.in_bounds(iy, ix)
            wall = np.zeros(spec.shape, dtype=bool)
            wall[iy[inside], ix[inside]] = True
            distance = wall_distance(wall, spec.cell_m, solver=solver)
            wall_points = np.stack([dx[inside], dy[inside]], axis=1)
            tree = _exact_near(distance, spec, wall_points, threshold)
            thickened = wall | (distance < threshold)
            clearance = distance - robot_radius_m
            endpoints = np.stack([dx + x, dy + y], axis=1)
        lmap = cls(
            spec=spec,
            wall=wall,
            distance_m=distance,
            thickened=thickened,
            clearance_m=clearance,
            robot_radius_m=float(robot_radius_m),
            margin_m=float(margin_m),
            endpoints_xy_m=endpoints,
            wall_points_m=wall_points,
            scan=scan,
            heading_rad=th,
        )
        if tree is not None:  # the same points: point_distance reuses the tree
            lmap.__dict__["_wall_tree"] = tree
        return lmap

    def distance_at_offsets(self, dx, dy) -> np.ndarray:
        """Wall distance of the cells holding the offsets; ``inf`` outside the map (unknown)."""
        iy, ix = self.spec.offsets_to_cells(dx, dy)
        inside = self.spec.in_bounds(iy, ix)
        n = self.spec.n_cells
        out = self.distance_m[np.clip(iy, 0, n - 1), np.clip(ix, 0, n - 1)]
        return np.where(inside, out, np.inf)

    @cached_property
    def seen(self) -> np.ndarray:
        """(ny, nx) bool: cells whose centre a beam of the scan passed through or ended in.

        A cell is seen when its bearing from the robot lies within the scan's angular coverage
        (within half a beam spacing of a beam) and it is no farther than that beam's range (up
        to ``range_max_m`` for a miss; not at all for a reading that is NaN or below
        ``range_min_m``). The rest -- behind the robot for a
        180 degree laser, behind walls, beyond the range -- the scan says nothing about; the
        paper's map treats it as free like the seen space.
        """
        if self.scan is None:
            return np.ones(self.spec.shape, dtype=bool)
        scan = self.scan
        order, angles, half = _beam_table(np.asarray(scan.angles_rad, dtype=float).tobytes())
        slack = 0.5 * self.spec.cell_m
        kernels = _kernels(None)
        if kernels is not None:  # the same, the reaches below included, in one call
            polar = _cell_polar_order(self.spec.n_cells, self.spec.cell_m)
            return kernels.seen_cells(polar, self.heading_rad, angles, half, scan, order, slack)
        bearing_table, distance_table = _cell_polar(self.spec.n_cells, self.spec.cell_m)
        ranges = np.asarray(scan.ranges_m, dtype=float)[order]
        # A miss (at or beyond the maximum range) saw free space all the way; NaN, zero,
        # negative or below-minimum readings saw nothing.
        with np.errstate(invalid="ignore"):
            miss = ranges >= scan.range_max_m
        reach = np.where(scan.valid_mask()[order], ranges, np.where(miss, scan.range_max_m, 0.0))
        bearing = np.mod(bearing_table - self.heading_rad, 2.0 * np.pi)
        # Nearest beam by angle, on the circle.
        hi = np.searchsorted(angles, bearing) % angles.size
        lo = (hi - 1) % angles.size
        gap_hi = np.mod(angles[hi] - bearing, 2.0 * np.pi)
        gap_lo = np.mod(bearing - angles[lo], 2.0 * np.pi)
        # Seen through either neighbouring beam (not just the nearer one: between two beams
        # the choice would depend on how the world is rotated or mirrored).
        by_lo = (gap_lo <= half[lo]) & (distance_table <= reach[lo] + slack)
        by_hi = (gap_hi <= half[hi]) & (distance_table <= reach[hi] + slack)
        return by_lo | by_hi

    @cached_property
    def _wall_points_in_map(self) -> np.ndarray:
        """(W, 2) the wall points :meth:`point_distance` measures to (offsets, metres)."""
        points = self.wall_points_m
        if points is None:
            cx, cy = self.spec.centre_xy_m
            points = np.asarray(self.endpoints_xy_m, dtype=float).reshape(-1, 2) - (cx, cy)
            iy, ix = self.spec.offsets_to_cells(points[:, 0], points[:, 1])
            points = points[self.spec.in_bounds(iy, ix)]
        return points

    @cached_property
    def _wall_tree(self) -> cKDTree | None:
        points = self._wall_points_in_map
        return cKDTree(points) if len(points) else None

    @cached_property
    def wall_index(self):
        """The wall points sorted by cell, for the compiled searches
        (:func:`planner.map_kernels.cell_index`)."""
        from planner.map_kernels import cell_index

        spec = self.spec
        return cell_index(self._wall_points_in_map, spec.cell_m, spec.half_size_m, spec.n_cells)

    def point_distance(self, dx, dy, *, below_m: float, solver: str | None = None) -> np.ndarray:
        """Distance (metres) from offsets ``(dx, dy)`` to the nearest wall point of the scan.

        Exact wherever it is below ``below_m``; elsewhere a value >= ``below_m`` (the cell
        estimate, which is enough to know the point is farther). ``inf`` outside the map (the
        map's own convention: nothing is known there) and when the scan has no wall point.

        The cell estimate ``distance_m`` of the point's cell is within one cell diagonal of the
        exact value (half a diagonal from the point to its cell centre, half from the wall point
        to its cell centre), so only points whose estimate is below ``below_m`` plus a diagonal
        are measured exactly -- usually a small share of the arc samples.
        """
        dx = np.asarray(dx, dtype=float)
        dy = np.asarray(dy, dtype=float)
        kernels = _kernels(solver)
        if kernels is not None:
            # One point (the robot's, every cycle) needs no broadcasting (~5 us).
            bx, by = (dx, dy) if dx.shape == dy.shape else np.broadcast_arrays(dx, dy)
            out = kernels.point_distances(
                np.ascontiguousarray(bx).reshape(-1),
                np.ascontiguousarray(by).reshape(-1),
                self.distance_m,
                below_m,
                self.spec.cell_m,
                self.spec.half_size_m,
                self.wall_index,
            )
            return out.reshape(bx.shape)
        coarse = np.broadcast_to(self.distance_at_offsets(dx, dy), np.broadcast(dx, dy).shape)
        out = np.array(coarse, dtype=float)
        near = out < below_m + self.spec.cell_m * np.sqrt(2.0)
        tree = self._wall_tree
        if tree is None or not near.any():
            return out
        pts = np.stack(np.broadcast_arrays(dx, dy), axis=-1)[near]
        out[near], _ = tree.query(pts)
        return out


@lru_cache(maxsize=8)
def _cell_polar(n_cells: int, cell_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(ny, nx) bearing (radians, world frame) and distance (metres) of every cell centre from
    the map centre: the same for every map of this size, since the map moves with the robot."""
    spec = GridSpec((0.0, 0.0), cell_m, n_cells)
    iy, ix = np.indices(spec.shape)
    dx, dy = spec.cell_centres_offsets(iy, ix)
    bearing, distance = np.arctan2(dy, dx), np.hypot(dx, dy)
    bearing.flags.writeable = False
    distance.flags.writeable = False
    return bearing, distance


@lru_cache(maxsize=8)
def _cell_polar_order(n_cells: int, cell_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_cell_polar`'s cells sorted by bearing: (flat cell indices (n*n,) int64, their
    bearings, their distances), for the compiled seen layer's walk round the robot."""
    bearing, distance = _cell_polar(n_cells, cell_m)
    perm = np.argsort(bearing.reshape(-1), kind="stable")
    out = (perm, bearing.reshape(-1)[perm], distance.reshape(-1)[perm])
    for a in out:
        a.flags.writeable = False
    return out


@lru_cache(maxsize=8)
def _beam_table(angles_bytes: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(order, sorted angles in [0, 2 pi), half spacing + 1e-12) of a scan's beam angles
    (float64 bytes): the same for every scan of a laser, so worked out once per laser."""
    angles = np.mod(np.frombuffer(angles_bytes, dtype=float), 2.0 * np.pi)
    order = np.argsort(angles)
    angles = angles[order]
    half = 0.5 * _beam_spacing(angles) + 1e-12
    for a in (order, angles, half):
        a.flags.writeable = False
    return order, angles, half


def _beam_spacing(sorted_angles: np.ndarray) -> np.ndarray:
    """(B,) the angular gap each beam stands for: the larger of its gaps to its neighbours,
    except at the ends of a partial field of view, where only the inner gap counts."""
    if sorted_angles.size == 1:
        return np.array([0.0])
    gaps = np.diff(sorted_angles)
    wrap = 2.0 * np.pi - (sorted_angles[-1] - sorted_angles[0])
    typical = float(np.median(gaps))
    inner_left = np.concatenate([[wrap], gaps])
    inner_right = np.concatenate([gaps, [wrap]])
    # A gap much wider than the typical spacing is the edge of the field of view, not a beam.
    left = np.where(inner_left > 3 * typical, 0.0, inner_left)
    right = np.where(inner_right > 3 * typical, 0.0, inner_right)
    return np.maximum(left, right)


def _exact_near(
    distance: np.ndarray, spec: GridSpec, points: np.ndarray, threshold: float
) -> cKDTree | None:
    """Replace, in place, the cell-centre distances that could fall on either side of
    ``threshold`` by the exact distance from the cell centre to the nearest wall point.

    A wall-cell-centre distance is within half a cell diagonal of the distance to the wall
    point in that cell, so only cells within that much of the threshold can change sides;
    measuring them exactly makes "thickened" mean what it says: the cell centre is closer
    than ``threshold`` to something the scan hit. Without it, a cell could be planned through
    whose centre is 7 cm closer to a wall than the robot's arcs may come.

    Returns the KD-tree of ``points`` (None without points), which ``point_distance`` reuses.
    """
    if len(points) == 0:
        return None
    half_diagonal = 0.5 * np.sqrt(2.0) * spec.cell_m
    band = np.abs(distance - threshold) <= half_diagonal
    tree = cKDTree(points)
    if not band.any():
        return tree
    iy, ix = np.nonzero(band)
    cx, cy = spec.cell_centres_offsets(iy, ix)
    exact, _ = tree.query(np.stack([cx, cy], axis=1))
    distance[iy, ix] = exact
    return tree


def wall_distance(wall: np.ndarray, cell_m: float, *, solver: str | None = None) -> np.ndarray:
    """Exact Euclidean distance (metres) from every cell centre to the nearest wall cell.

    scipy's ``distance_transform_edt``, or its compiled port (:mod:`planner.map_kernels`, the
    same bits) when ``solver`` (default :func:`planner.utility.default_solver`) is ``"numba"``.
    """
    if not wall.any():
        return np.full(wall.shape, np.inf)
    kernels = _kernels(solver)
    if kernels is not None:
        return kernels.wall_distance(wall, cell_m)
    return ndimage.distance_transform_edt(~wall, sampling=cell_m)


def _kernels(solver: str | None):
    """:mod:`planner.map_kernels` when the compiled path runs, else None.

    The choice is the cost-to-go solver's (``$LAP_SOLVER``, numba when installed): one switch
    for every stage, so ``LAP_SOLVER=scipy`` runs the numpy/scipy code throughout.
    """
    global _utility, _map_kernels
    if _utility is None:
        from planner import utility  # imports this module, hence imported here

        _utility = utility
    if _utility._checked_solver(solver) != "numba":
        return None
    if _map_kernels is None:
        from planner import map_kernels

        _map_kernels = map_kernels
    return _map_kernels


_utility = None
_map_kernels = None
"""planner.utility and planner.map_kernels once imported (an import statement in a function
costs a dictionary walk on every call; :func:`_kernels` runs a dozen times a cycle)."""
