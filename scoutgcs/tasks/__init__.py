"""Scouting tasks built on the planner: survey an area, visit many sites in the best order,
inspect a building's facade, scan a corridor along a line or a road route.

Planning-side only: these modules see maps, planners, the altitude QP and verification, never
MAVLink or mission files (missions for every job are built in :mod:`scoutgcs.app.missions`).
"""
