"""One hostile input (:class:`Case`) and the valid files the mutations start from.

Apart from :mod:`hostile_inputs.corpus`, so the case families it gathers
(:mod:`hostile_inputs.files_and_flags`, :mod:`hostile_inputs.geodata`) build on these without
importing the corpus that imports them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["BASE_ARGS", "BASE_MAP", "BaseFiles", "Case", "make_base_files"]

BASE_MAP = "builtin:city-block?size=120"
BASE_ARGS = [
    *("--start", "5,5", "--target", "110,110", "--origin", "47.39,8.54,488"),
    # The band plan's path file: the tokens of every case come from one generator, so the
    # regression cases keep their names only while the base files keep their fields.
    *("--cost", "length"),
]


@dataclass(frozen=True)
class Case:
    """One hostile input: files to create in an empty directory, and the CLI argv to run there."""

    name: str
    reader: str
    argv: tuple[str, ...]
    files: dict[str, bytes] = field(default_factory=dict, compare=False, hash=False)
    makers: tuple[Callable[[Path], object], ...] = field(default=(), compare=False, hash=False)
    """Functions that write large or binary files into the case directory."""
    time_limit_s: float | None = None
    """A stated longer limit for a legitimately large input (None: the bench's default)."""
    memory_limit_mb: float | None = None
    """A stated larger peak memory for a legitimately large input (None: the bench's default)."""
    expect_stderr: tuple[str, ...] = ()
    """Text the case's stderr must hold (a reader's account of what it dropped): without it the
    case fails, however it ends, because something would have been dropped silently."""

    def materialise(self, directory: Path) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        for name, data in self.files.items():
            (directory / name).write_bytes(data)
        for make in self.makers:
            make(directory)


@dataclass(frozen=True)
class BaseFiles:
    """Valid files the mutations start from (what ``scoutgcs plan`` writes for a small city)."""

    plan: str
    waypoints: str
    geojson: str
    path_json: str
    scenario: str


def make_base_files(directory: Path, run: Callable[[list[str]], int]) -> BaseFiles:
    """Plan a small mission with ``run`` (the CLI's ``main``) and read back what it wrote."""
    directory.mkdir(parents=True, exist_ok=True)
    outs = ["m.plan", "m.waypoints", "m.geojson", "p.json"]
    argv = ["plan", "--map", BASE_MAP, *BASE_ARGS]
    for out in outs:
        argv += ["-o", str(directory / out)]
    code = run(argv)
    if code != 0:
        raise RuntimeError(f"planning the base mission failed with exit code {code}")
    text = {out: (directory / out).read_text(encoding="utf-8") for out in outs}
    scenario = (
        f'[map]\nsource = "{BASE_MAP}"\n[start]\nx = 5\ny = 5\n[target]\nx = 110\ny = 110\n'
        "[vehicle]\nradius_m = 1.0\nmax_alt_m = 120\n[planner]\nsample_spacing_m = 1.0\n"
        "scout_height_m = 35\n[origin]\nlat_deg = 47.39\nlon_deg = 8.54\nalt_amsl_m = 488\n"
        '[mission]\nspeed_m_s = 5\nend = "land"\n'
    )
    return BaseFiles(
        text["m.plan"], text["m.waypoints"], text["m.geojson"], text["p.json"], scenario
    )
