"""Block corridors: the same cells, graph and path as the corridor's mask would give."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import ndimage

from scoutgcs.planning.path2d.corridor import Corridor, search_mask
from scoutgcs.trajectory import GridSpec


def _mask(corridor: Corridor) -> np.ndarray:
    """The corridor's cells as a whole-map mask, level by level (what the blocks stand for)."""
    mask = corridor.component.copy()
    nx, ny = mask.shape
    for k, selected in corridor.levels:
        mask &= np.kron(selected, np.ones((k, k), dtype=bool))[:nx, :ny]
    return mask


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    shape=st.tuples(st.integers(20, 90), st.integers(20, 90)),
    fill=st.sampled_from([0.1, 0.3]),
    factors=st.sampled_from([(7, 3), (12, 5), (9, 4, 2)]),
    weighted=st.booleans(),
)
def test_a_block_corridor_finds_the_path_its_mask_gives(
    seed: int, shape: tuple[int, int], fill: float, factors: tuple[int, ...], weighted: bool
) -> None:
    rng = np.random.default_rng(seed)
    blocked = rng.random(shape) < fill
    grid = GridSpec(shape, 1.0)
    labels, _ = ndimage.label(~blocked)
    free = np.argwhere(~blocked)
    if len(free) == 0:
        return
    a = free[rng.integers(len(free))]
    component = labels == labels[a[0], a[1]]
    joined = np.argwhere(component)  # the planner searches only within the start's component
    b = joined[rng.integers(len(joined))]
    cost = rng.uniform(1.0, 3.0, shape) if weighted else None
    corridor: Corridor | None = Corridor(component)
    for k in factors:
        assert corridor is not None
        nxt = corridor.refine(grid, a, b, cost, k)
        if nxt is None:
            break
        corridor = nxt
        mask = _mask(corridor)
        cells = np.argwhere(np.ones(shape, dtype=bool))
        assert np.array_equal(corridor.contains(cells[:, 0], cells[:, 1]), mask.ravel())
        got = corridor.search(grid, a, b, cost)
        want = search_mask(mask, grid, a, b, cost)
        assert (got is None) == (want is None)
        if got is not None and want is not None:
            assert np.array_equal(got, want)
