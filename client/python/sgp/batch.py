"""Whole trajectories through the daemon: samples in, the ``sgp solve`` CSV out.

:func:`solve_csv` streams a trajectory CSV (one row read, sent and written
at a time, a few requests in flight) and writes byte for byte what
``sgp solve --trajectory FILE`` writes, when the daemon serves the same
platform.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from typing import IO, Iterable

from ._wire import MAX_IN_FLIGHT, Status
from .client import Client
from .csvio import format_solution_row, read_trajectory, write_solution_header
from .errors import TrajectoryError
from .trajectory import Sample

#: Requests a batch keeps in flight by default.
DEFAULT_DEPTH = 4


@dataclass
class BatchSummary:
    """What a batch did."""

    #: Samples solved (written).
    samples: int = 0
    #: Samples per status.
    statuses: Counter[Status] = field(default_factory=Counter)
    #: Wall time of the batch (s).
    wall_s: float = 0.0

    @property
    def ok(self) -> int:
        """Samples with status ok."""
        return self.statuses[Status.OK]

    @property
    def failed(self) -> int:
        """Samples with another status."""
        return self.samples - self.ok

    def __str__(self) -> str:
        lines = [f"samples: {self.samples} ({self.ok} ok, {self.failed} failed)"]
        for status, n in sorted(self.statuses.items()):
            if status is not Status.OK:
                lines.append(f"  {status.label}: {n}")
        rate = self.samples / self.wall_s if self.wall_s > 0 else float("nan")
        lines.append(f"wall time: {self.wall_s:.3f} s ({rate:.0f} samples/s)")
        return "\n".join(lines)


def solve_samples(
    client: Client,
    samples: Iterable[Sample],
    out: IO[str],
    *,
    timeout: float = 1.0,
    depth: int = DEFAULT_DEPTH,
) -> BatchSummary:
    """Solves every sample through ``client`` in order and writes the
    ``sgp solve`` CSV (header and one row per sample) to ``out``.

    ``depth`` requests are kept in flight (1..MAX_IN_FLIGHT). The samples are
    consumed lazily; if the iterable raises (a malformed CSV row), the rows
    already sent are written first, then the exception propagates. Raises
    :class:`~sgp.errors.DaemonGone`, :class:`~sgp.errors.RequestTimeout` and
    the other client errors.
    """
    if not 1 <= depth <= MAX_IN_FLIGHT:
        raise ValueError(f"depth must be in 1..{MAX_IN_FLIGHT}, got {depth}")
    summary = BatchSummary()
    started = time.perf_counter()
    write_solution_header(out)
    window: list[int] = []

    def write_oldest() -> None:
        sol = client.wait(window.pop(0), timeout)
        out.write(format_solution_row(sol.t, sol.status, sol.tau, sol.lambda_))
        summary.samples += 1
        summary.statuses[sol.status] += 1

    try:
        for s in samples:
            if len(window) == depth:
                write_oldest()
            window.append(client.submit(s.t, s.x, s.xd, s.xdd))
        while window:
            write_oldest()
    except TrajectoryError:
        # The input is bad, not the daemon: write the rows already sent,
        # then report the bad row.
        try:
            while window:
                write_oldest()
        finally:
            client.cancel(window)
        raise
    except BaseException:
        client.cancel(window)  # their answers, if any, are not wanted any more
        raise
    summary.wall_s = time.perf_counter() - started
    return summary


def solve_csv(
    client: Client,
    trajectory: str | IO[str],
    out: IO[str],
    *,
    timeout: float = 1.0,
    depth: int = DEFAULT_DEPTH,
    origin: str | None = None,
) -> BatchSummary:
    """Streams a trajectory CSV (a path or an open text file) through the
    daemon and writes the ``sgp solve`` CSV to ``out``.

    Raises :class:`~sgp.errors.TrajectoryError` (file, line and field named)
    for a malformed file, after writing the rows before the bad one.
    """
    if isinstance(trajectory, str):
        with open(trajectory, newline="", encoding="utf-8") as f:
            return solve_samples(
                client, read_trajectory(f, origin or trajectory), out, timeout=timeout, depth=depth
            )
    name = origin or getattr(trajectory, "name", "<trajectory>")
    return solve_samples(client, read_trajectory(trajectory, str(name)), out, timeout=timeout, depth=depth)
