"""The vehicle link: connection (the only socket code), sans-IO transfer machines, and the client.

pymavlink reads the wire version from the process-wide ``MAVLINK20`` variable when mavutil is first
imported; without it the MAVLink 1 dialect loads and ``mission_type`` silently disappears. So it is
set here, before any module of this package (or a test or fake importing through it) loads mavutil.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")
