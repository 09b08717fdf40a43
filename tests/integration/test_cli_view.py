"""``scoutgcs view`` without a browser: what it refuses, and that a page is whole or absent."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from scoutgcs.cli import main

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def _data(html: Path) -> dict[str, object]:
    text = html.read_text(encoding="utf-8")
    found = re.search(
        r'<script type="application/json" id="scoutgcs-data">(.*?)</script>', text, re.S
    )
    assert found is not None
    return json.loads(found.group(1).replace("<\\/", "</"), parse_constant=_no_constants)


def _no_constants(name: str) -> float:
    raise AssertionError(f"page data holds {name}, which strict JSON does not allow")


def test_the_page_is_offline_by_its_content_security_policy(tmp_path: Path) -> None:
    html = tmp_path / "p.html"
    assert main(["view", str(MISSIONS / "city-block.plan"), "-o", str(html)]) == 0
    text = html.read_text(encoding="utf-8")
    assert "default-src 'none'" in text and "img-src data:;" in text
    assert not re.search(r'<(script|link|img|iframe)[^>]+(src|href)="https?:', text)
    data = _data(html)
    assert data["tiles"] is None and len(data["flights"]) == 1  # type: ignore[arg-type]


def test_tiles_open_the_policy_to_images_only(tmp_path: Path) -> None:
    html = tmp_path / "t.html"
    url = "https://tile.example.org/{z}/{x}/{y}.png"
    assert main(["view", str(MISSIONS / "city-block.plan"), "--tiles", url, "-o", str(html)]) == 0
    text = html.read_text(encoding="utf-8")
    assert "img-src data: https: http:" in text and "script-src 'unsafe-inline'" in text
    assert _data(html)["tiles"] == url


def test_a_file_with_no_positioned_item_is_refused_and_no_page_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    plan = tmp_path / "empty.plan"
    doc = json.loads((MISSIONS / "city-block.plan").read_text())
    doc["mission"]["items"] = [i for i in doc["mission"]["items"] if i["command"] == 178]
    plan.write_text(json.dumps(doc))
    html = tmp_path / "e.html"
    assert main(["view", str(plan), "-o", str(html)]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no positioned mission item" in err[0] and "empty.plan" in err[0]
    assert not html.exists()


def test_an_unreadable_map_is_refused_with_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "dsm.tif"
    bad.write_bytes(b"not a tiff at all")
    html = tmp_path / "m.html"
    code = main(["view", str(MISSIONS / "city-block.plan"), "--map", str(bad), "-o", str(html)])
    assert code == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "dsm.tif" in err[0]
    assert not html.exists()


def test_a_local_map_without_an_origin_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    html = tmp_path / "o.html"
    code = main(
        ["view", str(MISSIONS / "city-block.plan"), "--map", "builtin:city-block", "-o", str(html)]
    )
    assert code == 3 and "--origin" in capsys.readouterr().err
    assert not html.exists()


def test_the_page_never_replaces_an_input(tmp_path: Path) -> None:
    plan = tmp_path / "city.html"
    plan.write_text((MISSIONS / "city-block.plan").read_text())
    before = plan.read_bytes()
    assert main(["view", str(plan), "-o", str(plan)]) == 3
    assert plan.read_bytes() == before
