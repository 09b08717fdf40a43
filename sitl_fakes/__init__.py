"""Test doubles that speak the real MAVLink wire protocol: a fake autopilot, a lossy proxy.

- :class:`~sitl_fakes.autopilot.FakeAutopilot`: an ArduPilot- or PX4-flavoured vehicle on a UDP or
  TCP socket, with seeded fault injection; it stores what it is sent.
- :class:`~sitl_fakes.proxy.LinkProxy`: a UDP relay with per-direction loss, latency, jitter and
  bandwidth, for any MAVLink peer.
- :class:`~sitl_fakes.lanes.LaneSettings`: how one direction of a link misbehaves.

This package sits beside ``scoutgcs`` and never imports its link code (the code under test).
"""

from sitl_fakes.autopilot import FakeAutopilot, FakeCounters, FakeSettings
from sitl_fakes.lanes import LaneSettings, LaneStats
from sitl_fakes.proxy import LinkProxy

__all__ = [
    "FakeAutopilot",
    "FakeCounters",
    "FakeSettings",
    "LaneSettings",
    "LaneStats",
    "LinkProxy",
]
