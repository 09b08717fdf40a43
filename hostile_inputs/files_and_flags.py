"""Hostile files and flag values: FIFOs and devices as inputs, an output over its input, text in
the wrong encoding, and every range-checked numeric flag at nan, inf, 1e308 and 1e-9.

Each case is judged like the rest of the corpus (one line, an exit code of the contract, bounded
time and memory); none may block (a FIFO has no writer), none may harm an input.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator
from pathlib import Path

from hostile_inputs.case import BASE_ARGS, BASE_MAP, BaseFiles, Case

FLAG_VALUES = ("nan", "inf", "1e308", "1e-9")
SURVEY_ARGS = ("--area", "10,10;110,10;110,110;10,110", "--start", "5,5")
DEVICE = os.devnull


def _fifo(name: str) -> Callable[[Path], object]:
    return lambda d: os.mkfifo(d / name)


def _link(target: str, name: str, hard: bool = False) -> Callable[[Path], object]:
    def make(d: Path) -> None:
        (os.link if hard else os.symlink)(d / target, d / name)

    return make


def fifo_cases() -> Iterator[Case]:
    """Every kind of file input as a FIFO nobody writes to: refused from stat, never opened."""
    plan = ("plan", "--map", BASE_MAP, *BASE_ARGS)
    inputs = {
        "scenario": ("s.toml", ("plan", "s.toml")),
        "mission": ("m.plan", ("export", "m.plan", "-o", "out.waypoints")),
        "waypoints": ("m.waypoints", ("render", "m.waypoints", "-o", "out.png")),
        "path": ("p.json", ("export", "p.json", "-o", "out.plan")),
        "map-geojson": ("b.geojson", ("map", "info", "b.geojson")),
        "map-osm": ("b.osm", ("plan", "--map", "b.osm", *BASE_ARGS)),
        "map-stl": ("c.stl", ("plan", "--map", "c.stl", *BASE_ARGS)),
        "map-npz": ("m.npz", ("map", "info", "m.npz")),
        "map-tif": ("d.tif", ("map", "info", "d.tif")),
        "ground": ("g.tif", (*plan, "--ground", "g.tif")),
        "area": (
            "a.geojson",
            ("survey", "--map", BASE_MAP, "--area", "a.geojson", "--start", "5,5"),
        ),
        "sites": ("s.geojson", (*plan, "--visit", "s.geojson")),
        "fleet": ("fleet.toml", ("upload", "--fleet", "fleet.toml")),
    }
    for kind, (name, argv) in inputs.items():
        yield Case(f"files:fifo-{kind}", "files", argv, makers=(_fifo(name),))
    devices = {
        "scenario": ("plan", DEVICE),
        "mission": ("export", DEVICE, "-o", "out.plan"),
        "path": ("render", DEVICE, "-o", "out.png"),
        "area": ("survey", "--map", BASE_MAP, "--area", DEVICE, "--start", "5,5"),
    }
    for kind, argv in devices.items():
        yield Case(f"files:device-{kind}", "files", argv)


def same_file_cases(base: BaseFiles) -> Iterator[Case]:
    """An output naming an input (directly, through a symbolic link, through a hard link)."""
    plan_file = {"m.plan": base.plan.encode()}
    yield Case("files:same-export", "files", ("export", "m.plan", "-o", "m.plan"), plan_file)
    yield Case(
        "files:same-export-symlink",
        "files",
        ("export", "link.plan", "-o", "m.plan"),
        plan_file,
        makers=(_link("m.plan", "link.plan"),),
    )
    yield Case(
        "files:same-export-hardlink",
        "files",
        ("export", "m.plan", "-o", "hard.geojson"),
        plan_file,
        makers=(_link("m.plan", "hard.geojson", hard=True),),
    )
    buildings = b'{"type": "FeatureCollection", "features": []}'
    yield Case(
        "files:same-plan-map",
        "files",
        ("plan", "--map", "b.geojson", "--start", "5,5", "--target", "9,9", "-o", "b.geojson"),
        {"b.geojson": buildings},
    )
    area = (
        b'{"type": "Polygon", "coordinates": [[[8.54, 47.39], [8.541, 47.39], [8.541, 47.391], '
        b"[8.54, 47.39]]]}"
    )
    yield Case(
        "files:same-survey-area",
        "files",
        (
            "survey",
            "--map",
            BASE_MAP,
            "--area",
            "a.geojson",
            "--start",
            "5,5",
            "--png",
            "a.geojson",
        ),
        {"a.geojson": area},
    )
    yield Case(
        "files:same-scenario-output",
        "files",
        ("plan", "s.toml", "-o", "s.toml"),
        {"s.toml": base.scenario.encode()},
    )
    yield Case(
        "files:same-render",
        "files",
        ("render", "p.json", "-o", "p.json"),
        {"p.json": base.path_json.encode()},
    )


def encoding_cases(base: BaseFiles) -> Iterator[Case]:
    """Mission, path and scenario text in encodings the readers do not take."""
    texts = {
        "m.plan": (base.plan, ("export", "m.plan", "-o", "out.waypoints")),
        "m.waypoints": (base.waypoints, ("export", "m.waypoints", "-o", "out.plan")),
        "p.json": (base.path_json, ("export", "p.json", "-o", "out.plan")),
        "s.toml": (base.scenario, ("plan", "s.toml")),
    }
    encodings: dict[str, Callable[[str], bytes]] = {
        "utf-16": lambda t: t.encode("utf-16"),
        "utf-32": lambda t: t.encode("utf-32"),
        "utf-8-bom": lambda t: b"\xef\xbb\xbf" + t.encode(),
        "latin-1-bytes": lambda t: t.replace("\n", "\n\xe9\xff", 1).encode("latin-1", "replace"),
        "nul-bytes": lambda t: t.replace("\n", "\n\0\0", 1).encode(),
        "crlf": lambda t: t.replace("\n", "\r\n").encode(),
        "cr-only": lambda t: t.replace("\n", "\r").encode(),
    }
    for name, (text, argv) in texts.items():
        for label, encode in encodings.items():
            yield Case(f"files:{name}-{label}", "files", argv, {name: encode(text)})


def numeric_flag_cases() -> Iterator[Case]:
    """Every range-checked numeric flag at nan, inf, 1e308 and 1e-9 on a command that takes it
    (``plan`` first, then ``survey``, then any other)."""
    from scoutgcs.cli import _leaf_parsers, build_parser
    from scoutgcs.cli.flag_ranges import NUMERIC_FLAG_RANGES

    runs = {
        "plan": ("plan", "--map", BASE_MAP, *BASE_ARGS),
        "survey": ("survey", "--map", BASE_MAP, *SURVEY_ARGS),
    }
    owner: dict[str, tuple[str, ...]] = {}
    for leaf in _leaf_parsers(build_parser()):
        words = tuple(leaf.prog.split()[1:])
        for action in leaf._actions:
            if action.dest not in NUMERIC_FLAG_RANGES or not action.option_strings:
                continue
            flag = action.option_strings[-1]
            rank = list(runs).index(words[0]) if words[0] in runs else len(runs)
            current = owner.get(flag)
            current_rank = (
                list(runs).index(current[0]) if current and current[0] in runs else len(runs)
            )
            if current is None or rank < current_rank:
                owner[flag] = runs.get(words[0], words)
    for flag, argv in sorted(owner.items()):
        for value in FLAG_VALUES:
            yield Case(f"flags:{argv[0]}:{flag}={value}", "flags", (*argv, f"{flag}={value}"))


def simulator_flag_cases() -> Iterator[Case]:
    """The simulators' numeric flags (checked by their commands, exit 3) at the same values, each
    run for a moment on an ephemeral port."""
    fake = ("fake-autopilot", "--listen", "udpin:127.0.0.1:0", "--quiet", "--duration", "0.05")
    proxy = (
        *("link-proxy", "--listen", "udpin:127.0.0.1:0", "--target", "udpout:127.0.0.1:9"),
        *("--duration", "0.05"),
    )
    flags = {
        fake: ("--latency", "--speedup", "--sysid", "--compid", "--seed", "--loss", "--duration"),
        proxy: ("--latency", "--jitter", "--bandwidth", "--seed", "--loss", "--duration"),
    }
    for argv, names in flags.items():
        for flag in names:
            for value in FLAG_VALUES:
                yield Case(f"flags:{argv[0]}:{flag}={value}", "flags", (*argv, f"{flag}={value}"))
    for value in ("nan", "inf", "1e308"):  # 1e-9 is a fine loss: the whole demo would run
        yield Case(f"flags:demo:--loss={value}", "flags", ("demo", f"--loss={value}"))


def file_and_flag_cases(base: BaseFiles) -> list[Case]:
    """The families of this module, in a fixed order."""
    return [
        *fifo_cases(),
        *same_file_cases(base),
        *encoding_cases(base),
        *numeric_flag_cases(),
        *simulator_flag_cases(),
    ]
