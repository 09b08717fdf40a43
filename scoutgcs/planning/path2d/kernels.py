"""Compiled kernels of the exact planner: sight lines and the A* over the taut visibility graph.

Why compiled: the exact search spends its time in per-expansion work on a few thousand corners and
in sight lines that mostly die within a few cells; numpy pays a call and an allocation per step
of that work, which made a query 30-300 times slower than a compiled grid A*. numba compiles these
loops on first use and caches the machine code on disk (``cache=True``), so only the first run on
a machine pays the compile time.

The sight test is the same rule, and the same floating-point steps, as
:func:`~scoutgcs.planning.geometry.segments_free` (the supercover of closed squares: a segment is
free when none of the squares holding its event points, its ends and its grid-line crossings, is
blocked), walked in order along the segment so a blocked line stops at its first blocked square.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from scoutgcs.config import GEOMETRY_EPS_CELLS
from scoutgcs.trajectory import FloatArray, GridSpec

BoolArray = np.ndarray


@njit(cache=True, inline="always")
def _point_blocked(mask: np.ndarray, px: float, py: float, eps: float) -> int:
    """A blocked square holding the point (cell units), as ``x * ny + y``, or -1 when none is
    (squares off the map are clipped onto their partner inside, as the vectorised check does)."""
    nx: int = mask.shape[0]
    ny: int = mask.shape[1]
    rx = np.rint(px)
    ry = np.rint(py)
    if abs(px - rx) <= eps:
        lx, hx = int(rx) - 1, int(rx)
    else:
        lx = hx = math.floor(px)
    if abs(py - ry) <= eps:
        ly, hy = int(ry) - 1, int(ry)
    else:
        ly = hy = math.floor(py)
    lx = min(max(lx, 0), nx - 1)
    hx = min(max(hx, 0), nx - 1)
    ly = min(max(ly, 0), ny - 1)
    hy = min(max(hy, 0), ny - 1)
    if mask[lx, ly]:
        return lx * ny + ly
    if mask[lx, hy]:
        return lx * ny + hy
    if mask[hx, ly]:
        return hx * ny + ly
    if mask[hx, hy]:
        return hx * ny + hy
    return -1


@njit(cache=True)
def first_blocked(mask: np.ndarray, ax: float, ay: float, bx: float, by: float, eps: float) -> int:
    """The first blocked square (``x * ny + y``) along one segment in cell units; -1 when the
    segment is inside the map and touches none, -2 when it leaves the map."""
    nx, ny = mask.shape
    lim_x = nx + eps
    lim_y = ny + eps
    if not (ax >= -eps and ax <= lim_x and bx >= -eps and bx <= lim_x) or not (
        ay >= -eps and ay <= lim_y and by >= -eps and by <= lim_y
    ):
        return -2
    hit = _point_blocked(mask, ax, ay, eps)
    if hit >= 0:
        return hit
    hit = _point_blocked(mask, bx, by, eps)
    if hit >= 0:
        return hit
    dx = bx - ax
    dy = by - ay
    # Crossings of the x lines and the y lines, each in order of t, merged.
    if abs(dx) > eps:
        kx0 = float(math.ceil(min(ax, bx)))
        cx = int(math.floor(max(ax, bx)) - kx0 + 1.0)
        cx = max(cx, 0)
    else:
        kx0 = 0.0
        cx = 0
    if abs(dy) > eps:
        ky0 = float(math.ceil(min(ay, by)))
        cy = int(math.floor(max(ay, by)) - ky0 + 1.0)
        cy = max(cy, 0)
    else:
        ky0 = 0.0
        cy = 0
    step_x = 1.0 if dx > 0 else -1.0
    step_y = 1.0 if dy > 0 else -1.0
    first_x = kx0 if dx > 0 else kx0 + cx - 1.0
    first_y = ky0 if dy > 0 else ky0 + cy - 1.0
    i = 0
    j = 0
    kx = 0.0
    ky = 0.0
    while i < cx or j < cy:
        tx = math.inf
        ty = math.inf
        if i < cx:
            kx = first_x + step_x * i
            tx = (kx - ax) / dx
        if j < cy:
            ky = first_y + step_y * j
            ty = (ky - ay) / dy
        if tx <= ty:
            px = kx
            py = ay + tx * dy
            i += 1
        else:
            px = ax + ty * dx
            py = ky
            j += 1
        hit = _point_blocked(mask, px, py, eps)
        if hit >= 0:
            return hit
    return -1


@njit(cache=True)
def segment_free_cells(
    mask: np.ndarray, ax: float, ay: float, bx: float, by: float, eps: float
) -> bool:
    """One segment in cell units: inside the map and touching no blocked square."""
    return first_blocked(mask, ax, ay, bx, by, eps) == -1


@njit(cache=True)
def segments_free_cells(mask: np.ndarray, ua: np.ndarray, ub: np.ndarray, eps: float) -> np.ndarray:
    """:func:`segment_free_cells` for each row of ``ua``, ``ub`` (N, 2), in cell units."""
    n = ua.shape[0]
    out = np.zeros(n, dtype=np.bool_)
    for k in range(n):
        out[k] = segment_free_cells(mask, ua[k, 0], ua[k, 1], ub[k, 0], ub[k, 1], eps)
    return out


def to_cell_units(grid: GridSpec, points_m: FloatArray) -> FloatArray:
    """Points in cell units, by the same arithmetic as the vectorised check."""
    origin = np.asarray(grid.origin_m, dtype=np.float64)
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 2)
    return np.ascontiguousarray((pts - origin) / grid.resolution_m)


def sight_free(blocked: BoolArray, grid: GridSpec, a_m: FloatArray, b_m: FloatArray) -> BoolArray:
    """Compiled :func:`~scoutgcs.planning.geometry.segments_free` (same rule, same answers)."""
    ua = to_cell_units(grid, a_m)
    ub = to_cell_units(grid, b_m)
    ua, ub = np.broadcast_arrays(ua, ub)
    mask = np.asarray(blocked, dtype=np.bool_)
    if mask.shape != grid.shape:
        raise ValueError(f"blocked shape {mask.shape} does not match grid {grid.shape}")
    return np.asarray(
        segments_free_cells(
            mask, np.ascontiguousarray(ua), np.ascontiguousarray(ub), GEOMETRY_EPS_CELLS
        )
    )


@njit(cache=True, inline="always")
def _heap_push(keys: np.ndarray, ids: np.ndarray, size: int, key: float, node: int) -> int:
    i = size
    keys[i] = key
    ids[i] = node
    while i > 0:
        p = (i - 1) >> 1
        if keys[p] <= keys[i]:
            break
        keys[p], keys[i] = keys[i], keys[p]
        ids[p], ids[i] = ids[i], ids[p]
        i = p
    return size + 1


@njit(cache=True, inline="always")
def _heap_pop(keys: np.ndarray, ids: np.ndarray, size: int) -> int:
    size -= 1
    keys[0] = keys[size]
    ids[0] = ids[size]
    i = 0
    while True:
        left = 2 * i + 1
        if left >= size:
            break
        c = left
        if left + 1 < size and keys[left + 1] < keys[left]:
            c = left + 1
        if keys[i] <= keys[c]:
            break
        keys[c], keys[i] = keys[i], keys[c]
        ids[c], ids[i] = ids[i], ids[c]
        i = c
    return size


@njit(cache=True, inline="always")
def _grow(keys: np.ndarray, ids: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    if size + 2 <= len(keys):
        return keys, ids
    cap = 2 * len(keys)
    return (
        np.concatenate((keys, np.empty(cap - len(keys)))),
        np.concatenate((ids, np.empty(cap - len(ids), dtype=np.int64))),
    )


@njit(cache=True, inline="always")
def square_span(a0: float, a1: float, a2: float, a3: float) -> tuple[bool, float, float]:
    """The directions a square's four corners (angles on [-pi, pi]) span, seen from outside it:
    ``(False, lo, hi)``, or ``(True, pos, neg)`` when it is seen across the -x direction and
    spans the two pieces [pos, pi] and [-pi, neg] (the smallest positive, the largest negative
    corner angle). One rule for every shadow test of the exact searches."""
    lo = min(min(a0, a1), min(a2, a3))
    hi = max(max(a0, a1), max(a2, a3))
    if hi - lo <= math.pi:
        return False, lo, hi
    neg = -math.pi
    pos = math.pi
    for a in (a0, a1, a2, a3):
        if a < 0:
            neg = max(neg, a)
        else:
            pos = min(pos, a)
    return True, pos, neg


@njit(cache=True)
def _close_sectors(
    closed: np.ndarray,
    reach_up: np.ndarray,
    reach_down: np.ndarray,
    taut: np.ndarray,
    lo: float,
    hi: float,
) -> int:
    """Record that the directions [lo, hi] (radians on [-pi, pi]) are hidden; returns how many
    taut sectors this closed.

    Each sector k, widened by ``_SHADOW_MARGIN_RAD`` on both sides, keeps how far hidden
    directions reach contiguously up from its low end (``reach_up``) and down from its high end
    (``reach_down``); it is closed once the two meet. Intervals of squares that touch at a grid
    point share that point's direction exactly (one table), so touching squares chain up.
    """
    n_sec = len(closed)
    width = 2.0 * math.pi / n_sec
    k0 = max(math.floor((lo - _SHADOW_MARGIN_RAD + math.pi) / width), 0)
    k1 = min(math.floor((hi + _SHADOW_MARGIN_RAD + math.pi) / width), n_sec - 1)
    shut = 0
    for k in range(k0, k1 + 1):
        if closed[k]:
            continue
        a = -math.pi + k * width - _SHADOW_MARGIN_RAD
        b = -math.pi + (k + 1) * width + _SHADOW_MARGIN_RAD
        if hi < a or lo > b:
            continue
        if lo <= reach_up[k]:
            reach_up[k] = max(reach_up[k], hi)
        if hi >= reach_down[k]:
            reach_down[k] = min(reach_down[k], lo)
        if reach_up[k] >= reach_down[k]:
            closed[k] = True
            if taut[k]:
                shut += 1
    return shut


@njit(cache=True, inline="always")
def _box_gap(
    px: float,
    py: float,
    bx: int,
    by: int,
    bucket_cells: int,
    origin_x: float,
    origin_y: float,
    res: float,
) -> float:
    """Distance (metres) from a point to block (bx, by)'s square, grown by a cell for bend
    points off their vertices: a lower bound on the distance to any of its candidates."""
    x0 = origin_x + res * (bx * bucket_cells - 1)
    y0 = origin_y + res * (by * bucket_cells - 1)
    side = res * (bucket_cells + 2)
    gx = max(x0 - px, 0.0, px - (x0 + side))
    gy = max(y0 - py, 0.0, py - (y0 + side))
    return math.hypot(gx, gy)


@njit(cache=True)
def _block_hidden(
    shadow: np.ndarray,
    taut: np.ndarray,
    px: float,
    py: float,
    x0: float,
    y0: float,
    side: float,
) -> bool:
    """True when every direction from (px, py) into the square [x0, x0 + side] x [y0, y0 + side]
    (metres) lies in a hidden or a non-taut sector (so none of its corners is a neighbour)."""
    if x0 <= px <= x0 + side and y0 <= py <= y0 + side:
        return False
    n_sec = len(shadow)
    width = 2.0 * math.pi / n_sec
    a0 = math.atan2(y0 - py, x0 - px)
    a1 = math.atan2(y0 - py, x0 + side - px)
    a2 = math.atan2(y0 + side - py, x0 - px)
    a3 = math.atan2(y0 + side - py, x0 + side - px)
    wraps, lo, hi = square_span(a0, a1, a2, a3)
    if wraps:  # lo, hi = pos, neg
        return _sectors_hidden(shadow, taut, lo, math.pi, width) and _sectors_hidden(
            shadow, taut, -math.pi, hi, width
        )
    return _sectors_hidden(shadow, taut, lo, hi, width)


@njit(cache=True, inline="always")
def _sectors_hidden(
    shadow: np.ndarray, taut: np.ndarray, lo: float, hi: float, width: float
) -> bool:
    n_sec = len(shadow)
    k0 = max(math.floor((lo + math.pi) / width) - 1, 0)
    k1 = min(math.floor((hi + math.pi) / width) + 1, n_sec - 1)
    for k in range(k0, k1 + 1):  # noqa: SIM110 (a loop numba compiles)
        if taut[k] and not shadow[k]:
            return False
    return True


_DEFER_SPAN = 0.2
"""Partial expansion looks at most this fraction of the start-target distance past the frontier."""

_SHADOW_MARGIN_RAD = 1e-9
"""A sector counts as shadowed only when it lies this far inside a square's directions (far above
the rounding of atan2, far below any real gap between squares)."""


_BOXES = 16
"""Blocked rectangles the A* keeps (the most recently found) to settle sight lines without
walking them."""

_BOX_REACH_CELLS = 32
"""How far a found blocked square grows into a blocked rectangle, each way along each axis."""

_BOX_SHRINK_CELLS = 1e-6
"""A segment counts as hitting a kept rectangle only through this much of its inside, far above
rounding: such a segment touches a blocked square, which the walked rule reports too."""


@njit(cache=True)
def _grow_box(mask: np.ndarray, code: int, boxes: np.ndarray, slot: int) -> None:
    """Store in ``boxes[slot]`` a blocked rectangle (cell units, shrunk) around square ``code``:
    its row's blocked run, then the neighbouring rows while the whole run is blocked."""
    nx, ny = mask.shape
    cx = code // ny
    cy = code % ny
    x0 = cx
    while x0 > 0 and cx - x0 < _BOX_REACH_CELLS and mask[x0 - 1, cy]:
        x0 -= 1
    x1 = cx
    while x1 < nx - 1 and x1 - cx < _BOX_REACH_CELLS and mask[x1 + 1, cy]:
        x1 += 1
    y0 = cy
    while y0 > 0 and cy - y0 < _BOX_REACH_CELLS and _run_blocked(mask, x0, x1, y0 - 1):
        y0 -= 1
    y1 = cy
    while y1 < ny - 1 and y1 - cy < _BOX_REACH_CELLS and _run_blocked(mask, x0, x1, y1 + 1):
        y1 += 1
    boxes[slot, 0] = x0 + _BOX_SHRINK_CELLS
    boxes[slot, 1] = y0 + _BOX_SHRINK_CELLS
    boxes[slot, 2] = x1 + 1.0 - _BOX_SHRINK_CELLS
    boxes[slot, 3] = y1 + 1.0 - _BOX_SHRINK_CELLS


@njit(cache=True, inline="always")
def _run_blocked(mask: np.ndarray, x0: int, x1: int, y: int) -> bool:
    for x in range(x0, x1 + 1):  # noqa: SIM110 (a loop numba compiles)
        if not mask[x, y]:
            return False
    return True


@njit(cache=True, inline="always")
def _hits_box(ax: float, ay: float, bx: float, by: float, box: np.ndarray) -> bool:
    """Whether the segment meets the rectangle (x0, y0, x1, y1): the slab test."""
    t0 = 0.0
    t1 = 1.0
    dx = bx - ax
    if dx == 0.0:
        if ax < box[0] or ax > box[2]:
            return False
    else:
        ta = (box[0] - ax) / dx
        tb = (box[2] - ax) / dx
        t0 = max(t0, min(ta, tb))
        t1 = min(t1, max(ta, tb))
        if t0 > t1:
            return False
    dy = by - ay
    if dy == 0.0:
        return bool(box[1] <= ay <= box[3])
    ta = (box[1] - ay) / dy
    tb = (box[3] - ay) / dy
    t0 = max(t0, min(ta, tb))
    t1 = min(t1, max(ta, tb))
    return t0 <= t1


_GROUP_BLOCKS = 8
"""Blocks per side of the groups the scan past the rings settles first (the ellipse's box holds
thousands of blocks on a 2048^2 street grid, most of them out of the ellipse around a corner)."""


@njit(cache=True)
def _read_blocks(
    out: np.ndarray,
    count: int,
    bx0: int,
    bx1: int,
    by0: int,
    by1: int,
    n_by: int,
    bucket_start: np.ndarray,
    bucket_items: np.ndarray,
    bucket_cells: int,
    shadow: np.ndarray,
    taut: np.ndarray,
    xy: np.ndarray,
    u: int,
    g_u: float,
    limit: float,
    cut: float,
    origin_x: float,
    origin_y: float,
    res: float,
) -> tuple[int, float]:
    """Append to ``out`` (from ``count``) the candidates of the blocks [bx0, bx1] x [by0, by1]
    that may hold a neighbour of u now; returns the new count and the least f of the blocks that
    wait (inf when none does)."""
    wait = np.inf
    for bx in range(bx0, bx1 + 1):
        for by in range(by0, by1 + 1):
            b = bx * n_by + by
            if bucket_start[b + 1] == bucket_start[b]:
                continue
            # No candidate of the block has f via u below this bound: the block waits (or is
            # dropped past the limit) as its candidates would.
            f_low = g_u + _box_gap(
                xy[u, 0], xy[u, 1], bx, by, bucket_cells, origin_x, origin_y, res
            )
            f_low += _box_gap(xy[1, 0], xy[1, 1], bx, by, bucket_cells, origin_x, origin_y, res)
            if f_low > limit:
                continue
            if f_low > cut:
                wait = min(wait, f_low)
                continue
            if _block_hidden(
                shadow,
                taut,
                xy[u, 0],
                xy[u, 1],
                # One cell of margin: bend points sit off their vertices.
                origin_x + res * (bx * bucket_cells - 1),
                origin_y + res * (by * bucket_cells - 1),
                res * (bucket_cells + 2),
            ):
                continue
            for it in range(bucket_start[b], bucket_start[b + 1]):
                out[count] = bucket_items[it]
                count += 1
    return count, wait


@njit(cache=True)
def taut_astar(
    mask: np.ndarray,
    uxy: np.ndarray,
    xy: np.ndarray,
    vert: np.ndarray,
    towards: np.ndarray,
    node_at: np.ndarray,
    local: np.ndarray,
    angles: np.ndarray,
    taut_sectors: np.ndarray,
    bucket_start: np.ndarray,
    bucket_items: np.ndarray,
    bucket_cells: int,
    block_lo: np.ndarray,
    block_hi: np.ndarray,
    vertex_lo: np.ndarray,
    vertex_hi: np.ndarray,
    origin_x: float,
    origin_y: float,
    res: float,
    bound: float,
    tol: float,
    eps: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """A* from node 0 to node 1 over the taut visibility graph of the nodes; returns
    (g, parent, expansions). ``g[1]`` is infinite when no path within ``bound`` exists.

    Nodes 0 and 1 are the start and target; the rest are corners with integer vertices ``vert``
    (cell units) and diagonals ``towards`` into their blocked squares; ``xy`` are the bend points
    in metres (lengths), ``uxy`` the same in cell units (sight lines). An edge must be tangent at
    each corner end and turn around the corner's square at its start.

    A corner finds its candidates ring by ring around its vertex (``node_at`` maps a vertex to a
    corner id, ``local`` that id to a node or -1) while it collects the directions its nearby
    blocked squares hide (``angles``: grid-point directions seen from a bend point, per corner
    type, out to the table's radius, in ``taut_sectors``' sectors); once every taut sector is hidden
    no farther corner can be seen, and a candidate in a hidden sector needs no sight line. Past the
    table's radius the remaining candidates are scanned, by groups of blocks then blocks. A
    blocked sight line's square grows into a blocked rectangle (``_grow_box``); the last
    ``_BOXES`` of them settle later sight lines that cross them without a walk. Partial
    expansion: a closed node checks the candidates whose f via it is at most halfway from the
    frontier to the bound, and waits in the heap, keyed by the least f left, for the rest.
    """
    n = xy.shape[0]
    nvx, nvy = node_at.shape
    radius = (angles.shape[1] - 1) // 2
    n_sec = taut_sectors.shape[1]
    width = 2.0 * math.pi / n_sec
    h = np.empty(n)
    for i in range(n):
        h[i] = math.hypot(xy[i, 0] - xy[1, 0], xy[i, 1] - xy[1, 1])
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    done_upto = np.full(n, -np.inf)  # a closed node's candidates with f <= this are handled
    resume = np.full(n, np.inf)
    q_sign = np.empty(n, dtype=np.int64)
    kind = np.empty(n, dtype=np.int64)
    ivx = np.empty(n, dtype=np.int64)
    ivy = np.empty(n, dtype=np.int64)
    for i in range(n):
        q_sign[i] = towards[i, 0] * towards[i, 1]
        kind[i] = 2 * (towards[i, 0] > 0) + (towards[i, 1] > 0)
        ivx[i] = int(vert[i, 0]) if i >= 2 else 0
        ivy[i] = int(vert[i, 1]) if i >= 2 else 0
    shadow = np.zeros(n_sec, dtype=np.bool_)
    reach_up = np.empty(n_sec)
    reach_down = np.empty(n_sec)
    ring_nodes = np.empty(max(8 * radius + 9, n), dtype=np.int64)
    n_by = (nvy + bucket_cells - 1) // bucket_cells
    boxes = np.empty((_BOXES, 4))
    n_boxes = 0
    box_slot = 0
    keys = np.empty(1024)
    ids = np.empty(1024, dtype=np.int64)
    size = 0
    g[0] = 0.0
    size = _heap_push(keys, ids, size, h[0], 0)
    expansions = 0
    while size > 0:
        key = keys[0]
        node = ids[0]
        size = _heap_pop(keys, ids, size)
        if node >= n:
            u = node - n
            if key != resume[u]:
                continue
        else:
            u = node
            if closed[u] or key != g[u] + h[u]:
                continue
            if key > bound:
                break
            closed[u] = True
            expansions += 1
            if u == 1:
                break
        frontier = key
        limit = min(bound, g[1] + tol)
        # Without a bound (or a loose one) the batch still ends a fraction of the start's
        # straight-line distance past the frontier; any cut at or past the frontier is exact.
        cut = frontier + 0.5 * (min(limit, frontier + _DEFER_SPAN * h[0]) - frontier) + tol
        lower = done_upto[u]
        nxt = np.inf
        ux = vert[u, 0]
        uy = vert[u, 1]
        corner_u = u >= 2
        ax = 0.0
        ay = 0.0
        side = 0.0
        if corner_u:
            p = parent[u]
            ax = ux - vert[p, 0]
            ay = uy - vert[p, 1]
            side = ax * towards[u, 1] - ay * towards[u, 0]
        # Rings first (corners only), then a scan of what lies beyond them.
        scan_from = 0  # the scan takes candidates with L-infinity offset above this
        scanning = False
        ring = 1
        open_taut = 0
        if corner_u:
            shadow[:] = False
            for k in range(n_sec):
                reach_up[k] = -math.pi + k * width - _SHADOW_MARGIN_RAD
                reach_down[k] = -math.pi + (k + 1) * width + _SHADOW_MARGIN_RAD
                if taut_sectors[kind[u], k]:
                    open_taut += 1
        # No candidate lies farther than this ring (their vertices' bounding box).
        reach = 0
        if corner_u:
            reach = max(
                ivx[u] - vertex_lo[0],
                vertex_hi[0] - ivx[u],
                ivy[u] - vertex_lo[1],
                vertex_hi[1] - ivy[u],
            )
        while True:
            if corner_u and ring > max(reach, 1):
                break
            count = 0
            if corner_u and ring == 1:
                ring_nodes[0] = 1  # the target is no vertex: it is checked with the first ring
                count = 1
            if corner_u and ring <= radius:
                # The corners on this ring.
                for side_i in range(4):
                    for step in range(2 * ring):
                        if side_i == 0:
                            dx, dy = -ring + step, -ring
                        elif side_i == 1:
                            dx, dy = ring, -ring + step
                        elif side_i == 2:
                            dx, dy = ring - step, ring
                        else:
                            dx, dy = -ring, ring - step
                        vx = ivx[u] + dx
                        vy = ivy[u] + dy
                        if vx < 0 or vy < 0 or vx >= nvx or vy >= nvy:
                            continue
                        cid = node_at[vx, vy]
                        if cid < 0:
                            continue
                        w = local[cid]
                        if w >= 0:
                            ring_nodes[count] = w
                            count += 1
            elif not corner_u:
                count = -1  # the start scans every candidate
            elif ring == radius + 1:
                # Beyond the rings: the candidates of the blocks of vertices that reach into a
                # sector still open and taut.
                count = 0
                # Blocks of blocks first: a group beyond the limit, waiting, or hidden as a whole
                # settles every block in it (each block's square lies inside the group's).
                group = bucket_cells * _GROUP_BLOCKS
                for gx in range(block_lo[0] // _GROUP_BLOCKS, block_hi[0] // _GROUP_BLOCKS + 1):
                    for gy in range(block_lo[1] // _GROUP_BLOCKS, block_hi[1] // _GROUP_BLOCKS + 1):
                        g_low = g[u] + _box_gap(
                            xy[u, 0], xy[u, 1], gx, gy, group, origin_x, origin_y, res
                        )
                        g_low += _box_gap(
                            xy[1, 0], xy[1, 1], gx, gy, group, origin_x, origin_y, res
                        )
                        if g_low > limit:
                            continue
                        if g_low > cut:
                            nxt = min(nxt, g_low)
                            continue
                        if _block_hidden(
                            shadow,
                            taut_sectors[kind[u]],
                            xy[u, 0],
                            xy[u, 1],
                            origin_x + res * (gx * group - 1),
                            origin_y + res * (gy * group - 1),
                            res * (group + 2),
                        ):
                            continue
                        bx0 = max(block_lo[0], gx * _GROUP_BLOCKS)
                        bx1 = min(block_hi[0], gx * _GROUP_BLOCKS + _GROUP_BLOCKS - 1)
                        by0 = max(block_lo[1], gy * _GROUP_BLOCKS)
                        by1 = min(block_hi[1], gy * _GROUP_BLOCKS + _GROUP_BLOCKS - 1)
                        count, wait = _read_blocks(
                            ring_nodes,
                            count,
                            bx0,
                            bx1,
                            by0,
                            by1,
                            n_by,
                            bucket_start,
                            bucket_items,
                            bucket_cells,
                            shadow,
                            taut_sectors[kind[u]],
                            xy,
                            u,
                            g[u],
                            limit,
                            cut,
                            origin_x,
                            origin_y,
                            res,
                        )
                        nxt = min(nxt, wait)
                scanning = True
            else:
                break
            m = n if count < 0 else count
            for idx in range(m):
                w = idx if count < 0 else ring_nodes[idx]
                if closed[w] or w == u:
                    continue
                ddx = vert[w, 0] - ux
                ddy = vert[w, 1] - uy
                if scanning and (w == 1 or max(abs(ddx), abs(ddy)) <= scan_from):
                    continue
                if w >= 2 and q_sign[w] * ddx * ddy > 0:
                    continue
                if corner_u:
                    if q_sign[u] * ddx * ddy > 0:
                        continue
                    turn = ax * ddy - ay * ddx
                    if turn * side < 0:
                        continue
                new_g = g[u] + math.hypot(xy[w, 0] - xy[u, 0], xy[w, 1] - xy[u, 1])
                f_via = new_g + h[w]
                if f_via <= lower or f_via > limit or not new_g < g[w] - tol:
                    continue
                if corner_u and w >= 2:
                    theta = math.atan2(xy[w, 1] - xy[u, 1], xy[w, 0] - xy[u, 0])
                    k = min(max(math.floor((theta + math.pi) / width), 0), n_sec - 1)
                    if shadow[k]:
                        continue
                if f_via > cut:
                    nxt = min(nxt, f_via)
                    continue
                # A kept blocked rectangle settles the sight line without a walk.
                boxed = False
                for bi in range(n_boxes):
                    if _hits_box(uxy[u, 0], uxy[u, 1], uxy[w, 0], uxy[w, 1], boxes[bi]):
                        boxed = True
                        break
                if boxed:
                    continue
                hit = first_blocked(mask, uxy[u, 0], uxy[u, 1], uxy[w, 0], uxy[w, 1], eps)
                if hit >= 0:
                    _grow_box(mask, hit, boxes, box_slot)
                    box_slot = (box_slot + 1) % _BOXES
                    n_boxes = min(n_boxes + 1, _BOXES)
                elif hit == -1:
                    g[w] = new_g
                    parent[w] = u
                    keys, ids = _grow(keys, ids, size)
                    size = _heap_push(keys, ids, size, f_via, w)
                    if w == 1:
                        limit = min(limit, new_g + tol)
            if count < 0 or scanning:
                break
            # The blocked squares of this ring of squares now hide their directions.
            for side_i in range(4):
                for step in range(2 * ring):
                    if side_i == 0:
                        sx, sy = -ring + step, -ring
                    elif side_i == 1:
                        sx, sy = ring - 1, -ring + step
                    elif side_i == 2:
                        sx, sy = ring - 1 - step, ring - 1
                    else:
                        sx, sy = -ring, ring - 1 - step
                    cx = ivx[u] + sx
                    cy = ivy[u] + sy
                    # Squares off the map hide their directions too: a segment between two
                    # points of the map never enters one.
                    inside = cx >= 0 and cy >= 0 and cx < nvx - 1 and cy < nvy - 1
                    if inside and not mask[cx, cy]:
                        continue
                    kk = kind[u]
                    a0 = angles[kk, sx + radius, sy + radius]
                    a1 = angles[kk, sx + 1 + radius, sy + radius]
                    a2 = angles[kk, sx + radius, sy + 1 + radius]
                    a3 = angles[kk, sx + 1 + radius, sy + 1 + radius]
                    wraps, lo, hi = square_span(a0, a1, a2, a3)
                    if wraps:  # seen across the -x direction: [lo, pi] and [-pi, hi]
                        open_taut -= _close_sectors(
                            shadow, reach_up, reach_down, taut_sectors[kk], lo, math.pi
                        )
                        open_taut -= _close_sectors(
                            shadow, reach_up, reach_down, taut_sectors[kk], -math.pi, hi
                        )
                    else:
                        open_taut -= _close_sectors(
                            shadow, reach_up, reach_down, taut_sectors[kk], lo, hi
                        )
            scan_from = ring
            if open_taut <= 0:
                break
            ring += 1
        done_upto[u] = cut
        resume[u] = nxt
        if nxt < np.inf:
            keys, ids = _grow(keys, ids, size)
            size = _heap_push(keys, ids, size, nxt, u + n)
    if not closed[1]:
        g[1] = np.inf
    return g, parent, expansions
