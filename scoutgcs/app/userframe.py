"""Positions as the user typed them: local metres as given, or LAT,LON with ``--coords wgs84``.

A plan works in its own local frame (on a georeferenced route, ENU at home), but what the user
reads must be in the frame they wrote their points in: metres east and north of the map's local
origin (the south-west corner of a georeferenced map), or latitude and longitude. Summaries,
``--json`` positions and error messages all go through :meth:`UserFrame.show` and
:meth:`UserFrame.positions`, so they agree with each other and with the input.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from scoutgcs.trajectory import FloatArray

if TYPE_CHECKING:
    from scoutgcs.mission.geo import GeoOrigin

__all__ = ["UserFrame", "show_position"]

LATLON_DECIMALS = 7
"""Degrees shown to 1e-7 (about 1 cm), the resolution of a mission's degE7 coordinates."""


def show_position(values: tuple[float, float], coords: str) -> str:
    """The one way a position is written in a message: ``(x, y) m`` or ``(lat, lon)``."""
    a, b = values
    if coords == "wgs84":
        return f"({a:.{LATLON_DECIMALS}f}, {b:.{LATLON_DECIMALS}f})"
    return f"({a:.2f}, {b:.2f}) m"


@dataclass(frozen=True)
class UserFrame:
    """How to turn the plan's local positions into the user's."""

    coords: str = "local"
    """``local`` or ``wgs84``, as the user gave their points."""
    plan_origin: GeoOrigin | None = None
    """The geodetic position of the plan's local (0, 0, 0) (None: not placed on Earth)."""
    user_origin: GeoOrigin | None = None
    """The geodetic position of the map's own local (0, 0, 0), in which the user gives local
    metres, when it is not the plan's (a georeferenced route is framed at home, but local metres
    count from the map's south-west corner)."""

    def _user_xyz(self, points_m: FloatArray) -> FloatArray:
        from scoutgcs.mission.geo import enu2geodetic

        pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        if self.coords == "wgs84" and self.plan_origin is not None:
            lat, lon, _ = enu2geodetic(pts, self.plan_origin)
            alt = self.plan_origin.alt_amsl_m + pts[:, 2]
            return np.column_stack([np.atleast_1d(lat), np.atleast_1d(lon), alt])
        return self._map_xyz(pts)

    def _map_xyz(self, pts: FloatArray) -> FloatArray:
        """Local points in metres from the map's own local origin (``user_origin``)."""
        from scoutgcs.mission.geo import enu2geodetic, geodetic2enu

        if self.user_origin is None or self.plan_origin is None:
            return pts
        lat, lon, _ = enu2geodetic(pts, self.plan_origin)
        enu = geodetic2enu(lat, lon, self.user_origin.alt_amsl_m, self.user_origin)
        enu = np.asarray(enu, dtype=np.float64).reshape(-1, 3)
        z = pts[:, 2] + (self.plan_origin.alt_amsl_m - self.user_origin.alt_amsl_m)
        return np.column_stack([enu[:, 0], enu[:, 1], z])

    @property
    def map_offset_m(self) -> tuple[float, float]:
        """Where the plan's local (0, 0) lies in metres from the map's own local origin, for
        pictures (drawn in the map's metres whatever the coords): (0, 0) when they coincide."""
        x, y, _ = self._map_xyz(np.zeros((1, 3)))[0]
        return float(x), float(y)

    @property
    def shown_coords(self) -> str:
        """The frame positions are shown in: wgs84 only when the plan is placed on Earth."""
        return "wgs84" if self.coords == "wgs84" and self.plan_origin is not None else "local"

    def show(self, x_m: float, y_m: float) -> str:
        """A local position as the user would have typed it, for messages."""
        user = self._user_xyz(np.array([[x_m, y_m, 0.0]]))[0]
        return show_position((float(user[0]), float(user[1])), self.shown_coords)

    def positions(self, points_m: FloatArray) -> list[list[float]]:
        """Local (N, 3) points as the user's ``[x, y, z]`` metres (z up from the user's frame
        origin), or ``[lat, lon, alt_amsl]``, for ``--json``."""
        return [[float(v) for v in row] for row in self._user_xyz(points_m)]

    @property
    def description(self) -> str:
        """What the numbers of :meth:`positions` are, for ``--json`` readers."""
        if self.shown_coords == "wgs84":
            return "wgs84: [lat_deg, lon_deg, alt_amsl_m]"
        return "local: [x_m, y_m, z_m] east, north, up from the map's local origin"
