"""``scoutgcs upload A.plan B.plan --connect URL_A --connect URL_B`` (or ``--fleet FLEET.toml``).

Every vehicle is uploaded and verified at the same time; one progress line per vehicle on stderr,
one result line per vehicle at the end, exit 5 if any vehicle failed.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from scoutgcs.errors import EXIT_LINK, ConfigError
from scoutgcs.jsontext import dumps_json

_TYPES = {"mission": 0, "fence": 1, "rally": 2, "all": 255}


@contextmanager
def _bars(enabled: bool, count: int) -> Iterator[Any]:
    """One rich progress line per vehicle on stderr; nothing when stderr is not a terminal."""
    if not enabled:
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        console=Console(stderr=True),
        transient=True,
    ) as bar:
        tasks = [bar.add_task(f"vehicle {i + 1}", total=None) for i in range(count)]

        def update(index: int, stage: str, done: int, total: int) -> None:
            bar.update(
                tasks[index],
                description=f"vehicle {index + 1} {stage}",
                completed=done,
                total=total,
            )

        yield update


def upload_several(args: argparse.Namespace) -> int:
    from scoutgcs.fleet.upload import pair_jobs, read_fleet_file, upload_fleet
    from scoutgcs.mission.formats import format_for

    if args.fleet and (args.file or args.connect):
        raise ConfigError("upload --fleet FLEET.toml: give no FILE or --connect beside it")
    if not args.timeout > 0:
        raise ConfigError(f"--timeout {args.timeout}: expected > 0 s")
    jobs = read_fleet_file(args.fleet) if args.fleet else pair_jobs(args.file, args.connect)
    for job in jobs:  # refuse an unknown suffix before any link is opened
        format_for(job.file)
    kinds = (_TYPES[args.mission_type or "all"],)

    def waiting(index: int, elapsed_s: float, limit_s: float) -> None:
        print(
            f"vehicle {index + 1} ({jobs[index].connect}): waiting for a heartbeat "
            f"({elapsed_s:.0f} of {limit_s:g} s)",
            file=sys.stderr,
        )

    with _bars(sys.stderr.isatty(), len(jobs)) as progress:
        results = upload_fleet(
            jobs, kinds, timeout_s=args.timeout, progress=progress, on_wait=waiting
        )
    for i, r in enumerate(results):
        print(r.line(i), file=sys.stderr)
    ok = all(r.ok for r in results)
    if args.json:
        print(
            dumps_json(
                {
                    "ok": ok,
                    "vehicles": [
                        {
                            "file": r.job.file,
                            "connect": r.job.connect,
                            "ok": r.ok,
                            "items": r.items,
                            "duration_s": round(r.duration_s, 4),
                            "error": r.error or None,
                        }
                        for r in results
                    ],
                },
                sort_keys=True,
            )
        )
    failed = [str(i + 1) for i, r in enumerate(results) if not r.ok]
    if failed:
        print(f"scoutgcs: error: upload failed on vehicle {', '.join(failed)}", file=sys.stderr)
        return EXIT_LINK
    return 0
