"""scoutgcs: plan a scouting UAV's flight over an obstacle map, hand the mission to an autopilot."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = ["__version__", "plan_path"]

if TYPE_CHECKING:
    from scoutgcs.app.pipeline import plan_path


def __getattr__(name: str) -> Any:
    # Lazy, so that ``import scoutgcs`` (and the CLI's --help) never pays for numpy and the solvers.
    if name == "plan_path":
        from scoutgcs.app.pipeline import plan_path

        return plan_path
    raise AttributeError(f"module 'scoutgcs' has no attribute {name!r}")
