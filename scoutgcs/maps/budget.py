"""The map size budget: every source checks the cells it would allocate BEFORE allocating them.

A 128-byte ``.npy`` header, a zip-bombed ``.npz``, a 68-byte PNG or a mesh 10,000 km wide can all
claim more cells than the machine has memory for; numpy or Pillow would then try to allocate it, or
run for minutes. Loaders call :func:`check_map_cells` with the shape they are about to build (from
a header, an image size, a mesh extent) and get one line naming the size and the flag to raise it.
The budget is a context variable, so ``--max-cells`` reaches every loader without changing their
signatures: ``with map_cell_budget(n): load_map(...)``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar

from scoutgcs.config import MAP_BYTES_PER_CELL, MAX_CELLS_FLAG, MAX_MAP_CELLS
from scoutgcs.errors import ConfigError, MapError

_BUDGET: ContextVar[int] = ContextVar("map_cell_budget", default=MAX_MAP_CELLS)


def max_map_cells() -> int:
    """The number of cells a map may have in the current context."""
    return _BUDGET.get()


@contextmanager
def map_cell_budget(max_cells: int) -> Iterator[None]:
    """Let maps loaded inside the ``with`` block hold up to ``max_cells`` cells."""
    if isinstance(max_cells, bool) or not isinstance(max_cells, int) or max_cells < 1:
        raise ConfigError(f"{MAX_CELLS_FLAG} must be a whole number >= 1, got {max_cells!r}")
    token = _BUDGET.set(max_cells)
    try:
        yield
    finally:
        _BUDGET.reset(token)


def map_cells(shape: Sequence[int | float]) -> int:
    """Cells of a grid of ``shape`` as an exact integer (no float or int64 overflow)."""
    # A side is capped at 2**63 (an inf or 1e308 extent), so the product stays printable.
    return math.prod(
        min(MAX_SIDE_CELLS, max(1, math.ceil(s))) if math.isfinite(s) else MAX_SIDE_CELLS
        for s in shape
    )


MAX_SIDE_CELLS = 2**63


def check_map_cells(source: object, shape: Sequence[int | float], what: str = "the map") -> int:
    """Raise :class:`MapError` if a grid of ``shape`` is over the budget; return its cell count.

    ``shape`` may hold floats (an extent divided by a resolution, before rounding) so that a mesh
    spanning 1e7 m at 1e-6 m cells is refused without ever forming the huge integer grid.
    """
    cells = map_cells(shape)
    budget = max_map_cells()
    if cells > budget:
        dims = " x ".join(_dim(s) for s in shape)
        gib = cells * MAP_BYTES_PER_CELL / 2**30
        size = f"{gib:,.1f} GiB" if gib < 1e6 else f"{gib:.1e} GiB"
        raise MapError(
            f"{source}: {what} would be {dims} = {_count(cells)} cells (about {size} to plan "
            f"over), over the "
            f"map budget of {budget:,} cells; raise it with {MAX_CELLS_FLAG} N if that is intended"
        )
    return cells


def _dim(size: int | float) -> str:
    if not math.isfinite(size):
        return "inf"
    return f"{math.ceil(size):,}" if size < 1e12 else f"{size:.3g}"


def _count(cells: int) -> str:
    return f"{cells:,}" if cells < 10**15 else f"{float(cells):.3g}"
