"""The map page in a real browser: headless Chromium opens what ``scoutgcs view`` writes.

Expectations come from the mission files themselves, read here with plain ``json`` (the count of
positioned items a vehicle would fly to), not from the page builder's own figures.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path
from typing import Any

import pytest

from scoutgcs.cli import main
from tests.browser import OpenedPage, chromium

__all__ = ["chromium"]  # fixture used by name below

pytestmark = [pytest.mark.timeout(90)]

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
CITY = "builtin:city-block"
ORIGIN = "47.3977,8.5456,488"
NAV_WITH_PLACE = {16, 17, 18, 19, 21, 22, 31, 82, 84, 85}
"""NAV commands that fly to (or take off or land at) a place: the page marks each."""
GLOBAL_FRAMES = {0, 3, 5, 6, 10, 11}


def positioned_items_in_plan(path: Path) -> int:
    """Positioned items of a .plan read as JSON: nav commands with a place, the take-off and
    landing (which act where the vehicle is), and not ArduPilot's home placeholder at seq 0."""
    doc = json.loads(path.read_text())
    count = 0
    for k, item in enumerate(doc["mission"]["items"]):
        cmd, frame, params = item["command"], item["frame"], item["params"]
        if cmd not in NAV_WITH_PLACE or frame not in GLOBAL_FRAMES:
            continue
        if k == 0 and cmd == 16 and frame in (0, 5) and doc["mission"]["firmwareType"] == 3:
            continue  # the home line
        has_place = (params[4] or 0) != 0 or (params[5] or 0) != 0
        if has_place or cmd in (21, 22, 84, 85):
            count += 1
    return count


def _run(*argv: str) -> tuple[int, dict[str, Any]]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(list(argv))
    text = out.getvalue()
    return code, (json.loads(text) if text.strip() else {})


def markers_shown(page: Any) -> int:
    return int(page.evaluate("window.scoutgcsPage.markersShown()"))


def click_marker(page: Any, flight: int, index: int) -> str:
    """Click item marker ``index`` of flight ``flight`` where it is drawn; the popup's text."""
    x, y = page.evaluate(f"window.scoutgcsPage.markerPoints({flight})")[index]
    page.mouse.click(x, y + page.locator("#map").bounding_box()["y"])
    popup = page.locator(".leaflet-popup-content")
    popup.wait_for(timeout=5000)
    return str(popup.inner_text())


def _page(chromium: Any, html: Path, shot: Path) -> OpenedPage:
    opened = OpenedPage(chromium, html)
    opened.page.screenshot(path=str(shot))
    return opened


def test_route_page_marks_every_positioned_item_and_opens_a_popup(
    chromium: Any, tmp_path: Path
) -> None:
    plan = tmp_path / "city.plan"
    code, _ = _run(
        "plan", "--map", CITY, "--start", "5,5", "--target", "210,205", "--origin", ORIGIN,
        "-o", str(plan),
    )  # fmt: skip
    assert code == 0
    html = tmp_path / "city.html"
    code, summary = _run(
        "view", str(plan), "--map", CITY, "--origin", ORIGIN, "--min-agl", "20", "-o", str(html),
        "--json",
    )  # fmt: skip
    assert code == 0 and summary["bytes"] < 2_000_000
    opened = _page(chromium, html, tmp_path / "route.png")
    page = opened.page
    assert opened.errors == []
    assert all(url.startswith(("file:", "data:")) for url in opened.requests)
    assert markers_shown(page) == positioned_items_in_plan(plan)
    text = click_marker(page, 0, -1)
    assert "item " in text and "NAV_LAND" in text and "height above ground" in text
    assert "unknown" not in text  # the map gives the ground under it
    flight = page.locator("#profile path[data-series=flight_m]").get_attribute("d") or ""
    ground = page.locator("#profile path[data-series=ground_m]").get_attribute("d") or ""
    assert flight.count("L") > 50 and ground.count("L") > 50
    assert page.locator("#profile path[data-series=floor_m]").count() == 1


def test_hovering_the_profile_marks_the_map_and_layers_toggle(
    chromium: Any, tmp_path: Path
) -> None:
    html = tmp_path / "example.html"
    plan = MISSIONS / "city-block.plan"
    assert _run("view", str(plan), "--map", CITY, "--origin", ORIGIN, "-o", str(html))[0] == 0
    opened = _page(chromium, html, tmp_path / "toggle.png")
    page = opened.page
    box = page.locator("#profile rect.hit").bounding_box()
    assert box is not None
    page.mouse.move(box["x"] + box["width"] * 0.5, box["y"] + box["height"] * 0.5)
    assert page.locator("#profile line.cursor").get_attribute("visibility") == "visible"
    assert "along the flight" in page.locator("#profile-readout").inner_text()
    assert page.evaluate("window.scoutgcsPage.map.hasLayer !== undefined")
    markers = markers_shown(page)
    assert markers == positioned_items_in_plan(plan) > 0
    toggle = page.locator(".leaflet-control-layers-overlays label", has_text="city-block.plan")
    toggle.locator("input").uncheck()
    assert markers_shown(page) == 0
    toggle.locator("input").check()
    assert markers_shown(page) == markers
    obstacles = page.locator(".leaflet-control-layers-overlays label", has_text="obstacles")
    assert page.locator("img.leaflet-image-layer").count() == 1
    obstacles.locator("input").uncheck()
    assert page.locator("img.leaflet-image-layer").count() == 0
    assert opened.errors == []


def test_survey_sorties_and_fleet_pages_show_each_flight_in_its_own_layer(
    chromium: Any, tmp_path: Path
) -> None:
    base = tmp_path / "s.plan"
    code, _ = _run(
        "survey", "--map", CITY, "--area", "20,20;200,20;200,200;20,200", "--start", "5,5",
        "--origin", ORIGIN, "--vehicles", "2", "--max-flight-time", "400", "-o", str(base),
        "--json",
    )  # fmt: skip
    assert code == 0
    plans = sorted(tmp_path.glob("s-*.plan"))
    assert len(plans) >= 2
    html = tmp_path / "fleet.html"
    assert (
        _run("view", *map(str, plans), "--map", CITY, "--origin", ORIGIN, "-o", str(html))[0] == 0
    )
    opened = _page(chromium, html, tmp_path / "fleet.png")
    page = opened.page
    assert opened.errors == []
    assert markers_shown(page) == sum(map(positioned_items_in_plan, plans))
    labels = page.locator(".leaflet-control-layers-overlays label").all_inner_texts()
    assert all(any(p.name in label for label in labels) for p in plans)
    options = page.locator("#profile-flight option").all_inner_texts()
    assert options == [p.name for p in plans]
    page.select_option("#profile-flight", index=len(plans) - 1)
    assert (page.locator("#profile path[data-series=flight_m]").get_attribute("d") or "").count(
        "L"
    ) > 20


def test_a_page_without_a_map_says_heights_above_ground_are_unknown(
    chromium: Any, tmp_path: Path
) -> None:
    html = tmp_path / "bare.html"
    assert _run("view", str(MISSIONS / "city-block.waypoints"), "-o", str(html))[0] == 0
    opened = _page(chromium, html, tmp_path / "bare.png")
    assert opened.errors == []
    assert "no --map given" in opened.page.locator("#notes").inner_text()
    assert "unknown" in click_marker(opened.page, 0, 1)  # the first is at home


def test_a_job_writes_its_page_beside_its_missions_and_numbers_sites_as_the_summary(
    chromium: Any, tmp_path: Path
) -> None:
    base, html = tmp_path / "v.plan", tmp_path / "v.html"
    visits = ["--visit", "100,5", "--visit", "5,100", "--visit", "105,105"]
    code, _ = _run(
        "plan", "--map", CITY, "--start", "5,5", *visits, "--origin", ORIGIN, "--vehicles", "2",
        "-o", str(base), "-o", str(html), "--json",
    )  # fmt: skip
    assert code == 0 and html.exists()
    plans = sorted(tmp_path.glob("v-*.plan"))
    assert len(plans) == 2
    opened = _page(chromium, html, tmp_path / "job.png")
    page = opened.page
    assert opened.errors == []
    assert markers_shown(page) == sum(map(positioned_items_in_plan, plans))
    labels = page.locator(".site-label").all_inner_texts()
    assert sorted(labels) == [f"site {k}" for k in range(1, 4)]
    assert page.locator("#profile-flight option").count() == 2
