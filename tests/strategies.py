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


# --- 2D planning problems (scoutgcs.planning) ---


@st.composite
def planning_problems(draw: st.DrawFn, max_side: int = 14) -> object:
    """A small PlanningProblem: random obstacles (0-45 % of cells), start and target in free cells.

    Endpoints sit on a quarter-cell lattice inside their cells, sometimes on a cell edge (where they
    may touch a blocked neighbour, which planners must report as invalid).
    """
    from scoutgcs.geometry import clearance_field_m
    from scoutgcs.planning.base import PlanningProblem
    from scoutgcs.trajectory import GridSpec

    nx = draw(st.integers(2, max_side))
    ny = draw(st.integers(2, max_side))
    density = draw(st.sampled_from([0.0, 0.1, 0.2, 0.3, 0.45]))
    seed = draw(st.integers(0, 2**32 - 1))
    blocked = np.random.default_rng(seed).random((nx, ny)) < density
    free_cells = np.argwhere(~blocked)
    if len(free_cells) == 0:
        blocked[0, 0] = False
        free_cells = np.argwhere(~blocked)
    fraction = st.sampled_from([0.0, 0.25, 0.5, 0.75])
    ends = []
    for _ in range(2):
        cell = free_cells[draw(st.integers(0, len(free_cells) - 1))]
        ends.append((float(cell[0]) + draw(fraction), float(cell[1]) + draw(fraction)))
    grid = GridSpec((nx, ny), 1.0)
    return PlanningProblem(grid, blocked, clearance_field_m(blocked, 1.0), ends[0], ends[1])
