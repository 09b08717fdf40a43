"""Geodesy: the geodetic anchor of the local frame and the ENU <-> WGS84 conversions.

The only module that knows pymap3d. Local ENU metres (x east, y north, z up) are anchored at a
:class:`GeoOrigin`; geodetic positions are WGS84 degrees with altitudes in metres above mean sea
level. Conversions are vectorised and shape-preserving: scalars in give floats out.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from scoutgcs.config import LOCAL_MAX_ABS_M
from scoutgcs.errors import ConfigError
from scoutgcs.trajectory import FloatArray

LAT_LIMIT_DEG = 90.0
LON_LIMIT_DEG = 180.0


@dataclass(frozen=True)
class GeoOrigin:
    """The WGS84 position of local (0, 0, 0): latitude and longitude (deg), altitude AMSL (m)."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float = 0.0

    def __post_init__(self) -> None:
        for name in ("lat_deg", "lon_deg", "alt_amsl_m"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ConfigError(f"origin {name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ConfigError(f"origin {name} must be finite, got {value}")
            object.__setattr__(self, name, float(value))
        if abs(self.lat_deg) > LAT_LIMIT_DEG:
            raise ConfigError(f"origin latitude {self.lat_deg} deg is outside -90..90")
        if abs(self.lon_deg) > LON_LIMIT_DEG:
            raise ConfigError(f"origin longitude {self.lon_deg} deg is outside -180..180")
        if abs(self.alt_amsl_m) > LOCAL_MAX_ABS_M:  # 1e308 m would overflow in the geodesy
            raise ConfigError(
                f"origin alt_amsl_m {self.alt_amsl_m:g} m is outside +-{LOCAL_MAX_ABS_M:g} m"
            )

    @classmethod
    def parse(cls, text: str) -> GeoOrigin:
        """Read ``"LAT,LON,ALT"`` (ALT optional, default 0 m AMSL) as given on the command line."""
        parts = [p.strip() for p in text.split(",")]
        if len(parts) not in (2, 3) or not all(parts):
            raise ConfigError(
                f"origin {text!r}: expected LAT,LON,ALT in degrees, degrees, metres AMSL"
            )
        try:
            values = [float(p) for p in parts]
        except ValueError:
            raise ConfigError(
                f"origin {text!r}: expected LAT,LON,ALT as numbers (degrees, degrees, metres)"
            ) from None
        try:
            return cls(*values)
        except ConfigError as exc:
            raise ConfigError(f"origin {text!r}: {exc}") from None


def parse_origin(text: str) -> GeoOrigin:
    """Parse ``"LAT,LON,ALT"``; raises :class:`ConfigError` naming the value."""
    return GeoOrigin.parse(text)


def _shape_out(values: FloatArray, scalar: bool) -> FloatArray | float:
    return float(values) if scalar else values


def enu2geodetic(
    points_enu: FloatArray | tuple[float, float, float] | list[float], origin: GeoOrigin
) -> tuple[FloatArray | float, FloatArray | float, FloatArray | float]:
    """Local ENU points ``(..., 3)`` in metres to WGS84 ``(lat_deg, lon_deg, alt_amsl_m)``.

    Each result has the shape ``points_enu.shape[:-1]``; a single point gives three floats.
    """
    import pymap3d

    pts = np.asarray(points_enu, dtype=np.float64)
    if pts.shape[-1:] != (3,):
        raise ValueError(f"points_enu must have shape (..., 3), got {pts.shape}")
    scalar = pts.ndim == 1
    lat, lon, alt = pymap3d.enu2geodetic(
        pts[..., 0], pts[..., 1], pts[..., 2], origin.lat_deg, origin.lon_deg, origin.alt_amsl_m
    )
    return (
        _shape_out(np.asarray(lat, dtype=np.float64), scalar),
        _shape_out(np.asarray(lon, dtype=np.float64), scalar),
        _shape_out(np.asarray(alt, dtype=np.float64), scalar),
    )


def geodetic2enu(
    lat_deg: FloatArray | float,
    lon_deg: FloatArray | float,
    alt_amsl_m: FloatArray | float,
    origin: GeoOrigin,
) -> FloatArray:
    """WGS84 positions to local ENU metres, shape ``broadcast(lat, lon, alt).shape + (3,)``.

    Scalars give one (3,) array: (east, north, up) metres.
    """
    import pymap3d

    lat, lon, alt = np.broadcast_arrays(
        np.asarray(lat_deg, dtype=np.float64),
        np.asarray(lon_deg, dtype=np.float64),
        np.asarray(alt_amsl_m, dtype=np.float64),
    )
    e, n, u = pymap3d.geodetic2enu(lat, lon, alt, origin.lat_deg, origin.lon_deg, origin.alt_amsl_m)
    return np.stack(
        [np.asarray(e, dtype=np.float64), np.asarray(n, dtype=np.float64), np.asarray(u)],
        axis=-1,
    ).astype(np.float64)
