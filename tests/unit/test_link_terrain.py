"""The terrain protocol, ground side: which heights a TERRAIN_REQUEST gets, bit by bit."""

from __future__ import annotations

import numpy as np
import pymap3d
from hypothesis import given, settings
from hypothesis import strategies as st

from scoutgcs.link.terrain import TerrainResponder, grid_points_deg, terrain_blocks

LAT_E7, LON_E7 = 473_900_000, 85_400_000


def _plane(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """A tilted plane AMSL: 400 m rising 0.05 m per metre north and 0.02 per metre east."""
    e, n, _ = pymap3d.geodetic2enu(lat_deg, lon_deg, 0.0, LAT_E7 * 1e-7, LON_E7 * 1e-7, 0.0)
    return np.asarray(400.0 + 0.05 * n + 0.02 * e)


@settings(max_examples=30, deadline=None)
@given(bit=st.integers(0, 55), spacing=st.integers(5, 200), point=st.integers(0, 15))
def test_each_height_sits_at_its_row_and_column_of_the_block(
    bit: int, spacing: int, point: int
) -> None:
    blocks, unknown = terrain_blocks(LAT_E7, LON_E7, spacing, 1 << bit, _plane)
    assert unknown == [] and len(blocks) == 1 and blocks[0].gridbit == bit
    north_m = (bit // 8 * 4 + point // 4) * spacing
    east_m = (bit % 8 * 4 + point % 4) * spacing
    lat, lon, _ = pymap3d.enu2geodetic(east_m, north_m, 0.0, LAT_E7 * 1e-7, LON_E7 * 1e-7, 0.0)
    expected = 400.0 + 0.05 * north_m + 0.02 * east_m
    assert abs(blocks[0].heights_m[point] - expected) <= 0.5 + 1e-6
    lats, lons = grid_points_deg(LAT_E7, LON_E7, spacing, bit)
    assert abs(lats[point] - lat) < 1e-9 and abs(lons[point] - lon) < 1e-9


def test_a_full_mask_is_56_answers_and_unknown_ground_is_left_out() -> None:
    blocks, unknown = terrain_blocks(LAT_E7, LON_E7, 30, (1 << 56) - 1, _plane)
    assert sorted(b.gridbit for b in blocks) == list(range(56)) and unknown == []

    def west_only(lat: np.ndarray, lon: np.ndarray) -> np.ndarray:
        h = _plane(lat, lon)
        e, _, _ = pymap3d.geodetic2enu(lat, lon, 0.0, LAT_E7 * 1e-7, LON_E7 * 1e-7, 0.0)
        return np.where(np.asarray(e) < 16 * 30 - 1, h, np.nan)

    blocks, unknown = terrain_blocks(LAT_E7, LON_E7, 30, (1 << 56) - 1, west_only)
    assert sorted({b % 8 for b in unknown}) == [4, 5, 6, 7]
    assert all(b.gridbit % 8 < 4 for b in blocks)


class _Raw:
    def __init__(self, kind: str, **fields: int) -> None:
        self._kind = kind
        self.__dict__.update(fields)

    def get_type(self) -> str:
        return self._kind


class _Encoder:
    def __init__(self) -> None:
        self.sent: list[tuple[int, int, int, int, list[int]]] = []

    def terrain_data_send(
        self, lat: int, lon: int, spacing: int, bit: int, data: list[int]
    ) -> None:
        self.sent.append((lat, lon, spacing, bit, data))


def test_the_responder_answers_terrain_requests_and_ignores_the_rest() -> None:
    responder = TerrainResponder(_plane)
    enc = _Encoder()
    responder(_Raw("HEARTBEAT"), enc)
    responder(_Raw("TERRAIN_REQUEST", lat=LAT_E7, lon=LON_E7, grid_spacing=50, mask=0b1011), enc)
    assert [s[3] for s in enc.sent] == [0, 1, 3]
    assert all(s[:3] == (LAT_E7, LON_E7, 50) and len(s[4]) == 16 for s in enc.sent)
    assert responder.requests == 1 and responder.blocks_sent == 3


@given(
    lat_e7=st.integers(-(2**31), 2**31 - 1),
    lon_e7=st.integers(-(2**31), 2**31 - 1),
    spacing_m=st.integers(0, 65535),
    mask=st.integers(0, 2**56 - 1),
)
@settings(max_examples=60, deadline=None)
def test_any_wire_request_is_answered_or_left_unanswered_never_raised(
    lat_e7: int, lon_e7: int, spacing_m: int, mask: int
) -> None:
    answered, unknown = terrain_blocks(
        lat_e7, lon_e7, spacing_m, mask, lambda lat, lon: np.zeros_like(lat)
    )
    assert len(answered) + len(unknown) == bin(mask).count("1")
    if abs(lat_e7) > 900_000_000 or abs(lon_e7) > 1_800_000_000:
        assert answered == []
