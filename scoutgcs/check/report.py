"""The check's output: one line per finding saying where, and the strict-JSON summary.

Positions are given as the user gives them: ``LAT,LON`` degrees for mission files, and also local
``x,y`` metres when a local map was placed with ``--origin``.
"""

from __future__ import annotations

import math
from typing import Any

from scoutgcs.check.findings import Finding
from scoutgcs.check.run import CheckReport, FileReport
from scoutgcs.mission.geo import GeoOrigin, geodetic2enu


def _local_xy(f: Finding, origin: GeoOrigin | None) -> tuple[float, float] | None:
    if origin is None or not f.located:
        return None
    enu = geodetic2enu(f.lat_deg, f.lon_deg, origin.alt_amsl_m, origin)
    return float(enu[0]), float(enu[1])


def where_text(f: Finding, origin: GeoOrigin | None) -> str:
    """``item 4 at 47.3993009,8.5482625 (local 200.0,180.0 m)``, or what of it is known."""
    parts: list[str] = []
    if f.item is not None:
        parts.append(f"item {f.item}")
    if f.located:
        parts.append(f"at {f.lat_deg:.7f},{f.lon_deg:.7f}")
        xy = _local_xy(f, origin)
        if xy is not None:
            parts.append(f"(local {xy[0]:.1f},{xy[1]:.1f} m)")
    return " ".join(parts)


def finding_line(f: Finding, origin: GeoOrigin | None) -> str:
    where = where_text(f, origin)
    return f"{f.file}: {f.severity.value}: {f.check}{' ' + where if where else ''}: {f.message}"


def summary_line(r: FileReport) -> str:
    g = r.figures
    if not g.get("flies"):
        return f"{r.file}: {'FAILED' if r.failed else 'ok'}: no flight in the file"

    def num(key: str, unit: str) -> str:
        value = g.get(key)
        return "n/a" if not isinstance(value, float) else f"{value:.1f}{unit}"

    verdict = "FAILED" if r.failed else "ok"
    return (
        f"{r.file}: {verdict}: AGL {num('min_agl_m', ' m')}..{num('max_agl_m', ' m')}, "
        f"max climb {num('max_climb_deg', ' deg')}, max descent {num('max_descent_deg', ' deg')}, "
        f"flight time {num('flight_time_s', ' s')}, {num('length_m', ' m')} flown"
    )


def human_lines(report: CheckReport) -> list[str]:
    """Notes, then every finding, then one summary line per file and the verdict."""
    lines: list[str] = []
    for r in report.files:
        lines.extend(f"{r.file}: note: {n}" for n in r.notes)
    lines.extend(finding_line(f, report.local_origin) for f in report.findings)
    lines.extend(summary_line(r) for r in report.files)
    errors = sum(f.severity.value == "error" for f in report.findings)
    warnings = len(report.findings) - errors
    verdict = "FAILED" if report.failed else "passed"
    lines.append(
        f"check {verdict}: {len(report.files)} file(s) against {report.map_description}; "
        f"{errors} error(s), {warnings} warning(s)"
    )
    return lines


def _finite(value: Any) -> Any:
    """``value`` with every non-finite float as None (strict JSON has no NaN or Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def finding_json(f: Finding, origin: GeoOrigin | None) -> dict[str, Any]:
    out: dict[str, Any] = {
        "file": f.file,
        "check": f.check,
        "severity": f.severity.value,
        "item": f.item,
        "lat_deg": f.lat_deg if f.located else None,
        "lon_deg": f.lon_deg if f.located else None,
        "message": f.message,
    }
    xy = _local_xy(f, origin)
    if xy is not None:
        out["x_m"], out["y_m"] = xy
    return out


def report_json(report: CheckReport) -> dict[str, Any]:
    """The summary ``--json`` prints: status, per-file figures and findings, fleet findings."""
    origin = report.local_origin
    summary: dict[str, Any] = _finite(
        {
            "status": "failed" if report.failed else "ok",
            "exit_code": 4 if report.failed else 0,
            "map": report.map_description,
            "files": [
                {
                    "file": r.file,
                    "status": "failed" if r.failed else "ok",
                    "figures": r.figures,
                    "findings": [finding_json(f, origin) for f in r.findings],
                    "notes": r.notes,
                }
                for r in report.files
            ],
            "fleet": [finding_json(f, origin) for f in report.fleet],
        }
    )
    return summary
