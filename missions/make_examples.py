"""Regenerate the examples in this folder: the mesh city's ``.obj``, then each scenario's files.

    python missions/make_examples.py

Every ``NAME.toml`` here is planned with ``scoutgcs plan`` into ``NAME.plan``, ``NAME.waypoints``,
``NAME.geojson`` and ``NAME.json``, and drawn with ``scoutgcs render`` into ``NAME.png`` (default
and seed method side by side). ``tests/integration/test_examples.py`` re-plans each scenario with
the same commands (:func:`plan_argv`) and checks the shipped files still match.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from scoutgcs.cli import main as scoutgcs_main

MISSIONS_DIR = Path(__file__).resolve().parent
OUTPUT_SUFFIXES = (".plan", ".waypoints", ".geojson", ".json")
PICTURE_SUFFIX = ".png"

MESH_CITY_OBJ = "mesh-city.obj"
MESH_CITY_GROUND_M = (0.0, 0.0, 200.0, 200.0)
"""The streets: a ground slab under the whole 200 m square, so the map covers all of it."""
MESH_CITY_BOXES_M = np.array(
    [
        # x_min, y_min, x_max, y_max, height (m). Two towers stand above the 120 m ceiling.
        [20.0, 20.0, 45.0, 40.0, 15.0],
        [60.0, 15.0, 85.0, 45.0, 25.0],
        [105.0, 20.0, 130.0, 40.0, 12.0],
        [150.0, 15.0, 180.0, 45.0, 45.0],
        [15.0, 60.0, 40.0, 95.0, 26.0],
        [55.0, 60.0, 85.0, 90.0, 140.0],
        [100.0, 55.0, 125.0, 85.0, 20.0],
        [140.0, 60.0, 175.0, 90.0, 55.0],
        [20.0, 110.0, 50.0, 140.0, 18.0],
        [65.0, 105.0, 95.0, 135.0, 40.0],
        [110.0, 100.0, 135.0, 145.0, 160.0],
        [150.0, 110.0, 185.0, 140.0, 22.0],
        [30.0, 155.0, 60.0, 185.0, 35.0],
        [130.0, 160.0, 170.0, 185.0, 28.0],
    ]
)


def scenarios(directory: Path = MISSIONS_DIR) -> list[Path]:
    """The scenario files in ``directory``, in name order."""
    return sorted(directory.glob("*.toml"))


def plan_argv(scenario: Path, outdir: Path) -> list[str]:
    """The ``scoutgcs plan`` arguments that write ``scenario``'s mission and path files."""
    argv = ["plan", str(scenario)]
    for suffix in OUTPUT_SUFFIXES:
        argv += ["-o", str(outdir / f"{scenario.stem}{suffix}")]
    return argv


def render_argv(scenario: Path, outdir: Path) -> list[str]:
    """The ``scoutgcs render`` arguments that draw ``scenario`` with both methods."""
    return ["render", str(scenario), "-o", str(outdir / f"{scenario.stem}{PICTURE_SUFFIX}")]


def write_mesh_city(path: Path) -> Path:
    """Build the mesh city from :data:`MESH_CITY_BOXES_M` and write it to ``path``."""
    from scoutgcs.maps.mesh import box_city_mesh, export_mesh

    export_mesh(box_city_mesh(MESH_CITY_BOXES_M, MESH_CITY_GROUND_M), path)
    return path


PAGE_EXAMPLE = "city-block"
"""The scenario whose map page is shown in the README, as a screenshot (``NAME-page.png``)."""
PAGE_ORIGIN = "47.3977,8.5456,488"


def view_argv(scenario: Path, outdir: Path) -> list[str]:
    """``scoutgcs view`` of the scenario's mission over its map, as the README's tour runs it."""
    return [
        "view",
        str(outdir / f"{scenario.stem}.plan"),
        "--map",
        "builtin:city-block",
        "--origin",
        PAGE_ORIGIN,
        "--min-agl",
        "20",
        "-o",
        str(outdir / f"{scenario.stem}.html"),
    ]


def page_screenshot(html: Path, png: Path) -> bool:
    """A screenshot of the page in headless Chromium, hovering mid-profile; False without one."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return False
    sys.path.insert(0, str(MISSIONS_DIR.parent))
    from tests.browser import CHROMIUM_ARGS, chromium_path

    path = chromium_path()
    if path is None:
        return False
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=path, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1100, "height": 760})
        page.goto(html.resolve().as_uri())
        page.wait_for_function("window.scoutgcsPage && window.scoutgcsPage.ready")
        box = page.locator("#profile rect.hit").bounding_box()
        if box is not None:
            page.mouse.move(box["x"] + 0.45 * box["width"], box["y"] + 0.5 * box["height"])
        page.screenshot(path=str(png))
        browser.close()
    return True


def main() -> int:
    write_mesh_city(MISSIONS_DIR / MESH_CITY_OBJ)
    for scenario in scenarios():
        for argv in (plan_argv(scenario, MISSIONS_DIR), render_argv(scenario, MISSIONS_DIR)):
            code = scoutgcs_main(argv)
            if code != 0:
                print(f"{scenario.name}: scoutgcs {argv[0]} failed (exit {code})", file=sys.stderr)
                return code
    page_scenario = MISSIONS_DIR / f"{PAGE_EXAMPLE}.toml"
    html = MISSIONS_DIR / f"{PAGE_EXAMPLE}.html"
    if scoutgcs_main(view_argv(page_scenario, MISSIONS_DIR)) != 0:
        return 1
    shot = MISSIONS_DIR / f"{PAGE_EXAMPLE}-page.png"
    if not page_screenshot(html, shot):
        print(f"no Chromium: {shot.name} not redrawn", file=sys.stderr)
    html.unlink()  # the page is rebuilt by the tour; only its picture is shipped
    return 0


if __name__ == "__main__":
    sys.exit(main())
