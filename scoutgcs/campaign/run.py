"""Run a campaign's block tasks on Dask: a LocalCluster by default, or an existing scheduler.

Before any block, a pre-flight task runs on every worker (scoutgcs imports, every raster file
opens), so a worker that lacks either is named in one line. Blocks are submitted with
``retries=CAMPAIGN_RETRIES``; each finished block is cached the moment it arrives, so a lost
worker or a stopped run loses nothing already planned. Progress goes to stderr.
"""

from __future__ import annotations

import contextlib
import logging
import re
from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

from scoutgcs.campaign.cache import BlockCache
from scoutgcs.campaign.rasters import RasterSource
from scoutgcs.campaign.tasks import BlockResult, BlockTask, plan_block, preflight
from scoutgcs.config import (
    CAMPAIGN_CONNECT_TIMEOUT_S,
    CAMPAIGN_PREFLIGHT_TIMEOUT_S,
    CAMPAIGN_RETRIES,
)
from scoutgcs.errors import ConfigError, ConnectionFailed, MapError

if TYPE_CHECKING:
    from distributed import Client

__all__ = ["connect", "run_blocks"]

LOCAL = "local"
WORKER_ENV: dict[str, str] = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMEXPR_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "GDAL_NUM_THREADS": "1",
}
"""Every worker process runs its numerical libraries on one thread: a worker already is one
thread of a cluster sized to the cores, and a BLAS, OpenMP, numba or GDAL pool per worker on top
would oversubscribe them (2 workers x N threads on N cores). They are set through the nanny's
``env`` (given to LocalCluster, passed to each worker's Nanny), which places them in the worker
process's environment before it starts and imports numpy: a thread pool reads its size once,
when its library loads, so a ``client.run`` afterwards would be too late for the libraries
already imported. (Dask's own ``distributed.nanny.pre-spawn-environ`` sets the first three by
default; naming them here keeps them whatever the user's Dask configuration says.) OSQP solves
on the calling thread. Workers of a ``--scheduler`` cluster are started by whoever runs it, with
``dask worker --nthreads 1`` and these variables."""
LOCAL_CLUSTER_OPTIONS: dict[str, Any] = {
    "threads_per_worker": 1,
    "processes": True,
    "host": "127.0.0.1",
    "dashboard_address": None,
    # No dashboard, and the scheduler's small HTTP server on a free port: the default, 8787, is
    # often taken by another cluster on the machine.
    "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"},
    "silence_logs": logging.ERROR,
    "env": WORKER_ENV,
}
"""How the local cluster is started: worker processes on 127.0.0.1, one thread each."""


@contextlib.contextmanager
def connect(scheduler: str, workers: int | None = None) -> Iterator[Client]:
    """A Dask client: a LocalCluster on 127.0.0.1 (worker processes, one thread each) for
    ``local``, else the scheduler at ``tcp://HOST:PORT`` (one line if it does not answer)."""
    from distributed import Client, LocalCluster

    if scheduler == LOCAL:
        import os

        n = workers or max(1, min(os.cpu_count() or 1, 8))
        cluster = LocalCluster(n_workers=n, **LOCAL_CLUSTER_OPTIONS)  # type: ignore[no-untyped-call]
        try:
            with Client(cluster) as client:  # type: ignore[no-untyped-call]
                yield client
        finally:
            cluster.close()  # type: ignore[no-untyped-call]
        return
    if not scheduler.startswith(("tcp://", "tls://")):
        raise ConfigError(f"--scheduler {scheduler!r}: expected local or tcp://HOST:PORT")
    try:
        client = Client(scheduler, timeout=CAMPAIGN_CONNECT_TIMEOUT_S)  # type: ignore[no-untyped-call]
    except (OSError, TimeoutError) as exc:
        raise ConnectionFailed(
            f"--scheduler {scheduler}: no Dask scheduler answered within "
            f"{CAMPAIGN_CONNECT_TIMEOUT_S:g} s ({type(exc).__name__})"
        ) from None
    try:
        yield client
    finally:
        client.close()  # type: ignore[no-untyped-call]


def check_workers(client: Client, sources: Sequence[RasterSource]) -> int:
    """Run the pre-flight task on every worker; one line naming the first that fails."""
    try:
        client.wait_for_workers(1, timeout=CAMPAIGN_PREFLIGHT_TIMEOUT_S)
    except TimeoutError:
        raise ConnectionFailed(
            f"the Dask cluster has no worker (waited {CAMPAIGN_PREFLIGHT_TIMEOUT_S:g} s)"
        ) from None
    paths = tuple(f for s in sources for f in s.files)
    answers: dict[str, Any] = client.run(preflight, paths, tuple(sources), on_error="return")
    for worker, answer in sorted(answers.items()):
        if isinstance(answer, BaseException):
            # The worker could not even load the pre-flight task: say what it could not import.
            text = str(answer)
            missing = re.search(r"No module named '[^']+'", text)
            if missing is not None:
                what = f"cannot import scoutgcs ({missing.group(0)})"
            elif isinstance(answer, ImportError):
                what = f"cannot import scoutgcs ({text})"
            else:
                what = f"{type(answer).__name__}: {text}"
            raise MapError(f"worker {worker}: {what}")
        if not answer.get("ok"):
            raise MapError(f"worker {worker}: {answer.get('problem')}")
    return len(answers)


def run_blocks(
    client: Client,
    tasks: Sequence[BlockTask],
    cache: BlockCache,
    *,
    progress: bool = True,
    on_submitted: Callable[[Sequence[Any]], None] | None = None,
) -> list[BlockResult]:
    """Plan every task on the cluster; failed blocks come back with their reason."""
    from distributed import as_completed

    if not tasks:
        return []
    futures = [
        client.submit(
            plan_block, t, key=f"block-{t.block_id}-{t.key[:16]}", retries=CAMPAIGN_RETRIES
        )
        for t in tasks
    ]
    by_key = {f.key: t for f, t in zip(futures, tasks, strict=True)}
    if on_submitted is not None:
        on_submitted(futures)
    results: list[BlockResult] = []
    with _progress(len(tasks), progress) as advance:
        for future in as_completed(futures):  # type: ignore[no-untyped-call]
            task = by_key[future.key]
            if future.status == "finished":
                result: BlockResult = future.result()
                cache.put(result)
            else:
                exc = future.exception()
                result = BlockResult(
                    task.block_id,
                    task.key,
                    "failed",
                    f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}".rstrip(
                        ": "
                    ),
                )
            results.append(result)
            advance(result)
            future.release()
    return results


@contextlib.contextmanager
def _progress(total: int, shown: bool) -> Iterator[Callable[[BlockResult], None]]:
    """A rich progress bar over the blocks on stderr (nothing when not ``shown``)."""
    if not shown:
        yield lambda r: None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    failed = 0
    with Progress(
        TextColumn("planning blocks"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} failed"),
        TimeElapsedColumn(),
        console=Console(stderr=True),
        transient=False,
    ) as bar:
        task = bar.add_task("blocks", total=total, failed=0)

        def advance(r: BlockResult) -> None:
            nonlocal failed
            failed += r.status != "ok"
            bar.update(task, advance=1, failed=failed)

        yield advance
