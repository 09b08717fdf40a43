"""Clearance checks on the flown line: collision within the vehicle radius, the lowest and
highest height above the ground, and stretches the map does not know.

A collision is any surface within ``radius_m`` horizontally that reaches the flight altitude: an
obstacle, or the ground itself on the straight legs. The vertical take-off and landing are
checked against obstacles only, from just above the surface the vehicle stands on.
"""

from __future__ import annotations

import numpy as np

from scoutgcs.check.findings import Finding, Severity, runs
from scoutgcs.check.flown import FlownLine
from scoutgcs.check.limits import CheckLimits


def _finding(
    line: FlownLine, k: int, check: str, severity: Severity, message: str, file: str
) -> Finding:
    """A finding at sample ``k``: its item and position."""
    return Finding(
        check,
        severity,
        message,
        file,
        item=int(line.item[k]),
        lat_deg=float(line.lat_deg[k]),
        lon_deg=float(line.lon_deg[k]),
    )


def collision_findings(line: FlownLine, limits: CheckLimits, file: str) -> list[Finding]:
    s = line.samples
    reach = np.where(line.vertical, s.top_amsl_m, s.surface_amsl_m)
    margin = line.alt_amsl_m - reach  # <= 0: something within the radius reaches the flight
    found: list[Finding] = []
    for lo, hi in runs(margin <= 0.0):
        k = lo + int(np.argmin(margin[lo:hi]))
        what = "obstacle top" if s.top_amsl_m[k] >= line.alt_amsl_m[k] else "ground"
        phase = "the take-off or landing" if line.vertical[k] else "the flight"
        found.append(
            _finding(
                line,
                k,
                "collision",
                Severity.ERROR,
                f"{what} at {reach[k]:.1f} m AMSL within {limits.radius_m:g} m of {phase} at "
                f"{line.alt_amsl_m[k]:.1f} m AMSL",
                file,
            )
        )
    return found


def unknown_findings(line: FlownLine, limits: CheckLimits, file: str) -> list[Finding]:
    found: list[Finding] = []
    for lo, _hi in runs(line.samples.unknown):
        found.append(
            _finding(
                line,
                lo,
                "unknown",
                Severity.WARNING,
                f"passes within {limits.radius_m:g} m of cells the map does not know (off the "
                "map or nodata): not checked there",
                file,
            )
        )
    return found


def height_findings(line: FlownLine, limits: CheckLimits, file: str) -> list[Finding]:
    """Lowest and highest height above the ground beneath, on the straight legs."""
    agl = np.where(line.cruise, line.agl_m, np.nan)
    found: list[Finding] = []
    with np.errstate(invalid="ignore"):
        low = agl < limits.min_agl_m
        high = agl > limits.max_alt_m
    for lo, hi in runs(low):
        k = lo + int(np.nanargmin(agl[lo:hi]))
        found.append(
            _finding(
                line,
                k,
                "min-agl",
                Severity.ERROR,
                f"{agl[k]:.1f} m above the ground, below the least height {limits.min_agl_m:g} m",
                file,
            )
        )
    for lo, hi in runs(high):
        k = lo + int(np.nanargmax(agl[lo:hi]))
        found.append(
            _finding(
                line,
                k,
                "max-alt",
                Severity.ERROR,
                f"{agl[k]:.1f} m above the ground, over the ceiling {limits.max_alt_m:g} m",
                file,
            )
        )
    return found


def height_figures(line: FlownLine) -> dict[str, float | None]:
    agl = line.agl_m[line.cruise & np.isfinite(line.agl_m)]
    if not len(agl):
        return {"min_agl_m": None, "max_agl_m": None}
    return {"min_agl_m": float(agl.min()), "max_agl_m": float(agl.max())}
