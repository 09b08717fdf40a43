"""The planning half: obstacle geometry, 2D path search, the altitude QP and 3D verification.

Nothing here knows MAVLink, GPS or mission files (see ``tests/unit/test_layering.py``).
"""
