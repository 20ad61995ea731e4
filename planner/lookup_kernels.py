"""Compiled lookups at projected positions and along the policy (numba, the ``fast`` extra).

:func:`sample_cost` and :func:`sample_cost_3d` compute what their numpy counterparts in
:mod:`planner.evaluators.base` compute, bit for bit, one point at a time instead of through a
dozen (P, 9) temporaries: the same 3 x 3 stencil with float32 weights ``max(0, 1.5 - d)``, the
same float64 products, and both sums over the 9 neighbours in numpy's order for a 9-element
reduction (pairwise over the first 8, then the 9th: ``_sum9``). Out-of-map neighbours read
``inf`` as the numpy path's inf-padded grid does, so they get no weight.

:func:`distance_to_polyline` is PFEF's distance from every projected position to the planned
path and :func:`policy_path` the walk along the successors that ``extract_path`` does, with
the same operations as their numpy/Python counterparts.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "distance_to_polyline",
    "policy_path",
    "sample_cost",
    "sample_cost_3d",
    "stencil_cells",
]

_RADIUS_CELLS = np.float32(1.5)
"""The stencil's radius in cells (``planner.evaluators.base._RADIUS_CELLS``)."""


@numba.njit(cache=True, inline="always")
def _sum9(a):
    """numpy's ``a.sum()`` of 9 numbers: its pairwise kernel's 8 partial sums, then the 9th."""
    return (((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))) + a[8]


@numba.njit(cache=True)
def _stencils(dx, dy, half_size_m, cell_m, n):
    """Every point's 3 x 3 stencil: its centre cell (``cy``, ``cx`` (P,), clipped to one cell
    beyond the map) and the float32 weights ``wts`` (9, P) of its neighbours in the order
    (dy, dx) = (-1, -1), (-1, 0), ... Neighbour by neighbour over all points, so the square
    roots run as vector instructions (9 scalar ones a point cost about half the lookup); the
    same float32 operations as the numpy path's (P, 9) temporaries."""
    p = dx.size
    cys = np.empty(p, dtype=np.int64)
    cxs = np.empty(p, dtype=np.int64)
    ry = np.empty(p, dtype=np.float32)
    rx = np.empty(p, dtype=np.float32)
    for i in range(p):
        fx = (dx[i] + half_size_m) / cell_m - 0.5
        fy = (dy[i] + half_size_m) / cell_m - 0.5
        cy = min(max(math.floor(fy + 0.5), -1.0), float(n))
        cx = min(max(math.floor(fx + 0.5), -1.0), float(n))
        ry[i] = np.float32(fy - cy)
        rx[i] = np.float32(fx - cx)
        cys[i] = int(cy)
        cxs[i] = int(cx)
    wts = np.empty((9, p), dtype=np.float32)
    for j in range(9):
        oy = np.float32(j // 3 - 1)
        ox = np.float32(j % 3 - 1)
        row = wts[j]
        for i in range(p):
            ddy = oy - ry[i]
            ddx = ox - rx[i]
            w = _RADIUS_CELLS - np.sqrt(ddy * ddy + ddx * ddx)
            row[i] = w if w > np.float32(0.0) else np.float32(0.0)
    return cys, cxs, wts


@numba.njit(cache=True, inline="always")
def _interpolate_point(grid, layer, n, cy, cx, wts, i, w_ok, prods):
    """The weighted mean of the finite neighbour values of ``grid[layer]`` around point ``i``
    of :func:`_stencils`; inf if none."""
    for j in range(9):
        iy = cy + j // 3 - 1
        ix = cx + j % 3 - 1
        value = np.inf
        if 0 <= iy < n and 0 <= ix < n:
            value = grid[layer, iy, ix]
        if np.isfinite(value):
            w_ok[j] = wts[j, i]
            prods[j] = np.float64(wts[j, i]) * value
        else:
            w_ok[j] = np.float32(0.0)
            prods[j] = np.float64(np.float32(0.0)) * 0.0
    wsum = _sum9(w_ok)
    if wsum > np.float32(0.0):
        return _sum9(prods) / np.float64(wsum)
    return np.inf


@numba.njit(cache=True)
def _sample_kernel(grid, dx, dy, half_size_m, cell_m, out):
    n = grid.shape[1]
    cys, cxs, wts = _stencils(dx, dy, half_size_m, cell_m, n)
    w_ok = np.empty(9, dtype=np.float32)
    prods = np.empty(9)
    for i in range(dx.size):
        out[i] = _interpolate_point(grid, 0, n, cys[i], cxs[i], wts, i, w_ok, prods)


@numba.njit(cache=True)
def _sample_3d_kernel(grid3, dx, dy, theta, half_size_m, cell_m, out):
    k = grid3.shape[0]
    n = grid3.shape[1]
    two_pi = 2.0 * np.pi
    layer_rad = two_pi / k
    cys, cxs, wts = _stencils(dx, dy, half_size_m, cell_m, n)
    w_ok = np.empty(9, dtype=np.float32)
    prods = np.empty(9)
    for i in range(dx.size):
        # np.mod(theta, 2 pi): fmod, plus the divisor for a negative remainder, +0 for zero.
        m = np.fmod(theta[i], two_pi)
        if m < 0.0:
            m += two_pi
        elif m == 0.0:
            m = 0.0
        pos = m / layer_rad
        base = math.floor(pos)
        lo = int(base) % k
        hi = (lo + 1) % k
        frac = pos - float(base)
        v_lo = _interpolate_point(grid3, lo, n, cys[i], cxs[i], wts, i, w_ok, prods)
        v_hi = _interpolate_point(grid3, hi, n, cys[i], cxs[i], wts, i, w_ok, prods)
        ok_lo = np.isfinite(v_lo)
        ok_hi = np.isfinite(v_hi)
        if ok_lo and ok_hi:
            out[i] = (1.0 - frac) * v_lo + frac * v_hi
        elif ok_lo and frac < 0.5:
            out[i] = v_lo
        elif ok_hi and frac >= 0.5:
            out[i] = v_hi
        else:
            out[i] = np.inf


def _flat_points(dx, dy, *more):
    """(the points' common shape, each coordinate as a flat contiguous float64 array)."""
    arrays = [np.asarray(a, dtype=np.float64) for a in (dx, dy, *more)]
    shape = arrays[0].shape
    if any(a.shape != shape for a in arrays):  # broadcast only when needed (it costs ~5 us)
        arrays = np.broadcast_arrays(*arrays)
        shape = arrays[0].shape
    return shape, [np.ascontiguousarray(a).reshape(-1) for a in arrays]


def sample_cost(grid: np.ndarray, dx, dy, half_size_m: float, cell_m: float) -> np.ndarray:
    """``planner.evaluators.base.sample_cost`` of the (n, n) ``grid`` at offsets ``dx``, ``dy``
    (metres from the map centre, any broadcastable shapes) of a map ``2 * half_size_m`` wide."""
    shape, (fx, fy) = _flat_points(dx, dy)
    out = np.empty(fx.size)
    g = np.ascontiguousarray(grid, dtype=np.float64).reshape(1, *grid.shape)
    _sample_kernel(g, fx, fy, float(half_size_m), float(cell_m), out)
    return out.reshape(shape)


def sample_cost_3d(
    grid3: np.ndarray, dx, dy, theta, half_size_m: float, cell_m: float
) -> np.ndarray:
    """``planner.evaluators.base.sample_cost_3d`` of the (K, n, n) ``grid3`` at poses
    ``(dx, dy, theta)`` (metres from the map centre, radians)."""
    shape, (fx, fy, ft) = _flat_points(dx, dy, theta)
    out = np.empty(fx.size)
    g = np.ascontiguousarray(grid3, dtype=np.float64)
    _sample_3d_kernel(g, fx, fy, ft, float(half_size_m), float(cell_m), out)
    return out.reshape(shape)


@numba.njit(cache=True)
def _stencil_cells_kernel(dx, dy, half_size_m, cell_m, out):
    n = out.shape[0]
    # The nearest centre of every point (_stencils', clipped to one cell beyond the
    # map), marked on a grid with a ring of one cell around the map, then grown by the 3 x 3
    # neighbourhood within the marked centres' bounding box: far fewer stores than 9 a point
    # (consecutive states of an arc share their centres).
    w = n + 2
    centre = np.zeros((w, w), dtype=np.bool_)
    # The centres first, in a loop of arithmetic alone (it runs as vector instructions), then
    # marked; the robot's own position (0, 0) last.
    p = dx.size
    cys = np.empty(p + 1, dtype=np.int64)
    cxs = np.empty(p + 1, dtype=np.int64)
    for i in range(p):
        fx = (dx[i] + half_size_m) / cell_m - 0.5
        fy = (dy[i] + half_size_m) / cell_m - 0.5
        cys[i] = int(min(max(math.floor(fy + 0.5), -1.0), float(n))) + 1
        cxs[i] = int(min(max(math.floor(fx + 0.5), -1.0), float(n))) + 1
    fx = (0.0 + half_size_m) / cell_m - 0.5
    fy = (0.0 + half_size_m) / cell_m - 0.5
    cys[p] = int(min(max(math.floor(fy + 0.5), -1.0), float(n))) + 1
    cxs[p] = int(min(max(math.floor(fx + 0.5), -1.0), float(n))) + 1
    y0, y1, x0, x1 = w, -1, w, -1
    for i in range(p + 1):
        cy = cys[i]
        cx = cxs[i]
        centre[cy, cx] = True
        y0, y1, x0, x1 = min(y0, cy), max(y1, cy), min(x0, cx), max(x1, cx)
    for iy in range(max(y0 - 1, 1), min(y1 + 2, n + 1)):
        for ix in range(max(x0 - 1, 1), min(x1 + 2, n + 1)):
            if (
                centre[iy - 1, ix - 1] or centre[iy - 1, ix] or centre[iy - 1, ix + 1]
                or centre[iy, ix - 1] or centre[iy, ix] or centre[iy, ix + 1]
                or centre[iy + 1, ix - 1] or centre[iy + 1, ix] or centre[iy + 1, ix + 1]
            ):  # fmt: skip
                out[iy - 1, ix - 1] = True


def stencil_cells(dx, dy, half_size_m: float, cell_m: float, n: int) -> np.ndarray:
    """(n, n) bool: every cell that :func:`sample_cost` or :func:`sample_cost_3d` reads at the
    offsets ``dx``, ``dy`` (any shapes, metres from the map centre) or at the centre itself."""
    _, (fx, fy) = _flat_points(dx, dy)
    out = np.zeros((n, n), dtype=np.bool_)
    _stencil_cells_kernel(fx, fy, float(half_size_m), float(cell_m), out)
    return out


@numba.njit(cache=True)
def _polyline_kernel(px, py, path, out):
    m = path.shape[0] - 1
    # Each segment's start, direction and squared length once, not once per point (the same
    # operations, so the same bits).
    ax = np.empty(m)
    ay = np.empty(m)
    abx = np.empty(m)
    aby = np.empty(m)
    ab2 = np.empty(m)
    for j in range(m):
        ax[j] = path[j, 0]
        ay[j] = path[j, 1]
        abx[j] = path[j + 1, 0] - ax[j]
        aby[j] = path[j + 1, 1] - ay[j]
        ab2[j] = max(abx[j] * abx[j] + aby[j] * aby[j], 1e-12)
    for i in range(px.size):
        # The smallest squared distance, and its square root at the end: the square root is
        # correctly rounded and monotone, so that is the smallest of the distances exactly.
        best = np.inf
        for j in range(m):
            apx = px[i] - ax[j]
            apy = py[i] - ay[j]
            t = min(max((apx * abx[j] + apy * aby[j]) / ab2[j], 0.0), 1.0)
            ex = apx - t * abx[j]
            ey = apy - t * aby[j]
            d2 = ex * ex + ey * ey
            if d2 < best:
                best = d2
        out[i] = np.sqrt(best)


def distance_to_polyline(px, py, path: np.ndarray) -> np.ndarray:
    """``planner.evaluators.pfef.distance_to_polyline`` for a path of at least 2 points."""
    fx = np.ascontiguousarray(px, dtype=np.float64).reshape(-1)
    fy = np.ascontiguousarray(py, dtype=np.float64).reshape(-1)
    out = np.empty(fx.size)
    _polyline_kernel(fx, fy, np.ascontiguousarray(path, dtype=np.float64), out)
    return out.reshape(np.shape(px))


@numba.njit(cache=True)
def _walk_kernel(next_node, node, n_cells, cells):
    count = 1
    cells[0] = node % n_cells
    for _ in range(next_node.size):
        node = next_node[node]
        if node < 0:
            break
        cell = node % n_cells
        if cell != cells[count - 1]:
            cells[count] = cell
            count += 1
    return count


@numba.njit(cache=True)
def _cells_xy_kernel(cells, count, n, cell_m, half_size_m, cx, cy, out):
    for i in range(count):
        iy = cells[i] // n
        ix = cells[i] - iy * n
        # GridSpec.cells_to_world: the cell centre's offset, then the map centre added.
        out[i, 0] = ((float(ix) + 0.5) * cell_m - half_size_m) + cx
        out[i, 1] = ((float(iy) + 0.5) * cell_m - half_size_m) + cy


def policy_path(next_node: np.ndarray, node: int, spec) -> np.ndarray:
    """(M, 2) world centres of the cells visited following ``next_node`` from ``node`` until
    -1 (consecutive repeats, turns on the spot, merged; at most one visit per node) on the grid ``spec``
    (:class:`planner.grid.GridSpec`), as ``spec.cells_to_world`` computes them."""
    n = spec.n_cells
    cells = np.empty(next_node.size + 1, dtype=np.int64)
    count = _walk_kernel(np.ascontiguousarray(next_node), int(node), n * n, cells)
    out = np.empty((count, 2))
    cx, cy = spec.centre_xy_m
    _cells_xy_kernel(cells, count, n, spec.cell_m, spec.half_size_m, float(cx), float(cy), out)
    return out
