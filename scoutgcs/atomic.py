"""Atomic output: a temporary file beside the target, then ``os.replace``.

Every file scoutgcs writes goes through here, so readers never see a half-written file and a failed
write leaves the old one untouched. A replaced file keeps its permissions; a new one gets the usual
0o666 less the umask (not mkstemp's private 0o600). The temporary file is removed on any exception,
KeyboardInterrupt and (through the CLI's handler) SIGTERM; one left by SIGKILL or a power cut is
removed by the next write beside it once it is ``STALE_TEMP_AGE_S`` old.

Several files that belong together (a fleet's missions, a task's sorties, a plan's mission and its
picture) are written inside :func:`all_or_nothing`: each goes to its temporary file as usual, and
only when every one is written are they all renamed over their targets; a failure on the way
removes every temporary file, so no target is touched.
"""

from __future__ import annotations

import errno
import os
import re
import secrets
import stat
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path

from scoutgcs.config import STALE_TEMP_AGE_S
from scoutgcs.errors import InputError

DEFAULT_FILE_MODE = 0o666


def _file_mode(target: Path) -> int:
    try:
        return target.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return DEFAULT_FILE_MODE & ~umask


def _temp_name_pattern(target: Path) -> re.Pattern[str]:
    """Names ``mkstemp`` gives our temporary files for ``target`` (8 random characters)."""
    return re.compile(
        rf"\.{re.escape(target.name)}\.[A-Za-z0-9_]{{8}}\.tmp{re.escape(target.suffix)}"
    )


def remove_stale_temp_files(target: Path, *, now_s: float | None = None) -> list[Path]:
    """Delete our temporary files for ``target`` older than ``STALE_TEMP_AGE_S``; return them.

    Only names this module makes, only regular files the current user owns, and only old ones: a
    write running in parallel keeps its fresh temporary file.
    """
    directory = target.parent if str(target.parent) else Path(".")
    pattern = _temp_name_pattern(target)
    cutoff_s = (time.time() if now_s is None else now_s) - STALE_TEMP_AGE_S
    removed: list[Path] = []
    try:
        names = [n for n in os.listdir(directory) if pattern.fullmatch(n)]
    except OSError:
        return removed
    for name in names:
        path = directory / name
        try:
            info = path.lstat()
            if (
                stat.S_ISREG(info.st_mode)
                and info.st_uid == os.getuid()
                and (info.st_mtime < cutoff_s)
            ):
                path.unlink()
                removed.append(path)
        except OSError:
            continue
    return removed


_PENDING: ContextVar[list[tuple[Path, Path]] | None] = ContextVar(
    "scoutgcs_pending_renames", default=None
)
"""Inside :func:`all_or_nothing`: (temporary file, target) written and waiting to be renamed."""


@contextmanager
def all_or_nothing(*, error: type[InputError] = InputError) -> Iterator[None]:
    """Writes inside the block land together or not at all (see the module's docstring).

    A block inside another joins the outer one. If a rename itself fails (a target turned into a
    directory, the directory vanished between the writes and the renames), every target is put
    back as it was (one already replaced from a hard link to its old file, one created removed),
    the remaining temporary files are removed, and ``error`` names the file.
    """
    if _PENDING.get() is not None:
        yield
        return
    pending: list[tuple[Path, Path]] = []
    token = _PENDING.set(pending)
    try:
        yield
    except BaseException:
        for tmp, _ in pending:
            tmp.unlink(missing_ok=True)
        raise
    finally:
        _PENDING.reset(token)
    _rename_all(pending, error)


def _rename_all(pending: list[tuple[Path, Path]], error: type[InputError]) -> None:
    """Rename every temporary file over its target; if one rename fails, put every target back
    as it was (a replaced one from its hard-linked copy, a created one removed)."""
    done: list[tuple[Path, Path | None]] = []  # (target, its old file's copy or None: created)
    for k, (tmp, target) in enumerate(pending):
        try:
            old = _keep_old(target)
            try:
                os.replace(tmp, target)
            except BaseException:
                if old is not None:
                    old.unlink(missing_ok=True)
                raise
        except OSError as exc:
            _undo(pending[k:], done)
            raise error(f"{target}: cannot write ({exc.strerror})") from None
        except BaseException:
            _undo(pending[k:], done)
            raise
        done.append((target, old))
    for _, old in done:
        if old is not None:
            old.unlink(missing_ok=True)


def _keep_old(target: Path) -> Path | None:
    """A hard link to the file ``target`` names now (None: there is none), under a temporary
    name of ours (so a copy left by SIGKILL is removed like any stale temporary file)."""
    try:
        if not stat.S_ISREG(target.lstat().st_mode):
            return None  # nothing to restore; a directory fails the rename itself
    except FileNotFoundError:
        return None
    for _ in range(_KEEP_ATTEMPTS):
        keep = target.with_name(f".{target.name}.{secrets.token_hex(4)}.tmp{target.suffix}")
        try:
            os.link(target, keep)
        except FileExistsError:
            continue
        return keep
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(target))


_KEEP_ATTEMPTS = 8


def _undo(remaining: list[tuple[Path, Path]], done: list[tuple[Path, Path | None]]) -> None:
    for tmp, _ in remaining:
        tmp.unlink(missing_ok=True)
    for target, old in reversed(done):
        try:
            if old is None:
                target.unlink(missing_ok=True)
            else:
                os.replace(old, target)
        except OSError:
            continue  # the directory itself is gone: nothing left to put back


def write_atomically(
    path: str | os.PathLike[str],
    write: Callable[[Path], None],
    *,
    error: type[InputError] = InputError,
) -> None:
    """Call ``write(tmp)`` on a temporary path beside ``path``, then rename it over ``path``.

    An operating-system failure (missing directory, permissions, full disk) becomes ``error`` with
    one line naming the file.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    remove_stale_temp_files(target)
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=directory
        )
    except OSError as exc:
        raise error(f"{path}: cannot write ({exc.strerror})") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.chmod(tmp, _file_mode(target))
        pending = _PENDING.get()
        if pending is not None:  # renamed with the rest when the batch ends
            pending.append((tmp, target))
        else:
            os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise error(f"{path}: cannot write ({exc.strerror})") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(
    path: str | os.PathLike[str], text: str, *, error: type[InputError] = InputError
) -> None:
    """Write ``text`` (UTF-8, line endings as given) so that ``path`` is untouched or complete."""

    def write(tmp: Path) -> None:
        with open(tmp, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)

    write_atomically(path, write, error=error)
