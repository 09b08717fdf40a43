"""Exact shortest paths among many corners: the taut visibility graph built in bulk, then Dijkstra.

Why a second exact search: the A* of :mod:`~scoutgcs.planning.path2d.visgraph` checks, for each
corner it expands, sight lines to every candidate it would improve, so its cost grows as the square
of the corners in reach (seconds at 10,000 corners, hours at 250,000 on a field of scattered
cells). There sight lines are short, and this module builds the whole graph with numpy work per
corner that depends on its neighbourhood, not on the number of corners:

1. **Sight certificates by sector.** Seen from a corner's bend point, each blocked square within
   L-infinity radius ``r`` of its vertex covers a closed interval of directions. Where their union
   covers a sector of directions, every ray in it touches a square inside that box, so no corner
   farther out in that sector is visible. Directions come from one angle table per corner type (the
   bend point sits at the same offset for every corner of a type), so squares touching at a grid
   point share that point's angle bit for bit and a diagonal squeeze stays closed, as the supercover
   rule has it; true gaps are far wider than rounding (they are at least about the corner offset
   over the radius squared). Only sectors with taut directions matter (an edge must be tangent to
   the corner's square). Radii rise through ``EXACT_BULK_RADII``: each ring of offsets is paired
   only in the sectors the previous radius left open; past the last radius, and for the start and
   target, every candidate is checked with marched sight lines.
2. **Pairs by stencil.** A pair needs an edge tangent at both ends. The squares its segment touches
   depend only on the offset between the two vertices and the two corners' types, so each stencil
   is computed once per call and every pair with it is checked by array lookups, nearest square
   first; a blocked pair drops out at its first blocked square.
3. **Search.** scipy's compiled Dijkstra from the start, limited to the bound. Every shortest path
   is a path of this graph and every edge is free, so the target's distance is the exact length.

The caller checks the legs with :func:`~scoutgcs.planning.geometry.segments_free` again.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy import sparse
from scipy.sparse import csgraph

from scoutgcs.config import (
    EXACT_BULK_CHUNK_ELEMENTS,
    EXACT_BULK_RADII,
    EXACT_BULK_SECTORS,
    EXACT_BULK_STENCIL_RADIUS,
    EXACT_CORNER_OFFSET_M,
    EXACT_TOL_M,
)
from scoutgcs.deadline import check_deadline
from scoutgcs.planning.geometry import touch_events
from scoutgcs.planning.path2d.sight import sight_lines
from scoutgcs.trajectory import FloatArray, GridSpec, IntArray

BoolArray = NDArray[np.bool_]

_TYPES = np.array([[-1, -1], [-1, 1], [1, -1], [1, 1]], dtype=np.int64)
"""Corner types: the diagonal from the vertex into its blocked square, index 2 (x > 0) + (y > 0)."""

_CoverTable = tuple[IntArray, IntArray, FloatArray, FloatArray]


def type_index(towards: IntArray) -> IntArray:
    """Index into ``_TYPES`` of each corner's diagonal."""
    return np.asarray(2 * (towards[:, 0] > 0) + (towards[:, 1] > 0), dtype=np.int64)


def _offsets(inner: int, outer: int) -> IntArray:
    """Integer offsets d with ``inner < max(|dx|, |dy|) <= outer`` (a square ring)."""
    span = np.arange(-outer, outer + 1)
    ox, oy = np.meshgrid(span, span, indexing="ij")
    d = np.column_stack([ox.ravel(), oy.ravel()])
    ring = np.abs(d).max(axis=1)
    return np.asarray(d[(ring > inner) & (ring <= outer)], dtype=np.int64)


@lru_cache(maxsize=256)
def _cover_table(radius: int, eps_cells: float, kind: int) -> _CoverTable:
    """Square offsets of the box around a corner of type ``kind``, and their direction intervals.

    Returns the squares (K, 2) and, sorted by start, each interval piece's owner square (M,), start
    and end (M,) in radians on [-pi, pi]; a square seen across the -x direction gives two pieces.
    The square holding the bend point (free by the definition of a corner) is left out.
    """
    t = _TYPES[kind]
    span = np.arange(-radius, radius + 1)
    vx, vy = np.meshgrid(span, span, indexing="ij")
    # The bend point is at -eps * t from the vertex, so grid point c is seen along c + eps * t.
    angle = np.arctan2(vy + eps_cells * t[1], vx + eps_cells * t[0])
    sq = np.arange(-radius, radius)
    ax, ay = (a.ravel() for a in np.meshgrid(sq, sq, indexing="ij"))
    own = (ax == (-1 if t[0] > 0 else 0)) & (ay == (-1 if t[1] > 0 else 0))
    ax, ay = ax[~own], ay[~own]
    ix, iy = ax + radius, ay + radius
    seen = np.stack(
        [angle[ix, iy], angle[ix + 1, iy], angle[ix, iy + 1], angle[ix + 1, iy + 1]], axis=1
    )
    lo, hi = seen.min(axis=1), seen.max(axis=1)
    wraps = hi - lo > math.pi
    nw = int(wraps.sum())
    owner = np.concatenate([np.flatnonzero(~wraps), np.flatnonzero(wraps), np.flatnonzero(wraps)])
    starts = np.concatenate([lo[~wraps], hi[wraps], np.full(nw, -math.pi)])
    ends = np.concatenate([hi[~wraps], np.full(nw, math.pi), lo[wraps]])
    order = np.argsort(starts, kind="stable")
    return np.column_stack([ax, ay]), owner[order], starts[order], ends[order]


@lru_cache(maxsize=8)
def _taut_sectors(eps_cells: float) -> BoolArray:
    """(4, S): sectors holding a direction an edge tangent at a corner of each type may take.

    Tangency is judged on the vertices (d_x d_y q <= 0 with q the type's sign product); the bend
    points are at most ``2 sqrt(2) eps`` off that direction over one cell or more: the margin.
    """
    n = EXACT_BULK_SECTORS
    width = 2.0 * math.pi / n
    a = -math.pi + width * np.arange(n)
    b = a + width
    margin = math.asin(min(1.0, 3.0 * eps_cells))
    out = np.zeros((4, n), dtype=np.bool_)
    for kind, t in enumerate(_TYPES):
        # Taut quadrants: x and y of opposite sign when q = +1, of the same sign when q = -1.
        quads = [(math.pi / 2, math.pi), (-math.pi / 2, 0.0)]
        if t[0] * t[1] < 0:
            quads = [(0.0, math.pi / 2), (-math.pi, -math.pi / 2)]
        for q_lo, q_hi in quads:
            out[kind] |= (a <= q_hi + margin) & (b >= q_lo - margin)
    out[:, 0] = out[:, -1] = True  # the -pi / pi seam, where a margin wraps round
    return out


def _open_sectors(
    cover_flat: BoolArray, here: IntArray, stride: int, table: _CoverTable
) -> BoolArray:
    """(C, S) for corners at flat positions ``here`` (one type): True where some direction of the
    sector misses every blocked square of the box (so a corner farther out may be visible)."""
    squares, owner, starts, ends = table
    offsets = squares[:, 0] * stride + squares[:, 1]
    n_sec = EXACT_BULK_SECTORS
    width = 2.0 * math.pi / n_sec
    out = np.zeros((len(here), n_sec), dtype=np.bool_)
    chunk = max(1, EXACT_BULK_CHUNK_ELEMENTS // max(1, len(owner)))
    for lo in range(0, len(here), chunk):
        block = cover_flat[here[lo : lo + chunk, None] + offsets[None, :]][:, owner]
        c = len(block)
        reach = np.maximum.accumulate(np.where(block, ends[None, :], -math.inf), axis=1)
        before = np.concatenate(
            [np.full((c, 1), -math.pi), np.maximum(reach[:, :-1], -math.pi)], axis=1
        )
        # Gaps: open intervals (reach so far, next start), and (final reach, pi) at the end.
        row, col = np.nonzero(block & (starts[None, :] > before))
        g_row = np.concatenate([row, np.flatnonzero(reach[:, -1] < math.pi)])
        last = np.maximum(reach[:, -1], -math.pi)
        g_lo = np.concatenate([before[row, col], last[reach[:, -1] < math.pi]])
        g_hi = np.concatenate([starts[col], np.full(len(g_row) - len(row), math.pi)])
        k_lo = np.clip(np.floor((g_lo + math.pi) / width).astype(np.int64), 0, n_sec - 1)
        k_hi = np.clip(np.ceil((g_hi + math.pi) / width).astype(np.int64) - 1, 0, n_sec - 1)
        k_hi = np.maximum(k_hi, k_lo)
        marks = np.zeros((c, n_sec + 1), dtype=np.int64)
        np.add.at(marks, (g_row, k_lo), 1)
        np.add.at(marks, (g_row, k_hi + 1), -1)
        out[lo : lo + chunk] = np.cumsum(marks[:, :n_sec], axis=1) > 0
    return out


def _sector_edges() -> FloatArray:
    """Sector boundaries on [-pi, pi], both ends exact (so pi itself closes the last sector)."""
    edges = np.linspace(-math.pi, math.pi, EXACT_BULK_SECTORS + 1)
    edges[0], edges[-1] = -math.pi, math.pi
    return edges


@lru_cache(maxsize=256)
def _sector_table(radius: int, eps_cells: float, kind: int) -> tuple[_CoverTable, ...]:
    """Per sector, the interval pieces of the box's squares that reach into it, sorted by start:
    (squares (L, 2), piece starts, piece ends) as in :func:`_cover_table`, owner taken."""
    squares, owner, starts, ends = _cover_table(radius, eps_cells, kind)
    edges = _sector_edges()
    out = []
    for k in range(EXACT_BULK_SECTORS):
        idx = np.flatnonzero((starts <= edges[k + 1]) & (ends >= edges[k]))
        out.append((squares[owner[idx]], idx, starts[idx], ends[idx]))
    return tuple(out)


def _still_open(
    cover_flat: BoolArray,
    here: IntArray,
    sectors: IntArray,
    stride: int,
    table: tuple[_CoverTable, ...],
) -> BoolArray:
    """For (corner, sector) pairs: True where some direction of the closed sector misses every
    blocked square of the box (the box's squares that reach into the sector, swept by start)."""
    edges = _sector_edges()
    out = np.zeros(len(here), dtype=np.bool_)
    order = np.argsort(sectors, kind="stable")
    bounds = np.searchsorted(sectors[order], np.arange(EXACT_BULK_SECTORS + 1))
    for k in range(EXACT_BULK_SECTORS):
        pick = order[bounds[k] : bounds[k + 1]]
        if not len(pick):
            continue
        squares, _, st, en = table[k]
        if not len(st):
            out[pick] = True
            continue
        offsets = squares[:, 0] * stride + squares[:, 1]
        a, b = float(edges[k]), float(edges[k + 1])
        chunk = max(1, EXACT_BULK_CHUNK_ELEMENTS // len(st))
        for lo in range(0, len(pick), chunk):
            rows = pick[lo : lo + chunk]
            block = cover_flat[here[rows, None] + offsets[None, :]]
            reach = np.maximum.accumulate(np.where(block, en[None, :], -math.inf), axis=1)
            before = np.maximum(
                a, np.concatenate([np.full((len(rows), 1), -math.inf), reach[:, :-1]], axis=1)
            )
            gap = (block & (st[None, :] > before) & (before < b)).any(axis=1)
            out[rows] = gap | (np.maximum(reach[:, -1], a) < b)
    return out


def _sector_of(angle: FloatArray) -> IntArray:
    width = 2.0 * math.pi / EXACT_BULK_SECTORS
    k = np.floor((angle + math.pi) / width).astype(np.int64)
    return np.asarray(np.clip(k, 0, EXACT_BULK_SECTORS - 1), dtype=np.int64)


def _stencils(
    tu: IntArray, tw: IntArray, d: IntArray, eps_cells: float
) -> tuple[IntArray, IntArray, IntArray, IntArray]:
    """Squares touched by each segment from a type-``tu`` bend point (vertex at 0) to a type-``tw``
    one (vertex at ``d``), nearest first, relative to the first vertex.

    Ragged result: per segment a start and a length into the flat (dx, dy) arrays.
    """
    ua = -eps_cells * _TYPES[tu].astype(np.float64)
    ub = d - eps_cells * _TYPES[tw].astype(np.float64)
    seg, t, low, high = touch_events(ua, ub)
    seg4 = np.repeat(seg, 4)
    t4 = np.repeat(t, 4)
    cx = np.stack([low[:, 0], low[:, 0], high[:, 0], high[:, 0]], axis=1).ravel()
    cy = np.stack([low[:, 1], high[:, 1], low[:, 1], high[:, 1]], axis=1).ravel()
    order = np.lexsort((t4, seg4))
    seg4, cx, cy = seg4[order], cx[order], cy[order]
    span = 2 * int(np.abs(d).max(initial=0)) + 8
    code = (seg4 * span + (cx + span // 2)) * span + (cy + span // 2)
    _, first = np.unique(code, return_index=True)
    first = np.sort(first)  # back in (segment, t) order
    seg4, cx, cy = seg4[first], cx[first], cy[first]
    lengths = np.bincount(seg4, minlength=len(tu))
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    return starts, lengths, cx, cy


@dataclass(frozen=True)
class _Ring:
    """Offsets of one ring of the box, what sector each points to, and their stencils.

    ``sector[p, j]`` is the sector of the direction between the bend points of a corner pair of
    type pair p (= type_u * 4 + type_w) at offset j. The entries list, for each sign class of the
    first corner (c = (q + 1) / 2, only offsets tangent at it) and sector, the offsets to enumerate
    when that sector is open: each offset once under its lowest sector, and again under its other
    sectors (then marked with that lowest sector, to be skipped when it is open too). ``first``
    lists each class's offsets for a ring with no sector left out. Stencils are ragged over keys
    p * len(offsets) + j, or None to build them per call.
    """

    offsets: IntArray
    length: FloatArray
    sector: IntArray
    entry_start: IntArray  # (2, S) into entry_offset / entry_primary
    entry_len: IntArray  # (2, S)
    entry_offset: IntArray
    entry_primary: IntArray
    first: tuple[IntArray, IntArray]
    stencils: tuple[IntArray, IntArray, IntArray, IntArray] | None


@lru_cache(maxsize=32)
def _ring(inner: int, outer: int, eps_cells: float) -> _Ring:
    offsets = _offsets(inner, outer)
    n_off = len(offsets)
    shift = (_TYPES[:, None, :] - _TYPES[None, :, :]).reshape(16, 1, 2) * eps_cells
    rel = offsets[None, :, :] + shift
    sector = _sector_of(np.arctan2(rel[..., 1], rel[..., 0]))  # (16, n_off)
    lowest = sector.min(axis=0)
    member = np.zeros((EXACT_BULK_SECTORS, n_off), dtype=np.bool_)
    member[sector.ravel(), np.tile(np.arange(n_off), 16)] = True
    dd = offsets[:, 0] * offsets[:, 1]
    starts, lens, offs, prims, first = [], [], [], [], []
    base = 0
    for q in (-1, 1):
        k, j = np.nonzero(member & (q * dd <= 0)[None, :])  # sorted by sector
        prims.append(np.where(k == lowest[j], -1, lowest[j]))
        offs.append(j)
        length = np.bincount(k, minlength=EXACT_BULK_SECTORS)
        starts.append(base + np.concatenate([[0], np.cumsum(length)[:-1]]))
        lens.append(length)
        first.append(np.flatnonzero(q * dd <= 0))
        base += len(j)
    stencils = None
    if outer <= EXACT_BULK_STENCIL_RADIUS:
        keys = np.arange(16 * n_off)
        stencils = _stencils(
            keys // (4 * n_off), (keys // n_off) % 4, offsets[keys % n_off], eps_cells
        )
    return _Ring(
        offsets,
        np.linalg.norm(offsets, axis=1),
        sector,
        np.stack(starts),
        np.stack(lens),
        np.concatenate(offs),
        np.concatenate(prims),
        (first[0], first[1]),
        stencils,
    )


def _visible_pairs(
    free_flat: BoolArray,
    stride: int,
    here_u: IntArray,
    keys: IntArray,
    ring: _Ring,
    eps_cells: float,
) -> BoolArray:
    """True for pairs whose stencil squares are all free.

    ``keys`` = (type_u * 4 + type_w) * len(offsets) + offset index; ``here_u`` is u's flat vertex
    position in the padded window.
    """
    if not len(keys):
        return np.zeros(0, dtype=np.bool_)
    n_off = len(ring.offsets)
    if ring.stencils is not None:
        starts, lengths, cx, cy = ring.stencils
        k = keys
    else:
        unique, k = np.unique(keys, return_inverse=True)
        starts, lengths, cx, cy = _stencils(
            unique // (4 * n_off), (unique // n_off) % 4, ring.offsets[unique % n_off], eps_cells
        )
        k = k.ravel()
    flat = cx * stride + cy
    ok = np.ones(len(keys), dtype=np.bool_)
    alive = np.arange(len(keys))
    slot = 0
    while len(alive):
        check_deadline("searching the taut graph")
        kk = k[alive]
        has = lengths[kk] > slot
        alive, kk = alive[has], kk[has]
        good = free_flat[here_u[alive] + flat[starts[kk] + slot]]
        ok[alive[~good]] = False
        alive = alive[good]
        slot += 1
    return ok


class _Window:
    """The corners and the blocked squares around them in one padded array (flat indexing).

    Stencil squares outside the map count as free (a segment inside the map only touches them along
    the map edge, where their partners inside are touched too); for certificates they count as
    blocked (no segment inside the map gets there).
    """

    def __init__(self, blocked: BoolArray, vertex_cells: IntArray, pad: int) -> None:
        nx, ny = blocked.shape
        self.lo = vertex_cells.min(axis=0) - pad - 1
        hi = vertex_cells.max(axis=0) + pad + 2
        wx, wy = int(hi[0] - self.lo[0]), int(hi[1] - self.lo[1])
        self.stride = wy
        cover = np.ones((wx, wy), dtype=np.bool_)
        x0, y0 = max(0, int(self.lo[0])), max(0, int(self.lo[1]))
        x1, y1 = min(nx, int(hi[0])), min(ny, int(hi[1]))
        inner = np.asarray(blocked[x0:x1, y0:y1], dtype=np.bool_)
        cover[x0 - self.lo[0] : x1 - self.lo[0], y0 - self.lo[1] : y1 - self.lo[1]] = inner
        free = np.ones((wx, wy), dtype=np.bool_)
        free[x0 - self.lo[0] : x1 - self.lo[0], y0 - self.lo[1] : y1 - self.lo[1]] = ~inner
        self.cover_flat = cover.ravel()
        self.free_flat = free.ravel()
        self.here = (vertex_cells[:, 0] - self.lo[0]) * wy + (vertex_cells[:, 1] - self.lo[1])
        # Corner index + 1 at each vertex, 0 elsewhere (zeroed memory costs nothing to fill).
        self.node_at = np.zeros(wx * wy, dtype=np.int32)
        self.node_at[self.here] = np.arange(1, len(vertex_cells) + 1, dtype=np.int32)


class WorkBudgetExceeded(Exception):
    """The rings ahead would visit more corner-offset slots than the budget allows."""


@dataclass
class WorkBudget:
    """Corner-offset slots the rings may visit (``limit``) and those visited so far (``spent``)."""

    limit: float
    spent: float = 0.0

    def charge(self, slots: float) -> None:
        """Count ``slots`` about to be visited; raise :class:`WorkBudgetExceeded` past the limit."""
        if self.spent + slots > self.limit:
            raise WorkBudgetExceeded(f"{self.spent + slots:.3g} slots over {self.limit:.3g}")
        self.spent += slots


def taut_graph_path(
    blocked: BoolArray,
    grid: GridSpec,
    start_m: FloatArray,
    target_m: FloatArray,
    bound_m: float,
    vertex_cells: IntArray,
    towards: IntArray,
    bend_m: FloatArray,
    budget: WorkBudget | None = None,
) -> FloatArray | None:
    """Waypoints of the shortest path over the given corners no longer than ``bound_m``, or None.

    ``vertex_cells``, ``towards`` and ``bend_m`` describe the candidate corners (those in the
    bound's ellipse, see :mod:`~scoutgcs.planning.path2d.visgraph`). The start and target must not
    see each other (the caller answers that case directly). With a ``budget``, each ring is charged
    before it is visited (open corners x ring offsets, and the far candidates of the corners still
    open after the last ring); :class:`WorkBudgetExceeded` ends the search early.
    """
    n = len(vertex_cells)
    if n == 0:
        return None
    res = grid.resolution_m
    origin = np.asarray(grid.origin_m, dtype=np.float64)
    eps_cells = EXACT_CORNER_OFFSET_M / res
    s = np.asarray(start_m, dtype=np.float64)
    t = np.asarray(target_m, dtype=np.float64)
    xy = np.vstack([s, t, bend_m])
    to_s = np.linalg.norm(xy - s, axis=1)
    to_t = np.linalg.norm(xy - t, axis=1)
    limit = float(bound_m) + EXACT_TOL_M
    window = _Window(blocked, vertex_cells, max(EXACT_BULK_RADII))
    kind = type_index(towards)
    q = towards[:, 0] * towards[:, 1]
    taut = _taut_sectors(eps_cells)
    src: list[IntArray] = []
    dst: list[IntArray] = []

    active = np.arange(n)
    open_prev: BoolArray | None = None  # (len(active), S) sectors left open by the last radius
    inner = 0
    for radius in EXACT_BULK_RADII:
        if not len(active):
            break
        ring = _ring(inner, int(radius), eps_cells)
        if budget is not None:
            budget.charge(float(len(active)) * len(ring.offsets))
        a, b = _ring_edges(
            window, active, open_prev, ring, kind, q, to_s, to_t, limit, eps_cells, res
        )
        src.append(a)
        dst.append(b)
        # Which sectors stay open past this radius, for the corners still open at all.
        open_now = np.zeros((len(active), EXACT_BULK_SECTORS), dtype=np.bool_)
        for ti in range(4):
            sel = np.flatnonzero(kind[active] == ti)
            if not len(sel):
                continue
            if open_prev is None:
                table = _cover_table(int(radius), eps_cells, ti)
                open_now[sel] = _open_sectors(
                    window.cover_flat, window.here[active[sel]], window.stride, table
                )
                open_now[sel] &= taut[ti][None, :]
            else:
                rows, ks = np.nonzero(open_prev[sel])
                still = _still_open(
                    window.cover_flat,
                    window.here[active[sel[rows]]],
                    ks,
                    window.stride,
                    _sector_table(int(radius), eps_cells, ti),
                )
                open_now[sel[rows[still]], ks[still]] = True
        keep = open_now.any(axis=1)
        active, open_prev = active[keep], open_now[keep]
        inner = radius

    # Corners open past the last radius: every farther candidate in their open sectors.
    if budget is not None:
        budget.charge(float(len(active)) * n)
    vert = vertex_cells.astype(np.float64)
    last_open = open_prev if open_prev is not None else np.ones((len(active), 1), dtype=np.bool_)
    for row, u in enumerate(active.tolist()):
        d = vertex_cells - vertex_cells[u]
        dd = d[:, 0] * d[:, 1]
        ok = (np.abs(d).max(axis=1) > inner) & (q[u] * dd <= 0) & (q * dd <= 0)
        ok &= to_s[u + 2] + np.linalg.norm(bend_m - bend_m[u], axis=1) + to_t[2:] <= limit
        cand = np.flatnonzero(ok)
        rel = bend_m[cand] - bend_m[u]
        cand = cand[last_open[row, _sector_of(np.arctan2(rel[:, 1], rel[:, 0]))]]
        if len(cand):
            seen = sight_lines(blocked, grid, bend_m[u], bend_m[cand])
            src.append(np.full(int(seen.sum()), u + 2, dtype=np.int64))
            dst.append(cand[seen] + 2)
    # The start and target: every candidate (tangent at the corner's end).
    for end, node in ((s, 0), (t, 1)):
        d = vert - (end - origin) / res
        ok = q * d[:, 0] * d[:, 1] <= 0
        ok &= to_s[2:] + to_t[2:] <= limit
        cand = np.flatnonzero(ok)
        if len(cand):
            seen = sight_lines(blocked, grid, end, bend_m[cand])
            ends = np.full(int(seen.sum()), node, dtype=np.int64)
            src.append(ends if node == 0 else cand[seen] + 2)
            dst.append(cand[seen] + 2 if node == 0 else ends)
    a = np.concatenate(src)
    b = np.concatenate(dst)
    if not len(a):
        return None
    weight = np.linalg.norm(xy[b] - xy[a], axis=1)
    matrix = sparse.csr_matrix((weight, (a, b)), shape=(n + 2, n + 2))
    dist, pred = csgraph.dijkstra(
        matrix, directed=True, indices=0, return_predecessors=True, limit=limit
    )
    if not float(dist[1]) <= limit:
        return None
    chain = [1]
    while chain[-1] != 0:
        chain.append(int(pred[chain[-1]]))
    return np.asarray(xy[np.asarray(chain[::-1], dtype=np.int64)])


def _ring_edges(
    window: _Window,
    active: IntArray,
    open_prev: BoolArray | None,
    ring: _Ring,
    kind: IntArray,
    q: IntArray,
    to_s: FloatArray,
    to_t: FloatArray,
    limit: float,
    eps_cells: float,
    res: float,
) -> tuple[IntArray, IntArray]:
    """Visible taut edges (graph node ids) from corners ``active`` to the corners of ``ring``
    around them, only in the sectors ``open_prev`` leaves open (all, when None).

    Works through the corners in chunks of about ``EXACT_BULK_CHUNK_ELEMENTS`` candidate pairs.
    """
    if open_prev is None:
        per_row = np.full(len(active), len(ring.offsets))
    else:
        qc = (q[active] + 1) // 2
        per_row = (open_prev.astype(np.int64) @ ring.entry_len.T)[np.arange(len(active)), qc]
    # Chunk boundaries: about EXACT_BULK_CHUNK_ELEMENTS candidate pairs each.
    total = np.cumsum(per_row)
    cuts = (
        np.searchsorted(
            total,
            np.arange(1, 1 + int(total[-1]) // EXACT_BULK_CHUNK_ELEMENTS)
            * EXACT_BULK_CHUNK_ELEMENTS,
        )
        if len(total)
        else np.zeros(0, np.int64)
    )
    bounds = [0, *sorted(set((cuts + 1).tolist()) - {0}), len(active)]
    src: list[IntArray] = []
    dst: list[IntArray] = []
    for lo, hi in itertools.pairwise(bounds):
        if hi <= lo:
            continue
        sub = None if open_prev is None else open_prev[lo:hi]
        u, w = _ring_chunk(
            window, active[lo:hi], sub, ring, kind, q, to_s, to_t, limit, eps_cells, res
        )
        src.append(u)
        dst.append(w)
    if not src:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    return np.concatenate(src), np.concatenate(dst)


def _ring_chunk(
    window: _Window,
    active: IntArray,
    open_prev: BoolArray | None,
    ring: _Ring,
    kind: IntArray,
    q: IntArray,
    to_s: FloatArray,
    to_t: FloatArray,
    limit: float,
    eps_cells: float,
    res: float,
) -> tuple[IntArray, IntArray]:
    """:func:`_ring_edges` for one chunk of corners."""
    offsets = ring.offsets
    n_off = len(offsets)
    qc = (q[active] + 1) // 2
    if open_prev is None:
        parts = [np.flatnonzero(qc == c) for c in (0, 1)]
        row = np.concatenate([np.repeat(p, len(ring.first[c])) for c, p in enumerate(parts)])
        col = np.concatenate([np.tile(ring.first[c], len(p)) for c, p in enumerate(parts)])
    else:
        r, k = np.nonzero(open_prev)
        count = ring.entry_len[qc[r], k]
        row = np.repeat(r, count)
        at = np.repeat(ring.entry_start[qc[r], k] - (np.cumsum(count) - count), count)
        at += np.arange(len(row))
        col = ring.entry_offset[at]
        prim = ring.entry_primary[at]
        keep = prim < 0
        keep[~keep] = ~open_prev[row[~keep], prim[~keep]]
        row, col = row[keep], col[keep]
    flat_off = offsets[:, 0] * window.stride + offsets[:, 1]
    dd = offsets[:, 0] * offsets[:, 1]
    # A lower bound on each pair's length (bend points are within 2 sqrt(2) eps of the vertices).
    reach = (ring.length - 3.0 * eps_cells) * res
    u = active[row]
    w = window.node_at[window.here[u] + flat_off[col]].astype(np.int64) - 1
    ok = w >= 0
    row, col, u, w = row[ok], col[ok], u[ok], w[ok]
    ok = q[w] * dd[col] <= 0
    ok &= to_s[u + 2] + reach[col] + to_t[w + 2] <= limit
    row, col, u, w = row[ok], col[ok], u[ok], w[ok]
    pair = kind[u] * 4 + kind[w]
    if open_prev is not None:
        good = open_prev[row, ring.sector[pair, col]]
        col, u, w, pair = col[good], u[good], w[good], pair[good]
    seen = _visible_pairs(
        window.free_flat, window.stride, window.here[u], pair * n_off + col, ring, eps_cells
    )
    return u[seen] + 2, w[seen] + 2
