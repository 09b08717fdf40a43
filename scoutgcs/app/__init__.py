"""The application layer: wires planning and mission stages for the CLI and the Python API.

Scenario files, the path file, the outputs written side by side, pictures and the demo live here;
nothing below this package imports it.
"""
