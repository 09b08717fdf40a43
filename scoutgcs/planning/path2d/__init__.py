"""2D planners behind one interface (:mod:`scoutgcs.planning.path2d.base`)."""
