"""Hostile inputs for robustness tests and the fuzz bench: malformed files made on the spot.

Nothing here is shipped with scoutgcs' features; it only builds inputs that try to break it (huge
headers, zip bombs, deep nesting, values the wire cannot carry) so that the test suite and
``bench/robustness.py`` exercise every reader the same way.
"""
