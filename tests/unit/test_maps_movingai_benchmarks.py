"""The Moving AI Lab's published benchmark maps, one or more per family: each reads with its
published size, and on each the default planner's path is as short as the brute-force oracle's
and touches no blocked cell, so the published maps guard exactness, not only the bench."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from scoutgcs.maps import load_map
from scoutgcs.planning.geometry import clearance_field_m, segments_free
from scoutgcs.planning.path2d.base import PlanningProblem, PlanStatus
from scoutgcs.planning.path2d.default import DefaultPlanner
from tests.exact_oracle import oracle_length_cells

DATA = Path(__file__).resolve().parents[1] / "data" / "maps"
BENCHMARKS = DATA / "movingai"
LENGTH_TOLERANCE = 1.0005
"""The planner's length may exceed the oracle's by this factor (the bench's target)."""
PAIRS_PER_MAP = 3
PAIR_SEED = 11
PAIR_MAX_CELLS = 40.0
"""Pairs at most this far apart (straight line), so the bounded oracle looks at part of a map."""

# family, file, width, height, free cells (passable symbols), as published (tests/data/README.md)
PUBLISHED: list[tuple[str, Path, int, int, int]] = [
    ("street", BENCHMARKS / "Berlin_1_256.map", 256, 256, 47540),
    ("dragon age", BENCHMARKS / "arena.map", 49, 49, 2054),
    ("dragon age", BENCHMARKS / "lak103d.map", 49, 49, 861),
    ("dragon age", BENCHMARKS / "den520d.map", 256, 257, 28178),
    ("baldur's gate", BENCHMARKS / "AR0607SR.map", 60, 46, 1730),
    ("baldur's gate", BENCHMARKS / "AR0308SR.map", 112, 118, 4690),
    ("rooms", BENCHMARKS / "room-32-32-4.map", 32, 32, 682),
    ("rooms", BENCHMARKS / "room-64-64-8.map", 64, 64, 3232),
    ("mazes", BENCHMARKS / "maze-32-32-2.map", 32, 32, 668),
    ("mazes", BENCHMARKS / "maze-32-32-4.map", 32, 32, 790),
    ("random", DATA / "movingai_random-32-32-20.map", 32, 32, 819),
    ("random", BENCHMARKS / "random-64-64-10.map", 64, 64, 3687),
    ("warehouse", BENCHMARKS / "warehouse-10-20-10-2-1.map", 161, 63, 5699),
]
IDS = [path.stem for _, path, *_ in PUBLISHED]


def test_every_shipped_benchmark_map_is_listed() -> None:
    assert sorted(BENCHMARKS.glob("*.map")) == sorted(
        path for _, path, *_ in PUBLISHED if path.parent == BENCHMARKS
    )


@pytest.mark.parametrize(("family", "path", "width", "height", "free_cells"), PUBLISHED, ids=IDS)
def test_each_published_map_reads_with_its_published_size(
    family: str, path: Path, width: int, height: int, free_cells: int
) -> None:
    m = load_map(path)
    assert m.shape == (width, height) and not m.has_heights
    free = ~np.isinf(m.heightmap_m)
    rows = path.read_text().splitlines()[4:]
    # Counted from the text, apart from the reader: the passable symbols of the format.
    assert int(free.sum()) == sum(row.count(s) for row in rows for s in ".GS") == free_cells
    assert 0.2 * width * height < free_cells < width * height


def _pairs(blocked: np.ndarray) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Cell centres of the largest 4-connected free component, a seeded few, not too far apart."""
    labels, _ = ndimage.label(~blocked)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    cells = np.argwhere(labels == int(np.argmax(sizes))) + 0.5
    rng = np.random.default_rng(PAIR_SEED)
    out: list[tuple[tuple[float, float], tuple[float, float]]] = []
    while len(out) < PAIRS_PER_MAP:
        a = cells[rng.integers(len(cells))]
        near = cells[np.linalg.norm(cells - a, axis=1) <= PAIR_MAX_CELLS]
        b = near[rng.integers(len(near))]
        if math.dist(a, b) >= 4.0:
            out.append(((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))))
    return out


@pytest.mark.parametrize(("family", "path"), [row[:2] for row in PUBLISHED], ids=IDS)
def test_default_planner_is_as_short_as_the_oracle_and_collision_free(
    family: str, path: Path
) -> None:
    m = load_map(path)
    blocked = np.asarray(np.isinf(m.heightmap_m))
    clearance = clearance_field_m(blocked, m.resolution_m)
    planner = DefaultPlanner()
    for start, target in _pairs(blocked):
        result = planner.plan(PlanningProblem(m.grid, blocked, clearance, start, target))
        assert result.status is PlanStatus.REACHED and result.path is not None
        pts = result.path.points_m
        assert segments_free(blocked, m.grid, pts[:-1], pts[1:]).all(), (start, target)
        length = result.path.length_m
        oracle = oracle_length_cells(blocked, start, target, bound_cells=length)
        assert math.isfinite(oracle), (start, target)
        assert oracle - 1e-6 <= length <= LENGTH_TOLERANCE * oracle + 1e-6, (start, target)


@pytest.mark.parametrize("name", ["maze-32-32-4", "arena", "lak103d"])
def test_the_oracle_bounded_by_a_path_length_finds_the_unbounded_answer(name: str) -> None:
    blocked = np.asarray(np.isinf(load_map(BENCHMARKS / f"{name}.map").heightmap_m))
    for start, target in _pairs(blocked)[:2]:
        whole_map = oracle_length_cells(blocked, start, target)
        assert math.isfinite(whole_map)
        for slack in (1.0, 1.3):
            bounded = oracle_length_cells(blocked, start, target, bound_cells=slack * whole_map)
            assert bounded == pytest.approx(whole_map, rel=1e-12, abs=1e-9)
        # Below the optimum the pruned graph may miss the way, but never finds a shorter one.
        assert oracle_length_cells(blocked, start, target, 0.9 * whole_map) >= whole_map - 1e-9
