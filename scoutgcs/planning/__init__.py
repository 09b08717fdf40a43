"""2D planners behind one interface (:mod:`scoutgcs.planning.base`)."""
