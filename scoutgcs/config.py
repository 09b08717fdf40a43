"""Frozen settings for each stage, their defaults, and named tolerances.

Every tunable number lives here (no magic numbers in the stages). Each stage owns one dataclass;
scenario TOML files map onto them table by table (see :mod:`scoutgcs.scenario`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Occupancy thresholds (the usual occupancy-map values): occupied at p >= 0.65, free at p <= 0.20.
OCCUPIED_P = 0.65
FREE_P = 0.20

# The paper's parameters.
PAPER_SCOUT_HEIGHT_M = 35.0
PAPER_CLIMB_STEP_M = 1.0
PAPER_STEP_CELLS = math.sqrt(2.0)


@dataclass(frozen=True)
class VehicleLimits:
    """What the vehicle and the airspace allow."""

    radius_m: float = 1.0
    """Vehicle radius plus safety margin: horizontal inflation of obstacles."""
    vertical_clearance_m: float = 5.0
    """Height kept above any overflown obstacle or the ground."""
    max_alt_m: float = 120.0
    """Ceiling above ground level."""
    min_alt_m: float = 0.0
    max_climb_m: float = PAPER_CLIMB_STEP_M
    """Largest altitude change per ``step_m`` of horizontal travel."""
    step_m: float = PAPER_STEP_CELLS
    """Horizontal distance over which ``max_climb_m`` applies."""

    @property
    def max_climb_slope(self) -> float:
        """Largest |dz/ds|, metres of altitude per metre of horizontal travel."""
        return self.max_climb_m / self.step_m


@dataclass(frozen=True)
class PlannerSettings:
    """How the path is planned."""

    method: str = "default"
    """``default`` (global search, provably collision-free) or ``seed`` (the paper's stepwise SQP)."""
    projection: str = "band"
    """``band``: obstacles below the flight band are overflown; ``all``: the paper's prism rule."""
    scout_height_m: float = PAPER_SCOUT_HEIGHT_M
    """The height the sensors want; the altitude QP holds it where the limits allow."""
    clearance_weight: float = 0.0
    """Preference for clearance from obstacles (0 = shortest path)."""
    altitude_tolerance_m: float = 0.05
    """Largest altitude error allowed when dropping altitude breakpoints the autopilot does not need."""
    sample_spacing_m: float = 1.0
    """Horizontal spacing of altitude samples along the 2D path."""
    unknown_is_free: bool = False
    """Treat unknown cells (0.20 < p < 0.65) as free instead of occupied."""


# Numerical tolerances.
QP_CONSTRAINT_TOL_M = 1e-6
VERIFY_SAMPLES_PER_CELL = 4


# --- Grid geometry and obstacle maps (scoutgcs.geometry, scoutgcs.maps) ---
GEOMETRY_EPS_CELLS = 1e-9
"""A coordinate this close (in cells) to a grid line counts as on it: both neighbours touch."""
SEGMENT_BATCH_EVENTS = 2_000_000
"""About how many grid-line crossings segments_free handles per vectorised batch (bounds memory)."""
