"""scoutgcs: plan a scouting UAV's flight over an obstacle map and hand the mission to an autopilot."""

__version__ = "0.1.0"
