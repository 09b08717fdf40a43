"""The application layer: wires planning and mission stages for the CLI and the Python API.

Every job (route, site visit, survey, inspection, corridor) ends in one flight plan
(:mod:`scoutgcs.app.flightplan`) that the outputs written side by side, the pictures and the
summaries read; scenario files, the path file and the demo live here too. Nothing below this
package imports it.
"""
