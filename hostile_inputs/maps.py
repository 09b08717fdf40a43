"""Map files that claim far more cells than they hold: tiny on disk, huge if believed."""

from __future__ import annotations

import io
import struct
import zipfile
import zlib
from pathlib import Path

import numpy as np


def npy_header_only(path: Path, shape: tuple[int, ...], dtype: str = "<f8") -> Path:
    """A valid ``.npy`` header declaring ``shape``, followed by no data at all (about 128 bytes)."""
    buffer = io.BytesIO()
    header = {"descr": dtype, "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(buffer, header)
    path.write_bytes(buffer.getvalue())
    return path


def npz_bomb(path: Path, cells: int, *, chunk_cells: int = 1 << 20) -> Path:
    """An ``.npz`` whose ``occupancy`` member really holds ``cells`` zeros, deflated to almost
    nothing (1e9 cells is about 8 MB on disk): a zip bomb if it were expanded."""
    side = int(cells**0.5)
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (side, cells // side)}
    )
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        with archive.open("occupancy.npy", "w", force_zip64=True) as member:
            member.write(header.getvalue())
            zeros = bytes(8 * chunk_cells)
            left = side * (cells // side)
            while left > 0:
                n = min(left, chunk_cells)
                member.write(zeros[: 8 * n])
                left -= n
        archive.writestr("resolution_m.npy", _npy_bytes(np.float64(1.0)))
    return path


def npz_lying_header(path: Path, shape: tuple[int, ...]) -> Path:
    """An ``.npz`` whose member header claims ``shape`` but holds only a few bytes."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("occupancy.npy", header.getvalue() + bytes(64))
        archive.writestr("resolution_m.npy", _npy_bytes(np.float64(1.0)))
    return path


def png_header_bomb(path: Path, width_px: int, height_px: int) -> Path:
    """A PNG whose IHDR claims ``width_px`` x ``height_px`` grey pixels, with one empty IDAT."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc)

    ihdr = struct.pack(">IIBBBBB", width_px, height_px, 8, 0, 0, 0, 0)
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr)
    data += chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")
    path.write_bytes(data)
    return path


def sparse_png(path: Path, width_px: int, height_px: int) -> Path:
    """A real, all-white PNG of ``width_px`` x ``height_px`` with one dark wall across it: tiny on
    disk (zlib packs the white rows), every pixel a map cell once decoded."""
    from PIL import Image

    grey = np.full((height_px, width_px), 255, dtype=np.uint8)
    grey[
        height_px // 2 : height_px // 2 + max(1, height_px // 100), width_px // 10 : -width_px // 10
    ] = 0
    Image.fromarray(grey, "L").save(path)
    return path


def wide_mesh_obj(path: Path, span_m: float) -> Path:
    """A closed tetrahedron ``span_m`` wide (a valid, watertight mesh of absurd extent)."""
    s = span_m
    path.write_text(
        f"v 0 0 0\nv {s} 0 0\nv 0 {s} 0\nv 0 0 10\nf 1 3 2\nf 1 2 4\nf 2 3 4\nf 3 1 4\n"
    )
    return path


def _npy_bytes(value: np.generic) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, value)
    return buffer.getvalue()
