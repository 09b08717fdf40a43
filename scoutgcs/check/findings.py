"""What a check found: one :class:`Finding` per defect, saying where (item and position)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class Severity(Enum):
    """An ``ERROR`` fails the check (exit 4); a ``WARNING`` is reported but lets it pass."""

    ERROR = "error"
    WARNING = "warning"


@dataclass(frozen=True)
class Finding:
    """One defect of one mission file (or of a pair of them, for the fleet checks).

    ``item`` is the mission item (seq, as the file numbers it) of the leg flown toward, None for
    findings about the file as a whole; ``lat_deg``/``lon_deg`` is where (NaN: nowhere in
    particular).
    """

    check: str
    severity: Severity
    message: str
    file: str
    item: int | None = None
    lat_deg: float = math.nan
    lon_deg: float = math.nan

    @property
    def located(self) -> bool:
        return math.isfinite(self.lat_deg) and math.isfinite(self.lon_deg)


def is_failure(findings: list[Finding]) -> bool:
    """True when any finding is an error (a hard check failed)."""
    return any(f.severity is Severity.ERROR for f in findings)


def runs(mask: object) -> list[tuple[int, int]]:
    """The ``[start, stop)`` index ranges where ``mask`` (1-D bool) is true, in order."""
    import numpy as np

    m = np.asarray(mask, dtype=bool).ravel()
    if not m.any():
        return []
    edges = np.flatnonzero(np.diff(np.concatenate([[False], m, [False]]).astype(np.int8)))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]
