"""formats: a file whose suffix does not say (.txt, none) is read by its content."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings

from scoutgcs.mission.formats import geojson, qgc_plan, qgc_wpl, read_mission
from scoutgcs.mission.formats.options import WriteOptions
from scoutgcs.mission.items import Autopilot, Mission, MissionType, looks_like_home
from tests.strategies import missions


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=30)
@given(missions())
@pytest.mark.parametrize("name", ["mission.txt", "mission"])
def test_any_format_saved_under_an_uninformative_name_reads_back_the_same(
    tmp_path: Path, name: str, mission: Mission
) -> None:
    assume(mission.items or mission.fence or mission.rally)  # an empty file is refused
    path = tmp_path / name
    for module in (qgc_plan, geojson):
        path.write_text(module.dumps(mission), encoding="utf-8")
        assert read_mission(path) == mission
    if mission.items:
        path.write_text(qgc_wpl.dumps(mission, options=WriteOptions(loader="qgc")), "utf-8")
        assert read_mission(path, autopilot=mission.autopilot).items == mission.items
        if not looks_like_home(mission.items[0]) or mission.autopilot == Autopilot.ARDUPILOT:
            path.write_text(qgc_wpl.dumps(mission), encoding="utf-8")
            assert read_mission(path, autopilot=mission.autopilot).items == mission.items


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=30)
@given(missions(with_fence=True))
def test_fence_and_rally_list_files_read_back_into_their_lists(tmp_path: Path, mission):
    for kind, fmt, suffix in (
        (MissionType.FENCE, qgc_wpl.FENCE_FILE, ".fence.txt"),
        (MissionType.RALLY, qgc_wpl.RALLY_FILE, ".rally.txt"),
    ):
        items = mission.items_of(kind)
        if not items:
            continue
        path = tmp_path / f"list{suffix}"
        path.write_text(fmt.dumps(mission), encoding="utf-8")
        back = read_mission(path)
        assert back.items == () and back.items_of(kind) == items
