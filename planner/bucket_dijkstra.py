"""Dijkstra on the planner's two fixed graphs with a bucket queue, compiled by numba.

The compiled path of :mod:`planner.utility` (the optional ``fast`` extra; without numba the
utility falls back to ``scipy.sparse.csgraph.dijkstra``). Both graphs keep their structure in
index arithmetic, so nothing is built per cycle: the kernels read the free mask and compute each
edge's cost when they relax it.

* **Grid** (DEF2D, DCEF): the 8-connected cells. The move ``s -> c`` costs
  ``step_m[k] * (1 + penalty[c])`` and needs ``s`` and ``c`` free and, for a diagonal, both
  corner cells free (no cutting the corner of a thickened cell).
* **Lattice** (DEF3D): nodes ``(heading h, cell c)``. A forward move goes one lattice step along
  ``h`` and needs its swept cells free; a turn changes ``h`` by one step in a free cell.

Both are solved backwards from a *seed* cost per cell (the cost of the edge "cell -> virtual
goal", ``inf`` for none): the cost-to-go and each node's successor on its optimal path.

**The queue** is Dinitz's bucket variant of Dial's algorithm (Dinitz 1978; Dial 1969): bucket
``i`` holds the nodes whose tentative cost lies in ``[d0 + i * width, d0 + (i + 1) * width)``
with ``width`` just below the cheapest edge. Relaxing an edge then always lands in a later
bucket, so every node of the current bucket is final when it is reached, in any order -- O(1)
per push and pop instead of a heap's O(log n), and the buckets in use at any time span only the
most expensive edge (plus the spread of the seeds): a short ring of them. Where the cheapest
edge is zero or so small that the ring or the count of empty buckets would blow up (a turn cost
of 0), or the costs are too large for the bucket index to be exact, the solvers return None and
:mod:`planner.utility` uses scipy for that call. (A binary heap in the same kernels was 2-4x
slower than the buckets and barely faster than scipy's Fibonacci heap: see docs/performance.md.)

**Exactness.** Any label-setting algorithm that relaxes each edge as ``fl(d[c] + w)`` ends with
``d[s] = min(seed[s], min_c fl(d[c] + w(s -> c)))`` over all neighbours ``c``: neighbours that
are finalised later have ``d[c] >= d[s]`` and cannot lower it. The costs ``w`` are computed with
the same floating-point operations as the scipy path's edge weights, so the cost-to-go is bitwise
the same as scipy's. The successors can differ where two paths cost exactly the same; both are
shortest paths.

**Stopping early.** Given the cells a planning cycle will read (``needed``), a solve returns
as soon as every free one of them is settled: their costs are final then, and so are the
costs and successors of every node on their optimal paths (settled before them). The queue
is kept (compacted to its pending entries) in an :class:`Unfinished`, whose ``finish()``
continues the same loop to the empty queue: exactly the events of an uninterrupted run, so
the finished arrays are the same to the bit, successors included.

numba compiles the kernels on their first call (about 1.5 s each) and caches the machine code
next to this file (or in numba's user cache when this directory is read-only); a later process
pays about 0.5-1 s on its first cycle (importing numba, loading the cache) and some 0.5 s more
at exit (tearing numba's modules down).
"""

from __future__ import annotations

import threading

import numba
import numpy as np

__all__ = ["MAX_BUCKET_SPAN", "Unfinished", "bucket_width", "solve_grid", "solve_lattice"]

GRID_OFFSETS = np.array([(0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (1, -1), (-1, 1), (-1, -1)])
"""(8, 2) the neighbour offsets ``(dy, dx)``; the first four are orthogonal (the same order as
the scipy path's)."""

_WIDTH_FRACTION = 1.0 - 1e-6
"""Bucket width as a fraction of the cheapest edge: a relaxation lands at least ``1e-6`` of a
bucket beyond the current one, far above the rounding error of the bucket index (below)."""

MAX_BUCKET_SPAN = 1e7
"""Upper bound on ``(largest possible cost - smallest seed) / width`` for the bucket queue; above
it (huge penalties, tiny turn costs, goals millions of cells away) the solvers return None. It
bounds the empty buckets scanned (about 1 ns each) and keeps the bucket index exact: costs stay
below ``1e7`` widths, so the rounding error of an index is ~1e-9 of a bucket."""

_DY = GRID_OFFSETS[:, 0].copy()
_DX = GRID_OFFSETS[:, 1].copy()
_NONE = np.zeros(1)
"""The penalty array passed when there is none (numba needs an array of the same type)."""


def bucket_width(
    min_edge: float, seeds: tuple[float, float], max_edge: float, n_nodes: int
) -> float:
    """The bucket width for edges in ``[min_edge, max_edge]`` (metres), or 0: no buckets here.

    ``seeds``: (smallest, largest) finite seed cost; ``n_nodes`` bounds the edges on a path.
    """
    if not (min_edge > 0 and np.isfinite(max_edge)):
        return 0.0
    width = min_edge * _WIDTH_FRACTION
    lo, hi = seeds
    if (hi - lo + n_nodes * max_edge) / width > MAX_BUCKET_SPAN or hi / width > MAX_BUCKET_SPAN:
        return 0.0
    return float(width)


def _largest(pen: np.ndarray, known: float | None, use_penalty: bool) -> float:
    """The largest penalty: ``known`` if given, else found (0 without a penalty)."""
    if not use_penalty:
        return 0.0
    return float(pen.max()) if known is None else float(known)


def _seed_range(seed: np.ndarray) -> tuple[float, float] | None:
    """(smallest, largest) finite seed cost, or None when no cell is a goal."""
    finite = seed[seed < np.inf]
    return (float(finite.min()), float(finite.max())) if finite.size else None


# --------------------------------------------------------------------------------------------
# Move penalties (the weights' factor 1 + penalty)
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _penalty_kernel(distance, seen, a, theta_m, use_clearance, unseen_extra, use_unseen, out):
    largest = 0.0
    for c in range(out.size):
        if use_clearance:
            # a * np.maximum(0.0, theta - np.minimum(d, theta)): the difference is >= +0.0
            d = distance[c]
            short = theta_m - (d if d < theta_m else theta_m)
            p = a * (short if short > 0.0 else 0.0)
            if use_unseen:
                p = p + (0.0 if seen[c] else unseen_extra)
        else:
            p = 0.0 if seen[c] else unseen_extra
        out[c] = p
        if p > largest:
            largest = p
    return largest


def move_penalty(
    distance: np.ndarray,
    seen: np.ndarray | None,
    clearance: tuple[float, float] | None,
    unseen_extra: float,
) -> tuple[np.ndarray, float]:
    """(penalty (n, n), its largest value) in one pass, the same bits as
    :func:`planner.utility.move_penalty`'s numpy path: ``clearance`` = (a per metre,
    theta_m) adds ``a * max(0, theta - min(distance, theta))``; ``seen`` (n, n) bool or None
    adds ``unseen_extra`` where not seen (``distance`` (n, n) metres is read only with a
    clearance). One of them must be given."""
    use_clearance = clearance is not None
    use_unseen = seen is not None
    a, theta_m = clearance if use_clearance else (0.0, 0.0)
    flat_d = np.ascontiguousarray(distance, dtype=np.float64).reshape(-1)
    flat_s = np.ascontiguousarray(seen, dtype=np.bool_).reshape(-1) if use_unseen else NO_CELLS
    out = np.empty(flat_d.size)
    largest = _penalty_kernel(
        flat_d,
        flat_s,
        float(a),
        float(theta_m),
        use_clearance,
        float(unseen_extra),
        use_unseen,
        out,
    )
    return out.reshape(np.shape(distance)), float(largest)


# --------------------------------------------------------------------------------------------
# The queue: a ring of buckets, each a singly linked list of entries (``nodes[e]``, ``links[e]``
# the next entry, ``head[b]`` the first of bucket ``b``; -1 ends a list). Entries are never
# removed when a node's cost drops: the stale ones are skipped when reached. The queue state
# lives in the kernels' local variables: kept in an array, it costs 3x (numba cannot prove
# that the entry stores leave it alone, so every push and pop reloads it). It goes to the
# ``counters`` array only when a kernel returns: (current bucket, pending entries, entries
# written, started).
# --------------------------------------------------------------------------------------------
def _ring(width: float, seeds: tuple[float, float], max_edge: float, capacity: int):
    """(nodes, links, head, d0, inv_width): an empty queue of ``capacity`` entries."""
    d0, hi = seeds
    # Pending entries span at most the seeds' spread plus one edge; a power of two makes the
    # ring index a mask instead of a division.
    span = int((hi - d0) / width) + int(max_edge / width) + 3
    head = np.full(1 << (span - 1).bit_length(), -1, dtype=np.int32)  # 2 ** ceil(log2(span))
    nodes = np.empty(capacity, dtype=np.int32)
    links = np.empty(capacity, dtype=np.int32)
    return nodes, links, head, d0, 1.0 / width


_COUNTERS = 4
"""Length of a kernel's ``counters``: current bucket, pending entries, entries written, started."""
NO_CELLS = np.zeros(1, dtype=np.bool_)
"""A ``needed`` mask with no cell: the kernel runs until the queue is empty."""


@numba.njit(cache=True)
def _compact_queue(nodes, links, head, count):
    """The ``count`` pending entries of a queue copied to the front of fresh arrays, every
    bucket's list in its order: (nodes, links, head)."""
    out_nodes = np.empty(count, dtype=np.int32)
    out_links = np.empty(count, dtype=np.int32)
    out_head = np.full(head.size, -1, dtype=np.int32)
    k = 0
    for b in range(head.size):
        e = head[b]
        prev = -1
        while e != -1:
            out_nodes[k] = nodes[e]
            out_links[k] = -1
            if prev == -1:
                out_head[b] = k
            else:
                out_links[prev] = k
            prev = k
            k += 1
            e = links[e]
    return out_nodes, out_links, out_head


class Unfinished:
    """A solve that stopped once every node of its needed cells was final (:func:`solve_grid`,
    :func:`solve_lattice` with ``needed``): :meth:`finish` runs it on to the empty queue,
    in place in the ``dist`` and ``succ`` arrays it returned, with exactly the events of an
    uninterrupted run, so the result is the same to the bit.

    It keeps only the settled flags and the pending entries (compacted), not the queue's full
    capacity, so a decision that is never looked at in full holds little. Thread-safe: the
    first caller finishes, the others wait for it.
    """

    def __init__(self, run, done, nodes, links, head, counters, capacity: int):
        self._run = run  # run(done, nodes, links, head, counters): the kernel call
        self._state = (done, nodes, links, head, counters)
        self._capacity = capacity
        self._lock = threading.Lock()

    @property
    def finished(self) -> bool:
        return self._state is None

    def finish(self) -> None:
        with self._lock:
            if self._state is None:
                return
            done, nodes, links, head, counters = self._state
            count = int(counters[2])
            full_nodes = np.empty(self._capacity, dtype=np.int32)
            full_links = np.empty(self._capacity, dtype=np.int32)
            full_nodes[:count] = nodes
            full_links[:count] = links
            self._run(done, full_nodes, full_links, head, counters)
            self._state = None


def _needed_flat(needed, n_cells: int) -> np.ndarray:
    """``needed`` ((n, n) bool or None) as the kernels take it: flat, or :data:`NO_CELLS`."""
    if needed is None:
        return NO_CELLS
    flat = np.ascontiguousarray(needed, dtype=np.bool_).reshape(-1)
    if flat.size != n_cells:
        raise ValueError(f"needed cells must be one flag per cell ({n_cells}), got {flat.size}")
    return flat


def _stopped(run, done, nodes, links, head, counters, capacity: int) -> Unfinished | None:
    """None when the kernel emptied its queue, else what it needs to go on (queue compacted)."""
    if counters[1] == 0:
        return None
    nodes, links, head = _compact_queue(nodes, links, head, int(counters[1]))
    counters[2] = counters[1]  # the pending entries now sit at the front
    return Unfinished(run, done, nodes, links, head, counters, capacity)


@numba.njit(cache=True)
def _seed_queue(layers, n_cells, seed, dist, succ, done, nodes, links, head, d0, inv_width):
    """A fresh solve: every node of the ``layers`` x ``n_cells`` unsettled and unreached but
    the seeds, which are queued (each layer's copy of a seeded cell, layer by layer); returns
    (entries written, entries pending)."""
    mask = head.size - 1
    used = 0
    for h in range(layers):
        for c in range(n_cells):
            node = h * n_cells + c
            done[node] = False
            dist[node] = np.inf
            succ[node] = -1
            if seed[c] < np.inf:
                dist[node] = seed[c]
                b = int((seed[c] - d0) * inv_width) & mask
                nodes[used] = node
                links[used] = head[b]
                head[b] = used
                used += 1
    return used, used


# --------------------------------------------------------------------------------------------
# Grid (DEF2D, DCEF)
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _grid_kernel(
    free,
    n,
    step_m,
    penalty,
    use_penalty,
    seed,
    dist,
    succ,
    done,
    nodes,
    links,
    head,
    d0,
    inv_width,
    counters,
    needed,
):
    mask = head.size - 1
    current = counters[0]  # the bucket being emptied
    pending = counters[1]  # entries in the ring
    used = counters[2]  # entries written
    if counters[3] == 0:
        used, pending = _seed_queue(1, n * n, seed, dist, succ, done, nodes, links, head, d0,
                                    inv_width)  # fmt: skip
        counters[3] = 1
    # Stop early once every needed free cell is final (its cost and the successors on its
    # optimal path no longer change); other cells may still be tentative.
    stop_early = needed.size == n * n
    remaining = 0
    if stop_early:
        for c in range(n * n):
            if needed[c] and free[c] and not done[c]:
                remaining += 1
        stop_early = remaining > 0
    while pending > 0:
        b = current & mask
        while head[b] == -1:
            current += 1
            b = current & mask
        e = head[b]
        head[b] = links[e]
        pending -= 1
        c = nodes[e]
        if done[c]:
            continue  # a stale entry: c was reached again more cheaply and settled then
        done[c] = True
        d = dist[c]
        cy = c // n
        cx = c - cy * n
        factor = 1.0 + penalty[c] if use_penalty else 1.0
        for k in range(8):
            sy = cy + _DY[k]
            sx = cx + _DX[k]
            if sy < 0 or sy >= n or sx < 0 or sx >= n:
                continue
            s = sy * n + sx
            if done[s] or not free[s]:
                continue
            if k >= 4 and not (free[sy * n + cx] and free[cy * n + sx]):
                continue
            # The scipy path's weight is (step * cell) * (1 + penalty): the same operations.
            cost = d + (step_m[k] * factor if use_penalty else step_m[k])
            if cost < dist[s]:
                dist[s] = cost
                succ[s] = c
                b = max(int((cost - d0) * inv_width), current) & mask
                nodes[used] = s
                links[used] = head[b]
                head[b] = used
                used += 1
                pending += 1
        if stop_early and needed[c]:
            remaining -= 1
            if remaining == 0:
                break
    counters[0] = current
    counters[1] = pending
    counters[2] = used


def solve_grid(
    free: np.ndarray,
    step_m: np.ndarray,
    penalty: np.ndarray | None,
    seed: np.ndarray,
    needed: np.ndarray | None = None,
    *,
    penalty_max: float | None = None,
    seed_range: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, Unfinished | None] | None:
    """Cost-to-go and successors on the 8-connected grid; None where buckets cannot be exact.

    ``free`` (n, n) bool: cells that may be entered and left. ``step_m`` (8,): the cost of a move
    along each of :data:`GRID_OFFSETS` in metres (``hypot(dy, dx) * cell_m``). ``penalty``
    (n, n) >= 0 or None: a move *into* cell ``c`` costs ``step_m * (1 + penalty[c])``. ``seed``
    (n * n,): the cost of stopping in each cell (``inf`` = not a goal). ``needed`` (n, n) bool
    or None: stop as soon as every free one of these cells is final. ``penalty_max`` (the
    largest penalty) and ``seed_range`` (the smallest and largest finite seed) when the
    caller knows them, else found here (a pass over the grid each).

    Returns ``dist`` (n * n,) metres (``inf``: unreachable) and ``succ`` (n * n,) int32, the next
    cell on the optimal path (-1 at a seed that is its own best, or unreachable), and None -- or,
    when the solve stopped early, an :class:`Unfinished` whose ``finish()`` completes both
    arrays in place (until then only the needed cells, and the cells on their optimal paths,
    are final). None instead of all that when :func:`bucket_width` refuses these costs
    (the caller then uses another solver).
    """
    n = free.shape[0]
    seed = np.ascontiguousarray(seed, dtype=np.float64)
    step_m = np.ascontiguousarray(step_m, dtype=np.float64)
    use_penalty = penalty is not None
    pen = np.ascontiguousarray(penalty, dtype=np.float64).reshape(-1) if use_penalty else _NONE
    max_edge = float(step_m.max() * (1.0 + _largest(pen, penalty_max, use_penalty)))
    seeds = _seed_range(seed) if seed_range is None else seed_range
    if seeds is None:  # no goal cell: nothing is reachable
        return np.full(n * n, np.inf), np.full(n * n, -1, dtype=np.int32), None
    width = bucket_width(float(step_m.min()), seeds, max_edge, n * n)
    if width == 0.0:
        return None
    # Each cell is pushed once as a seed and at most once per in-edge that lowers its cost.
    capacity = 9 * n * n
    nodes, links, head, d0, inv_width = _ring(width, seeds, max_edge, capacity)
    free_flat = np.ascontiguousarray(free, dtype=np.bool_).reshape(-1)
    dist = np.empty(n * n)  # the kernel fills both
    succ = np.empty(n * n, dtype=np.int32)
    done = np.empty(n * n, dtype=np.bool_)
    counters = np.zeros(_COUNTERS, dtype=np.int64)

    def run(done, nodes, links, head, counters, needed=NO_CELLS):
        _grid_kernel(
            free_flat, n, step_m, pen, use_penalty, seed, dist, succ, done,
            nodes, links, head, d0, inv_width, counters, needed,
        )  # fmt: skip

    run(done, nodes, links, head, counters, _needed_flat(needed, n * n))
    return dist, succ, _stopped(run, done, nodes, links, head, counters, capacity)


# --------------------------------------------------------------------------------------------
# Lattice (DEF3D)
# --------------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _lattice_kernel(
    free,
    n,
    k,
    steps,
    swept,
    forward_m,
    penalty,
    use_penalty,
    turn_m,
    seed,
    dist,
    succ,
    done,
    nodes,
    links,
    head,
    d0,
    inv_width,
    counters,
    needed,
):
    mask = head.size - 1
    n_cells = n * n
    current = counters[0]
    pending = counters[1]
    used = counters[2]
    if counters[3] == 0:
        used, pending = _seed_queue(k, n_cells, seed, dist, succ, done, nodes, links, head, d0,
                                    inv_width)  # fmt: skip
        counters[3] = 1
    # Stop early once every node (any heading) of the needed free cells is final.
    stop_early = needed.size == n_cells
    remaining = 0
    if stop_early:
        for h in range(k):
            for c in range(n_cells):
                if needed[c] and free[c] and not done[h * n_cells + c]:
                    remaining += 1
        stop_early = remaining > 0
    while pending > 0:
        b = current & mask
        while head[b] == -1:
            current += 1
            b = current & mask
        e = head[b]
        head[b] = links[e]
        pending -= 1
        node = nodes[e]
        if done[node]:
            continue
        done[node] = True
        d = dist[node]
        h = node // n_cells
        c = node - h * n_cells
        cy = c // n
        cx = c - cy * n
        # Forward: from (h, s) one lattice step along h lands on (h, c).
        sy = cy - steps[h, 0]
        sx = cx - steps[h, 1]
        passable = True
        for j in range(swept.shape[1]):
            y = sy + swept[h, j, 0]
            x = sx + swept[h, j, 1]
            if y < 0 or y >= n or x < 0 or x >= n or not free[y * n + x]:
                passable = False
                break
        if passable:
            s = h * n_cells + sy * n + sx
            # The scipy path's weight is (length * cell) * (1 + penalty): the same operations.
            cost = d + (forward_m[h] * (1.0 + penalty[c]) if use_penalty else forward_m[h])
            if not done[s] and cost < dist[s]:
                dist[s] = cost
                succ[s] = node
                b = max(int((cost - d0) * inv_width), current) & mask
                nodes[used] = s
                links[used] = head[b]
                head[b] = used
                used += 1
                pending += 1
        # Turns: (h +- 1, c) -> (h, c), only where the robot may stand.
        if free[c]:
            cost = d + turn_m
            for t in range(2):
                hh = (h + 1) % k if t == 0 else (h + k - 1) % k
                s = hh * n_cells + c
                if not done[s] and cost < dist[s]:
                    dist[s] = cost
                    succ[s] = node
                    b = max(int((cost - d0) * inv_width), current) & mask
                    nodes[used] = s
                    links[used] = head[b]
                    head[b] = used
                    used += 1
                    pending += 1
        if stop_early and needed[c]:
            remaining -= 1
            if remaining == 0:
                break
    counters[0] = current
    counters[1] = pending
    counters[2] = used


def solve_lattice(
    free: np.ndarray,
    steps: np.ndarray,
    swept: np.ndarray,
    forward_m: np.ndarray,
    turn_m: float,
    seed: np.ndarray,
    penalty: np.ndarray | None = None,
    needed: np.ndarray | None = None,
    *,
    penalty_max: float | None = None,
    seed_range: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, Unfinished | None] | None:
    """Cost-to-go and successors on the (heading, cell) lattice of ``K = len(steps)`` headings.

    ``free`` (n, n) bool. ``steps`` (K, 2) int: the lattice step ``(dy, dx)`` of a forward move
    in each heading. ``swept`` (K, S, 2) int: the cells (relative to the move's source) that
    must be free for it, source and target included. ``forward_m`` (K,): its cost, metres.
    ``turn_m``: the cost of one heading step. ``seed`` (n * n,): the cost of stopping in each
    cell, any heading. ``penalty`` (n, n) >= 0 or None: a forward move *into* cell ``c`` costs
    ``forward_m * (1 + penalty[c])``. ``needed``: as for :func:`solve_grid`, every heading of
    its free cells; ``penalty_max`` and ``seed_range`` as for :func:`solve_grid`. Node index
    ``h * n * n + c``; returns ``dist`` (K * n * n,), ``succ``
    (K * n * n,) int32 and None or an :class:`Unfinished` as :func:`solve_grid` does, or None
    (a turn cost of 0, say).
    """
    n = free.shape[0]
    k = len(steps)
    seed = np.ascontiguousarray(seed, dtype=np.float64)
    forward_m = np.ascontiguousarray(forward_m, dtype=np.float64)
    use_penalty = penalty is not None
    pen = np.ascontiguousarray(penalty, dtype=np.float64).reshape(-1) if use_penalty else _NONE
    worst = 1.0 + _largest(pen, penalty_max, use_penalty)
    max_edge = float(max(forward_m.max() * worst, turn_m))
    seeds = _seed_range(seed) if seed_range is None else seed_range
    if seeds is None:
        return np.full(k * n * n, np.inf), np.full(k * n * n, -1, dtype=np.int32), None
    width = bucket_width(float(min(forward_m.min(), turn_m)), seeds, max_edge, k * n * n)
    if width == 0.0:
        return None
    # Each node: one seed entry, then at most one per in-edge (1 forward, 2 turns).
    capacity = 4 * k * n * n
    nodes, links, head, d0, inv_width = _ring(width, seeds, max_edge, capacity)
    dist = np.empty(k * n * n)
    succ = np.empty(k * n * n, dtype=np.int32)
    done = np.empty(k * n * n, dtype=np.bool_)
    counters = np.zeros(_COUNTERS, dtype=np.int64)
    free_flat = np.ascontiguousarray(free, dtype=np.bool_).reshape(-1)
    steps = np.ascontiguousarray(steps, dtype=np.int64)
    swept = np.ascontiguousarray(swept, dtype=np.int64)
    turn_m = float(turn_m)

    def run(done, nodes, links, head, counters, needed=NO_CELLS):
        _lattice_kernel(
            free_flat, n, k, steps, swept, forward_m, pen, use_penalty, turn_m, seed,
            dist, succ, done, nodes, links, head, d0, inv_width, counters, needed,
        )  # fmt: skip

    run(done, nodes, links, head, counters, _needed_flat(needed, n * n))
    return dist, succ, _stopped(run, done, nodes, links, head, counters, capacity)
