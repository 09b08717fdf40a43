"""Untrusted text files: size, nesting and digit limits give one line, before the work is done."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from scoutgcs.app.pathfile import loads_path_json, read_path_json
from scoutgcs.app.scenario import loads_scenario
from scoutgcs.config import INPUT_FILE_MAX_BYTES, INPUT_MAX_NESTING
from scoutgcs.errors import ConfigError, InputError, MissionFormatError, MissionLimitError
from scoutgcs.inputs import check_json_nesting, loads_json, read_text_file, show_number
from scoutgcs.mission.formats import qgc_plan, qgc_wpl, read_mission


def _nested(depth: int) -> str:
    return "[" * depth + "]" * depth


def test_a_file_over_the_size_limit_is_refused_before_it_is_read(tmp_path: Path) -> None:
    path = tmp_path / "big.waypoints"
    with path.open("wb") as handle:  # sparse: the size is all that is checked
        handle.truncate(INPUT_FILE_MAX_BYTES + 1)
    with pytest.raises(MissionFormatError, match=r"big.waypoints: 33,554,433 bytes is over the "):
        read_mission(path)


def test_a_file_name_too_long_is_one_line_naming_it(tmp_path: Path) -> None:
    path = tmp_path / ("n" * 300 + ".json")
    with pytest.raises(MissionFormatError, match=r"cannot read path \(File name too long\)"):
        read_path_json(path)


def test_a_directory_in_place_of_a_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="is a directory"):
        read_text_file(tmp_path, error=ConfigError, what="scenario")


@pytest.mark.parametrize("depth", [INPUT_MAX_NESTING + 1, 1000, 100_000])
def test_json_nested_deeper_than_the_limit_is_one_line_for_every_json_reader(depth: int) -> None:
    text = _nested(depth)
    with pytest.raises(MissionFormatError, match=f"nest {depth} deep"):
        loads_path_json(text, "p.json")
    with pytest.raises(MissionFormatError, match=f"m.plan: arrays and objects nest {depth + 1} "):
        qgc_plan.loads('{"a": ' + text + "}", "m.plan")


def test_brackets_inside_strings_do_not_count_as_nesting() -> None:
    text = json.dumps({"s": "[" * 500 + '\\"{' * 100, "t": [[1]]})
    assert loads_json(text, error=InputError)["t"] == [[1]]


@given(
    st.recursive(st.integers() | st.text(), lambda c: st.lists(c) | st.dictionaries(st.text(), c))
)
def test_nesting_check_accepts_exactly_what_json_nests_within_the_limit(value: object) -> None:
    def depth(v: object) -> int:
        if isinstance(v, list):
            return 1 + max((depth(x) for x in v), default=0)
        if isinstance(v, dict):
            return 1 + max((depth(x) for x in v.values()), default=0)
        return 0

    text = json.dumps(value)
    if depth(value) <= INPUT_MAX_NESTING:
        check_json_nesting(text, error=InputError)
    else:
        with pytest.raises(InputError):
            check_json_nesting(text, error=InputError)


def test_an_integer_literal_of_5000_digits_is_one_line_not_a_conversion_error() -> None:
    with pytest.raises(MissionFormatError, match="an integer literal of 5,000 digits"):
        loads_path_json('{"frame": ' + "9" * 5000 + "}", "p.json")
    with pytest.raises(ConfigError, match=r"s.toml: not valid TOML \(Exceeds the limit"):
        loads_scenario("[map]\nsource = 'builtin:random'\nresolution = " + "9" * 5000, "s.toml")


def test_deep_toml_is_one_line() -> None:
    text = "[map]\nsource = 'builtin:random'\nx = " + _nested(3000) + "\n"
    with pytest.raises(ConfigError, match=r"s\.toml: nested too deeply"):
        loads_scenario(text, "s.toml")


def test_a_huge_scenario_number_is_named_without_its_digits() -> None:
    text = "[map]\nsource = 'builtin:random'\nresolution = " + "9" * 400 + "\n"
    with pytest.raises(ConfigError, match="an integer of about 400 digits") as info:
        loads_scenario(text, "s.toml")
    assert len(str(info.value)) < 200


def test_waypoints_over_the_item_limit_are_refused_before_their_lines_are_parsed() -> None:
    rows = "\n".join(f"{i}\t0\t3\t16\t0\t0\t0\t0\tnot-a-number\t8.5\t30\t1" for i in range(800))
    with pytest.raises(MissionLimitError, match="items exceed the largest list any autopilot"):
        qgc_wpl.loads("QGC WPL 110\n" + rows, "w.waypoints")


def test_show_number_keeps_messages_short() -> None:
    assert show_number(10**5000) == "an integer of about 5000 digits"
    assert show_number(-(10**30)) == "a negative integer of about 30 digits"
    assert show_number(12) == "12" and show_number("x" * 100).endswith("...")
    assert os.linesep not in show_number("a\nb")


def test_read_text_file_refuses_a_fifo_without_opening_it(tmp_path: Path) -> None:
    fifo = tmp_path / "m.plan"
    os.mkfifo(fifo)  # an open() would block here until a writer came
    with pytest.raises(MissionFormatError, match=r"is a FIFO \(named pipe\), expected a regular"):
        read_text_file(fifo, error=MissionFormatError, what="mission")


@pytest.mark.parametrize("name", ["city.stl", "b.geojson", "b.osm", "m.npz", "dsm.tif"])
def test_load_map_refuses_a_fifo(tmp_path: Path, name: str) -> None:
    from scoutgcs.errors import MapError
    from scoutgcs.maps import load_map

    fifo = tmp_path / name
    os.mkfifo(fifo)
    with pytest.raises(MapError, match="is a FIFO"):
        load_map(fifo)
