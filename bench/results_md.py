"""One section of bench/RESULTS.md, replaced in place between its own markers.

Each bench owns ``<!-- bench:NAME:start -->`` ... ``<!-- bench:NAME:end -->``; writing one never
touches the others. The file is replaced atomically, so a killed bench leaves it whole.
"""

from __future__ import annotations

from pathlib import Path

RESULTS = Path(__file__).with_name("RESULTS.md")


def write_section(name: str, table: str, heading: str, results: Path = RESULTS) -> None:
    """Put ``table`` between ``name``'s markers, appending the section under ``heading`` if new."""
    start, end = f"<!-- bench:{name}:start -->", f"<!-- bench:{name}:end -->"
    block = f"{start}\n{table}\n{end}"
    text = results.read_text() if results.exists() else "# Benchmark results\n"
    if start in text and end in text:
        head, rest = text.split(start, 1)
        _, tail = rest.split(end, 1)
        text = head + block + tail
    else:
        text = text.rstrip("\n") + f"\n\n## {heading}\n\n" + block + "\n"
    tmp = results.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(results)
