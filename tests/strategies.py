"""Shared Hypothesis strategies; each area keeps its own section."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

# --- maps and grids (scoutgcs.geometry, scoutgcs.maps) ---


@st.composite
def blocked_masks(draw: st.DrawFn, max_side: int = 12) -> np.ndarray:
    """A small [ix, iy] boolean mask, from empty to mostly blocked."""
    nx = draw(st.integers(1, max_side))
    ny = draw(st.integers(1, max_side))
    return draw(hnp.arrays(np.bool_, (nx, ny), elements=st.booleans()))


def quarter_coords(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Coordinates on a quarter-cell lattice: exact in floating point, and often on corners."""
    return st.integers(int(lo * 4), int(hi * 4)).map(lambda q: q / 4.0)


@st.composite
def quarter_points(draw: st.DrawFn, lo: float, hi: float) -> tuple[float, float]:
    return (draw(quarter_coords(lo, hi)), draw(quarter_coords(lo, hi)))


@st.composite
def height_columns(draw: st.DrawFn, max_side: int = 8, max_layers: int = 6) -> np.ndarray:
    """A small 3D occupancy grid [ix, iy, iz] of probabilities on the thresholds' both sides."""
    nx = draw(st.integers(1, max_side))
    ny = draw(st.integers(1, max_side))
    nz = draw(st.integers(1, max_layers))
    values = st.sampled_from([0.0, 0.1, 0.2, 0.4, 0.65, 0.9, 1.0])
    return draw(hnp.arrays(np.float64, (nx, ny, nz), elements=values))
