"""Compiled kernels of the map stage and the admissibility check (numba, the ``fast`` extra).

Each kernel computes bit for bit what its numpy/scipy counterpart in :mod:`planner.grid` or
:mod:`planner.dynamics` computes (those stay the fallback without numba and the reference in
the tests): the same floating-point operations in the same order on the same operands, only
without the temporaries and the per-call overhead of a dozen array operations.

* :func:`wall_distance` -- scipy's exact Euclidean distance transform
  (``ndimage.distance_transform_edt``), ported decision for decision: its feature transform is
  Maurer, Qi & Raghavan (2003) as scipy implements it (``ni_morphology.c``, ``_ComputeFT`` and
  ``_VoronoiFT``: one pass down every column, one along every row, ties kept by the same
  comparisons), and the distance is computed from the chosen feature as scipy does. Equally
  near wall cells give different bits (``hypot(3, 4) * 0.1`` is not ``5 * 0.1``), so the
  port has to pick the same one.
* :func:`exact_band` -- the exact distance from every cell centre near the thickening
  threshold to the nearest wall point (what ``cKDTree.query`` returns there): every wall point
  updates the cells around it instead of every cell searching a tree.
* :func:`seen_cells` -- ``LocalMap.seen``: the nearest beams of every cell, found from a guess
  by the mean beam spacing instead of a binary search.
* :func:`point_distances` -- ``LocalMap.point_distance``: the exact distance to the nearest
  wall point where it matters, searched in the cells around the query
  (:func:`cell_index` sorts the wall points by cell, a counting sort).
* :func:`first_blocked_distances` -- the distance to the first arc sample closer to a wall
  point than the threshold, for every arc: each arc is projected point by point
  (:func:`planner.arc_kernels.arc_point`) and left at its first blocked point (the numpy
  version projects and measures every sample of every arc).

The exact distances agree with ``cKDTree`` because both take the minimum over the same wall
points of ``sqrt((qx - px)**2 + (qy - py)**2)`` evaluated in the same order (the tree prunes
only with lower bounds that are themselves no larger), and the kernels search a superset of
the points that can be nearest.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planner.arc_kernels import arc_point

__all__ = [
    "exact_band",
    "first_blocked_distances",
    "map_layers",
    "point_distances",
    "seen_cells",
    "wall_distance",
]

_SLACK_CELLS = 1
"""Extra cells searched around every bound: the bounds are exact in real numbers; a cell more
on each side covers their rounding."""


# --------------------------------------------------------------------------------------------
# Euclidean distance transform (scipy's algorithm)
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _voronoi_row(fr_row, row, sampling, g, across_sq, out_row):
    """scipy's ``_VoronoiFT`` along one row (rank 2, uniform sampling), and the distance.

    ``fr_row`` (nx,) is the column pass's nearest wall row of every cell of row ``row`` (-1:
    none in that column); along the row the features sit at their own columns, so a site is
    just its column. ``across_sq`` (nx,) is scratch for each site's squared distance across
    the row, ``0.0 + t * t`` with ``t = (fr - row) * sampling`` as scipy computes it (once
    per site instead of at every comparison; the same bits). Every cell of ``out_row`` gets
    the square root of the squared distance the second pass chose its site by:
    ``0.0 + dx * dx + dy * dy``, the same bits as scipy's ``dy * dy + dx * dx`` from the
    chosen feature (adding +0.0 to a square leaves it, and the sum of two terms does not
    depend on their order), so no pass over the features is needed afterwards. False (and
    ``out_row`` untouched) when the row has no site at all.
    """
    length = fr_row.size
    top = -1
    for ii in range(length):
        if fr_row[ii] >= 0:
            tw = float(fr_row[ii] - row) * sampling
            wr = 0.0 + tw * tw
            across_sq[ii] = wr
            f_ii = float(ii)
            while top >= 1:
                idx1 = g[top]
                idx2 = g[top - 1]
                f1 = float(idx1)
                a = (f1 - float(idx2)) * sampling
                b = (f_ii - f1) * sampling
                c = a + b
                if c * across_sq[idx1] - b * across_sq[idx2] - a * wr - a * b * c <= 0.0:
                    break
                top -= 1
            top += 1
            g[top] = ii
    maxl = top
    if maxl < 0:
        return False
    top = 0
    for ii in range(length):
        site = g[top]
        t_d = float(site - ii) * sampling
        delta1 = 0.0 + t_d * t_d + across_sq[site]
        while top < maxl:
            site = g[top + 1]
            t_d = float(site - ii) * sampling
            delta2 = 0.0 + t_d * t_d + across_sq[site]
            if delta1 <= delta2:
                break
            delta1 = delta2
            top += 1
        out_row[ii] = math.sqrt(delta1)
    return True


@numba.njit(cache=True)
def _distance_kernel(wall, sampling, out):
    ny, nx = wall.shape
    # scipy's _ComputeFT for rank 2: every column along axis 0 (the wall cells its features),
    # then every row along axis 1. Along a column all sites share their column, so its Voronoi
    # step removes no site and each cell takes the nearest wall cell of its column, the lower
    # row on a tie (the squared distances it compares grow with the row difference): two
    # sweeps over the rows (cache-friendly, unlike a walk down each column) give the same.
    fr = np.empty((ny, nx), dtype=np.int32)  # the feature's row (-1: none in the column)
    below = np.full(nx, -1, dtype=np.int32)  # the last wall row at or above i, per column
    for i in range(ny):
        for j in range(nx):
            if wall[i, j]:
                below[j] = i
            fr[i, j] = below[j]
    above = np.full(nx, -1, dtype=np.int32)  # the next wall row at or below i
    for i in range(ny - 1, -1, -1):
        for j in range(nx):
            if wall[i, j]:
                above[j] = i
            if above[j] >= 0 and (fr[i, j] < 0 or above[j] - i < i - fr[i, j]):
                fr[i, j] = above[j]
    g = np.empty(nx, dtype=np.int64)
    across_sq = np.empty(nx)
    for i in range(ny):
        if not _voronoi_row(fr[i], i, sampling, g, across_sq, out[i]):
            out[i, :] = np.inf  # no wall cell at all (callers handle that case before)


def wall_distance(wall: np.ndarray, cell_m: float) -> np.ndarray:
    """(ny, nx) metres from every cell centre to the nearest wall cell centre; at least one
    cell of ``wall`` must be set (the caller handles the empty map)."""
    wall = np.ascontiguousarray(wall, dtype=np.bool_)
    out = np.empty(wall.shape)
    _distance_kernel(wall, float(cell_m), out)
    return out


# --------------------------------------------------------------------------------------------
# The whole map in one call
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _map_kernel(ranges, angles, range_min, range_max, th, x, y, half, cell, n, radius, threshold):
    # The valid returns (Scan.valid_mask) and their offsets, r cos(a), r sin(a) with a = angle
    # + heading, as numpy computes them element by element.
    m = ranges.size
    endpoints = np.empty((m, 2))
    points = np.empty((m, 2))
    wall = np.zeros((n, n), dtype=np.bool_)
    count = 0
    inside = 0
    for i in range(m):
        r = ranges[i]
        if not (np.isfinite(r) and r > 0.0 and r >= range_min and r < range_max):
            continue
        a = angles[i] + th
        dx = r * np.cos(a)
        dy = r * np.sin(a)
        endpoints[count, 0] = dx + x
        endpoints[count, 1] = dy + y
        count += 1
        # GridSpec.offsets_to_cells: floor((offset + half) / cell); in the map iff that lies
        # in [0, n), decided on the float (no integer overflow far outside).
        fx = (dx + half) / cell
        fy = (dy + half) / cell
        if 0.0 <= fx < n and 0.0 <= fy < n:
            wall[int(fy), int(fx)] = True  # truncation is floor for these non-negative values
            points[inside, 0] = dx
            points[inside, 1] = dy
            inside += 1
    distance = np.empty((n, n))
    if inside > 0:
        _distance_kernel(wall, cell, distance)
        half_diagonal = 0.5 * np.sqrt(2.0) * cell
        reach = threshold + 2.0 * half_diagonal
        _band_kernel(distance, threshold, half_diagonal, points[:inside], cell, half, reach)
    else:
        distance[:] = np.inf
    thickened = np.empty((n, n), dtype=np.bool_)
    clearance = np.empty((n, n))
    for iy in range(n):
        for ix in range(n):
            d = distance[iy, ix]
            thickened[iy, ix] = wall[iy, ix] or d < threshold
            clearance[iy, ix] = d - radius
    return endpoints[:count], points[:inside], wall, distance, thickened, clearance


def map_layers(scan, pose, n: int, cell_m: float, robot_radius_m: float, threshold_m: float):
    """``LocalMap.from_scan``'s arrays of a validated ``scan`` at ``pose`` = (x, y, theta) on
    an n x n grid of ``cell_m`` cells centred on the robot: (endpoints (M, 2) world, wall
    points (W, 2) offsets, wall, distance, thickened, clearance (n, n)), each as the numpy
    path computes it."""
    x, y, th = pose
    return _map_kernel(
        np.ascontiguousarray(scan.ranges_m, dtype=np.float64),
        np.ascontiguousarray(scan.angles_rad, dtype=np.float64),
        float(scan.range_min_m),
        float(scan.range_max_m),
        float(th),
        float(x),
        float(y),
        0.5 * n * cell_m,
        float(cell_m),
        int(n),
        float(robot_radius_m),
        float(threshold_m),
    )


# --------------------------------------------------------------------------------------------
# Exact distances to the wall points
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _band_kernel(distance, threshold, half_diagonal, points, cell_m, half_size_m, reach_m):
    n = distance.shape[0]
    best = np.full((n, n), np.inf)
    band = np.abs(distance - threshold) <= half_diagonal
    reach_cells = math.ceil(reach_m / cell_m) + _SLACK_CELLS
    for p in range(points.shape[0]):
        px = points[p, 0]
        py = points[p, 1]
        # Cells whose centre can lie within reach_m of the point: around the point's cell.
        pix = math.floor((px + half_size_m) / cell_m)
        piy = math.floor((py + half_size_m) / cell_m)
        for iy in range(max(piy - reach_cells, 0), min(piy + reach_cells + 1, n)):
            cy = (float(iy) + 0.5) * cell_m - half_size_m
            d1 = cy - py
            for ix in range(max(pix - reach_cells, 0), min(pix + reach_cells + 1, n)):
                if band[iy, ix]:
                    cx = (float(ix) + 0.5) * cell_m - half_size_m
                    d0 = cx - px
                    sq = 0.0 + d0 * d0 + d1 * d1
                    if sq < best[iy, ix]:
                        best[iy, ix] = sq
    for iy in range(n):
        for ix in range(n):
            if band[iy, ix]:
                distance[iy, ix] = math.sqrt(best[iy, ix])


def exact_band(
    distance: np.ndarray,
    points: np.ndarray,
    threshold_m: float,
    half_diagonal_m: float,
    cell_m: float,
    half_size_m: float,
) -> None:
    """In place: cells with ``|distance - threshold| <= half_diagonal`` get the exact distance
    from their centre to the nearest of ``points`` ((W, 2) offsets, at least one).

    Such a cell is within ``threshold + half_diagonal`` of a wall-cell centre, and that cell holds
    a wall point within another half diagonal: every point farther than
    ``threshold + 2 * half_diagonal`` is irrelevant to it.
    """
    reach = threshold_m + 2.0 * half_diagonal_m
    pts = np.ascontiguousarray(points, dtype=np.float64)
    _band_kernel(distance, threshold_m, half_diagonal_m, pts, cell_m, half_size_m, reach)


@numba.njit(cache=True, inline="always")
def _nearest_sq(qx, qy, points, order, starts, piy, pix, reach_cells, n):
    """Smallest squared distance from (qx, qy) to the points in the cells within ``reach_cells``
    of cell (piy, pix); ``inf`` if there are none."""
    best = np.inf
    for iy in range(max(piy - reach_cells, 0), min(piy + reach_cells + 1, n)):
        row = iy * n
        lo = starts[row + max(pix - reach_cells, 0)]
        hi = starts[row + min(pix + reach_cells + 1, n)]
        for k in range(lo, hi):
            p = order[k]
            d0 = qx - points[p, 0]
            d1 = qy - points[p, 1]
            sq = 0.0 + d0 * d0 + d1 * d1
            if sq < best:
                best = sq
    return best


@numba.njit(cache=True)
def _point_kernel(dx, dy, distance, below_m, cell_m, half_size_m, points, order, starts, out):
    n = distance.shape[0]
    diagonal = cell_m * math.sqrt(2.0)
    near_m = below_m + diagonal
    reach_cells = math.ceil((below_m + 2.0 * diagonal) / cell_m) + _SLACK_CELLS
    for i in range(dx.size):
        ix = math.floor((dx[i] + half_size_m) / cell_m)
        iy = math.floor((dy[i] + half_size_m) / cell_m)
        if ix < 0 or ix >= n or iy < 0 or iy >= n:
            out[i] = np.inf
            continue
        coarse = distance[iy, ix]
        if coarse < near_m and points.shape[0] > 0:
            coarse = math.sqrt(
                _nearest_sq(dx[i], dy[i], points, order, starts, iy, ix, reach_cells, n)
            )
        out[i] = coarse


@numba.njit(cache=True)
def _cell_index_kernel(pts, cell_m, half_size_m, n, starts):
    """A counting sort of the points by cell: ``starts`` (n * n + 1,) filled, the order
    returned (stable: points of a cell keep their order)."""
    flat = np.full(pts.shape[0], -1, dtype=np.int64)
    for p in range(pts.shape[0]):
        ix = math.floor((pts[p, 0] + half_size_m) / cell_m)
        iy = math.floor((pts[p, 1] + half_size_m) / cell_m)
        if 0 <= ix < n and 0 <= iy < n:
            flat[p] = iy * n + ix
            starts[flat[p] + 1] += 1
    for c in range(n * n):
        starts[c + 1] += starts[c]
    fill = starts[:-1].copy()
    order = np.empty(starts[n * n], dtype=np.int64)
    for p in range(pts.shape[0]):
        if flat[p] >= 0:
            order[fill[flat[p]]] = p
            fill[flat[p]] += 1
    return order


def cell_index(points: np.ndarray, cell_m: float, half_size_m: float, n: int):
    """(points, order, starts): the points ((W, 2) float64), their indices sorted by cell
    (row-major, stable) and where each cell's run begins ((n * n + 1,)), for the searches of
    :func:`point_distances` and :func:`first_blocked_distances`. Points outside the map are left
    out."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 2)
    starts = np.zeros(n * n + 1, dtype=np.int64)
    order = _cell_index_kernel(pts, float(cell_m), float(half_size_m), int(n), starts)
    return pts, order, starts


def point_distances(dx, dy, distance, below_m, cell_m, half_size_m, index) -> np.ndarray:
    """``LocalMap.point_distance`` for flat float arrays ``dx``, ``dy``; ``index`` from
    :func:`cell_index`."""
    out = np.empty(dx.size)
    pts, order, starts = index
    _point_kernel(dx, dy, distance, float(below_m), cell_m, half_size_m, pts, order, starts, out)
    return out


@numba.njit(cache=True)
def _blocked_kernel(theta0, v, w, s, distance, threshold_m, cell_m, half_size_m, idx, out):
    points, order, starts = idx
    n = distance.shape[0]
    diagonal = cell_m * math.sqrt(2.0)
    near_m = threshold_m + diagonal
    reach_cells = math.ceil((threshold_m + 2.0 * diagonal) / cell_m) + _SLACK_CELLS
    for a in range(v.size):
        moving = v[a] > 1e-9
        curvature = w[a] / v[a] if moving else 0.0  # 1/m
        first = -1
        # A turn in place stays where it starts: only its first sample matters.
        count = s.size if moving else 1
        speed = 1.0 if moving else 0.0
        for j in range(count):
            # The arc by arc length: a "time" s with speed 1 and turn rate = curvature.
            px, py, _ = arc_point(theta0, speed, curvature, s[j])
            ix = math.floor((px + half_size_m) / cell_m)
            iy = math.floor((py + half_size_m) / cell_m)
            if ix < 0 or ix >= n or iy < 0 or iy >= n:
                continue  # outside the map: inf, never blocked
            d = distance[iy, ix]
            if d < near_m and points.shape[0] > 0:
                d = math.sqrt(_nearest_sq(px, py, points, order, starts, iy, ix, reach_cells, n))
            if d < threshold_m:
                first = j
                break
        # The distance of the last free sample before the blocked one; a turn in place is
        # blocked only where it starts (first_blocked_distance).
        if moving:
            out[a] = s[max(first - 1, 0)] if first >= 0 else np.inf
        else:
            out[a] = 0.0 if first == 0 else np.inf


def first_blocked_distances(
    theta0_rad, v, w, s, distance, threshold_m, cell_m, half_size_m, index
) -> np.ndarray:
    """``planner.dynamics.first_blocked_distance`` of the commands ``v``, ``w`` (N,) from
    heading ``theta0_rad`` at the map centre, with arc-length samples ``s`` (S,): (N,) metres
    to the last free sample before the first one closer than ``threshold_m`` to a wall point
    (``inf`` for none); each arc is walked only up to that point."""
    out = np.empty(len(v))
    _blocked_kernel(
        float(theta0_rad),
        np.ascontiguousarray(v, dtype=np.float64),
        np.ascontiguousarray(w, dtype=np.float64),
        np.ascontiguousarray(s, dtype=np.float64),
        distance,
        float(threshold_m),
        cell_m,
        half_size_m,
        index,
        out,
    )
    return out


# --------------------------------------------------------------------------------------------
# The seen layer
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True, inline="always")
def mod_2pi(y):
    """``np.mod(y, 2 * np.pi)``, the same bits: numpy takes ``fmod`` (exact), adds the divisor
    to a negative remainder and turns a zero into +0. ``fmod`` is the identity below the
    divisor, where it is skipped (numba's own float ``%`` costs ~10 ns)."""
    two_pi = 2.0 * np.pi
    m = y if -two_pi < y < two_pi else np.fmod(y, two_pi)
    if m < 0.0:
        m += two_pi
    elif m == 0.0:
        m = 0.0
    return m


@numba.njit(cache=True)
def _seen_kernel(
    perm, sorted_bearing, sorted_distance, heading, angles, half, ranges, order, r_min, r_max,
    slack, out,
):  # fmt: skip
    n_beams = angles.size
    # How far each beam (in angle order) saw, plus the slack: a valid return its range, a miss
    # (at or beyond the maximum range) all of it, anything else (NaN, zero, negative, below
    # the minimum) nothing; LocalMap.seen's numpy path, beam by beam.
    reach_slack = np.empty(n_beams)
    for b in range(n_beams):
        r = ranges[order[b]]
        if np.isfinite(r) and r > 0.0 and r >= r_min and r < r_max:
            reach = r
        elif r >= r_max:
            reach = r_max
        else:
            reach = 0.0
        reach_slack[b] = reach + slack
    # The cells in the order of their world bearing (``perm``, fixed per grid): the bearing
    # relative to the robot then rises from cell to cell but at most twice (where it wraps
    # round), so np.searchsorted(angles, bearing) is a pointer moved a step now and then.
    # The pointer is walked both ways, so the answer never depends on that order.
    last = n_beams - 1
    hi = 0
    for c in range(perm.size):
        bearing = mod_2pi(sorted_bearing[c] - heading)
        while hi > 0 and angles[hi - 1] >= bearing:
            hi -= 1
        while hi < n_beams and angles[hi] < bearing:
            hi += 1
        # The two neighbouring beams. Between them angles[lo] < bearing <= angles[hi], so the
        # gaps are differences of ordered numbers, which np.mod leaves as they are; across
        # the wrap it adds 2 pi.
        if hi == 0:
            lo = last
            up = 0
            gap_lo = mod_2pi(bearing - angles[lo])
            gap_hi = angles[up] - bearing
        elif hi == n_beams:
            up = 0
            lo = last
            gap_lo = bearing - angles[lo]
            gap_hi = mod_2pi(angles[up] - bearing)
        else:
            up = hi
            lo = hi - 1
            gap_lo = bearing - angles[lo]
            gap_hi = angles[up] - bearing
        d = sorted_distance[c]
        out[perm[c]] = ((gap_lo <= half[lo]) & (d <= reach_slack[lo])) | (
            (gap_hi <= half[up]) & (d <= reach_slack[up])
        )


def seen_cells(polar_order, heading_rad, angles, half, scan, order, slack_m) -> np.ndarray:
    """``LocalMap.seen`` from the grid's cells in bearing order (``polar_order`` = (flat cell
    indices, their world bearings, their distances from the centre), fixed per grid), the
    sorted beam angles with their half spacings, the (validated) ``scan`` and ``order`` (its
    beams in angle order); a beam's reach counts ``slack_m`` further. (n, n) bool for an
    n x n grid."""
    perm, sorted_bearing, sorted_distance = polar_order
    n = math.isqrt(perm.size)
    out = np.empty((n, n), dtype=np.bool_)
    _seen_kernel(
        perm,
        sorted_bearing,
        sorted_distance,
        float(heading_rad),
        angles,
        half,
        np.ascontiguousarray(scan.ranges_m, dtype=np.float64),
        np.ascontiguousarray(order, dtype=np.int64),
        float(scan.range_min_m),
        float(scan.range_max_m),
        float(slack_m),
        out.reshape(-1),
    )
    return out
