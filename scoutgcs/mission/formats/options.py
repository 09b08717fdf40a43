"""What a writer may be told beyond the mission itself: the loader a file is for, and the survey
area a ``.plan`` ComplexItem or a KML drawing shows.

Every field has a default that writes the file the way scoutgcs always has, so ``export`` and
callers that know nothing of these options write the same files as before.
"""

from __future__ import annotations

from dataclasses import dataclass

from scoutgcs.errors import ConfigError

LOADERS = ("qgc", "mavproxy", "mp")
"""``--for`` values: QGroundControl, MAVProxy (with pymavlink and MAVSDK, which read alike), and
Mission Planner."""

HOME_LINE_LOADERS = frozenset({"qgc", "mp"})
"""Loaders that take line 0 of a QGC WPL 110 file as the home whatever it holds (QGC
``MissionController::_loadTextMissionFile``, Mission Planner); the others keep it as an item."""


@dataclass(frozen=True)
class TransectArea:
    """A transect-style job's area and the camera numbers QGC's CameraCalc keeps.

    ``outline_deg`` is the outer ring as (lat_deg, lon_deg), open (first vertex not repeated);
    ``holes_deg`` the rings inside it. ``distance_to_surface_m`` is the scouting height.
    """

    outline_deg: tuple[tuple[float, float], ...]
    holes_deg: tuple[tuple[tuple[float, float], ...], ...] = ()
    angle_deg: float = 0.0
    spacing_m: float = 0.0
    trigger_distance_m: float = 0.0
    distance_to_surface_m: float = 0.0
    kind: str = "survey"
    """QGC's complexItemType: ``survey`` (``CorridorScan`` reuses the writer later)."""

    def __post_init__(self) -> None:
        if len(self.outline_deg) < 3:
            raise ConfigError(
                f"survey area: {len(self.outline_deg)} vertices, a polygon needs at least 3"
            )


@dataclass(frozen=True)
class WriteOptions:
    """How to write a mission file; the defaults write what scoutgcs always wrote."""

    loader: str | None = None
    """``--for``: the tool a ``.waypoints`` file is for where their rules differ (line 0 of a PX4
    file); None: the default for the autopilot (:func:`scoutgcs.mission.formats.qgc_wpl.dumps`)."""
    area: TransectArea | None = None
    """The survey area: drawn in KML, and written as a QGC ComplexItem with ``qgc_complex``."""
    qgc_complex: bool = False
    """``--qgc-survey``: write the survey as a QGC ``survey`` ComplexItem in a ``.plan``."""

    def __post_init__(self) -> None:
        if self.loader is not None and self.loader not in LOADERS:
            raise ConfigError(f"--for {self.loader!r} is not one of {', '.join(LOADERS)}")
        if self.qgc_complex and self.area is None:
            raise ConfigError("--qgc-survey needs a survey area (scoutgcs survey --area ...)")


DEFAULT_OPTIONS = WriteOptions()
