"""Atomic output: a temporary file beside the target, then ``os.replace``.

Every file scoutgcs writes goes through here, so readers never see a half-written file and a failed
write leaves the old one untouched. A replaced file keeps its permissions; a new one gets the usual
0o666 less the umask (not mkstemp's private 0o600).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path

from scoutgcs.errors import InputError

DEFAULT_FILE_MODE = 0o666


def _file_mode(target: Path) -> int:
    try:
        return target.stat().st_mode & 0o777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return DEFAULT_FILE_MODE & ~umask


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
