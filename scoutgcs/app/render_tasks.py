"""Pictures of scouting tasks: the area, cells, lanes, picture coverage, site order, vehicles.

Like :mod:`scoutgcs.app.render`, it draws plain arrays handed to it in a :class:`TaskPicture`
(matplotlib, Agg backend), so it knows nothing of how they were planned.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from scoutgcs.atomic import write_atomically
from scoutgcs.errors import InputError
from scoutgcs.trajectory import FloatArray, GridSpec

if TYPE_CHECKING:
    from matplotlib.axes import Axes

VEHICLE_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
CELL_COLOURS = ("#fde0dd", "#e0f3db", "#deebf7", "#fff7bc", "#efedf5", "#fee6ce")
COVERAGE_COLOUR = "#80cdc1"
COVERAGE_ALPHA = 0.55


@dataclass(frozen=True)
class TaskFlightPicture:
    """One vehicle's (or sortie's) flight: (N, 3) local metres and which legs do the work."""

    label: str
    points_m: FloatArray
    work_leg: tuple[bool, ...]
    sites_m: FloatArray | None = None
    """Sites in visiting order (K, 2), numbered on the picture."""


@dataclass(frozen=True)
class TaskPicture:
    grid: GridSpec
    heightmap_m: FloatArray
    too_tall: NDArray[np.bool_] | None
    flights: tuple[TaskFlightPicture, ...]
    launches_m: tuple[tuple[float, float], ...]
    """Each vehicle's take-off and landing point."""
    area_m: FloatArray | None = None
    """Exterior ring (M, 2) of the survey area."""
    cells_m: tuple[FloatArray, ...] = ()
    """Each cell's lanes as the hull ring (M, 2) of their end points."""
    seen: NDArray[np.bool_] | None = None
    """Map cells the pictures see (on the ground or on the roof they photograph)."""
    title: str = ""
    notes: dict[str, str] = field(default_factory=dict)


def _draw(ax: Axes, pic: TaskPicture) -> None:
    import matplotlib.colors as mcolors

    x0, y0, x1, y1 = pic.grid.bounds_m
    hm = np.asarray(pic.heightmap_m, dtype=np.float64)
    shown = np.ma.masked_where(~np.isfinite(hm) | (hm <= 0), hm)
    cmap = mcolors.LinearSegmentedColormap.from_list("buildings", ["#e6e6e6", "#7a7a7a"])
    ax.imshow(shown.T, origin="lower", extent=(x0, x1, y0, y1), cmap=cmap, interpolation="nearest")
    if pic.too_tall is not None:
        tall = np.ma.masked_where(~np.asarray(pic.too_tall), np.ones(pic.too_tall.shape))
        ax.imshow(
            tall.T,
            origin="lower",
            extent=(x0, x1, y0, y1),
            cmap=mcolors.ListedColormap(["#222222"]),
            interpolation="nearest",
        )
    for i, ring in enumerate(pic.cells_m):
        ax.fill(ring[:, 0], ring[:, 1], color=CELL_COLOURS[i % len(CELL_COLOURS)], alpha=0.45)
    if pic.seen is not None and pic.seen.any():
        seen = np.ma.masked_where(~np.asarray(pic.seen), np.ones(pic.seen.shape))
        ax.imshow(
            seen.T,
            origin="lower",
            extent=(x0, x1, y0, y1),
            cmap=mcolors.ListedColormap([COVERAGE_COLOUR]),
            alpha=COVERAGE_ALPHA,
            interpolation="nearest",
        )
        # An image has no legend entry: an empty patch of its colour stands for it.
        ax.fill([], [], color=COVERAGE_COLOUR, alpha=COVERAGE_ALPHA, label="picture coverage")
    if pic.area_m is not None:
        ax.plot(pic.area_m[:, 0], pic.area_m[:, 1], color="#ffbf00", lw=2.2, label="area")
    for v, flight in enumerate(pic.flights):
        colour = VEHICLE_COLOURS[v % len(VEHICLE_COLOURS)]
        p = np.asarray(flight.points_m)
        for j in range(len(p) - 1):
            work = j < len(flight.work_leg) and flight.work_leg[j]
            ax.plot(
                p[j : j + 2, 0],
                p[j : j + 2, 1],
                color=colour,
                lw=1.4 if work else 0.9,
                ls="-" if work else "--",
                label=flight.label if j == 0 else None,
            )
        if flight.sites_m is not None:
            for k, (sx, sy) in enumerate(np.asarray(flight.sites_m)):
                ax.plot(sx, sy, "o", ms=9, color=colour, mec="k")
                ax.annotate(str(k + 1), (sx, sy), ha="center", va="center", fontsize=7, color="w")
    launches = np.asarray(pic.launches_m, dtype=np.float64).reshape(-1, 2)
    ax.plot(
        launches[:, 0],
        launches[:, 1],
        marker="^",
        ms=12,
        color="#2ca02c",
        mec="k",
        ls="",
        label="take-off" if len(launches) == 1 else "take-off points",
    )
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("east x [m]")
    ax.set_ylabel("north y [m]")
    ax.set_title("Task from above (black: too tall to overfly; solid: camera on, dashed: transit)")
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)


def render_task(pic: TaskPicture, out_png: str | Path) -> Path:
    """Draw the task into one PNG, written atomically; returns the path written."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    out = Path(out_png)
    if out.suffix.lower() != ".png":
        raise InputError(f"{out}: pictures are written as .png, got {out.suffix or '(none)'!r}")
    if not pic.flights:
        raise InputError("nothing to draw: no flight was given")
    fig = plt.figure(figsize=(10, 10), dpi=110, layout="constrained")
    _draw(fig.add_subplot(1, 1, 1), pic)
    if pic.title:
        fig.suptitle(pic.title, fontsize=13)
    if pic.notes:
        notes = "   ".join(f"{k}: {v}" for k, v in pic.notes.items())
        fig.supxlabel(notes, fontsize=8.5, family="monospace", x=0.01, ha="left")
    try:
        write_atomically(out, lambda tmp: fig.savefig(tmp, format="png"))
    finally:
        plt.close(fig)
    return out
