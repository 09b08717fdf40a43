"""One direction of an imperfect link: loss, duplication, reordering, latency, jitter, bandwidth.

A :class:`Lane` decides, for each packet pushed in, whether and when it comes out. It draws the same
number of random numbers per packet from its own seeded generator, so a run is reproducible
packet for packet. The fake autopilot uses two lanes (in and out); the proxy uses two (up and down).
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

T = TypeVar("T")

# A radio buffers about a second of traffic before it starts to drop (SiK radios hold a few KB).
MAX_BACKLOG_S = 2.0
# Least extra delay of a packet picked for reordering (otherwise about the lane's latency).
REORDER_MIN_DELAY_S = 0.02
_DRAWS_PER_PACKET = 5


@dataclass(frozen=True)
class LaneSettings:
    """How one direction misbehaves. Probabilities in [0, 1], times in s, bandwidth in bytes/s."""

    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    latency_s: float = 0.0
    jitter_s: float = 0.0
    bandwidth_bytes_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} must be a probability in [0, 1], got {value}")
        for name in ("latency_s", "jitter_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be >= 0 seconds, got {value}")
        if self.bandwidth_bytes_s is not None and not self.bandwidth_bytes_s > 0:
            raise ValueError(f"bandwidth_bytes_s must be > 0 bytes/s, got {self.bandwidth_bytes_s}")

    @property
    def is_perfect(self) -> bool:
        return self == LaneSettings()


@dataclass
class LaneStats:
    """What a lane did, for tests."""

    pushed: int = 0
    delivered: int = 0
    dropped: int = 0
    duplicated: int = 0
    reordered: int = 0
    overflowed: int = 0
    bytes_delivered: int = 0


class Lane(Generic[T]):
    """A delay line with seeded faults. Not thread-safe: one owner thread pushes and pops."""

    def __init__(self, settings: LaneSettings, rng: np.random.Generator) -> None:
        self.settings = settings
        self.stats = LaneStats()
        self._rng = rng
        self._heap: list[tuple[float, int, bytes, T]] = []
        self._order = itertools.count()
        self._busy_until_s = 0.0

    def push(self, now_s: float, data: bytes, dest: T) -> None:
        """Queue ``data`` for ``dest``; it comes out of :meth:`pop_due` when its time has come."""
        s = self.settings
        self.stats.pushed += 1
        u_loss, u_dup, u_reorder, u_jitter, u_extra = self._rng.random(_DRAWS_PER_PACKET)
        if u_loss < s.loss:
            self.stats.dropped += 1
            return
        copies = 2 if u_dup < s.duplicate else 1
        if copies == 2:
            self.stats.duplicated += 1
        for copy in range(copies):
            start_s = max(now_s, self._busy_until_s)
            if s.bandwidth_bytes_s is not None:
                if start_s - now_s > MAX_BACKLOG_S:
                    self.stats.overflowed += 1
                    continue
                start_s += len(data) / s.bandwidth_bytes_s
                self._busy_until_s = start_s
            due_s = start_s + s.latency_s + s.jitter_s * float(u_jitter)
            if copy == 0 and u_reorder < s.reorder:
                self.stats.reordered += 1
                due_s += max(REORDER_MIN_DELAY_S, s.latency_s) * (1.0 + float(u_extra))
            heapq.heappush(self._heap, (due_s, next(self._order), data, dest))

    def pop_due(self, now_s: float) -> list[tuple[bytes, T]]:
        """Everything whose delivery time has passed, in delivery order."""
        out: list[tuple[bytes, T]] = []
        while self._heap and self._heap[0][0] <= now_s:
            _, _, data, dest = heapq.heappop(self._heap)
            out.append((data, dest))
            self.stats.delivered += 1
            self.stats.bytes_delivered += len(data)
        return out

    def next_due_s(self) -> float | None:
        """When the next packet is due (monotonic seconds), or None if the lane is empty."""
        return self._heap[0][0] if self._heap else None

    def clear(self) -> None:
        self._heap.clear()
