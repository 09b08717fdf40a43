"""No litter: SIGTERM removes the temporary file like Ctrl-C does, and a file left by SIGKILL is
removed by the next write beside it once it is stale."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

from scoutgcs.atomic import remove_stale_temp_files, write_text_atomic
from scoutgcs.config import STALE_TEMP_AGE_S

ROOT = Path(__file__).resolve().parents[2]

# A CLI command whose write is interrupted by a real SIGTERM half-way through the temporary file.
_TERMINATED_WRITE = textwrap.dedent(
    """
    import os, signal, sys, time
    from pathlib import Path
    import scoutgcs.cli as cli
    from scoutgcs.atomic import write_atomically

    def half_write(tmp: Path) -> None:
        tmp.write_text("half")
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)

    def command(args) -> int:
        write_atomically(sys.argv[1], half_write)
        return 0

    parser = cli.build_parser
    def build():
        p = parser()
        for leaf in cli._leaf_parsers(p):
            if leaf.prog.endswith(" info"):
                leaf.set_defaults(func=command)
        return p
    cli.build_parser = build
    sys.exit(cli.main(["map", "info", "builtin:random"]))
    """
)


def _ours(directory: Path) -> list[str]:
    return sorted(n for n in os.listdir(directory) if ".tmp" in n)


def test_sigterm_during_a_write_leaves_no_temporary_file(tmp_path: Path) -> None:
    out = tmp_path / "k.png"
    done = subprocess.run(
        [sys.executable, "-c", _TERMINATED_WRITE, str(out)],
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 128 + signal.SIGTERM, done.stderr
    assert done.stderr.strip() == "scoutgcs: terminated"
    assert os.listdir(tmp_path) == []


def test_a_stale_temporary_file_is_removed_by_the_next_write_and_a_fresh_one_is_kept(
    tmp_path: Path,
) -> None:
    out = tmp_path / "m.plan"
    stale = tmp_path / ".m.plan.ab12_XYZ.tmp.plan"
    fresh = tmp_path / ".m.plan.cd34_XYZ.tmp.plan"
    other = tmp_path / ".n.plan.ab12_XYZ.tmp.plan"
    for path in (stale, fresh, other):
        path.write_text("left by a killed run")
    old_s = time.time() - STALE_TEMP_AGE_S - 5
    os.utime(stale, (old_s, old_s))
    os.utime(other, (old_s, old_s))
    write_text_atomic(out, "done")
    assert out.read_text() == "done"
    assert _ours(tmp_path) == sorted([fresh.name, other.name])


def test_only_names_of_our_own_pattern_are_ever_removed(tmp_path: Path) -> None:
    out = tmp_path / "m.plan"
    keep = [".m.plan.tmp.plan", "m.plan.ab12_XYZ.tmp.plan", ".m.plan.ab12_XYZ.tmp.json"]
    for name in keep:
        (tmp_path / name).write_text("x")
    (tmp_path / ".m.plan.ab12_XYZ.tmp.plan").mkdir()
    assert remove_stale_temp_files(out, now_s=time.time() + 3600) == []
    assert len(os.listdir(tmp_path)) == len(keep) + 1


def test_writes_in_a_batch_land_together_when_all_succeed(tmp_path: Path) -> None:
    from scoutgcs.atomic import all_or_nothing

    old = tmp_path / "a.plan"
    old.write_text("old")
    with all_or_nothing():
        write_text_atomic(old, "new a")
        write_text_atomic(tmp_path / "b.plan", "new b")
        assert old.read_text() == "old" and not (tmp_path / "b.plan").exists()  # not yet
    assert old.read_text() == "new a" and (tmp_path / "b.plan").read_text() == "new b"
    assert _ours(tmp_path) == []


def test_a_failure_in_a_batch_leaves_every_target_untouched(tmp_path: Path) -> None:
    import pytest

    from scoutgcs.atomic import all_or_nothing
    from scoutgcs.errors import InputError

    old = tmp_path / "a.plan"
    old.write_text("old")
    with pytest.raises(InputError, match="missing"), all_or_nothing():
        write_text_atomic(old, "new a")
        write_text_atomic(tmp_path / "b.plan", "new b")
        write_text_atomic(tmp_path / "missing" / "c.plan", "never")
    assert old.read_text() == "old" and not (tmp_path / "b.plan").exists()
    assert _ours(tmp_path) == []


def test_a_rename_that_fails_in_a_batch_removes_what_the_batch_created(tmp_path: Path) -> None:
    import pytest

    from scoutgcs.atomic import all_or_nothing
    from scoutgcs.errors import InputError

    (tmp_path / "z.plan").mkdir()  # the last rename meets a directory
    with pytest.raises(InputError, match=r"z\.plan: cannot write"), all_or_nothing():
        write_text_atomic(tmp_path / "a.plan", "a")
        write_text_atomic(tmp_path / "z.plan", "z")
    assert sorted(os.listdir(tmp_path)) == ["z.plan"]


def test_a_rename_that_fails_in_a_batch_puts_back_a_target_already_replaced(
    tmp_path: Path,
) -> None:
    import pytest

    from scoutgcs.atomic import all_or_nothing
    from scoutgcs.errors import InputError

    old = tmp_path / "a.plan"
    old.write_text("old a")
    old.chmod(0o640)
    (tmp_path / "z.plan").mkdir()  # renamed last, after a.plan was replaced
    with pytest.raises(InputError, match=r"z\.plan: cannot write"), all_or_nothing():
        write_text_atomic(old, "new a")
        write_text_atomic(tmp_path / "b.plan", "new b")
        write_text_atomic(tmp_path / "z.plan", "z")
    assert old.read_text() == "old a" and old.stat().st_mode & 0o777 == 0o640
    assert sorted(os.listdir(tmp_path)) == ["a.plan", "z.plan"]
