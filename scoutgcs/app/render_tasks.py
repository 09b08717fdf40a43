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
    from matplotlib.figure import Figure

VEHICLE_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
CELL_COLOURS = ("#fde0dd", "#e0f3db", "#deebf7", "#fff7bc", "#efedf5", "#fee6ce")


@dataclass(frozen=True)
class TaskFlightPicture:
    """One vehicle's (or sortie's) flight: (N, 3) local metres and which legs do the work."""

    label: str
    points_m: FloatArray
    work_leg: tuple[bool, ...]
    sites_m: FloatArray | None = None
    """Sites in visiting order (K, 2)."""
    site_labels: tuple[str, ...] = ()
    """Each site's number as the summary gives it (input order), in visiting order."""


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
    coverage_m: tuple[FloatArray, ...] = ()
    """Exterior rings of the ground the pictures see."""
    title: str = ""
    notes: dict[str, str] = field(default_factory=dict)
    ground_m: FloatArray | None = None
    """The map's ground ``[ix, iy]`` (local z) over terrain: shaded under the map, and the
    ground line of the profile."""


def _draw(ax: Axes, pic: TaskPicture) -> None:
    import matplotlib.colors as mcolors

    from scoutgcs.app.render import obstacle_colour_map, shade_relief

    x0, y0, x1, y1 = pic.grid.bounds_m
    if pic.ground_m is not None:
        shade_relief(ax, pic.ground_m, pic.grid)
    hm = np.asarray(pic.heightmap_m, dtype=np.float64)
    shown = np.ma.masked_where(~np.isfinite(hm) | (hm <= 0), hm)
    image = None
    if shown.count():
        image = ax.imshow(
            shown.T,
            origin="lower",
            extent=(x0, x1, y0, y1),
            cmap=obstacle_colour_map(),
            interpolation="nearest",
            vmin=0.0,
        )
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
    for k, ring in enumerate(pic.coverage_m):
        ax.fill(
            ring[:, 0],
            ring[:, 1],
            color="#80cdc1",
            alpha=0.25,
            label="picture coverage" if k == 0 else None,
        )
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
                ax.plot(sx, sy, "o", ms=11, color=colour, mec="k")
                label = flight.site_labels[k] if k < len(flight.site_labels) else str(k + 1)
                ax.annotate(label, (sx, sy), ha="center", va="center", fontsize=7, color="w")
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
    said = []
    if pic.too_tall is not None and np.asarray(pic.too_tall).any():
        said.append("black: too tall to overfly")
    if any(any(f.work_leg) for f in pic.flights):
        said.append("solid: camera on, dashed: transit")
    else:
        said.append("dashed: flight")
    if any(f.sites_m is not None for f in pic.flights):
        said.append("sites numbered as in the summary")
    ax.set_title("Task from above\n" + "; ".join(said), fontsize=10)
    # Below the map, outside it: inside, the legend would hide a site or part of a route.
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=4, fontsize=8, frameon=False)
    if image is not None:
        ax.figure.colorbar(image, ax=ax, shrink=0.6, label="obstacle height above ground [m]")


def _draw_profile(ax: Axes, pic: TaskPicture) -> None:
    """Each flight's altitude over its distance, with the ground and the obstacles under it."""
    from scoutgcs.trajectory import bilinear_at_m, cumulative_distance_m, resample_polyline

    hm = np.where(np.isfinite(pic.heightmap_m), pic.heightmap_m, np.nan)
    longest = 0.0
    for v, flight in enumerate(pic.flights):
        colour = VEHICLE_COLOURS[v % len(VEHICLE_COLOURS)]
        p = np.asarray(flight.points_m)
        d = cumulative_distance_m(p[:, :2])
        longest = max(longest, float(d[-1]))
        ax.plot(d, p[:, 2], color=colour, lw=1.4, label=f"{flight.label} altitude")
        samples = resample_polyline(p[:, :2], pic.grid.resolution_m / 2)
        ds = cumulative_distance_m(samples)
        cells = pic.grid.metres2cell(samples)
        ix = np.clip(cells[:, 0], 0, pic.grid.shape[0] - 1)
        iy = np.clip(cells[:, 1], 0, pic.grid.shape[1] - 1)
        ground = (
            np.zeros(len(samples))
            if pic.ground_m is None
            else bilinear_at_m(pic.ground_m, pic.grid, samples)
        )
        tops = ground + np.nan_to_num(hm[ix, iy], nan=0.0, posinf=0.0)
        if v == 0:
            ax.fill_between(ds, ground.min() - 5, ground, color="#c8a46e", alpha=0.6,
                            label="ground")  # fmt: skip
            ax.fill_between(ds, ground, tops, where=tops > ground, color="#bd0026", alpha=0.5,
                            step="mid", label="obstacles under the first flight")  # fmt: skip
    ax.set_xlim(0, max(longest, 1.0))
    ax.set_xlabel("distance along the flight [m]")
    ax.set_ylabel("altitude, local z [m]")
    ax.set_title("Altitude profile")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def draw_task(pic: TaskPicture) -> Figure:
    """The task's map from above and its altitude profile in one figure (the caller closes it)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    if not pic.flights:
        raise InputError("nothing to draw: no flight was given")
    fig = plt.figure(figsize=(10, 13), dpi=110, layout="constrained")
    grid = fig.add_gridspec(2, 1, height_ratios=(3.0, 1.0))
    _draw(fig.add_subplot(grid[0]), pic)
    _draw_profile(fig.add_subplot(grid[1]), pic)
    if pic.title:
        fig.suptitle(pic.title, fontsize=13)
    if pic.notes:
        notes = "   ".join(f"{k}: {v}" for k, v in pic.notes.items())
        fig.supxlabel(notes, fontsize=8.5, family="monospace", x=0.01, ha="left")
    return fig


def render_task(pic: TaskPicture, out_png: str | Path) -> Path:
    """Draw the task into one PNG, written atomically; returns the path written."""
    out = Path(out_png)
    if out.suffix.lower() != ".png":
        raise InputError(f"{out}: pictures are written as .png, got {out.suffix or '(none)'!r}")
    fig = draw_task(pic)  # selects the Agg backend before pyplot is imported
    import matplotlib.pyplot as plt

    try:
        write_atomically(out, lambda tmp: fig.savefig(tmp, format="png"))
    finally:
        plt.close(fig)
    return out
