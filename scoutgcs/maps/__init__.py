"""Obstacle maps: ``load_map(source)`` chooses a loader by suffix (or ``builtin:`` name).

Sources: ``.npz`` / ``.npy`` / ``.png`` grids (:mod:`.grid`), Moving AI benchmark ``.map`` grids
(:mod:`.movingai`), ``.obj .stl .ply .glb .off`` meshes (:mod:`.mesh`), and ``builtin:city-block`` /
``builtin:random`` (:mod:`.builtin`).
"""

from __future__ import annotations

from scoutgcs import geodata  # noqa: F401  (registers .tif/.tiff; imports maps.base)
from scoutgcs.maps import builtin, grid, mesh, movingai  # noqa: F401  (each registers its sources on import)
from scoutgcs.maps.base import ObstacleMap
from scoutgcs.maps.grid import save_npz
from scoutgcs.maps.info import map_summary
from scoutgcs.maps.registry import load_map, resolve_map_source, supported_suffixes

__all__ = [
    "ObstacleMap",
    "load_map",
    "map_summary",
    "resolve_map_source",
    "save_npz",
    "supported_suffixes",
]
