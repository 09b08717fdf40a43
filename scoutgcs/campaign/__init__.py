"""Region-scale campaigns: a whole area cut into blocks of one sortie each, shared over many
vehicles and launch sites, every block planned as its own task on a Dask cluster.

The stages, one module each: :mod:`.region` (the area in WGS84), :mod:`.rasters` (the DSM/DTM:
a GeoTIFF, a VRT or a folder of tiles), :mod:`.blocks` (cut the region into blocks sized to one
sortie under the flight-time model), :mod:`.assign` (blocks to launch sites and vehicles, each
vehicle its own altitude band), :mod:`.tasks` (one block = one task: read its window, plan its
survey with the survey job, return its missions as text), :mod:`.cache` (finished blocks by a
content hash of their inputs), :mod:`.run` (Dask), :mod:`.report` (the files a campaign writes).
"""
