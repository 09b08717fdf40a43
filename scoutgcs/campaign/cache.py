"""Finished blocks kept in the output folder, keyed by a content hash of everything they read.

The key covers the block's polygon and launch spot, every setting, the scoutgcs version and the
identity of every raster file read (path, size, modification time), so a re-run plans only what
changed or was not finished. An entry is written atomically as soon as its block finishes, so a
run stopped at any point keeps every block it finished.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

from scoutgcs.campaign.tasks import BlockResult, BlockTask

__all__ = ["BlockCache", "task_key"]

CACHE_DIR = ".campaign-cache"


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in sorted(value.items())}
    if isinstance(value, float):
        return repr(value)
    return value


def task_key(task: BlockTask) -> str:
    """The hash of every input of ``task`` except its key (and the dsm/dtm's worker paths)."""
    from scoutgcs import __version__

    fields = {f.name: getattr(task, f.name) for f in dataclasses.fields(task) if f.name != "key"}
    for name in ("dsm", "dtm"):
        src = fields[name]
        fields[name] = None if src is None else {"identity": src.identity, "vrt": src.vrt_text}
    doc = json.dumps({"version": __version__, **_plain(fields)}, sort_keys=True)
    return hashlib.sha256(doc.encode("utf-8")).hexdigest()


class BlockCache:
    """Block results by key, one JSON file each under ``OUTDIR/.campaign-cache``."""

    def __init__(self, outdir: Path) -> None:
        self.folder = outdir / CACHE_DIR

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def get(self, key: str) -> BlockResult | None:
        p = self._path(key)
        try:
            result = BlockResult.from_json(json.loads(p.read_text(encoding="utf-8")))
        except (OSError, ValueError, KeyError, TypeError):
            return None  # absent or unreadable: plan the block again
        return result if result.key == key and result.status == "ok" else None

    def put(self, result: BlockResult) -> None:
        """Keep a finished block (failed ones are planned again next time)."""
        from scoutgcs.atomic import write_text_atomic

        if result.status != "ok":
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        write_text_atomic(self._path(result.key), json.dumps(result.as_json()))
