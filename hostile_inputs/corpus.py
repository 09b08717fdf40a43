"""The fuzz corpus: hundreds of malformed inputs for every reader, each a command line to run.

Cases are derived from real files scoutgcs writes (a small planned mission in every format, its
path JSON, a scenario TOML) by replacing one value at a time with something hostile, plus
structural damage (truncation, deep nesting, huge literals, binary noise), map files that lie about
their size, and hostile command-line values. Generation is deterministic: the same seed gives the
same corpus. Every case is judged the same way: no traceback, an exit code of the CLI contract,
one line of error, bounded time and memory.
"""

from __future__ import annotations

import json
import zlib
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from hostile_inputs.case import BASE_ARGS, BASE_MAP, BaseFiles, Case
from hostile_inputs.maps import (
    npy_header_only,
    npz_bomb,
    npz_lying_header,
    png_header_bomb,
    sparse_png,
    wide_mesh_obj,
)

HUGE_DIGITS = "9" * 5000
DEEP = 2000

JSON_VALUES: tuple[str, ...] = (
    "null", '""', '"x"', "true", "[]", "{}", "-1", "0", "1e308", "-1e308", "NaN", "Infinity",
    "-Infinity", "18446744073709551616", "9" * 40, HUGE_DIGITS, "1e-320", "300", "65536",
    "[1e308, 1e308, 1e308]", "[" * DEEP + "]" * DEEP, '"' + "a" * 5000 + '"',
)  # fmt: skip
"""JSON text fragments put in place of one value (as text, so NaN, huge literals and nesting
survive exactly as written)."""

TOML_VALUES: tuple[str, ...] = (
    "nan", "inf", "-inf", "1e308", "-1e308", HUGE_DIGITS, "9" * 30, '"str"', "[]", "{}", "true",
    "-1", "0", "1e-300", "[" * DEEP + "]" * DEEP, "0x7fffffffffffffff",
)  # fmt: skip

WPL_TOKENS: tuple[str, ...] = (
    "nan", "inf", "-inf", "1e308", "-1e308", "-1", "300", "70000", "4294967296", HUGE_DIGITS,
    "", "abc", "0x10", "1e39", "2147483648", "91", "181",
)  # fmt: skip

LEGIT_LARGE_MAPS = frozenset({"npz-bomb-small"})
"""Maps inside the budget (4 M cells) that are only hostile to a loader that expands blindly."""
LEGIT_LARGE_TIME_S = 60.0
"""The stated limit for inputs that are legitimately large (a 20 km city at 10 m, planned)."""
LEGIT_LARGE_MEMORY_MB = 4096.0
"""The stated memory limit for them: a 143 KB PNG of 11,000 x 11,000 pixels is 121 M cells, and
a map takes about 27 bytes a cell to load (its float64 probabilities and heights)."""

CLI_VALUES: tuple[str, ...] = ("nan", "inf", "-1", "0", "1e308", "-1e308", "1e-300", HUGE_DIGITS)


def _leaves(value: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Every position in a JSON document (containers too, except the root)."""
    if path:
        yield path
    if isinstance(value, dict):
        for key, child in value.items():
            yield from _leaves(child, (*path, key))
    elif isinstance(value, list):
        for index, child in enumerate(value):
            yield from _leaves(child, (*path, index))


_MARK = "\u0000HOSTILE\u0000"


def _json_with(doc: Any, where: tuple[Any, ...], fragment: str) -> bytes:
    copy = json.loads(json.dumps(doc))
    target = copy
    for key in where[:-1]:
        target = target[key]
    target[where[-1]] = _MARK
    return json.dumps(copy, indent=1).replace(json.dumps(_MARK), fragment).encode()


PINNED: dict[str, frozenset[tuple[str, str]]] = {
    "plan": frozenset(
        {("geoFence/polygons/0/polygon/2", "1e308"), ("mission/items/3/params/4", "1e308")}
    ),
    "waypoints": frozenset({("line1:field10", "inf")}),
}
"""(position, value) cases that once failed: always in the corpus, whatever the random draw."""


def _with_pinned(
    reader: str, label: str, tokens: tuple[str, ...], drawn: Iterable[int]
) -> list[str]:
    """The drawn tokens, plus any pinned for this position (each once)."""
    picked = [tokens[int(i)] for i in drawn]
    pinned = [t for (at, t) in sorted(PINNED.get(reader, ())) if at == label and t not in picked]
    return picked + pinned


def _json_cases(
    reader: str, text: str, name: str, argv: list[str], rng: np.random.Generator, per_leaf: int
) -> Iterator[Case]:
    doc = json.loads(text)
    for where in _leaves(doc):
        label = "/".join(str(k) for k in where)
        drawn = rng.choice(len(JSON_VALUES), size=per_leaf, replace=False)
        for fragment in _with_pinned(reader, label, JSON_VALUES, drawn):
            yield Case(
                f"{reader}:{label}={fragment[:12]}",
                reader,
                tuple(argv),
                {name: _json_with(doc, where, fragment)},
            )
    yield from _structural(reader, text, name, argv, rng)


def _structural(
    reader: str, text: str, name: str, argv: list[str], rng: np.random.Generator
) -> Iterator[Case]:
    data = text.encode()
    cuts = sorted({int(c) for c in rng.integers(1, len(data), size=4)})
    for cut in cuts:
        yield Case(f"{reader}:truncated@{cut}", reader, tuple(argv), {name: data[:cut]})
    noise = rng.integers(0, 256, size=512, dtype=np.uint8).tobytes()
    yield Case(f"{reader}:binary", reader, tuple(argv), {name: noise})
    yield Case(f"{reader}:empty", reader, tuple(argv), {name: b""})
    yield Case(
        f"{reader}:bom+crlf",
        reader,
        tuple(argv),
        {name: b"\xef\xbb\xbf" + data.replace(b"\n", b"\r\n")},
    )
    yield Case(f"{reader}:latin1", reader, tuple(argv), {name: data + "é".encode("latin-1")})
    deep = ("[" * 100_000 + "]" * 100_000).encode()
    yield Case(f"{reader}:deep-100k", reader, tuple(argv), {name: deep})
    yield Case(
        f"{reader}:over-size-limit",
        reader,
        tuple(argv),
        makers=(lambda d, n=name: _sparse(d / n, 40 * 2**20),),
    )
    yield Case(f"{reader}:missing-file", reader, tuple(argv))
    yield Case(
        f"{reader}:directory", reader, tuple(argv), makers=(lambda d, n=name: (d / n).mkdir(),)
    )


def _sparse(path: Path, size_bytes: int) -> None:
    with path.open("wb") as handle:
        handle.truncate(size_bytes)


def _wpl_cases(text: str, rng: np.random.Generator, per_field: int) -> Iterator[Case]:
    lines = text.rstrip("\n").split("\n")
    argv = ["export", "m.waypoints", "-o", "out.plan"]
    for row in range(1, len(lines)):
        fields = lines[row].split("\t")
        for col in range(len(fields)):
            drawn = rng.choice(len(WPL_TOKENS), size=per_field, replace=False)
            for token in _with_pinned("waypoints", f"line{row}:field{col}", WPL_TOKENS, drawn):
                changed = list(fields)
                changed[col] = token
                body = [*lines[:row], "\t".join(changed), *lines[row + 1 :]]
                yield Case(
                    f"waypoints:line{row}:field{col}={token[:12]}",
                    "waypoints",
                    tuple(argv),
                    {"m.waypoints": ("\n".join(body) + "\n").encode()},
                )
    many = [lines[0]] + ["\t".join([str(i), *lines[2].split("\t")[1:]]) for i in range(100_000)]
    yield Case(
        "waypoints:100k-lines", "waypoints", tuple(argv), {"m.waypoints": "\n".join(many).encode()}
    )
    yield Case(
        "waypoints:13-fields",
        "waypoints",
        tuple(argv),
        {"m.waypoints": (text.replace("\n1\t", "\n1\t0\t", 1)).encode()},
    )
    for col, token in ((8, "1e308"), (9, "-1e308"), (10, "1e39")):  # once an OverflowError
        fields = lines[1].split("\t")
        fields[col] = token
        body = "\n".join([lines[0], "\t".join(fields), *lines[2:]]) + "\n"
        yield Case(
            f"waypoints:home-field{col}={token}",
            "waypoints",
            tuple(argv),
            {"m.waypoints": body.encode()},
        )
    yield Case(
        "waypoints:px4", "waypoints", (*argv, "--autopilot", "px4"), {"m.waypoints": text.encode()}
    )
    yield from _structural("waypoints", text, "m.waypoints", argv, rng)


def _toml_cases(text: str, rng: np.random.Generator, per_key: int) -> Iterator[Case]:
    argv = ["plan", "s.toml", "-o", "out.json"]
    lines = text.split("\n")
    for row, line in enumerate(lines):
        if "=" not in line:
            continue
        key = line.split("=")[0].strip()
        for index in rng.choice(len(TOML_VALUES), size=per_key, replace=False):
            value = TOML_VALUES[int(index)]
            body = [*lines[:row], f"{key} = {value}", *lines[row + 1 :]]
            yield Case(
                f"scenario:{row}:{key}={value[:12]}",
                "scenario",
                tuple(argv),
                {"s.toml": "\n".join(body).encode()},
            )
    extra = {
        "unknown-key": text + "\n[vehicle2]\nx = 1\n",
        "dup-table": text + "\n[map]\nsource = 'x'\n",
        "spacing-1e-4": text.replace("sample_spacing_m = 1.0", "sample_spacing_m = 1e-4"),
        "long-map-name": text.replace(BASE_MAP, "m" * 5000 + ".npy"),
        "map-bomb": text.replace(BASE_MAP, "builtin:city-block?size=100000"),
        "random-fill-1": text.replace(BASE_MAP, "builtin:random?fill=1&size=5000"),
        "deep-array": text + "\n[extra]\nx = " + "[" * 3000 + "]" * 3000 + "\n",
        "dotted-keys": text + "\n[" + ".".join(["a"] * 3000) + "]\n",
    }
    for label, body in extra.items():
        yield Case(f"scenario:{label}", "scenario", tuple(argv), {"s.toml": body.encode()})
    yield from _structural("scenario", text, "s.toml", argv, rng)


def _map_cases() -> Iterator[Case]:
    info = ("map", "info")
    plan = ("plan", "--map")
    files: list[tuple[str, str, Callable[[Path], object]]] = [
        ("npy-header-1e10", "m.npy", lambda d: npy_header_only(d / "m.npy", (100_000, 100_000))),
        ("npy-header-3d", "m.npy", lambda d: npy_header_only(d / "m.npy", (5000, 5000, 5000))),
        ("npy-header-neg", "m.npy", lambda d: npy_header_only(d / "m.npy", (10, -5))),
        ("npy-header-1d", "m.npy", lambda d: npy_header_only(d / "m.npy", (10,))),
        ("npy-header-small-no-data", "m.npy", lambda d: npy_header_only(d / "m.npy", (100, 100))),
        (
            "npy-object",
            "m.npy",
            lambda d: np.save(d / "m.npy", np.array([{}, 1], dtype=object), allow_pickle=True),
        ),
        ("npy-nan", "m.npy", lambda d: np.save(d / "m.npy", np.full((5, 5), np.nan))),
        ("npy-complex", "m.npy", lambda d: np.save(d / "m.npy", np.zeros((5, 5), complex))),
        ("npy-strings", "m.npy", lambda d: np.save(d / "m.npy", np.array([["a"]]))),
        ("npy-empty", "m.npy", lambda d: np.save(d / "m.npy", np.zeros((0, 5)))),
        ("npy-4d", "m.npy", lambda d: np.save(d / "m.npy", np.zeros((2, 2, 2, 2)))),
        ("npy-out-of-range", "m.npy", lambda d: np.save(d / "m.npy", np.full((5, 5), 7.0))),
        ("npz-lying-header", "m.npz", lambda d: npz_lying_header(d / "m.npz", (100_000, 100_000))),
        ("npz-bomb-small", "m.npz", lambda d: npz_bomb(d / "m.npz", 4_000_000)),
        ("npz-not-zip", "m.npz", lambda d: (d / "m.npz").write_bytes(b"PK\x03\x04garbage")),
        ("npz-no-arrays", "m.npz", lambda d: np.savez(d / "m.npz")),
        (
            "npz-extra-array",
            "m.npz",
            lambda d: np.savez(
                d / "m.npz", occupancy=np.zeros((5, 5)), resolution_m=1.0, evil=np.zeros(3)
            ),
        ),
        (
            "npz-res-nan",
            "m.npz",
            lambda d: np.savez(d / "m.npz", occupancy=np.zeros((5, 5)), resolution_m=np.nan),
        ),
        (
            "npz-res-1e308",
            "m.npz",
            lambda d: np.savez(d / "m.npz", occupancy=np.zeros((5, 5)), resolution_m=1e308),
        ),
        (
            "npz-res-1e-300",
            "m.npz",
            lambda d: np.savez(d / "m.npz", occupancy=np.zeros((5, 5)), resolution_m=1e-300),
        ),
        (
            "npz-res-neg",
            "m.npz",
            lambda d: np.savez(d / "m.npz", occupancy=np.zeros((5, 5)), resolution_m=-1.0),
        ),
        (
            "npz-res-array",
            "m.npz",
            lambda d: np.savez(d / "m.npz", occupancy=np.zeros((5, 5)), resolution_m=np.ones(3)),
        ),
        (
            "npz-origin-1e308",
            "m.npz",
            lambda d: np.savez(
                d / "m.npz",
                occupancy=np.zeros((5, 5)),
                resolution_m=1.0,
                origin_m=np.array([1e308, 1e308]),
            ),
        ),
        (
            "npz-origin-inf",
            "m.npz",
            lambda d: np.savez(
                d / "m.npz",
                occupancy=np.zeros((5, 5)),
                resolution_m=1.0,
                origin_m=np.array([np.inf, 0]),
            ),
        ),
        (
            "npz-heights-neg",
            "m.npz",
            lambda d: np.savez(d / "m.npz", heightmap_m=-np.ones((5, 5)), resolution_m=1.0),
        ),
        (
            "npz-heights-1e308",
            "m.npz",
            lambda d: np.savez(d / "m.npz", heightmap_m=np.full((5, 5), 1e308), resolution_m=1.0),
        ),
        (
            "npz-both",
            "m.npz",
            lambda d: np.savez(
                d / "m.npz",
                heightmap_m=np.zeros((5, 5)),
                occupancy=np.zeros((5, 5)),
                resolution_m=1.0,
            ),
        ),
        (
            "npz-zres-zero",
            "m.npz",
            lambda d: np.savez(
                d / "m.npz", occupancy=np.zeros((5, 5, 3)), resolution_m=1.0, z_resolution_m=0.0
            ),
        ),
        (
            "npz-1km-cells",
            "m.npz",
            lambda d: np.savez(d / "m.npz", occupancy=np.zeros((50, 50)), resolution_m=1000.0),
        ),
        ("png-bomb", "m.png", lambda d: png_header_bomb(d / "m.png", 100_000, 100_000)),
        ("png-bomb-pillow", "m.png", lambda d: png_header_bomb(d / "m.png", 15_000, 15_000)),
        ("png-zero", "m.png", lambda d: png_header_bomb(d / "m.png", 0, 0)),
        (
            "png-truncated",
            "m.png",
            lambda d: (d / "m.png").write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00"),
        ),
        ("png-garbage", "m.png", lambda d: (d / "m.png").write_bytes(bytes(range(256)) * 4)),
        ("mesh-1e7", "m.obj", lambda d: wide_mesh_obj(d / "m.obj", 1e7)),
        ("mesh-1e308", "m.obj", lambda d: wide_mesh_obj(d / "m.obj", 1e308)),
        (
            "mesh-nan",
            "m.obj",
            lambda d: (d / "m.obj").write_text("v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n"),
        ),
        ("mesh-empty", "m.obj", lambda d: (d / "m.obj").write_text("")),
        (
            "mesh-open",
            "m.obj",
            lambda d: (d / "m.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
        ),
        (
            "mesh-garbage-stl",
            "m.stl",
            lambda d: (d / "m.stl").write_bytes(b"\x00" * 80 + b"\xff\xff\xff\x7f"),
        ),
        (
            "mesh-bad-faces",
            "m.obj",
            lambda d: (d / "m.obj").write_text("v 0 0 0\nf 1 2 99999999\n"),
        ),
        ("unknown-suffix", "m.tif2", lambda d: (d / "m.tif2").write_bytes(b"x")),
        ("tif-garbage", "m.tif", lambda d: (d / "m.tif").write_bytes(b"II*\x00" + bytes(200))),
        ("tif-no-crs", "m.tif", lambda d: _tif(d / "m.tif", (50, 50), crs=None)),
        (
            "tif-huge-sparse",
            "m.tif",
            lambda d: _tif(d / "m.tif", (200_000, 200_000), crs="EPSG:32632"),
        ),
        (
            "asc-huge-header",
            "m.asc",
            lambda d: (d / "m.asc").write_text(
                "ncols 1000000\nnrows 1000000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n"
            ),
        ),
        (
            "asc-nan",
            "m.asc",
            lambda d: (d / "m.asc").write_text(
                "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize nan\n1 2\n3 4\n"
            ),
        ),
        ("las-garbage", "m.las", lambda d: (d / "m.las").write_bytes(b"LASF" + bytes(400))),
        ("laz-empty", "m.laz", lambda d: (d / "m.laz").write_bytes(b"")),
        (
            "osm-garbage",
            "m.osm",
            lambda d: (d / "m.osm").write_text("<osm><way id='1'><nd ref='99'/></way>" * 3),
        ),
        ("osm-billion-laughs", "m.osm", lambda d: (d / "m.osm").write_text(_LAUGHS)),
        ("long-name", "n" * 300 + ".npy", lambda d: None),
        (
            "movingai-bomb",
            "m.map",
            lambda d: (d / "m.map").write_text("type octile\nheight 1000000\nwidth 1000000\nmap\n"),
        ),
        (
            "movingai-ragged",
            "m.map",
            lambda d: (d / "m.map").write_text("type octile\nheight 3\nwidth 3\nmap\n...\n..\n"),
        ),
        ("movingai-garbage", "m.map", lambda d: (d / "m.map").write_bytes(bytes(range(256)) * 4)),
        (
            "movingai-symbols",
            "m.map",
            lambda d: (d / "m.map").write_text("type octile\nheight 2\nwidth 2\nmap\n.\x00\n..\n"),
        ),
    ]
    for label, name, make in files:
        yield Case(f"map:{label}", "map", (*info, name), makers=(make,))
        if label in LEGIT_LARGE_MAPS:
            continue  # within the budget: planning on it is real work, not a hostile input
        yield Case(
            f"map-plan:{label}",
            "map",
            (*plan, name, "--start", "1,1", "--target", "3,3"),
            makers=(make,),
        )
    builtins = [
        "city-block?size=100000", "random?size=20000&resolution=0.5", "random?fill=1&size=5000",
        "random?fill=0.9&size=1000", "city-block?size=1e308", "city-block?size=nan",
        "city-block?size=inf", "city-block?size=-1", "city-block?resolution=1e-300",
        "city-block?resolution=0", "city-block?seed=" + "9" * 50, "city-block?seed=-1",
        "city-block?seed=1.5", "random?fill=0", "random?fill=nan", "city-block?nope=1",
        "city-block?size", "city-block?size=10&size=20", "city-block?&&&", "nope",
        "city-block?size=" + HUGE_DIGITS, "city-block?size=100&resolution=1e-6",
        "city-block?size=20000&resolution=10",
    ]  # fmt: skip
    for spec in builtins:
        yield Case(f"builtin:{spec[:40]}", "map", (*info, f"builtin:{spec}"))
    yield Case(
        "builtin-plan:long-legs",
        "map",
        ("plan", "--map", "builtin:city-block?size=20000&resolution=10", "--start", "5,5",
         "--target", "19990,19990", "--max-alt", "200"),
        time_limit_s=LEGIT_LARGE_TIME_S,
    )  # fmt: skip
    yield Case(
        "map-info:png-11000-square",
        "map",
        (*info, "big.png"),
        makers=(lambda d: sparse_png(d / "big.png", 11_000, 11_000),),
        time_limit_s=LEGIT_LARGE_TIME_S,
        memory_limit_mb=LEGIT_LARGE_MEMORY_MB,
    )
    for flag_value in ("1e-6", "0", "nan", "inf", "-1", "1e308", HUGE_DIGITS):
        yield Case(
            f"map:--resolution={flag_value[:12]}",
            "map",
            (*info, "builtin:city-block?size=100", "--resolution", flag_value),
        )


_LAUGHS = (
    '<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
    + "".join(
        f'<!ENTITY lol{i} "{("&lol" + (str(i - 1) if i > 1 else "") + ";") * 10}">'
        for i in range(1, 10)
    )
    + ']><osm version="0.6"><node id="1" lat="0" lon="0"><tag k="x" v="&lol9;"/></node></osm>'
)
"""The billion-laughs XML entity bomb (a few hundred bytes, gigabytes if expanded)."""


def _tif(path: Path, shape: tuple[int, int], crs: str | None) -> None:
    """A GeoTIFF of ``shape`` pixels: tiled and compressed, with only one tile written (sparse)."""
    import rasterio
    from rasterio.transform import from_origin
    from rasterio.windows import Window

    profile = {
        "driver": "GTiff", "width": shape[1], "height": shape[0], "count": 1, "dtype": "float32",
        "crs": crs, "transform": from_origin(500_000, 5_300_000, 1.0, 1.0), "tiled": True,
        "compress": "deflate", "sparse_ok": True, "BIGTIFF": "YES",
    }  # fmt: skip
    with rasterio.open(path, "w", **profile) as out:
        out.write(np.zeros((1, 16, 16), dtype=np.float32), window=Window(0, 0, 16, 16))


def _cli_cases() -> Iterator[Case]:
    base = ["plan", "--map", BASE_MAP, *BASE_ARGS]
    options = ["--height", "--radius", "--vertical-clearance", "--max-alt", "--max-climb", "--step"]
    for option in options:
        for value in CLI_VALUES:
            yield Case(f"cli:{option}={value[:12]}", "cli", (*base, option, value))
    points = [
        "nan,nan",
        "inf,0",
        "1e308,1e308",
        "1e7,1e7",
        "-5,-5",
        "1,2,3,4",
        "1",
        "a,b",
        HUGE_DIGITS + ",1",
        "",
    ]
    for point in points:
        yield Case(
            f"cli:--start={point[:12]}",
            "cli",
            ("plan", "--map", BASE_MAP, "--start", point, "--target", "110,110"),
        )
        yield Case(
            f"cli:--target={point[:12]}",
            "cli",
            ("plan", "--map", BASE_MAP, "--start", "5,5", "--target", point),
        )
    origins = [
        "91,0,0",
        "0,181,0",
        "0,0,1e308",
        "nan,0,0",
        "0,0,-1e308",
        "47,8",
        "47,8,inf",
        "0,0," + HUGE_DIGITS,
    ]
    for origin in origins:
        args = (
            "plan",
            "--map",
            BASE_MAP,
            "--start",
            "5,5",
            "--target",
            "110,110",
            "--origin",
            origin,
            "-o",
            "o.plan",
        )
        yield Case(f"cli:--origin={origin[:14]}", "cli", args)
    outputs = ["n" * 300 + ".plan", "nodir/x.plan", "x.unknown", "x", ".plan", "/", "x.json/"]
    for out in outputs:
        yield Case(f"cli:-o={out[:14]}", "cli", (*base, "-o", out))
    yield Case("cli:--max-cells=0", "cli", (*base, "--max-cells", "0"))
    yield Case("cli:--max-cells=x", "cli", (*base, "--max-cells", "x"))
    yield Case("cli:unknown-option", "cli", (*base, "--frobnicate"))
    yield Case("cli:unknown-command", "cli", ("fly",))


def build_corpus(base: BaseFiles, seed: int = 0) -> list[Case]:
    """Every case, in a fixed order (the same ``seed`` gives the same corpus).

    Each reader draws from its own random stream, so a field added to one base file (a new key in
    the path JSON) does not reshuffle the cases of every reader after it."""

    def rng_for(reader: str) -> np.random.Generator:
        return np.random.default_rng([seed, zlib.crc32(reader.encode())])

    cases: list[Case] = []
    cases += _json_cases(
        "plan", base.plan, "m.plan", ["export", "m.plan", "-o", "out.geojson"], rng_for("plan"), 1
    )
    cases += list(
        _json_cases(
            "geojson",
            base.geojson,
            "m.geojson",
            ["export", "m.geojson", "-o", "out.plan"],
            rng_for("geojson"),
            1,
        )
    )[::3]
    rng = rng_for("path")
    cases += _json_cases(
        "path", base.path_json, "p.json", ["export", "p.json", "-o", "out.plan"], rng, 2
    )
    cases += [
        Case(
            c.name.replace("path:", "path-render:", 1),
            "path",
            ("render", "p.json", "-o", "out.png"),
            c.files,
            c.makers,
        )
        for c in _json_cases("path", base.path_json, "p.json", [], rng, 1)
    ][::3]
    cases += _wpl_cases(base.waypoints, rng_for("waypoints"), 2)
    cases += _toml_cases(base.scenario, rng_for("scenario"), 3)
    cases += _map_cases()
    cases += _cli_cases()
    from hostile_inputs.files_and_flags import file_and_flag_cases

    cases += file_and_flag_cases(base)
    cases += _path_specials(base.path_json)
    cases += _geojson_specials(base.geojson)
    cases += _mavproxy_text_cases()
    from hostile_inputs.geodata import geodata_cases

    cases += geodata_cases()
    return cases


def _path_specials(text: str) -> Iterator[Case]:
    def variant(
        label: str, change: Callable[[dict[str, Any]], None], argv: tuple[str, ...]
    ) -> Case:
        copy = json.loads(text)
        change(copy)
        return Case(f"path:{label}", "path", argv, {"p.json": json.dumps(copy).encode()})

    far = [[1e7, 1e7, 35.0]]
    for argv in (("export", "p.json", "-o", "out.plan"), ("render", "p.json", "-o", "out.png")):
        yield variant(
            f"single-far-waypoint:{argv[0]}",
            lambda d: d.update(waypoints=far, start=far[0], target=far[0]),
            argv,
        )
        yield variant(
            f"map-bomb:{argv[0]}",
            lambda d: d["map"].update(source="builtin:city-block?size=100000"),
            argv,
        )
        yield variant(
            f"long-map-name:{argv[0]}", lambda d: d["map"].update(source="m" * 5000 + ".npz"), argv
        )
        yield variant(
            f"million-waypoints:{argv[0]}",
            lambda d: d.update(waypoints=[[5.0, 5.0, 35.0]] * 1_000_000),
            argv,
        )
    yield variant(
        "origin-alt-1e308",
        lambda d: d["origin"].update(alt_amsl_m=1e308),
        ("export", "p.json", "-o", "out.plan"),
    )
    yield variant(
        "waypoint-1e308",
        lambda d: d["waypoints"].__setitem__(0, [1e308, 1e308, 35.0]),
        ("export", "p.json", "-o", "out.plan"),
    )
    yield variant(
        "altitude-1e308",
        lambda d: d["waypoints"].__setitem__(0, [5.0, 5.0, 1e308]),
        ("export", "p.json", "-o", "out.plan"),
    )


def _geojson_specials(text: str) -> Iterator[Case]:
    """Damage the first item feature's properties (a found crash: an unhashable list name)."""
    doc = json.loads(text)
    first = next(
        i for i, f in enumerate(doc["features"]) if (f.get("properties") or {}).get("list")
    )
    argv = ("export", "m.geojson", "-o", "out.plan")
    for label, value in (("list-not-a-string", "[]"), ("list-unknown", '"other"')):
        where = ("features", first, "properties", "list")
        yield Case(
            f"geojson:{label}", "geojson", argv, {"m.geojson": _json_with(doc, where, value)}
        )


def _mavproxy_text_cases() -> Iterator[Case]:
    """MAVProxy's fence-point and rally text files (``.txt``, read by content)."""
    argv = ("export", "f.txt", "-o", "out.plan")
    bodies = {
        "fence-1e308": "47.39 8.54\n1e308 8.54\n47.40 8.55\n47.39 8.56\n",
        "fence-nan": "47.39 8.54\nnan nan\n47.40 8.55\n",
        "fence-100k": "".join(f"47.{i % 1000:03d} 8.54\n" for i in range(100_000)),
        "fence-huge-digits": f"47.39 8.54\n{HUGE_DIGITS} 8.54\n47.40 8.55\n",
        "rally-1e308": "RALLY 47.39 8.54 1e308 40 0 0\n",
        "rally-garbage": "RALLY x y z\n",
        "rally-50k": "".join("RALLY 47.39 8.54 30 40 0 0\n" for _ in range(50_000)),
    }
    for label, body in bodies.items():
        yield Case(f"mavproxy-text:{label}", "mavproxy-text", argv, {"f.txt": body.encode()})
