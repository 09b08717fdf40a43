"""Pictures of a plan: the map from above, a 3D view over the buildings, the altitude profile.

The only module that imports matplotlib (the Agg backend, so it works headless). It draws plain
arrays handed to it in a :class:`PlanPicture`, so it knows nothing of how they were made.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from scoutgcs.atomic import write_atomically
from scoutgcs.errors import InputError
from scoutgcs.trajectory import FloatArray, GridSpec, bilinear_at_m, cumulative_distance_m

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D

# Largest number of cells per side drawn in the 3D view (the surface is decimated beyond this).
MAX_SURFACE_CELLS = 160
# Colours per path label; unknown labels cycle through the rest.
PATH_STYLES: dict[str, dict[str, Any]] = {
    "default": {"color": "#d62728", "linewidth": 2.2},
    "seed": {"color": "#1f77b4", "linewidth": 1.6, "linestyle": "--"},
}
FALLBACK_COLOURS = ("#2ca02c", "#9467bd", "#8c564b", "#e377c2")
WALL_COLOUR = "#2b2b2b"
TERRAIN_COLOUR = "#c8a46e"
MARGIN_COLOUR = "#f4a582"
FENCE_COLOUR = "#7b3294"
START_COLOUR = "#2ca02c"
TARGET_COLOUR = "#ffbf00"
VIA_COLOUR = "#17becf"
MAX_MARKED_WAYPOINTS = 60
"""Waypoints are dotted on the map up to this many (a seed walk of hundreds would be a smear)."""


@dataclass(frozen=True)
class AltitudeProfile:
    """Altitude limits along one path: distance from the start, floor and ceiling (metres)."""

    distance_m: FloatArray
    floor_m: FloatArray
    ceiling_m: float
    scout_height_m: float
    ground_m: FloatArray | None = None
    """Over terrain: the ground (local z) under each sample; the limits are then local z too."""
    obstacle_top_m: FloatArray | None = None
    """Over terrain: ground plus the obstacle standing under each sample (local z)."""
    ceiling_profile_m: FloatArray | None = None
    """Over terrain: the ceiling above ground at each sample, as local z."""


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
    via_m: tuple[tuple[float, float], ...] = ()
    fence_boundary_m: FloatArray | None = None
    """The geofence polygon to stay inside (K, 2) ENU metres; None: no fence drawn."""
    fence_exclusions_m: tuple[FloatArray, ...] = ()
    ground_m: FloatArray | None = None
    """The map's ground ``[ix, iy]`` (local z) over terrain; the map view shades its relief."""


def _style(label: str, index: int) -> dict[str, Any]:
    if label in PATH_STYLES:
        return dict(PATH_STYLES[label])
    return {"color": FALLBACK_COLOURS[index % len(FALLBACK_COLOURS)], "linewidth": 1.6}


def _walls(heightmap_m: FloatArray) -> NDArray[np.bool_]:
    """Columns of unbounded height (a 2D map's obstacles): walls, never overflown."""
    return np.asarray(np.isinf(np.asarray(heightmap_m, dtype=np.float64)))


def _finite_heights(heightmap_m: FloatArray) -> FloatArray:
    """Heights with walls at ground level: they are drawn as footprints, not as towers."""
    hm = np.asarray(heightmap_m, dtype=np.float64)
    return np.where(np.isfinite(hm), hm, 0.0)


def _marker(ax: Any, xy: Sequence[float], **style: Any) -> None:
    """A point marker that stays whole at the map edge (not clipped by the axes)."""
    ax.plot(*xy[:2], ls="", clip_on=False, zorder=5, **style)


def _draw_map(ax: Axes, pic: PlanPicture) -> None:
    import matplotlib.colors as mcolors
    from matplotlib.patches import Patch

    x0, y0, x1, y1 = pic.grid.bounds_m
    if pic.ground_m is not None:
        shade_relief(ax, pic.ground_m, pic.grid)
    extent = (x0, x1, y0, y1)
    heights = _finite_heights(pic.heightmap_m)
    walls = _walls(pic.heightmap_m)
    extra: list[Any] = []
    image = None
    # imshow wants [row, col] = [y, x] with origin at the bottom: transpose our [ix, iy] arrays.
    if np.any(heights > 0):
        shown = np.ma.masked_where(heights <= 0, heights)
        image = ax.imshow(
            shown.T,
            origin="lower",
            extent=extent,
            cmap=obstacle_colour_map(),
            interpolation="nearest",
            vmin=0.0,
        )
    if walls.any():
        ax.imshow(
            np.ma.masked_where(~walls, np.ones(walls.shape)).T,
            origin="lower",
            extent=extent,
            cmap=mcolors.ListedColormap([WALL_COLOUR]),
            interpolation="nearest",
        )
        extra.append(Patch(color=WALL_COLOUR, label="wall (2D map: unbounded height)"))
    if pic.inflated is not None:
        margin = np.asarray(pic.inflated) & (np.asarray(pic.heightmap_m) <= 0)
        overlay = np.ma.masked_where(~margin, np.ones(margin.shape))
        ax.imshow(
            overlay.T,
            origin="lower",
            extent=extent,
            cmap=mcolors.ListedColormap([MARGIN_COLOUR]),
            alpha=0.55,
            interpolation="nearest",
        )
        extra.append(Patch(color=MARGIN_COLOUR, alpha=0.55, label="keep-out margin (radius)"))
    if pic.fence_boundary_m is not None:
        _polygon(ax, pic.fence_boundary_m, FENCE_COLOUR, "geofence (stay inside)")
    for i, outline in enumerate(pic.fence_exclusions_m):
        _polygon(ax, outline, FENCE_COLOUR, "geofence exclusion" if i == 0 else None, ls=":")
    for i, (label, pts) in enumerate(pic.paths.items()):
        p = np.asarray(pts)
        style = _style(label, i)
        ax.plot(p[:, 0], p[:, 1], label=f"{label} path", **style)
        if np.allclose(p[-1, :2], pic.target_m[:2]):
            if len(p) <= MAX_MARKED_WAYPOINTS:
                ax.plot(p[1:-1, 0], p[1:-1, 1], "o", ms=3.5, color=style["color"])
        else:
            # A path that stalled or collided: mark where it gave up.
            _marker(ax, p[-1], marker="X", ms=11, color=style["color"], mec="k",
                    label=f"{label} stopped")  # fmt: skip
    _marker(ax, pic.start_m, marker="^", ms=11, color=START_COLOUR, mec="k", label="start")
    _marker(ax, pic.target_m, marker="*", ms=15, color=TARGET_COLOUR, mec="k", label="target")
    for i, via in enumerate(pic.via_m):
        _marker(ax, via, marker="D", ms=8, color=VIA_COLOUR, mec="k",
                label="via point" if i == 0 else None)  # fmt: skip
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel("east x [m]")
    ax.set_ylabel("north y [m]")
    ax.set_aspect("equal")
    ax.set_title("Map from above")
    handles, _ = ax.get_legend_handles_labels()
    # Below the map, outside it: a legend inside would hide part of the flight.
    ax.legend(
        handles=[*handles, *extra],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.09),
        ncol=3,
        fontsize=8,
        frameon=False,
    )
    if image is not None:
        ax.figure.colorbar(image, ax=ax, shrink=0.7, label="obstacle height [m]")


def obstacle_colour_map() -> Any:
    """The obstacles' own colour scale (warm), kept apart from the hillshade's greys."""
    import matplotlib.colors as mcolors

    from scoutgcs.config import OBSTACLE_COLOUR_RAMP

    return mcolors.LinearSegmentedColormap.from_list("obstacles", list(OBSTACLE_COLOUR_RAMP))


def _pool(values: FloatArray, step: int, how: str) -> FloatArray:
    """Decimate a per-cell field by blocks of ``step`` cells: ``max`` keeps thin towers."""
    nx, ny = values.shape
    px, py = (nx // step) * step, (ny // step) * step
    blocks = np.asarray(values, dtype=np.float64)[:px, :py].reshape(
        px // step, step, py // step, step
    )
    pooled: FloatArray = blocks.max(axis=(1, 3)) if how == "max" else blocks.mean(axis=(1, 3))
    return pooled


def _polygon(
    ax: Axes, vertices_m: FloatArray, colour: str, label: str | None, ls: str = "--"
) -> None:
    ring = np.vstack([vertices_m, vertices_m[:1]])
    ax.plot(ring[:, 0], ring[:, 1], color=colour, lw=1.3, ls=ls, label=label)


def _draw_3d(ax: Axes3D, pic: PlanPicture) -> None:
    heights = _finite_heights(pic.heightmap_m)
    walls = _walls(pic.heightmap_m)
    nx, ny = heights.shape
    step = max(1, math.ceil(max(nx, ny) / MAX_SURFACE_CELLS))
    pooled = _pool(heights, step, "max")  # max-pool so thin towers survive the decimation
    ground = np.zeros_like(pooled) if pic.ground_m is None else _pool(pic.ground_m, step, "mean")
    xs = pic.grid.origin_m[0] + (np.arange(pooled.shape[0]) + 0.5) * step * pic.grid.resolution_m
    ys = pic.grid.origin_m[1] + (np.arange(pooled.shape[1]) + 0.5) * step * pic.grid.resolution_m
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    if pic.ground_m is not None or np.any(pooled > 0):
        # One surface: the terrain (brown) with the buildings standing on it in their own
        # colours, so a climb over a hill reads as one and a tower as a tower.
        import matplotlib.colors as mcolors

        cmap = obstacle_colour_map()
        top = float(max(np.max(pooled), 1.0))
        colours = cmap(np.clip(pooled / top, 0.0, 1.0))
        colours[pooled <= 0] = mcolors.to_rgba(TERRAIN_COLOUR)
        colours[..., 3] = np.where(pooled > 0, 0.85, 0.45)
        ax.plot_surface(
            gx, gy, ground + pooled, facecolors=colours, linewidth=0, antialiased=False,
            shade=False,
        )  # fmt: skip
    if walls.any():
        # Walls of unbounded height have no top to draw: their footprint is laid on the ground.
        wall_pool = _pool(walls.astype(np.float64), step, "max") > 0
        ax.contourf(
            gx, gy, wall_pool.astype(float), levels=[0.5, 1.5], zdir="z",
            offset=float(np.min(ground)), colors=[WALL_COLOUR],
        )  # fmt: skip
    # Paths and markers are drawn over the buildings (computed_zorder is off): a flight hidden
    # behind a tower says nothing.
    for i, (label, pts) in enumerate(pic.paths.items()):
        p = np.asarray(pts)
        style = _style(label, i)
        under = (
            np.zeros(len(p))
            if pic.ground_m is None
            else bilinear_at_m(pic.ground_m, pic.grid, p[:, :2])
        )
        ax.plot(
            p[:, 0],
            p[:, 1],
            under,
            color=style["color"],
            lw=0.9,
            ls=":",
            alpha=0.8,
            zorder=3,
        )  # fmt: skip  (the ground track)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], label=label, zorder=3, **style)
    ax.scatter(*pic.start_m, marker="^", s=80, color=START_COLOUR, edgecolors="k", zorder=4)
    ax.scatter(*pic.target_m, marker="*", s=160, color=TARGET_COLOUR, edgecolors="k", zorder=4)
    ax.set_xlabel("east x [m]")
    ax.set_ylabel("north y [m]")
    ax.set_zlabel("height z [m]")
    said = ["dotted: ground track"]
    if pic.ground_m is not None:
        said.insert(0, "terrain in brown")
    if walls.any():
        said.append("walls drawn at their footprint")
    ax.set_title(f"3D view ({'; '.join(said)})")
    ax.view_init(elev=32, azim=-60)


def _draw_terrain_profile(ax: Axes, pic: PlanPicture, prof: AltitudeProfile) -> None:
    """The profile over terrain: ground, what stands on it, the floor and ceiling that follow the
    ground, and each flown altitude, all in local z (metres above home)."""
    assert prof.ground_m is not None
    d = prof.distance_m
    bottom = float(np.min(prof.ground_m)) - 10.0
    ax.fill_between(d, bottom, prof.ground_m, color="#a6761d", alpha=0.55, label="ground (DTM)")
    if prof.obstacle_top_m is not None:
        ax.fill_between(
            d,
            prof.ground_m,
            prof.obstacle_top_m,
            where=prof.obstacle_top_m > prof.ground_m,
            color="#3a3a3a",
            alpha=0.6,
            step="mid",
            label="obstacles",
        )
    ax.plot(d, prof.floor_m, color="#7f7f7f", lw=1.0, label="floor (ground or roof + clearance)")
    if prof.ceiling_profile_m is not None:
        ax.plot(
            d,
            prof.ceiling_profile_m,
            color="#9467bd",
            ls=":",
            lw=1.2,
            label=f"ceiling {prof.ceiling_m:g} m above ground",
        )
    ax.plot(
        d,
        prof.ground_m + prof.scout_height_m,
        color="#2ca02c",
        ls="--",
        lw=1.0,
        label=f"h = {prof.scout_height_m:g} m above ground",
    )
    for i, (label, pts) in enumerate(pic.paths.items()):
        p = np.asarray(pts)
        style = _style(label, i)
        d_path = cumulative_distance_m(p[:, :2])
        ax.plot(d_path, p[:, 2], label=f"{label} altitude", **style)
        # Vertical take-off from the ground at the start, landing on the ground at the target.
        reached = np.allclose(p[-1, :2], pic.target_m[:2])
        said = "vertical take-off and landing" if reached else "vertical take-off"
        ax.plot([0.0, 0.0], [prof.ground_m[0], p[0, 2]], color=style["color"], lw=1.4, ls=":",
                label=said if i == 0 else None)  # fmt: skip
        if reached:
            ax.plot([d_path[-1], d_path[-1]], [p[-1, 2], prof.ground_m[-1]], color=style["color"],
                    lw=1.4, ls=":")  # fmt: skip
    top = prof.ceiling_profile_m if prof.ceiling_profile_m is not None else prof.floor_m
    ax.set_ylim(bottom, float(np.max(top)) + 10.0)
    ax.set_xlabel("distance along path [m]")
    ax.set_ylabel("altitude above home [m]")
    ax.set_title("Altitude profile over the terrain")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.85)


def shade_relief(ax: Axes, ground_m: FloatArray, grid: GridSpec) -> None:
    """Hill shading of the ground under a map view (terrain maps only), in greys of its own."""
    from matplotlib.colors import LightSource

    x0, y0, x1, y1 = grid.bounds_m
    res = grid.resolution_m
    shade = LightSource(azdeg=315, altdeg=45).hillshade(
        np.asarray(ground_m).T, vert_exag=1.0, dx=res, dy=res
    )
    ax.imshow(
        shade,
        origin="lower",
        extent=(x0, x1, y0, y1),
        cmap="gray",
        alpha=0.5,
        interpolation="bilinear",
    )


def _draw_profile(ax: Axes, pic: PlanPicture) -> None:
    if pic.profile is not None and pic.profile.ground_m is not None:
        _draw_terrain_profile(ax, pic, pic.profile)
        return
    for i, (label, pts) in enumerate(pic.paths.items()):
        p = np.asarray(pts)
        style = _style(label, i)
        d = cumulative_distance_m(p[:, :2])
        ax.plot(d, p[:, 2], label=f"{label} altitude", **style)
        # The mission takes off vertically at the start and lands at the target (NAV_LAND).
        reached = np.allclose(p[-1, :2], pic.target_m[:2])
        said = "vertical take-off and landing" if reached else "vertical take-off"
        ax.plot([0.0, 0.0], [0.0, p[0, 2]], color=style["color"], lw=1.4, ls=":",
                label=said if i == 0 else None)  # fmt: skip
        if reached:
            ax.plot([d[-1], d[-1]], [p[-1, 2], 0.0], color=style["color"], lw=1.4, ls=":")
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
    # Beside the profile, outside it: inside, it would cover the ceiling or the climb.
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)


def draw_plan(pic: PlanPicture) -> Figure:
    """The three views in one matplotlib figure (the caller closes it): the map from above, the 3D
    view and the altitude profile, as :func:`render_plan` writes them."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    if not pic.paths:
        raise InputError("nothing to draw: no path was given")
    fig = plt.figure(figsize=(16, 9), dpi=110, layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.1, 1.0), height_ratios=(1.0, 0.8))
    _draw_map(fig.add_subplot(grid[:, 0]), pic)
    _draw_3d(fig.add_subplot(grid[0, 1], projection="3d", computed_zorder=False), pic)
    _draw_profile(fig.add_subplot(grid[1, 1]), pic)
    if pic.title:
        fig.suptitle(pic.title, fontsize=13)
    if pic.notes:
        fig.supxlabel(
            "   ".join(f"{k}: {v}" for k, v in pic.notes.items()),
            fontsize=8.5,
            family="monospace",
            x=0.01,
            ha="left",
        )
    return fig


def render_plan(pic: PlanPicture, out_png: str | Path) -> Path:
    """Draw the three views into one PNG, written atomically; returns the path written."""
    out = Path(out_png)
    if out.suffix.lower() != ".png":
        raise InputError(
            f"{out}: pictures are written as .png, got suffix {out.suffix or '(none)'!r}"
        )
    fig = draw_plan(pic)  # selects the Agg backend before pyplot is imported
    import matplotlib.pyplot as plt

    try:
        write_atomically(out, lambda tmp: fig.savefig(tmp, format="png"))
    finally:
        plt.close(fig)
    return out
