"""The mission half: local ENU to WGS84, mission items, geofence and rally lists, mission files.

Nothing here knows the planner; the vehicle link (:mod:`scoutgcs.link`) carries what this builds.
"""
