"""Hostile input through the real CLI, in-process: one line, the right exit code, bounded work."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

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
