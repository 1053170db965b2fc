"""Running a sweep: its designs cut into chunks (``run.chunk`` designs per
task), the tasks on a Dask cluster (an existing scheduler, or a
``LocalCluster`` of ``run.workers`` processes on this machine) or, for the
reference, in this process one after the other. Results come back as they
finish (``distributed.as_completed``), with a progress line on stderr.

A worker that dies takes its unfinished tasks with it; the scheduler gives
them to another worker (Dask's own recovery: a task is retried on up to
``distributed.scheduler.allowed-failures`` lost workers). Each chunk's
result is kept once, under its first design; the table is checked to hold
every design exactly once before it is written.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from typing import IO, Callable

from .config import SweepConfig
from .designs import chunks
from .evaluate import ChunkResult, evaluate_chunk


class SweepRunError(RuntimeError):
    """The sweep could not be carried out (no scheduler, a chunk that failed
    on every retry, a table that is not complete)."""


@dataclass
class Progress:
    """The progress line: designs done of all, rate, time left. On a
    terminal it is redrawn in place; elsewhere a line is printed every
    tenth of the sweep."""

    total: int
    out: IO[str] | None = sys.stderr
    width: int = 30
    done: int = 0
    started: float = field(default_factory=time.perf_counter)
    _last_tenth: int = -1

    def update(self, n: int) -> None:
        self.done += n
        if self.out is None:
            return
        elapsed = time.perf_counter() - self.started
        rate = self.done / elapsed if elapsed > 0 else 0.0
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        filled = self.width * self.done // max(self.total, 1)
        bar = "#" * filled + "." * (self.width - filled)
        text = (f"sweep [{bar}] {self.done}/{self.total} designs ({100 * self.done / max(self.total, 1):.0f} %), "
                f"{rate:.1f} designs/s, {left:.0f} s left")
        tty = hasattr(self.out, "isatty") and self.out.isatty()
        tenth = 10 * self.done // max(self.total, 1)
        if tty:
            self.out.write("\r" + text + ("\n" if self.done >= self.total else ""))
        elif tenth != self._last_tenth or self.done >= self.total:
            self.out.write(text + "\n")
        self._last_tenth = tenth
        self.out.flush()


@dataclass
class RunInfo:
    """How the sweep ran: where, how long, the chunks' hosts and times."""

    mode: str
    scheduler: str
    workers: int
    seconds: float = 0.0
    #: Of ``seconds``, the time to start the cluster and connect (s).
    setup_seconds: float = 0.0
    chunks: list[dict[str, object]] = field(default_factory=list)


def run_serial(cfg: SweepConfig, on_chunk: Callable[[ChunkResult], None]) -> RunInfo:
    """Every chunk in this process, in order: the one-process reference."""
    info = RunInfo("serial", "", 1)
    for start, stop in chunks(cfg.designs, cfg.chunk):
        on_chunk(evaluate_chunk(cfg, start, stop))
    return info


#: The Dask settings of the local cluster a sweep makes: its background
#: work cut to what a sweep without a dashboard uses. With the defaults an
#: idle cluster of two workers used 0.51 s of CPU every 5 s (the worker's
#: statistical profiler sampling every 10 ms, the event loops' 20 ms
#: watchdog tick, the 0.5 s system monitor, the nannies' 0.1 s memory
#: monitor): 5 % of this 2-core machine, taken from the workers; with
#: these, 0.09 s (docs/sweep.md, "Speed"). A cluster of its own
#: (``--scheduler``) keeps its own settings.
QUIET_CLUSTER = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def run_dask(cfg: SweepConfig, on_chunk: Callable[[ChunkResult], None], scheduler: str | None = None,
             workers: int | None = None, client: object | None = None) -> RunInfo:
    """The chunks as tasks on a Dask cluster: ``client`` (a connected
    ``distributed.Client``), else the scheduler at ``scheduler``
    (``tcp://HOST:PORT``), else a ``LocalCluster`` of ``workers`` processes
    (one thread each) made for this sweep and closed after it."""
    try:
        import dask
        import distributed
    except ImportError as e:  # pragma: no cover - the error the command line turns into exit 4
        raise SweepRunError(
            "dask.distributed is not installed: pip install 'dask[distributed]' pyarrow "
            "(or pip install ./client/python[sweep])"
        ) from e
    own_cluster = own_client = None
    began = time.perf_counter()
    try:
        if client is None:
            if scheduler:
                try:
                    client = own_client = distributed.Client(scheduler, timeout="10s")
                except (OSError, TimeoutError) as e:
                    raise SweepRunError(f"no Dask scheduler at {scheduler}: {e}") from e
            else:
                n = workers or cfg.workers
                with dask.config.set(QUIET_CLUSTER):
                    own_cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                           dashboard_address=None)
                    client = own_client = distributed.Client(own_cluster)
        assert isinstance(client, distributed.Client)
        where = client.scheduler.address if client.scheduler is not None else str(scheduler)
        info = RunInfo("dask", where, len(client.scheduler_info().get("workers", {})))
        info.setup_seconds = time.perf_counter() - began
        # The job once to every worker (not pickled into each task).
        [job] = client.scatter([cfg], broadcast=True, hash=False)
        futures = [client.submit(evaluate_chunk, job, start, stop, key=f"sgp-sweep-{cfg.token[:12]}-{start}",
                                 pure=False)
                   for start, stop in chunks(cfg.designs, cfg.chunk)]
        for future in distributed.as_completed(futures):
            try:
                result = future.result()
            except Exception as e:
                raise SweepRunError(f"chunk {future.key} failed: {type(e).__name__}: {e}") from e
            on_chunk(result)
            future.release()
        return info
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


__all__ = ["Progress", "RunInfo", "SweepRunError", "run_dask", "run_serial"]
