"""The sweep's table: the chunks' rows gathered (each design exactly once,
checked), the Pareto front marked, written as CSV and Parquet.

The Pareto front is taken over the designs that solve every motion sample
(valid, ``failed`` = 0): a design is on it when no other has both a lower or
equal ``peak_tau`` and a higher or equal ``workspace_share``, one of them
strictly. Ties (equal figures) are all on the front.
"""

from __future__ import annotations

import csv
import math
from typing import IO, Any, Sequence

from ..csvio import format_f64
from .config import SweepConfig
from .evaluate import COLUMNS, ChunkResult


class IncompleteTable(RuntimeError):
    """Some design is missing from the results, or came back twice."""


class Table:
    """Columns by name (lists, one entry per design, in design order)."""

    def __init__(self, cfg: SweepConfig) -> None:
        self.cfg = cfg
        self.names = ["design", *(k for k, _ in cfg.axes), *COLUMNS, "pareto"]
        self._chunks: dict[int, ChunkResult] = {}
        self.columns: dict[str, list[Any]] = {}

    def add(self, chunk: ChunkResult) -> None:
        """Keeps a chunk's rows; a chunk seen before (a re-run) is refused."""
        if chunk.start in self._chunks:
            raise IncompleteTable(f"designs {chunk.start}..{chunk.stop - 1} came back twice")
        self._chunks[chunk.start] = chunk

    @property
    def done(self) -> int:
        return sum(c.stop - c.start for c in self._chunks.values())

    def finish(self) -> None:
        """Gathers the chunks in design order; every design once, or raises."""
        n = self.cfg.designs
        cols: dict[str, list[Any]] = {k: [] for k in self.names if k != "pareto"}
        for start in sorted(self._chunks):
            for k, v in self._chunks[start].columns.items():
                cols[k].extend(v)
        designs = cols["design"]
        if designs != list(range(n)):
            seen = set(designs)
            missing = [i for i in range(n) if i not in seen][:10]
            twice = len(designs) - len(seen)
            raise IncompleteTable(f"{n} designs expected, {len(designs)} rows: missing {missing}..., {twice} twice")
        cols["pareto"] = pareto(cols["peak_tau"], cols["workspace_share"],
                                [v and f == 0 for v, f in zip(cols["valid"], cols["failed"])])
        self.columns = cols

    def rows(self) -> list[list[Any]]:
        return [list(r) for r in zip(*(self.columns[k] for k in self.names))]

    def write_csv(self, out: IO[str]) -> None:
        """One header line and a line per design; numbers as Rust writes them
        (the shortest text that reads back bit for bit), booleans
        ``true``/``false``, text quoted when it holds a comma or a quote."""
        w = csv.writer(out, lineterminator="\n")
        w.writerow(self.names)
        for row in self.rows():
            w.writerow([_cell(v) for v in row])

    def arrow(self) -> Any:
        """The table as a ``pyarrow.Table`` (float64, int64, bool, string)."""
        import pyarrow as pa

        types = {"float": pa.float64(), "int": pa.int64(), "bool": pa.bool_(), "str": pa.string()}
        fields = [pa.field("design", pa.int64())]
        fields += [pa.field(k, pa.float64()) for k, _ in self.cfg.axes]
        fields += [pa.field(k, types[t]) for k, (t, _) in COLUMNS.items()]
        fields.append(pa.field("pareto", pa.bool_()))
        schema = pa.schema(fields)
        return pa.table({f.name: pa.array(self.columns[f.name], type=f.type) for f in schema}, schema=schema)

    def write_parquet(self, path: str) -> None:
        import pyarrow.parquet as pq

        pq.write_table(self.arrow(), path)


def _cell(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return format_f64(v)
    return str(v)


def pareto(cost: Sequence[float], gain: Sequence[float], eligible: Sequence[bool]) -> list[bool]:
    """Which points are on the front of low ``cost`` and high ``gain``."""
    idx = [i for i, e in enumerate(eligible) if e and not math.isnan(cost[i]) and not math.isnan(gain[i])]
    # By cost ascending, gain descending: a point is on the front when its
    # gain is at least the best gain of every point before it.
    idx.sort(key=lambda i: (cost[i], -gain[i]))
    front = [False] * len(cost)
    best = -math.inf
    best_cost = math.nan
    for i in idx:
        if gain[i] > best or (gain[i] == best and cost[i] == best_cost):
            front[i] = True
            if gain[i] > best:
                best, best_cost = gain[i], cost[i]
    return front


__all__ = ["IncompleteTable", "Table", "pareto"]
