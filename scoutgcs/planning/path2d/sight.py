"""Many sight lines from one point, each walked in order so a blocked line costs only its free part.

Shared by the exact searches (A* over corners, the bulk graph over many): among dense obstacles most
lines die within a few cells, and the compiled walk of
:func:`~scoutgcs.planning.path2d.kernels.segment_free_cells` stops at the first blocked square.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from scoutgcs.planning.path2d.kernels import sight_free
from scoutgcs.trajectory import FloatArray, GridSpec

BoolArray = NDArray[np.bool_]


def sight_lines(blocked: BoolArray, grid: GridSpec, a_m: FloatArray, b_m: FloatArray) -> BoolArray:
    """:func:`~scoutgcs.planning.geometry.segments_free` from one point ``a_m`` to many ``b_m``
    (K, 2), with the same answers."""
    a = np.asarray(a_m, dtype=np.float64).reshape(1, 2)
    b = np.asarray(b_m, dtype=np.float64).reshape(-1, 2)
    return sight_free(blocked, grid, a, b)
