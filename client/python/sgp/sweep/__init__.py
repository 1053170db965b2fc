"""``sgp.sweep``: design sweeps. A base platform and a design space (lists
or ranges of geometry, stroke, limb masses and payload, crossed as a grid),
motions (the paper's cases, trajectory files) and limits, from a SWEEP.toml;
for every design its validity, peak |tau_i|, peak |d_i'|, stroke used, worst
condition number, reachable share of a workspace grid and whether every
limit holds, computed by the native module in chunks on Dask (a
``LocalCluster`` or an existing scheduler), or in this process; the table as
CSV and Parquet, the Pareto front of peak force against workspace share as
an HTML page. ``docs/sweep.md`` has the format and the outputs.

>>> cfg = sgp.sweep.load("sweep.toml")                        # doctest: +SKIP
>>> result = sgp.sweep.run(cfg, scheduler=None)               # doctest: +SKIP
>>> result.write("out/")                                      # doctest: +SKIP

The command line: ``python -m sgp.sweep --config SWEEP.toml --out DIR`` (or
``sgp sweep ...``, which hands over to it).
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from typing import IO, Callable

from .config import PARAMETERS, SweepConfig, SweepConfigError, load, parse
from .engine import Progress, RunInfo, SweepRunError, run_dask, run_serial
from .evaluate import COLUMNS, ChunkResult
from .table import IncompleteTable, Table

#: The files a sweep writes into its output directory.
OUTPUTS = ("designs.csv", "designs.parquet", "pareto.html", "sweep.json")


@dataclass
class SweepResult:
    """A finished sweep: its table and how it ran."""

    table: Table
    info: RunInfo

    def write(self, out_dir: str | os.PathLike[str]) -> list[str]:
        """Writes :data:`OUTPUTS` into ``out_dir`` (made if missing); returns their paths."""
        from . import page

        d = os.fspath(out_dir)
        os.makedirs(d, exist_ok=True)
        paths = [os.path.join(d, f) for f in OUTPUTS]
        with open(paths[0], "w", encoding="utf-8", newline="") as f:
            self.table.write_csv(f)
        self.table.write_parquet(paths[1])
        i = self.info
        note = (f"Ran {i.mode}{' on ' + i.scheduler if i.scheduler else ''} with {i.workers} worker(s) "
                f"in {i.seconds:.1f} s.")
        page.write(self.table, paths[2], note)
        with open(paths[3], "w", encoding="utf-8") as f:
            json.dump({"config": self.table.cfg.origin, "designs": self.table.cfg.designs, **asdict(i)}, f, indent=1)
            f.write("\n")
        return paths


def run(cfg: SweepConfig, *, scheduler: str | None = None, serial: bool = False, workers: int | None = None,
        client: object | None = None, progress: IO[str] | None = None,
        on_chunk: Callable[[ChunkResult], None] | None = None) -> SweepResult:
    """Runs the sweep: in this process when ``serial``, else on Dask
    (``client``, or the scheduler at ``scheduler``, or a local cluster of
    ``workers`` processes, default ``run.workers``). ``progress``: where the
    progress line goes (None: nowhere); ``on_chunk`` is called with each
    chunk's result as it arrives (after it is kept)."""
    table = Table(cfg)
    bar = Progress(cfg.designs, progress)
    began = time.perf_counter()

    def keep(chunk: ChunkResult) -> None:
        table.add(chunk)
        bar.update(chunk.stop - chunk.start)
        if on_chunk is not None:
            on_chunk(chunk)

    info = run_serial(cfg, keep) if serial else run_dask(cfg, keep, scheduler, workers, client)
    info.seconds = time.perf_counter() - began
    info.chunks = [{"start": c.start, "stop": c.stop, "host": c.host, "pid": c.pid, "seconds": c.seconds}
                   for c in (table._chunks[s] for s in sorted(table._chunks))]
    table.finish()
    return SweepResult(table, info)


__all__ = ["COLUMNS", "OUTPUTS", "PARAMETERS", "ChunkResult", "IncompleteTable", "SweepConfig", "SweepConfigError",
           "SweepResult", "SweepRunError", "load", "parse", "run"]
