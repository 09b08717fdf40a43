"""Obstacle maps: ``load_map(source)`` chooses a loader by suffix (or ``builtin:`` name)."""
