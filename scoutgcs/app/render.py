"""Pictures of a plan: the map from above, a 3D view over the buildings, the altitude profile.

The only module that imports matplotlib (the Agg backend, so it works headless). It draws plain
arrays handed to it in a :class:`PlanPicture`, so it knows nothing of how they were made.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from scoutgcs.atomic import write_atomically
from scoutgcs.errors import InputError
from scoutgcs.trajectory import FloatArray, GridSpec, cumulative_distance_m

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from mpl_toolkits.mplot3d import Axes3D

# Largest number of cells per side drawn in the 3D view (the surface is decimated beyond this).
MAX_SURFACE_CELLS = 160
# Colours per path label; unknown labels cycle through the rest.
PATH_STYLES: dict[str, dict[str, Any]] = {
    "default": {"color": "#d62728", "linewidth": 2.2},
    "seed": {"color": "#1f77b4", "linewidth": 1.6, "linestyle": "--"},
}
FALLBACK_COLOURS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2")


@dataclass(frozen=True)
class AltitudeProfile:
    """Altitude limits along one path: distance from the start, floor and ceiling (metres)."""

    distance_m: FloatArray
    floor_m: FloatArray
    ceiling_m: float
    scout_height_m: float


@dataclass(frozen=True)
class PlanPicture:
    """Everything a plan picture shows. Paths are (N, 3) local ENU metres, keyed by a label."""

    grid: GridSpec
    heightmap_m: FloatArray
    inflated: NDArray[np.bool_] | None
    paths: dict[str, FloatArray]
    start_m: tuple[float, float, float]
    target_m: tuple[float, float, float]
    profile: AltitudeProfile | None = None
    title: str = ""
    notes: dict[str, str] = field(default_factory=dict)


def _style(label: str, index: int) -> dict[str, Any]:
    if label in PATH_STYLES:
        return dict(PATH_STYLES[label])
    return {"color": FALLBACK_COLOURS[index % len(FALLBACK_COLOURS)], "linewidth": 1.6}


def _finite_heights(heightmap_m: FloatArray) -> FloatArray:
    """Heights with unbounded (2D) obstacles drawn at a visible, finite height."""
    hm = np.asarray(heightmap_m, dtype=np.float64)
    finite = hm[np.isfinite(hm)]
    top = float(finite.max()) if finite.size else 0.0
    wall = max(top, 10.0) * 1.2 if top > 0 else 50.0
    return np.where(np.isfinite(hm), hm, wall)


def _draw_map(ax: Axes, pic: PlanPicture) -> None:
    import matplotlib.colors as mcolors

    x0, y0, x1, y1 = pic.grid.bounds_m
    heights = _finite_heights(pic.heightmap_m)
    shown = np.ma.masked_where(heights <= 0, heights)
    cmap = mcolors.LinearSegmentedColormap.from_list("buildings", ["#c9c9c9", "#3a3a3a"])
    # imshow wants [row, col] = [y, x] with origin at the bottom: transpose our [ix, iy] arrays.
    image = ax.imshow(
        shown.T, origin="lower", extent=(x0, x1, y0, y1), cmap=cmap, interpolation="nearest"
    )
    if pic.inflated is not None:
        margin = np.asarray(pic.inflated) & (np.asarray(pic.heightmap_m) <= 0)
        overlay = np.ma.masked_where(~margin, np.ones(margin.shape))
        ax.imshow(
            overlay.T,
            origin="lower",
            extent=(x0, x1, y0, y1),
            cmap=mcolors.ListedColormap(["#f4a582"]),
            alpha=0.55,
            interpolation="nearest",
        )
    for i, (label, pts) in enumerate(pic.paths.items()):
        p = np.asarray(pts)
        ax.plot(p[:, 0], p[:, 1], label=f"{label} path", **_style(label, i))
        if label == "default":
            ax.plot(p[:, 0], p[:, 1], "o", ms=3.5, color=_style(label, i)["color"])
        elif not np.allclose(p[-1, :2], pic.target_m[:2]):
            # A path that stalled or collided: mark where it gave up.
            ax.plot(
                p[-1, 0],
                p[-1, 1],
                marker="X",
                ms=11,
                color=_style(label, i)["color"],
                mec="k",
                ls="",
                label=f"{label} stopped",
            )
    ax.plot(*pic.start_m[:2], marker="^", ms=11, color="#2ca02c", mec="k", ls="", label="start")
    ax.plot(*pic.target_m[:2], marker="*", ms=15, color="#ffbf00", mec="k", ls="", label="target")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("east x [m]")
    ax.set_ylabel("north y [m]")
    ax.set_aspect("equal")
    ax.set_title("Map from above (grey: obstacles by height, orange: keep-out margin)")
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    fig = ax.figure
    fig.colorbar(image, ax=ax, shrink=0.7, label="obstacle height [m]")


def _draw_3d(ax: Axes3D, pic: PlanPicture) -> None:
    heights = _finite_heights(pic.heightmap_m)
    nx, ny = heights.shape
    step = max(1, math.ceil(max(nx, ny) / MAX_SURFACE_CELLS))
    # Max-pool so thin towers survive the decimation.
    px, py = (nx // step) * step, (ny // step) * step
    pooled = heights[:px, :py].reshape(px // step, step, py // step, step).max(axis=(1, 3))
    xs = pic.grid.origin_m[0] + (np.arange(pooled.shape[0]) + 0.5) * step * pic.grid.resolution_m
    ys = pic.grid.origin_m[1] + (np.arange(pooled.shape[1]) + 0.5) * step * pic.grid.resolution_m
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    ax.plot_surface(
        gx, gy, pooled, cmap="Greys", linewidth=0, antialiased=False, alpha=0.55, vmin=-20
    )
    # Paths and markers are drawn over the buildings (computed_zorder is off): a flight hidden
    # behind a tower says nothing.
    for i, (label, pts) in enumerate(pic.paths.items()):
        p = np.asarray(pts)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label=label, zorder=3, **_style(label, i))
    ax.scatter(*pic.start_m, marker="^", s=80, color="#2ca02c", edgecolors="k", zorder=4)
    ax.scatter(*pic.target_m, marker="*", s=160, color="#ffbf00", edgecolors="k", zorder=4)
    ax.set_xlabel("east x [m]")
    ax.set_ylabel("north y [m]")
    ax.set_zlabel("height z [m]")
    ax.set_title("3D view over the buildings")
    ax.view_init(elev=32, azim=-60)


def _draw_profile(ax: Axes, pic: PlanPicture) -> None:
    for i, (label, pts) in enumerate(pic.paths.items()):
        p = np.asarray(pts)
        ax.plot(
            cumulative_distance_m(p[:, :2]), p[:, 2], label=f"{label} altitude", **_style(label, i)
        )
    prof = pic.profile
    if prof is not None:
        ax.fill_between(
            prof.distance_m,
            0,
            prof.floor_m,
            color="#7f7f7f",
            alpha=0.45,
            step="mid",
            label="floor (ground / overflown obstacle + clearance)",
        )
        ax.axhline(
            prof.ceiling_m, color="#9467bd", ls=":", lw=1.2, label=f"ceiling {prof.ceiling_m:g} m"
        )
        ax.axhline(
            prof.scout_height_m,
            color="#2ca02c",
            ls="--",
            lw=1.2,
            label=f"scouting height h = {prof.scout_height_m:g} m",
        )
        ax.set_ylim(0, prof.ceiling_m * 1.08)
    ax.set_xlabel("distance along path [m]")
    ax.set_ylabel("height above ground [m]")
    ax.set_title("Altitude profile")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.85)


def render_plan(pic: PlanPicture, out_png: str | Path) -> Path:
    """Draw the three views into one PNG, written atomically; returns the path written."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    out = Path(out_png)
    if out.suffix.lower() != ".png":
        raise InputError(
            f"{out}: pictures are written as .png, got suffix {out.suffix or '(none)'!r}"
        )
    if not pic.paths:
        raise InputError("nothing to draw: no path was given")
    fig = plt.figure(figsize=(15, 8.5), dpi=110)
    grid = fig.add_gridspec(2, 2, width_ratios=(1.15, 1.0), height_ratios=(1.0, 0.8))
    _draw_map(fig.add_subplot(grid[:, 0]), pic)
    _draw_3d(fig.add_subplot(grid[0, 1], projection="3d", computed_zorder=False), pic)
    _draw_profile(fig.add_subplot(grid[1, 1]), pic)
    return save_figure(fig, out, pic.title, pic.notes)


def save_figure(fig: Any, out: Path, title: str, notes: dict[str, str]) -> Path:
    """Title, a line of notes at the foot, then the PNG written atomically; closes ``fig``."""
    import matplotlib.pyplot as plt

    if title:
        fig.suptitle(title, fontsize=13)
    if notes:
        fig.text(
            0.01,
            0.005,
            "   ".join(f"{k}: {v}" for k, v in notes.items()),
            fontsize=8.5,
            family="monospace",
        )
    fig.tight_layout(rect=(0, 0.02, 1, 0.97))
    try:
        write_atomically(out, lambda tmp: fig.savefig(tmp, format="png"))
    finally:
        plt.close(fig)
    return out
