"""Occupancy and height grids from ``.npz``, ``.npy`` and ``.png`` files, and the ``.npz`` writer.

Occupancy values are probabilities in [0, 1] (bool accepted): occupied at ``p >= OCCUPIED_P``, free
at ``p <= FREE_P``, unknown in between and counted as occupied (the safe reading), with the unknown
cells kept in ``ObstacleMap.unknown`` so a caller may choose otherwise.
"""

from __future__ import annotations

import math
import warnings
import zipfile
from pathlib import Path
from typing import IO

import numpy as np
from numpy.typing import NDArray

from scoutgcs.atomic import write_atomically
from scoutgcs.config import DEFAULT_MAP_RESOLUTION_M, FREE_P, OCCUPIED_P
from scoutgcs.errors import MapError
from scoutgcs.maps.base import UNBOUNDED_HEIGHT_M, ObstacleMap
from scoutgcs.maps.budget import check_map_cells
from scoutgcs.maps.registry import register_suffix
from scoutgcs.trajectory import FloatArray, GridSpec, frozen_in_place

NPZ_KEYS = ("occupancy", "heightmap_m", "resolution_m", "z_resolution_m", "origin_m")
NPZ_MAX_ITEM_BYTES = 16
"""Largest numeric dtype a map array may use (complex128 is refused later, but sized here)."""
NPZ_HEADER_SLACK_BYTES = 65_536
"""Room for an .npy member's header (numpy pads it to 64 bytes; version 2 allows 4 GB)."""


def occupancy_map(
    occupancy: NDArray[np.generic],
    resolution_m: float,
    *,
    z_resolution_m: float | None = None,
    origin_m: tuple[float, float] = (0.0, 0.0),
    source: str = "",
) -> ObstacleMap:
    """An :class:`ObstacleMap` from a checked 2D ``[ix, iy]`` or 3D ``[ix, iy, iz]`` occupancy grid.

    2D: occupied (or unknown) columns get unbounded height. 3D: each column's height is the top of
    its highest occupied (or unknown) cell, ``(iz_top + 1) * z_resolution_m``.
    """
    p = _checked_occupancy(occupancy, source)
    res = _checked_resolution(resolution_m, "resolution_m", source)
    unknown = frozen_in_place((p > FREE_P) & (p < OCCUPIED_P))
    solid = p >= OCCUPIED_P
    solid |= unknown
    grid = GridSpec((p.shape[0], p.shape[1]), res, origin_m)
    if p.ndim == 2:
        heights = frozen_in_place(np.where(solid, UNBOUNDED_HEIGHT_M, 0.0))
        del solid
        return ObstacleMap(
            grid, heights, occupancy=p, unknown=unknown, has_heights=False, source=source
        )
    z_res = res if z_resolution_m is None else z_resolution_m
    z_res = _checked_resolution(z_res, "z_resolution_m", source)
    any_solid = solid.any(axis=2)
    # argmax on the reversed column finds the highest solid layer.
    top = p.shape[2] - 1 - np.argmax(solid[:, :, ::-1], axis=2)
    heights = frozen_in_place(np.where(any_solid, (top + 1) * z_res, 0.0))
    return ObstacleMap(
        grid, heights, occupancy=p, z_resolution_m=z_res, unknown=unknown, source=source
    )


def heightmap_map(
    heightmap_m: NDArray[np.generic],
    resolution_m: float,
    *,
    origin_m: tuple[float, float] = (0.0, 0.0),
    source: str = "",
) -> ObstacleMap:
    """An :class:`ObstacleMap` from a checked 2D height map (obstacle top above ground, metres)."""
    hm = _checked_numeric(heightmap_m, "heightmap_m", source)
    if hm.ndim != 2:
        raise MapError(f"{source}: heightmap_m must be 2D [ix, iy], got shape {hm.shape}")
    if np.any(hm < 0):
        raise MapError(f"{source}: heightmap_m must be >= 0 m, found {float(hm.min())}")
    res = _checked_resolution(resolution_m, "resolution_m", source)
    return ObstacleMap(GridSpec((hm.shape[0], hm.shape[1]), res, origin_m), hm, source=source)


def load_npz(path: Path, resolution_m: float | None) -> ObstacleMap:
    """``.npz``: ``occupancy`` or ``heightmap_m``, and ``resolution_m``; see design.md."""
    src = str(path)
    if not zipfile.is_zipfile(path):  # np.load would take a bare .npy or try to unpickle it
        raise MapError(f"{src}: not a readable .npz file (not a zip archive of arrays)")
    try:
        with np.load(path, allow_pickle=False) as data:
            unexpected = sorted(set(data.files) - set(NPZ_KEYS))
            if unexpected:
                raise MapError(
                    f"{src}: unexpected arrays {unexpected}; expected only {list(NPZ_KEYS)}"
                )
            _check_npz_members(path, src)  # a zip bomb is refused from its headers, unexpanded
            arrays = {key: np.asarray(data[key]) for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        if isinstance(exc, MapError):
            raise
        raise MapError(f"{src}: not a readable .npz file ({_reason(exc)})") from None
    has_occ, has_hm = "occupancy" in arrays, "heightmap_m" in arrays
    if has_occ == has_hm:
        raise MapError(f"{src}: needs exactly one of 'occupancy' or 'heightmap_m'")
    if "resolution_m" in arrays:
        res = _scalar(arrays["resolution_m"], "resolution_m", src)
        if resolution_m is not None and not np.isclose(res, resolution_m):
            raise MapError(
                f"{src}: the file's resolution_m is {res} m; it cannot be resampled to "
                f"{resolution_m} m"
            )
    elif resolution_m is not None:
        res = resolution_m
    else:
        raise MapError(f"{src}: missing 'resolution_m' (cell size in metres)")
    origin = _origin(arrays.get("origin_m"), src)
    if has_hm:
        return heightmap_map(arrays["heightmap_m"], res, origin_m=origin, source=src)
    z_res = None
    if "z_resolution_m" in arrays:
        z_res = _scalar(arrays["z_resolution_m"], "z_resolution_m", src)
    return occupancy_map(
        arrays["occupancy"], res, z_resolution_m=z_res, origin_m=origin, source=src
    )


def load_npy(path: Path, resolution_m: float | None) -> ObstacleMap:
    """A bare 2D or 3D occupancy array, at 1 m cells unless told otherwise."""
    src = str(path)
    try:
        with path.open("rb") as fh:
            check_map_cells(src, _npy_shape(fh), "the array's header says the map")
        occ = np.load(path, allow_pickle=False)
    except MapError:
        raise
    except (OSError, ValueError, EOFError) as exc:
        raise MapError(f"{src}: not a readable .npy file ({_reason(exc)})") from None
    res = DEFAULT_MAP_RESOLUTION_M if resolution_m is None else resolution_m
    return occupancy_map(np.asarray(occ), res, source=src)


def load_png(path: Path, resolution_m: float | None) -> ObstacleMap:
    """A grey image: dark = occupied (p = 1 - grey), row 0 is the north edge, one pixel per cell."""
    from PIL import Image, UnidentifiedImageError

    src = str(path)
    try:
        with warnings.catch_warnings():
            # Our budget decides, not Pillow's: its warning would be a second line, and its
            # DecompressionBombError fires at twice its own 89 M pixel default.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            pillow_limit, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None
            try:
                with Image.open(path) as img:
                    width_px, height_px = img.size
                    check_map_cells(src, (width_px, height_px), "the image")
                    grey = np.asarray(img.convert("L"), dtype=np.uint8)
            finally:
                Image.MAX_IMAGE_PIXELS = pillow_limit
    except MapError:
        raise
    except (OSError, UnidentifiedImageError, ValueError, Image.DecompressionBombError) as exc:
        raise MapError(f"{src}: not a readable image ({_reason(exc)})") from None
    if grey.size == 0:
        raise MapError(f"{src}: the image is empty")
    # Image rows run north to south and columns west to east; maps are [ix (east), iy (north)].
    # A 256-entry table turns the bytes into probabilities in one pass: no float copy of the
    # image on the way (a big image would otherwise need three times the map's memory here).
    darkness = 1.0 - np.arange(256, dtype=np.float64) / 255.0
    occupancy = frozen_in_place(darkness[grey[::-1, :].T])
    del grey
    res = DEFAULT_MAP_RESOLUTION_M if resolution_m is None else resolution_m
    return occupancy_map(occupancy, res, source=src)


def save_npz(path: str | Path, m: ObstacleMap) -> None:
    """Write ``m`` as an ``.npz`` map file atomically (a temp file beside it, then a rename).

    Maps with occupancy keep it (and their 3D layers); others are written as a height map. A 2D map
    without occupancy is written as 0/1 occupancy so its unbounded obstacles survive the round trip.
    """
    target = Path(path)
    arrays: dict[str, FloatArray] = {
        "resolution_m": np.asarray(m.resolution_m, dtype=np.float64),
        "origin_m": np.asarray(m.grid.origin_m, dtype=np.float64),
    }
    if m.occupancy is not None:
        arrays["occupancy"] = np.asarray(m.occupancy, dtype=np.float64)
        if m.z_resolution_m is not None:
            arrays["z_resolution_m"] = np.asarray(m.z_resolution_m, dtype=np.float64)
    elif not m.has_heights:
        arrays["occupancy"] = np.asarray(m.heightmap_m > 0, dtype=np.float64)
    else:
        arrays["heightmap_m"] = np.asarray(m.heightmap_m, dtype=np.float64)

    def write(tmp: Path) -> None:
        with tmp.open("wb") as fh:
            np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]

    write_atomically(target, write)


def _npy_shape(fh: IO[bytes]) -> tuple[int, ...]:
    """The shape an ``.npy`` stream's header declares, read without touching its data."""
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        shape, _order, _dtype = np.lib.format.read_array_header_1_0(fh)
    elif version == (2, 0):
        shape, _order, _dtype = np.lib.format.read_array_header_2_0(fh)
    else:
        raise ValueError(f"unsupported .npy format version {version[0]}.{version[1]}")
    return tuple(int(s) for s in shape)


def _check_npz_members(path: Path, src: str) -> None:
    """Check every member's declared shape (and its uncompressed size) against the budget."""
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            with archive.open(info) as member:
                shape = _npy_shape(member)
            name = info.filename.removesuffix(".npy")
            check_map_cells(src, shape, f"array {name!r}")
            # A member bigger than its header says is not a valid array; refuse it unread.
            declared_bytes = math.prod(shape) * NPZ_MAX_ITEM_BYTES + NPZ_HEADER_SLACK_BYTES
            if info.file_size > declared_bytes:
                raise MapError(
                    f"{src}: array {name!r} expands to {info.file_size:,} bytes, more than its "
                    f"shape {shape} can hold"
                )


def _reason(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def _checked_numeric(values: NDArray[np.generic], name: str, src: str) -> FloatArray:
    arr = np.asarray(values)
    if arr.dtype.kind not in "biuf":
        raise MapError(f"{src}: {name} must hold numbers or booleans, got dtype {arr.dtype}")
    if arr.size == 0:
        raise MapError(f"{src}: {name} is empty (shape {arr.shape})")
    out = arr.astype(np.float64, copy=False)  # a read-only float array is shared, not copied
    if not np.all(np.isfinite(out)):
        raise MapError(f"{src}: {name} contains NaN or infinite values")
    return out


def _checked_occupancy(values: NDArray[np.generic], src: str) -> FloatArray:
    p = _checked_numeric(values, "occupancy", src)
    if p.ndim not in (2, 3):
        raise MapError(
            f"{src}: occupancy must be 2D [ix, iy] or 3D [ix, iy, iz], got shape {p.shape}"
        )
    if np.any((p < 0) | (p > 1)):
        raise MapError(
            f"{src}: occupancy probabilities must lie in [0, 1], found {float(p.min())}..."
            f"{float(p.max())}"
        )
    return p


def _checked_resolution(value: float, name: str, src: str) -> float:
    res = float(value)
    if not (np.isfinite(res) and res > 0):
        raise MapError(f"{src}: {name} must be a positive number of metres, got {value}")
    return res


def _scalar(value: NDArray[np.generic], name: str, src: str) -> float:
    arr = np.asarray(value)
    if arr.shape != () or arr.dtype.kind not in "iuf":
        raise MapError(f"{src}: {name} must be a number, got {arr.dtype} of shape {arr.shape}")
    return _checked_resolution(float(arr), name, src)


def _origin(value: NDArray[np.generic] | None, src: str) -> tuple[float, float]:
    if value is None:
        return (0.0, 0.0)
    arr = np.asarray(value)
    if arr.shape != (2,) or arr.dtype.kind not in "iuf" or not np.all(np.isfinite(arr)):
        raise MapError(f"{src}: origin_m must be two finite numbers (x, y), got {arr.tolist()}")
    return (float(arr[0]), float(arr[1]))


register_suffix((".npz",), load_npz)
register_suffix((".npy",), load_npy)
register_suffix((".png",), load_png)
