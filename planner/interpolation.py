"""Looking the cost-to-go up at projected states: interpolation over the 3 x 3 cells around a
point (2-D, and blended between heading layers for 3-D), and the escape fill that gives thickened
cells near the robot finite values so a robot pushed into the margin sees the way out.

Grids are indexed ``[iy, ix]`` (``[k, iy, ix]`` in 3-D) as in :mod:`planner.grid`; offsets are
metres from the map centre (the robot), headings radians.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from planner.grid import LocalMap, _kernels

__all__ = ["escape_fill", "escape_window", "sample_cost", "sample_cost_3d", "stencil_cells"]


def escape_fill(
    cost: np.ndarray, lmap: LocalMap, escape_weight: float, *, within_m: float = np.inf
) -> np.ndarray:
    """Cost-to-go with thickened (never expanded) cells given finite, rising values.

    A thickened cell gets the cheapest ``cost(f) + escape_weight * L`` over the expanded cells
    ``f``, where ``L`` is the length (metres) of an 8-connected walk from the cell to ``f``
    through thickened cells. Admissible candidates never *end* deep in the thickened zone, but
    their interpolation neighbourhoods touch it, and a robot that was pushed into the margin (a
    person stepped close) must see a way out instead of a flat ``inf``. Free cells that Dijkstra
    could not reach stay ``inf``. Works on (ny, nx) and (K, ny, nx) arrays.

    A minimum over all sources, not the cost of "the" nearest one: nearest cells tie often on a
    lattice, and breaking the tie by scan order would make the answer depend on how the world
    is rotated or mirrored.
    """
    if cost.ndim == 3:
        return np.stack(
            [escape_fill(layer, lmap, escape_weight, within_m=within_m) for layer in cost]
        )
    if np.isfinite(within_m):
        # Only the cells within ``within_m`` of the robot are ever looked up: relax a window.
        win = escape_window(lmap, within_m)
        out = np.array(cost, dtype=float)
        out[win] = _relax(cost[win], lmap.thickened[win], escape_weight * lmap.spec.cell_m)
        return out
    return _relax(cost, lmap.thickened, escape_weight * lmap.spec.cell_m)


def escape_window(lmap: LocalMap, within_m: float) -> tuple[slice, slice]:
    """The (rows, columns) around the robot that :func:`escape_fill` relaxes and reads for a
    finite ``within_m`` (metres)."""
    iy, ix = (int(i) for i in lmap.spec.offsets_to_cells(0.0, 0.0))
    r = int(np.ceil(within_m / lmap.spec.cell_m)) + 1
    n = lmap.spec.n_cells
    return (slice(max(iy - r, 0), min(iy + r, n)), slice(max(ix - r, 0), min(ix + r, n)))


def _relax(cost: np.ndarray, thickened: np.ndarray, step: float) -> np.ndarray:
    """:func:`escape_fill` on an array: ``step`` is the cost of one orthogonal cell step."""
    finite = np.isfinite(cost)
    todo = thickened & ~finite
    if not todo.any() or not finite.any():
        return cost
    # grey_erosion(f, structure=-s) is min over the 3 x 3 neighbours of f + s: one relaxation
    # of the walk lengths; a band of thickened cells needs about as many as it is cells deep.
    structure = -step * np.array([[_SQRT2, 1.0, _SQRT2], [1.0, 0.0, 1.0], [_SQRT2, 1.0, _SQRT2]])
    filled = np.where(finite, cost, np.inf)
    for _ in range(_ESCAPE_MAX_SWEEPS):
        relaxed = ndimage.grey_erosion(filled, structure=structure, mode="constant", cval=np.inf)
        update = todo & (relaxed < filled)
        if not update.any():
            break
        filled[update] = relaxed[update]
    return filled


_SQRT2 = float(np.sqrt(2.0))
_ESCAPE_MAX_SWEEPS = 1000
"""An upper bound on relaxation sweeps (each costs one 3 x 3 min-filter of the map); reached
only by a thickened region more than 1000 cells deep, which a 10 m map cannot hold."""


# Offsets of the 3x3 neighbourhood, (9, 2) as (dy, dx).
_NEIGHBOURS = np.array([(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1)])
_RADIUS_CELLS = 1.5
_NEIGHBOUR_DY = _NEIGHBOURS[:, 0].astype(np.float32)
_NEIGHBOUR_DX = _NEIGHBOURS[:, 1].astype(np.float32)


def sample_cost(grid: np.ndarray, lmap: LocalMap, dx, dy) -> np.ndarray:
    """Cost-to-go at offsets ``(dx, dy)`` from the map centre, by distance-weighted interpolation.

    The paper (4.2) interpolates "by distance-weighted linear interpolation using all eight
    neighbors of s including s". We weight each of the 9 cell centres by ``max(0, 1.5 - d)``
    (``d`` in cells): linear in the distance, and exactly zero for the cells that leave the
    neighbourhood when the point crosses a cell boundary, so the result is continuous. Non-finite
    and out-of-map neighbours get no weight; ``inf`` when none is left.
    """
    kernels = _lookup_kernels()
    if kernels is not None:
        return kernels.sample_cost(grid, dx, dy, lmap.spec.half_size_m, lmap.spec.cell_m)
    flat, w = _stencil(lmap, dx, dy)
    return _interpolate(_padded(grid).reshape(-1)[flat], w)


def stencil_cells(lmap: LocalMap, dx, dy) -> np.ndarray:
    """(ny, nx) bool: every cell :func:`sample_cost` / :func:`sample_cost_3d` read at the
    offsets ``(dx, dy)`` or at the map centre (the robot)."""
    kernels = _lookup_kernels()
    spec = lmap.spec
    if kernels is not None:
        return kernels.stencil_cells(dx, dy, spec.half_size_m, spec.cell_m, spec.n_cells)
    flat, _ = _stencil(lmap, np.append(np.ravel(dx), 0.0), np.append(np.ravel(dy), 0.0))
    n = spec.n_cells
    padded = np.zeros((n + 2) * (n + 2), dtype=bool)
    padded[flat.reshape(-1)] = True
    return padded.reshape(n + 2, n + 2)[1:-1, 1:-1].copy()


def _lookup_kernels():
    """:mod:`planner.lookup_kernels` when the compiled path runs (the solver switch of
    :func:`planner.utility.default_solver`), else None."""
    global _lookup
    if _kernels(None) is None:
        return None
    if _lookup is None:
        from planner import lookup_kernels

        _lookup = lookup_kernels
    return _lookup


_lookup = None
"""planner.lookup_kernels once imported (numba: only when the compiled path runs)."""


def _stencil(lmap: LocalMap, dx, dy) -> tuple[np.ndarray, np.ndarray]:
    """Indices into the inf-padded grid (..., 9) and weights (..., 9) of each point's 3x3 cells.

    Depends on the positions only, so one stencil serves every grid sampled at the same points.
    """
    spec = lmap.spec
    n = spec.n_cells
    fy, fx = spec.offsets_to_fractional(dx, dy)
    # Nearest cell centre (kept within one cell of the map: the padded grid's inf border); a
    # clipped neighbour is far from the point, so its weight below is zero anyway.
    cy = np.clip(np.floor(fy + 0.5), -1, n)
    cx = np.clip(np.floor(fx + 0.5), -1, n)
    # Offsets of the point from its nearest centre, in [-0.5, 0.5] cells: float32 is plenty
    # and halves the memory traffic of the (P, 9) arrays.
    ry = (fy - cy).astype(np.float32)[..., None]
    rx = (fx - cx).astype(np.float32)[..., None]
    flat = ((cy + 1) * (n + 2) + (cx + 1)).astype(np.intp)[..., None] + _NEIGHBOUR_FLAT[n]
    flat = np.clip(flat, 0, (n + 2) ** 2 - 1)
    ddy = _NEIGHBOUR_DY - ry
    ddx = _NEIGHBOUR_DX - rx
    w = np.maximum(np.float32(_RADIUS_CELLS) - np.sqrt(ddy * ddy + ddx * ddx), np.float32(0.0))
    return flat, w


def _interpolate(values: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Weighted mean over the last axis of the finite ``values``; ``inf`` if none is finite."""
    ok = np.isfinite(values)
    w = np.where(ok, w, np.float32(0.0))
    wsum = w.sum(axis=-1)
    # A plain product and sum (not einsum, whose order of additions depends on the CPU's
    # vector width): the compiled lookup (planner.lookup_kernels) adds in the same order.
    num = (w * np.where(ok, values, 0.0)).sum(axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(wsum > 0, num / np.where(wsum > 0, wsum, 1.0), np.inf)


class _NeighbourFlat(dict):
    """Flat offsets of the 3x3 neighbourhood in an (n + 2)-wide padded grid, per n."""

    def __missing__(self, n: int) -> np.ndarray:
        value = _NEIGHBOURS[:, 0] * (n + 2) + _NEIGHBOURS[:, 1]
        self[n] = value
        return value


_NEIGHBOUR_FLAT = _NeighbourFlat()


def _padded(grid: np.ndarray) -> np.ndarray:
    out = np.full((grid.shape[0] + 2, grid.shape[1] + 2), np.inf)
    out[1:-1, 1:-1] = grid
    return out


def sample_cost_3d(grid3: np.ndarray, lmap: LocalMap, dx, dy, theta) -> np.ndarray:
    """3-D cost-to-go at poses: spatial interpolation in the two nearest heading layers, blended
    linearly by the angle between them (so a turn in place changes the value smoothly). Where
    one of the two layers has no value, the nearer layer's value is used if it has one."""
    kernels = _lookup_kernels()
    if kernels is not None:
        spec = lmap.spec
        return kernels.sample_cost_3d(grid3, dx, dy, theta, spec.half_size_m, spec.cell_m)
    k = grid3.shape[0]
    pos = np.mod(np.asarray(theta, dtype=float), 2.0 * np.pi) / (2.0 * np.pi / k)
    lo = np.floor(pos).astype(np.intp) % k
    hi = (lo + 1) % k
    frac = pos - np.floor(pos)
    # One stencil for both layers: only the layer offset into the stacked padded grids differs.
    flat, w = _stencil(lmap, dx, dy)
    padded = np.stack([_padded(layer) for layer in grid3]).reshape(-1)
    layer_size = padded.size // k
    v_lo = _interpolate(padded[flat + (lo * layer_size)[..., None]], w)
    v_hi = _interpolate(padded[flat + (hi * layer_size)[..., None]], w)
    ok_lo, ok_hi = np.isfinite(v_lo), np.isfinite(v_hi)
    with np.errstate(invalid="ignore"):
        blended = (1.0 - frac) * v_lo + frac * v_hi
    return np.select(
        [ok_lo & ok_hi, ok_lo & (frac < 0.5), ok_hi & (frac >= 0.5)],
        [blended, v_lo, v_hi],
        default=np.inf,
    )
