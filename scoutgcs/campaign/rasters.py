"""The campaign's DSM and DTM: a GeoTIFF, a ``.vrt``, or a folder of tiles read as one mosaic.

A folder's tiles must share a CRS and a pixel size (one line names the first that does not);
they are joined into a GDAL VRT (rasterio has no BuildVRT, and the GDAL Python bindings are not
a dependency): a few lines of XML that every worker opens like any GeoTIFF and reads by window.
A raster's identity (path, size, modification time of every file it reads) keys the cache.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from scoutgcs.config import CAMPAIGN_TILE_RESOLUTION_TOL
from scoutgcs.errors import MapError

INPUTS = ".campaign-inputs"
"""The output folder's sub-folder where a mosaic of tiles is written as a VRT (``scoutgcs check
--map`` reads it too)."""

__all__ = ["RasterSource", "raster_source"]

TILE_SUFFIXES = (".tif", ".tiff")


@dataclass(frozen=True)
class RasterSource:
    """A DSM or DTM as workers open it."""

    given: str
    """As the user gave it (for messages)."""
    path: str
    """The file a worker opens: the GeoTIFF or ``.vrt`` given, or ``vrt_name`` built from tiles."""
    vrt_text: str | None
    """The mosaic of a folder of tiles (written beside the outputs and on every worker)."""
    files: tuple[str, ...]
    """Every file read (absolute), for the pre-flight check and the cache key."""
    identity: tuple[tuple[str, int, int], ...]
    """(path, size in bytes, mtime in ns) of every file read."""

    def materialise(self, folder: Path) -> Path:
        """The path to open here: a built mosaic is written into ``folder`` first."""
        if self.vrt_text is None:
            return Path(self.path)
        out = folder / Path(self.path).name
        if not out.is_file() or out.read_text(encoding="utf-8") != self.vrt_text:
            from scoutgcs.atomic import write_text_atomic

            folder.mkdir(parents=True, exist_ok=True)
            write_text_atomic(out, self.vrt_text, error=MapError)
        return out


def _identity(files: list[Path]) -> tuple[tuple[str, int, int], ...]:
    out = []
    for f in files:
        st = f.stat()
        out.append((str(f), st.st_size, st.st_mtime_ns))
    return tuple(out)


def _vrt_members(path: Path) -> list[Path]:
    """The files a VRT reads, besides itself (absolute)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise MapError(f"{path}: not a readable VRT ({exc})") from None
    members = []
    for node in root.iter("SourceFilename"):
        name = (node.text or "").strip()
        relative = node.get("relativeToVRT", "0") == "1"
        members.append((path.parent / name).resolve() if relative else Path(name))
    return members


def raster_source(given: str, role: str, vrt_name: str) -> RasterSource:
    """The source behind ``--map`` or ``--ground``: a file, a ``.vrt`` or a folder of tiles."""
    p = Path(given)
    if p.is_dir():
        tiles = sorted(q.resolve() for q in p.iterdir() if q.suffix.lower() in TILE_SUFFIXES)
        if not tiles:
            raise MapError(f"{given}: the {role} folder holds no GeoTIFF tiles (.tif)")
        text = _mosaic_vrt(tiles, given, role)
        return RasterSource(given, vrt_name, text, tuple(map(str, tiles)), _identity(tiles))
    if not p.is_file():
        raise MapError(f"{given}: no such {role} file or folder")
    files = [p.resolve()]
    if p.suffix.lower() == ".vrt":
        files += _vrt_members(p)
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise MapError(f"{given}: the VRT names {missing[0]}, which does not exist")
    return RasterSource(given, str(p.resolve()), None, tuple(map(str, files)), _identity(files))


@dataclass(frozen=True)
class _Tile:
    path: Path
    crs_wkt: str
    pixel: tuple[float, float]
    left: float
    top: float
    width: int
    height: int
    nodata: float | None
    dtype: str


def _read_tile(path: Path, role: str) -> _Tile:
    import rasterio
    from rasterio.errors import RasterioIOError

    try:
        with rasterio.open(path) as ds:
            if ds.crs is None:
                raise MapError(f"{path}: the {role} tile has no coordinate reference system")
            a, b, c, d, e, f = ds.transform[:6]
            if b != 0 or d != 0:
                raise MapError(f"{path}: the {role} tile is rotated; expected a north-up tile")
            return _Tile(
                path, ds.crs.to_wkt(), (a, e), c, f, ds.width, ds.height, ds.nodata, ds.dtypes[0]
            )
    except RasterioIOError as exc:
        raise MapError(f"{path}: not a readable GeoTIFF {role} tile ({exc})") from None


def _mosaic_vrt(paths: list[Path], given: str, role: str) -> str:
    """A GDAL VRT placing every tile on one pixel grid, after checking they can share one."""
    from pyproj import CRS

    tiles = [_read_tile(p, role) for p in paths]
    first = tiles[0]
    crs0 = CRS.from_wkt(first.crs_wkt)
    tol = CAMPAIGN_TILE_RESOLUTION_TOL
    for t in tiles[1:]:
        if not CRS.from_wkt(t.crs_wkt).equals(crs0):
            raise MapError(
                f"{t.path}: tile CRS {CRS.from_wkt(t.crs_wkt).to_string()} differs from "
                f"{first.path.name}'s {crs0.to_string()}; reproject the tiles of {given} to one CRS"
            )
        if any(abs(t.pixel[k] - first.pixel[k]) > tol * abs(first.pixel[k]) for k in (0, 1)):
            raise MapError(
                f"{t.path}: tile pixel {abs(t.pixel[0]):g} x {abs(t.pixel[1]):g} differs from "
                f"{first.path.name}'s {abs(first.pixel[0]):g} x {abs(first.pixel[1]):g}; "
                f"resample the tiles of {given} to one resolution"
            )
    px, py = first.pixel  # py < 0: north-up
    left = min(t.left for t in tiles)
    top = max(t.top for t in tiles)
    right = max(t.left + t.width * px for t in tiles)
    bottom = min(t.top + t.height * py for t in tiles)
    width = round((right - left) / px)
    height = round((bottom - top) / py)
    sources = []
    for t in tiles:
        col = (t.left - left) / px
        row = (t.top - top) / py
        if abs(col - round(col)) > 1e-3 or abs(row - round(row)) > 1e-3:
            raise MapError(
                f"{t.path}: tile is not on {first.path.name}'s pixel grid (offset "
                f"{col:.3f}, {row:.3f} pixels); expected tiles cut from one grid"
            )
        nodata = "" if t.nodata is None else f"<NODATA>{t.nodata!r}</NODATA>"
        sources.append(
            "    <ComplexSource>\n"
            f'      <SourceFilename relativeToVRT="0">{escape(str(t.path))}</SourceFilename>\n'
            "      <SourceBand>1</SourceBand>\n"
            f'      <SrcRect xOff="0" yOff="0" xSize="{t.width}" ySize="{t.height}"/>\n'
            f'      <DstRect xOff="{round(col)}" yOff="{round(row)}" xSize="{t.width}" '
            f'ySize="{t.height}"/>\n'
            f"      {nodata}\n"
            "    </ComplexSource>\n"
        )
    nodata_value = first.nodata if first.nodata is not None else -9999.0
    if not math.isfinite(nodata_value):
        nodata_value = -9999.0
    return (
        f'<VRTDataset rasterXSize="{width}" rasterYSize="{height}">\n'
        f"  <SRS>{escape(first.crs_wkt)}</SRS>\n"
        f"  <GeoTransform>{left!r}, {px!r}, 0.0, {top!r}, 0.0, {py!r}</GeoTransform>\n"
        '  <VRTRasterBand dataType="Float32" band="1">\n'
        f"    <NoDataValue>{nodata_value!r}</NoDataValue>\n"
        + "".join(sources)
        + "  </VRTRasterBand>\n</VRTDataset>\n"
    )
