"""The range of every numeric flag, checked while the command line is parsed.

A value outside its range (nan, inf, 1e308, a height of 1e-9 m, a negative speed) ends the command
with exit 2 and one line naming the flag and the range, before any file is read. The ranges are
physical: wide enough for every real vehicle, camera and map, narrow enough that no job sized from
them runs away (a 1e-9 m height would lay lanes a nanometre apart). Jobs still size themselves
before they start (:mod:`scoutgcs.tasks.sizing`): these bounds are per flag, that is per job.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class FlagRange:
    """``low <= value <= high`` (``low`` excluded when ``low_open``), in ``unit``."""

    low: float
    high: float
    unit: str
    low_open: bool = False

    def holds(self, value: float) -> bool:
        above = value > self.low if self.low_open else value >= self.low
        return math.isfinite(value) and above and value <= self.high

    def text(self) -> str:
        opening = "(" if self.low_open else "["
        return f"{self.unit} in {opening}{self.low:,.10g}, {self.high:,.10g}]"


_OVERLAP = FlagRange(0.0, 0.98, "a fraction")
"""Overlaps above 98 % put pictures or lanes closer than 2 % of a footprint apart: no survey
flies that, and the job's size grows as 1 / (1 - overlap)."""
_FOV = FlagRange(0.5, 170.0, "degrees")

NUMERIC_FLAG_RANGES: dict[str, FlagRange] = {
    # Vehicle and planner (plan, survey, plan --visit; check and view where they share a name).
    "height": FlagRange(0.5, 10_000.0, "metres above ground"),
    "resolution": FlagRange(0.001, 10_000.0, "metres"),
    "radius": FlagRange(0.0, 10_000.0, "metres"),
    "vertical_clearance": FlagRange(0.0, 10_000.0, "metres"),
    "max_alt": FlagRange(0.5, 10_000.0, "metres above ground"),
    "max_climb": FlagRange(0.001, 10_000.0, "metres"),
    "step": FlagRange(0.01, 10_000.0, "metres"),
    "clearance_weight": FlagRange(0.0, 1e6, "a weight"),
    "climb_rate": FlagRange(0.01, 100.0, "m/s"),
    "descent_rate": FlagRange(0.01, 100.0, "m/s"),
    "height_penalty": FlagRange(0.0, 1e6, "s per metre-second"),
    "min_agl": FlagRange(0.0, 10_000.0, "metres above ground"),
    # Check's slope limits: a climb or descent angle from the horizontal.
    "climb_angle": FlagRange(0.0, 90.0, "degrees", low_open=True),
    "descent_angle": FlagRange(0.0, 90.0, "degrees", low_open=True),
    # Mission and camera.
    "speed": FlagRange(0.1, 100.0, "m/s"),
    "trigger_distance": FlagRange(0.5, 100_000.0, "metres"),
    "overlap": _OVERLAP,
    "front_overlap": _OVERLAP,
    "side_overlap": _OVERLAP,
    "camera_fov": _FOV,
    "hfov": _FOV,
    "vfov": _FOV,
    "acceptance_radius": FlagRange(0.0, 1_000.0, "metres"),
    "fence_margin": FlagRange(0.0, 1_000.0, "metres"),
    # Endurance and fleet.
    "max_flight_time": FlagRange(1.0, 1e6, "seconds"),
    "max_distance": FlagRange(1.0, 1e7, "metres"),
    "vehicles": FlagRange(1, 100, "vehicles"),
    # Deadlines and run times.
    "timeout": FlagRange(0.0, 1e6, "seconds", low_open=True),
    "duration": FlagRange(0.0, 1e6, "seconds"),
}
"""Ranges by argparse ``dest``; a flag of that name on any command is checked against it."""


def _checked(convert: Callable[[str], Any], limits: FlagRange) -> Callable[[str], Any]:
    def parse(text: str) -> Any:
        value = convert(text)  # argparse words a value that is no number at all
        try:
            inside = limits.holds(float(value))
        except OverflowError:  # an integer of hundreds of digits
            inside = False
        if not inside:
            shown = text if len(text) <= 24 else f"{text[:24]}... ({len(text):,} characters)"
            raise argparse.ArgumentTypeError(f"{shown} is out of range: expected {limits.text()}")
        return value

    parse.__name__ = getattr(convert, "__name__", "number")  # argparse's "invalid float value"
    return parse


def check_ranges(parser: argparse.ArgumentParser) -> None:
    """Give every float or int flag of ``parser`` named in the table its range check."""
    for action in parser._actions:
        limits = NUMERIC_FLAG_RANGES.get(action.dest)
        if limits is not None and action.type in (float, int):
            action.type = _checked(action.type, limits)
