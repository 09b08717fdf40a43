"""The scoutgcs exception tree.

Every error a user can cause is a :class:`ScoutError`; the CLI turns each into one line and an
exit code::

    ScoutError                      base; ``exit_code`` says how the CLI ends
    ├── InputError(ValueError)      bad file, field or value (exit 3)
    │   ├── MapError                an obstacle map that cannot be used
    │   │   └── CoordinateError     map coordinates out of range, swapped or not in degrees
    │   ├── MissionFormatError      a .plan / .waypoints / .geojson / path .json that cannot be read
    │   └── ConfigError             a scenario TOML or option value out of range
    ├── PlanningError               no plan exists for valid input (exit 4)
    │   ├── InvalidEndpointError    start or target outside the map or inside an obstacle (exit 3)
    │   ├── UnreachableError        the target cannot be reached from the start
    │   ├── AltitudeInfeasibleError the altitude constraints cannot all hold on some leg
    │   ├── VerificationError       a plan failed the final collision check
    │   ├── DeadlineError           planning ran past --timeout
    │   └── MissionLimitError       a mission over the autopilot's item limits (exit 3)
    └── LinkError                   the vehicle link failed (exit 5)
        ├── ConnectionFailed        bad URL, port in use, no heartbeat
        └── TransferFailed          a mission transfer failed; carries a diagnosis

User errors also subclass :class:`ValueError` so that library callers can catch builtins.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_USAGE = 2
EXIT_BAD_INPUT = 3
EXIT_INFEASIBLE = 4
EXIT_LINK = 5
EXIT_INTERRUPTED = 130
"""Ctrl-C: 128 + SIGINT, the shell convention."""


class ScoutError(Exception):
    """Base of every error scoutgcs raises on purpose."""

    exit_code: int = 1


class InputError(ScoutError, ValueError):
    """A file, field or value the user gave is not what was expected."""

    exit_code = EXIT_BAD_INPUT


class MapError(InputError):
    """An obstacle map that cannot be loaded or used."""


class CoordinateError(MapError):
    """Map coordinates that cannot be WGS84 degrees: out of range, [lat, lon] order, projected."""


class MissionFormatError(InputError):
    """A mission or path file that cannot be parsed."""


class ConfigError(InputError):
    """A scenario file or option value out of range."""


class PlanningError(ScoutError):
    """Valid input, but no safe plan exists."""

    exit_code = EXIT_INFEASIBLE


class InvalidEndpointError(PlanningError, ValueError):
    """Start or target lies outside the map or inside an (inflated) obstacle."""

    exit_code = EXIT_BAD_INPUT


class UnreachableError(PlanningError):
    """No collision-free path joins the start and the target."""


class AltitudeInfeasibleError(PlanningError):
    """The altitude constraints (floor, ceiling, climb, end heights) conflict."""


class VerificationError(PlanningError):
    """A planned path failed the final check against the original map."""


class MissionLimitError(InputError):
    """A mission, fence or rally list over the autopilot's item limit."""


class LinkError(ScoutError):
    """The link to the vehicle failed."""

    exit_code = EXIT_LINK


class ConnectionFailed(LinkError):
    """The connection could not be opened or no vehicle answered."""


class TransferFailed(LinkError):
    """A mission transfer did not complete; the message is the diagnosis."""


class DeadlineError(PlanningError):
    """Planning ran past the command's ``--timeout`` (exit 4: no plan within the time given)."""
