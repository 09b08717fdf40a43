"""Hostile input through the real CLI, in-process: one line, the right exit code, bounded work."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hostile_inputs.case import Case, make_base_files
from hostile_inputs.corpus import build_corpus
from scoutgcs.cli import main
from scoutgcs.errors import EXIT_BAD_INPUT, EXIT_OK, EXIT_USAGE


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    return code, capsys.readouterr().err


def test_max_cells_raises_and_lowers_the_map_budget_before_or_after_the_subcommand(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "m.npy"
    np.save(path, np.zeros((50, 50)))
    code, err = _run(["map", "info", str(path), "--max-cells", "2499"], capsys)
    assert code == EXIT_BAD_INPUT and err.count("\n") == 1
    assert "2,500 cells" in err and "raise it with --max-cells N" in err
    code, err = _run(["--max-cells", "2500", "map", "info", str(path)], capsys)
    assert code == EXIT_OK, err
    code, err = _run(["map", "info", str(path), "--max-cells", "lots"], capsys)
    assert code == EXIT_USAGE and "expected a whole number of cells" in err


def test_a_built_in_map_of_ten_billion_cells_is_refused_in_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, err = _run(
        ["plan", "--map", "builtin:city-block?size=100000", "--start", "5,5", "--target", "90,90"],
        capsys,
    )
    assert code == EXIT_BAD_INPUT and err.count("\n") == 1
    assert "10,000,000,000 cells" in err


# --- a regression subset of the fuzz corpus (bench/robustness.py runs all of it) ----------------

REGRESSIONS = (
    "plan:mission/items/3/params/4=1e308",
    "plan:geoFence/polygons/0/polygon/2=1e308",
    "waypoints:home-field9=-1e308",
    "geojson:list-not-a-string",
    "waypoints:line1:field10=inf",
    "path:long-map-name:export",
    "path:single-far-waypoint:export",
    "path:origin-alt-1e308",
    "path:altitude-1e308",
    "path:waypoint-1e308",
    "map:mesh-1e308",
    "map:npy-header-1e10",
    "map:npz-lying-header",
    "map:png-bomb",
    "map:png-bomb-pillow",
    "builtin:random?fill=1&size=5000",
    "plan:deep-100k",
    "scenario:deep-array",
    "waypoints:100k-lines",
    "path:over-size-limit",
)
"""Cases that once ended in a traceback, a hang or a multi-line error."""
FUZZ_STRIDE = 29
"""Besides the regressions, every 29th corpus case that needs no planning or drawing."""


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> list[Case]:
    import contextlib
    import io

    with contextlib.redirect_stderr(io.StringIO()):
        base = make_base_files(tmp_path_factory.mktemp("base"), main)
    return build_corpus(base)


def _subset(cases: list[Case]) -> list[Case]:
    named = [c for c in cases if c.name in REGRESSIONS]
    cheap = [c for c in cases if c.argv[:1] not in (("plan",), ("render",))]
    return named + cheap[::FUZZ_STRIDE]


def test_the_regression_subset_names_every_case_it_means(corpus: list[Case]) -> None:
    assert {c.name for c in corpus} >= set(REGRESSIONS)
    assert len(corpus) >= 500


def test_hostile_files_end_in_one_line_and_a_contract_exit_code(
    corpus: list[Case],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    failures = []
    for index, case in enumerate(_subset(corpus)):
        where = tmp_path / f"case{index}"
        case.materialise(where)
        monkeypatch.chdir(where)
        code = main(list(case.argv))
        err = capsys.readouterr().err
        lines = [line for line in err.splitlines() if line.strip()]
        leftovers = [n.name for n in where.iterdir() if ".tmp" in n.name]
        if code not in (0, 2, 3, 4) or (code and len(lines) != 1) or leftovers:
            failures.append(f"{case.name}: exit {code}, {lines[:3]}, {leftovers}")
    assert failures == []


@pytest.mark.parametrize(
    "argv",
    [
        ["export", "{plan}", "-o", "{long}.geojson"],
        ["render", "{path}", "-o", "{long}.png"],
        ["plan", "--map", "builtin:city-block?size=120", "--start", "5,5", "--target", "110,110",
         "-o", "{long}.json"],
        ["demo", "--outdir", "{long}"],
    ],
)  # fmt: skip
def test_an_output_name_too_long_for_the_os_is_one_line(
    argv: list[str], corpus_base: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    long = str(tmp_path / ("n" * 300))
    names = {"plan": str(corpus_base / "m.plan"), "path": str(corpus_base / "p.json"), "long": long}
    code, err = _run([a.format(**names) for a in argv], capsys)
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == EXIT_BAD_INPUT and len(lines) == 1, err
    assert "File name too long" in err
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def corpus_base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    import contextlib
    import io

    where = tmp_path_factory.mktemp("outputs")
    with contextlib.redirect_stderr(io.StringIO()):
        make_base_files(where, main)
    return where


def test_a_radius_far_larger_than_the_map_plans_in_bounded_time(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # The clearance loops once walked (2 r / cell)^2 offsets: 4e8 for r = 1e4 m (the flag's top).
    import time

    argv = ["plan", "--map", "builtin:city-block?size=50", "--start", "5,5", "--target", "45,45"]
    start_s = time.perf_counter()
    code, err = _run([*argv, "--radius", "1e4"], capsys)
    assert code in (EXIT_OK, EXIT_BAD_INPUT, 4), err
    assert time.perf_counter() - start_s < 10
    code, err = _run([*argv, "--radius", "1e308"], capsys)
    assert code == EXIT_USAGE and "--radius: 1e308 is out of range: expected metres in [0," in err


def test_a_path_file_over_the_waypoint_limit_is_refused_by_count(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "p.json"
    point = "[5.0, 5.0, 35.0]"
    path.write_text(
        '{"frame": "local_enu", "units": "m", "start": [5, 5, 35], "target": [5, 5, 35], '
        f'"waypoints": [{", ".join([point] * 100_001)}]}}'
    )
    code, err = _run(["export", str(path), "-o", str(tmp_path / "m.plan")], capsys)
    assert code == EXIT_BAD_INPUT and "100,001 waypoints; a path holds at most 100,000" in err


def test_a_map_larger_than_the_free_memory_is_one_line_not_a_traceback(tmp_path: Path) -> None:
    """Inside the cell budget but beyond this process's memory (an address-space limit stands in
    for a small machine): the allocation failure is one line naming it, exit 3, nothing written."""
    import resource
    import subprocess
    import sys

    from PIL import Image

    png = tmp_path / "wide.png"
    Image.fromarray(np.full((6000, 6000), 255, dtype=np.uint8)).save(png)  # 36 M cells, 48 KB
    limit = 800 * 2**20

    def small_machine() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    out = tmp_path / "plan.json"
    argv = ["plan", "--map", str(png), "--start", "1,1", "--target", "5000,5000", "-o", str(out)]
    done = subprocess.run(
        [sys.executable, "-m", "scoutgcs", *argv],
        capture_output=True,
        text=True,
        preexec_fn=small_machine,
        timeout=120,
    )
    lines = done.stderr.strip().splitlines()
    assert done.returncode == EXIT_BAD_INPUT, done.stderr
    assert len(lines) == 1 and lines[0].startswith("scoutgcs: error: out of memory ("), lines
    assert "bytes a cell" in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["wide.png"]


@pytest.mark.parametrize("flag", ["--via", "--rally"])
@pytest.mark.parametrize("value", ["1e308,5", "5,1e308", "1e9,5", "nan,5"])
def test_a_point_far_beyond_any_map_is_one_line(
    flag: str, value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["plan", "--map", "builtin:city-block?size=60", "--start", "5,5", "--target", "50,50"]
    out = tmp_path / "m.plan"
    code, err = _run([*argv, f"{flag}={value}", "--origin", "47,8,400", "-o", str(out)], capsys)
    assert code == EXIT_BAD_INPUT and flag in err, err
    assert not out.exists()


@pytest.mark.parametrize(
    ("value", "needle"),
    [
        ("-1,5", "outside the map"),
        ("59.5,30", "outside the geofence"),
        ("70,30", "outside the map"),
    ],
)
def test_a_rally_point_outside_the_map_or_the_fence_is_refused(
    value: str, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["plan", "--map", "builtin:city-block?size=60", "--start", "5,5", "--target", "50,50"]
    out = tmp_path / "m.plan"
    code, err = _run([*argv, f"--rally={value}", "--origin", "47,8,400", "-o", str(out)], capsys)
    assert code == EXIT_BAD_INPUT and needle in err and "--rally" in err, err
    assert not out.exists()
    code, err = _run([*argv, "--rally=30,30", "--origin", "47,8,400", "-o", str(out)], capsys)
    assert code == EXIT_OK and out.exists(), err


def test_hostile_files_and_flag_values_end_in_one_line_and_harm_no_input(
    corpus: list[Case],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Every case of the files and flags families (FIFOs, devices, an output over its input,
    wrong encodings, each numeric flag at nan, inf, 1e308, 1e-9), in-process."""
    import time

    ours = [c for c in corpus if c.reader in ("files", "flags")]
    assert len(ours) >= 150
    failures = []
    for index, case in enumerate(ours):
        where = tmp_path / f"case{index}"
        case.materialise(where)
        before = {p.name: p.read_bytes() for p in where.iterdir() if p.is_file()}
        monkeypatch.chdir(where)
        start_s = time.perf_counter()
        code = main(list(case.argv))
        seconds = time.perf_counter() - start_s
        lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
        after = {name: (where / name).read_bytes() for name in before}
        if (
            code not in (0, 2, 3, 4)
            or (code and len(lines) != 1)
            or after != before
            or seconds > 10.0
        ):
            failures.append(f"{case.name}: exit {code} in {seconds:.1f} s, {lines[:3]}")
    assert failures == []
