"""Write one bench's table into bench/RESULTS.md between its own markers, leaving the rest alone."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


def write_section(name: str, heading: str, table: str, results: Path = RESULTS) -> None:
    """Replace the text between ``<!-- bench:NAME:start/end -->`` (re-read just before writing,
    replaced atomically); a missing section is appended under ``## heading``."""
    start, end = f"<!-- bench:{name}:start -->", f"<!-- bench:{name}:end -->"
    text = results.read_text(encoding="utf-8") if results.exists() else "# Benchmark results\n"
    block = f"{start}\n{table.rstrip()}\n{end}"
    if start in text and end in text:
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        text = head + block + tail
    else:
        text = text.rstrip("\n") + f"\n\n## {heading}\n\n" + block + "\n"
    fd, tmp = tempfile.mkstemp(prefix=".RESULTS.", suffix=".tmp", dir=results.parent)
    with os.fdopen(fd, "w", encoding="utf-8") as handle:
        handle.write(text)
    os.replace(tmp, results)
