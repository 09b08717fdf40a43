"""Many sight lines from one point, marched outwards so a blocked line costs only its free part.

Shared by the exact searches (A* over few corners, the bulk graph over many): among dense obstacles
most lines die within a few cells, so checking the first piece of every line before the rest keeps
a batch's work near the distance to the first obstacle rather than the full lengths.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from scoutgcs.config import EXACT_SIGHT_GROWTH, EXACT_SIGHT_STEP_CELLS
from scoutgcs.planning.geometry import segments_free
from scoutgcs.trajectory import FloatArray, GridSpec

BoolArray = NDArray[np.bool_]


def sight_lines(blocked: BoolArray, grid: GridSpec, a_m: FloatArray, b_m: FloatArray) -> BoolArray:
    """:func:`segments_free` from one point ``a_m`` to many ``b_m`` (K, 2), marching outwards.

    Each round checks the next piece of every still-open sight line (pieces grow geometrically), and
    drops the blocked ones, so the work follows the distance to the first obstacle, not the full
    length: among dense obstacles most lines die within a few cells. The union of the pieces'
    touched squares is the whole segment's.
    """
    a = np.asarray(a_m, dtype=np.float64).reshape(1, 2)
    b = np.asarray(b_m, dtype=np.float64).reshape(-1, 2)
    d = b - a
    span_cells = np.maximum(np.abs(d).max(axis=1) / grid.resolution_m, 1e-12)
    out = np.zeros(len(b), dtype=np.bool_)
    alive = np.arange(len(b))
    t0 = np.zeros(len(b))
    step_cells = EXACT_SIGHT_STEP_CELLS
    while len(alive):
        t1 = np.minimum(1.0, t0[alive] + step_cells / span_cells[alive])
        p0 = a + t0[alive, None] * d[alive]
        p1 = np.where((t1 >= 1.0)[:, None], b[alive], a + t1[:, None] * d[alive])
        free = segments_free(blocked, grid, p0, p1)
        done = free & (t1 >= 1.0)
        out[alive[done]] = True
        t0[alive] = t1
        alive = alive[free & ~done]
        step_cells *= EXACT_SIGHT_GROWTH
    return out
