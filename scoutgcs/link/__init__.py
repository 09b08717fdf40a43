"""The vehicle link: connection (the only socket code), sans-IO transfer machines, and the client.

pymavlink reads the wire version from the process-wide ``MAVLINK20`` variable when mavutil is first
imported; without it the MAVLink 1 dialect loads and ``mission_type`` silently disappears. So it is
set here, before any module of this package (or a test or fake importing through it) loads mavutil.
pymavlink itself is imported only inside the functions of :mod:`scoutgcs.link.connection`.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from scoutgcs.link.client import (
    Session,
    UploadReport,
    clear,
    download,
    set_current,
    upload,
)
from scoutgcs.link.connection import Connection, Vehicle, connect, parse_url

__all__ = [
    "Connection",
    "Session",
    "UploadReport",
    "Vehicle",
    "clear",
    "connect",
    "download",
    "parse_url",
    "set_current",
    "upload",
]
