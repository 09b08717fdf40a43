"""Georeferenced map files with the quirks real data has: CRSs and pixel orientations, bands,
height units, OSM topology, and geography (poles, the antimeridian, huge areas).

Each case is a command line over files written on the spot. Beyond the corpus' usual judgement
(an exit code of the contract, no traceback, one error line), a case may name what its stderr must
say: the reader's account of what it read, repaired and dropped, so that no obstacle is dropped
silently.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from hostile_inputs.case import Case

UTM = "EPSG:32632"
SW_UTM = (465_000.0, 5_247_000.0)
LAT0, LON0 = 48.1355, 10.0700
"""Where the footprint cases stand (a Bavarian village)."""
ACCOUNT = "dropped"
"""Every reader's last note names what it dropped (``..., 0 dropped``)."""


def _lonlat(crs: str, x: float, y: float) -> tuple[float, float]:
    from pyproj import Transformer

    lon, lat = Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(x, y)
    return float(lon), float(lat)


def _xy(crs: str, lon: float, lat: float) -> tuple[float, float]:
    from pyproj import Transformer

    x, y = Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(lon, lat)
    return float(x), float(y)


def write_raster(
    path: Path, bands: np.ndarray, crs: str | None, transform: tuple[float, ...]
) -> Path:
    """Bands ``(count, rows, cols)`` as a float32 GeoTIFF with the affine ``(a, b, c, d, e, f)``."""
    import rasterio
    from affine import Affine

    count, rows, cols = bands.shape
    with rasterio.open(
        path, "w", driver="GTiff", height=rows, width=cols, count=count, dtype="float32",
        crs=crs, transform=Affine(*transform), nodata=-9999.0,
    ) as ds:  # fmt: skip
        ds.write(bands.astype(np.float32))
    return path


def _dem(rows: int = 100, cols: int = 100, block_m: float = 20.0) -> np.ndarray:
    dem = np.full((rows, cols), 300.0) + 0.1 * np.arange(cols)[None, :]
    dem[rows // 2 - 5 : rows // 2 + 5, cols // 2 - 5 : cols // 2 + 5] += block_m
    return dem[None]


def _enu2lonlat(e: float, n: float, lat0: float = LAT0, lon0: float = LON0) -> tuple[float, float]:
    import pymap3d

    lat, lon, _ = pymap3d.enu2geodetic(e, n, 0.0, lat0, lon0, 0.0)
    return float((lon + 180.0) % 360.0 - 180.0), float(lat)


def _square(e: float, n: float, side_m: float, lat0: float, lon0: float) -> list[list[float]]:
    corners = [(e, n), (e + side_m, n), (e + side_m, n + side_m), (e, n + side_m), (e, n)]
    return [list(_enu2lonlat(x, y, lat0, lon0)) for x, y in corners]


def _feature(ring: Any, props: dict[str, Any]) -> dict[str, Any]:
    geometry = {"type": "Polygon", "coordinates": [ring]}
    return {"type": "Feature", "properties": props, "geometry": geometry}


def _geojson(features: list[dict[str, Any]], extra: dict[str, Any] | None = None) -> bytes:
    return json.dumps({"type": "FeatureCollection", **(extra or {}), "features": features}).encode()


def _osm(body: str) -> bytes:
    return f'<?xml version="1.0"?>\n<osm version="0.6">\n{body}\n</osm>\n'.encode()


def _nodes(points: dict[int, tuple[float, float]]) -> str:
    out = []
    for ident, (e, n) in points.items():
        lon, lat = _enu2lonlat(e, n)
        out.append(f'<node id="{ident}" lat="{lat:.8f}" lon="{lon:.8f}"/>')
    return "\n".join(out)


def _way(ident: int, refs: list[int], tags: dict[str, str] | None = None) -> str:
    nds = "".join(f'<nd ref="{r}"/>' for r in refs)
    chosen = {"building": "yes"} if tags is None else tags
    tag = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in chosen.items())
    return f'<way id="{ident}">{nds}{tag}</way>'


def _plan(name: str, start: tuple[float, float], target: tuple[float, float]) -> tuple[str, ...]:
    """``plan`` over ``name`` between two (lon, lat) points, in WGS84."""
    return (
        "plan", "--map", name, "--coords", "wgs84", "--start", f"{start[1]},{start[0]}",
        "--target", f"{target[1]},{target[0]}", "--height", "35", "--max-alt", "60",
    )  # fmt: skip


def _both(
    reader: str,
    label: str,
    name: str,
    files: dict[str, bytes] | None = None,
    makers: tuple[Callable[[Path], object], ...] = (),
    plan: tuple[str, ...] = (),
    expect: tuple[str, ...] = (),
) -> Iterator[Case]:
    """``map info`` over the file, and the plan when one is given."""
    yield Case(
        f"{reader}:{label}", reader, ("map", "info", name), dict(files or {}), makers,
        expect_stderr=expect,
    )  # fmt: skip
    if plan:
        yield Case(
            f"{reader}-plan:{label}", reader, plan, dict(files or {}), makers, expect_stderr=expect
        )


def _crs_cases() -> Iterator[Case]:
    reader = "geo-crs"
    x0, y0 = SW_UTM
    dem = _dem()
    north_up = (2.0, 0.0, x0, 0.0, -2.0, y0 + 200.0)
    south_up = (2.0, 0.0, x0, 0.0, 2.0, y0)
    a = _lonlat(UTM, x0 + 30.0, y0 + 30.0)
    b = _lonlat(UTM, x0 + 170.0, y0 + 170.0)
    mercator = _xy("EPSG:3857", *_lonlat(UTM, x0, y0))
    variants: dict[str, tuple[str | None, tuple[float, ...], np.ndarray]] = {
        "north-up": (UTM, north_up, dem),
        "south-up": (UTM, south_up, dem[:, ::-1]),
        "east-left": ((UTM), (-2.0, 0.0, x0 + 200.0, 0.0, -2.0, y0 + 200.0), dem[:, :, ::-1]),
        "rotated-30": (UTM, (1.732, -1.0, x0, -1.0, -1.732, y0 + 200.0), dem),
        "no-crs": (None, north_up, dem),
        "web-mercator": ("EPSG:3857", (3.0, 0, *mercator[:1], 0, -3.0, mercator[1] + 300.0), dem),
    }
    for label, (crs, transform, data) in variants.items():
        yield from _both(
            reader, label, "m.tif",
            makers=(lambda d, c=crs, t=transform, v=data: write_raster(d / "m.tif", v, c, t),),
            plan=_plan("m.tif", a, b),
        )  # fmt: skip
    # ArcticDEM's CRS far from its meridian, where grid north is 85 degrees off true north.
    px, py = _xy("EPSG:3413", 40.0, 80.0)
    polar = (2.0, 0.0, px - 100.0, 0.0, -2.0, py + 100.0)
    pa, pb = _lonlat("EPSG:3413", px - 60.0, py - 60.0), _lonlat("EPSG:3413", px + 60.0, py + 60.0)
    yield from _both(
        reader, "polar-stereographic", "m.tif",
        makers=(lambda d: write_raster(d / "m.tif", dem, "EPSG:3413", polar),),
        plan=_plan("m.tif", pa, pb),
    )  # fmt: skip
    pole = (2.0, 0.0, -100.0, 0.0, -2.0, 100.0)  # centred on the North Pole
    qa, qb = _lonlat("EPSG:3413", -60.0, -60.0), _lonlat("EPSG:3413", 60.0, 60.0)
    yield from _both(
        reader, "north-pole", "m.tif",
        makers=(lambda d: write_raster(d / "m.tif", dem, "EPSG:3413", pole),),
        plan=_plan("m.tif", qa, qb),
    )  # fmt: skip
    garbage_wkt = 'LOCAL_CS["nowhere",UNIT["metre",1]]'
    yield from _both(
        reader, "local-cs", "m.tif",
        makers=(lambda d: write_raster(d / "m.tif", dem, garbage_wkt, north_up),),
    )  # fmt: skip
    dtm = np.full((1, 100, 100), 300.0) + 0.1 * np.arange(100)[None, None, :]

    def with_ground(shift_m: float, cols: int = 100) -> Callable[[Path], object]:
        def make(d: Path) -> None:
            write_raster(d / "dsm.tif", dem + shift_m, UTM, north_up)
            write_raster(d / "dtm.tif", dtm[:, :, :cols], UTM, north_up)

        return make

    ground = ("--ground", "dtm.tif")
    for label, make in (
        ("dsm-100m-below-dtm", with_ground(-100.0)),
        ("dsm-1m-below-dtm", with_ground(-1.0)),
        ("dtm-west-half", with_ground(0.0, 50)),
    ):
        yield Case(
            f"{reader}-plan:{label}", reader, (*_plan("dsm.tif", a, b), *ground), makers=(make,)
        )
    near = _lonlat(UTM, x0 + 60.0, y0 + 60.0)
    yield Case(
        f"{reader}-plan:dtm-west-half-inside", reader, (*_plan("dsm.tif", a, near), *ground),
        makers=(with_ground(0.0, 50),), expect_stderr=("covers only",),
    )  # fmt: skip


def _band_cases() -> Iterator[Case]:
    reader = "geo-bands"
    x0, y0 = SW_UTM
    transform = (2.0, 0.0, x0, 0.0, -2.0, y0 + 200.0)
    three = np.concatenate([_dem(), _dem() + 5.0, _dem() * 0.0 + 7.0])
    a = _lonlat(UTM, x0 + 30.0, y0 + 30.0)
    b = _lonlat(UTM, x0 + 170.0, y0 + 170.0)

    def make(d: Path) -> None:
        write_raster(d / "m.tif", three, UTM, transform)

    for label, flags in (
        ("3-bands-no-flag", ()),
        ("3-bands-band-2", ("--band", "2")),
        ("3-bands-band-9", ("--band", "9")),
        ("3-bands-band-0", ("--band", "0")),
        ("3-bands-band-x", ("--band", "x")),
    ):
        yield Case(f"{reader}:{label}", reader, ("map", "info", "m.tif", *flags), makers=(make,))
        yield Case(
            f"{reader}-plan:{label}", reader, (*_plan("m.tif", a, b), *flags), makers=(make,)
        )
    many = np.repeat(_dem(20, 20), 300, axis=0)
    yield Case(
        f"{reader}:300-bands-band-300", reader, ("map", "info", "m.tif", "--band", "300"),
        makers=(lambda d: write_raster(d / "m.tif", many, UTM, transform),),
    )  # fmt: skip


HEIGHTS: tuple[Any, ...] = (
    "150 ft", "45;50", "45,5", "4.5e1", "10-12 m", "12'6\"", -45, "-45", 0, 5000, 1e308,
    "tall", "12 km", "1e999", True, [], {}, None, "", "NaN", "9" * 400,
)  # fmt: skip
"""``height`` values GeoJSON and OSM files carry (JSON values, written as they are)."""


def _unit_cases() -> Iterator[Case]:
    reader = "geo-units"
    wall = _square(40.0, -30.0, 4.0, LAT0, LON0)
    start, target = _enu2lonlat(0.0, 0.0), _enu2lonlat(80.0, 0.0)
    for value in HEIGHTS:
        props = {"height": value}
        label = f"geojson-height={json.dumps(value)[:14]}"
        yield from _both(
            reader, label, "b.geojson", {"b.geojson": _geojson([_feature(wall, props)])},
            plan=_plan("b.geojson", start, target),
        )  # fmt: skip
    for value in ("150 ft", "45;50", "45,5", "-45", "abc", "4.5e1"):
        body = _nodes({1: (40, -30), 2: (44, -30), 3: (44, 30), 4: (40, 30)})
        body += _way(1, [1, 2, 3, 4, 1], {"building": "yes", "height": value})
        yield from _both(
            reader, f"osm-height={value}", "m.osm", {"m.osm": _osm(body)},
            plan=_plan("m.osm", start, target),
        )  # fmt: skip
    for levels in ("4", "3;5", "-2", "many", "1e6"):
        feature = _feature(wall, {"building:levels": levels})
        yield from _both(
            reader, f"levels={levels}", "b.geojson", {"b.geojson": _geojson([feature])}
        )
    projected = [[465_000.0 + x * 1e5, 5_247_000.0 + y * 1e5] for x, y in np.array(wall) - wall[0]]
    crs_member = {"crs": {"type": "name", "properties": {"name": "EPSG:32632"}}}
    yield from _both(
        reader, "geojson-crs-member-utm", "b.geojson",
        {"b.geojson": _geojson([_feature(projected, {"height": 20})], crs_member)},
        expect=(ACCOUNT,),
    )  # fmt: skip
    yield from _both(
        reader, "geojson-projected-no-crs", "b.geojson",
        {"b.geojson": _geojson([_feature(projected, {"height": 20})])},
    )  # fmt: skip


def _osm_cases() -> Iterator[Case]:
    reader = "geo-osm"
    square = {1: (0.0, 0.0), 2: (20.0, 0.0), 3: (20.0, 20.0), 4: (0.0, 20.0)}
    nodes = _nodes(square)
    start, target = _enu2lonlat(-30.0, -30.0), _enu2lonlat(60.0, 60.0)
    member = '<member type="way" ref="{}" role="{}"/>'
    mp = '<tag k="type" v="multipolygon"/><tag k="building" v="yes"/><tag k="height" v="20"/>'
    bodies = {
        "closed": (nodes + _way(1, [1, 2, 3, 4, 1]), "read 1 building, 0 repaired, 0 dropped"),
        "missing-node": (nodes + _way(1, [1, 2, 99, 4, 1]), "1 dropped"),
        "unclosed": (nodes + _way(1, [1, 2, 3, 4]), "1 repaired"),
        "self-intersecting": (nodes + _way(1, [1, 2, 4, 3, 1]), "1 repaired"),
        "two-nodes": (nodes + _way(1, [1, 2, 1]), "no building footprints"),
        "no-nodes": (_way(1, [1, 2, 3, 4, 1]), "no building footprints"),
        "multipolygon-2-ways": (
            nodes
            + _way(10, [1, 2, 3], {})
            + _way(11, [3, 4, 1], {})
            + f"<relation id='7'>{member.format(10, 'outer')}{member.format(11, 'outer')}{mp}"
            "</relation>",
            "read 1 building, 0 repaired",
        ),
        "multipolygon-gap": (
            nodes
            + _way(10, [1, 2, 3], {})
            + _way(11, [4, 1], {})
            + f"<relation id='7'>{member.format(10, 'outer')}{member.format(11, 'outer')}{mp}"
            "</relation>",
            "1 repaired",
        ),
        "multipolygon-missing-member": (
            nodes
            + _way(10, [1, 2, 3], {})
            + f"<relation id='7'>{member.format(10, 'outer')}{member.format(12, 'outer')}{mp}"
            "</relation>",
            "no building footprints",
        ),
        "multipolygon-self-member": (
            nodes + _way(10, [1, 2, 3, 4, 1], {}) + f"<relation id='7'>{member.format(10, 'outer')}"
            "<member type='relation' ref='7' role='outer'/>" + mp + "</relation>",
            "read 1 building",
        ),
        "node-lat-abc": ('<node id="1" lat="abc" lon="10"/>' + _way(1, [1, 1, 1, 1]), ""),
        "node-lat-95": ('<node id="1" lat="95" lon="10"/>' + _way(1, [1, 1, 1, 1]), ""),
        "node-lon-1e308": ('<node id="1" lat="45" lon="1e308"/>' + _way(1, [1, 1, 1, 1]), ""),
        "node-lat-nan": ('<node id="1" lat="nan" lon="10"/>' + _way(1, [1, 1, 1, 1]), ""),
        "duplicate-node-ids": (nodes + nodes + _way(1, [1, 2, 3, 4, 1]), "read 1 building"),
        "way-100k-refs": (nodes + _way(1, [1, 2, 3, 4] * 25_000 + [1]), ""),
    }
    for label, (body, expect) in bodies.items():
        yield from _both(
            reader, label, "m.osm", {"m.osm": _osm(body)},
            plan=_plan("m.osm", start, target), expect=(expect,) if expect else (),
        )  # fmt: skip


def _geography_cases() -> Iterator[Case]:
    reader = "geo-geography"
    places = {
        "antimeridian": (-16.5, 179.99995),
        "near-north-pole": (89.9995, 0.0),
        "near-south-pole": (-89.9995, 135.0),
        "null-island": (0.0, 0.0),
        "lon-0-360-convention": (10.0, 190.0),
    }
    for label, (lat0, lon0) in places.items():
        features = [
            _feature(_square(-30.0, 0.0, 20.0, lat0, lon0), {"height": 20}),
            _feature(_square(10.0, 0.0, 20.0, lat0, lon0), {"height": 30}),
        ]
        if label == "lon-0-360-convention":
            for f in features:
                ring = f["geometry"]["coordinates"][0]
                f["geometry"]["coordinates"][0] = [[(x + 360.0) % 360.0, y] for x, y in ring]
        start = _enu2lonlat(-50.0, -20.0, lat0, lon0)
        target = _enu2lonlat(50.0, 40.0, lat0, lon0)
        yield from _both(
            reader, f"footprints-{label}", "b.geojson", {"b.geojson": _geojson(features)},
            plan=_plan("b.geojson", start, target), expect=("read 2 buildings",),
        )  # fmt: skip
    far = [
        _feature(_square(0.0, 0.0, 20.0, 10.0, 10.0), {"height": 20}),
        _feature(_square(0.0, 0.0, 20.0, -40.0, -120.0), {"height": 20}),
    ]
    yield from _both(reader, "footprints-10000-km-apart", "b.geojson", {"b.geojson": _geojson(far)})
    for label, ring in (
        ("footprints-lat-lon-order", [[y, x] for x, y in _square(0, 0, 20, 10.0, 170.0)]),
        ("footprints-lat-95", [[x, y + 90.0] for x, y in _square(0, 0, 20, 10.0, 10.0)]),
        ("footprints-nan", [[float("nan"), 0.0]] * 4),
    ):
        feature = _feature(ring, {"height": 20})
        yield from _both(reader, label, "b.geojson", {"b.geojson": _geojson([feature])})
    transform = (1e-5, 0.0, 179.999, 0.0, -1e-5, -16.499)
    dem = _dem(100, 200)
    west = (179.999 + 30e-5, -16.499 - 50e-5)
    east = (179.999 + 170e-5 - 360.0, -16.499 - 50e-5)
    yield from _both(
        reader, "raster-across-180", "m.tif",
        makers=(lambda d: write_raster(d / "m.tif", dem, "EPSG:4326", transform),),
        plan=_plan("m.tif", west, east),
    )  # fmt: skip
    world = (0.1, 0.0, -180.0, 0.0, -0.1, 90.0)
    flat_world = np.zeros((1, 1800, 3600))
    yield from _both(
        reader, "raster-whole-world", "m.tif",
        makers=(lambda d: write_raster(d / "m.tif", flat_world, "EPSG:4326", world),),
        plan=_plan("m.tif", (-170.0, -80.0), (170.0, 80.0)),
    )  # fmt: skip


def _las(path: Path, extra: list[tuple[float, float, float, int]], ground: bool = True) -> Path:
    import laspy
    import pyproj

    rng = np.random.default_rng(3)
    x, y = rng.uniform(0, 60, (2, 60_000))
    z = 400.0 + 0.05 * x
    cls = np.full(len(x), 2 if ground else 1, np.uint8)
    roof = (x > 20) & (x < 30) & (y > 20) & (y < 30)
    z[roof] += 12.0
    cls[roof] = 6
    for ex, ey, ez, ec in extra:
        x, y, z = np.append(x, ex), np.append(y, ey), np.append(z, ez)
        cls = np.append(cls, np.uint8(ec))
    header = laspy.LasHeader(point_format=3, version="1.4")
    header.scales = np.array([0.01, 0.01, 0.01])
    header.offsets = np.array([SW_UTM[0], SW_UTM[1], 0.0])
    header.add_crs(pyproj.CRS.from_epsg(32632))
    las = laspy.LasData(header)
    las.x, las.y, las.z = x + SW_UTM[0], y + SW_UTM[1], z
    las.classification = cls
    las.return_number = np.ones(len(x), np.uint8)
    las.number_of_returns = np.ones(len(x), np.uint8)
    las.write(path)
    return path


def _lidar_cases() -> Iterator[Case]:
    reader = "geo-lidar"
    clouds: dict[str, list[tuple[float, float, float, int]]] = {
        "clean": [],
        "noise-10km-up": [(30.0, 30.0, 10_400.0, 18)],
        "unclassified-10km-up": [(30.0, 30.0, 10_400.0, 1)],
        "low-noise-10km-down": [(30.0, 30.0, -9_600.0, 7)],
        "bridge-and-noise": [(40.0, 40.0, 415.0, 17), (40.0, 40.0, 10_400.0, 1)],
    }
    start = _lonlat(UTM, SW_UTM[0] + 5.0, SW_UTM[1] + 5.0)
    target = _lonlat(UTM, SW_UTM[0] + 55.0, SW_UTM[1] + 55.0)
    for label, extra in clouds.items():
        yield from _both(
            reader, label, "m.las", makers=(lambda d, e=extra: _las(d / "m.las", e),),
            plan=_plan("m.las", start, target), expect=("noise",),
        )  # fmt: skip
    yield from _both(
        reader, "all-noise", "m.las",
        makers=(lambda d: _las(d / "m.las", [(1.0, 1.0, 400.0, 18)], ground=False),),
    )  # fmt: skip


def geodata_cases() -> Iterator[Case]:
    """Every geodata case, in a fixed order."""
    yield from _crs_cases()
    yield from _band_cases()
    yield from _unit_cases()
    yield from _osm_cases()
    yield from _geography_cases()
    yield from _lidar_cases()
