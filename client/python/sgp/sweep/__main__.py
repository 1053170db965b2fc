"""``python -m sgp.sweep --config SWEEP.toml --out DIR [--scheduler tcp://HOST:PORT | --serial] [--workers N]``:
a design sweep (docs/sweep.md). ``sgp sweep`` hands over to this.

Exit codes as ``sgp``: 0 the sweep ran and its files are written (invalid
designs and broken limits are rows of the table, not failures); 2 bad usage
or a bad SWEEP.toml (the message names file, line and key); 4 it could not
run (no scheduler, a task that failed, an output that cannot be written).
"""

from __future__ import annotations

import argparse
import sys

from .._exit import BAD_INPUT, OK, RUNTIME, fail


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sgp.sweep", description=__doc__.splitlines()[0].strip("`"))
    p.add_argument("--config", required=True, metavar="SWEEP.toml", help="the sweep (docs/sweep.md)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="output directory: designs.csv, designs.parquet, pareto.html, sweep.json")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="run on this Dask scheduler (default: a LocalCluster on this machine)")
    where.add_argument("--serial", action="store_true", help="run in this process, no Dask (the reference)")
    p.add_argument("--workers", type=int, metavar="N", help="LocalCluster worker processes (default: run.workers)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    return p


def main(argv: list[str] | None = None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as e:
        return BAD_INPUT if e.code else OK
    try:
        import numpy  # noqa: F401

        from .. import _sgp  # noqa: F401
        from . import load, run
        from .config import SweepConfigError
        from .engine import SweepRunError
        from .table import IncompleteTable
    except ImportError as e:
        return fail(f"python -m sgp.sweep: {e}: install the package with `pip install ./client/python[sweep]`",
                    RUNTIME)
    if args.workers is not None and args.workers < 1:
        return fail("python -m sgp.sweep: --workers must be >= 1", BAD_INPUT)
    if not args.serial:
        try:
            import distributed  # noqa: F401
            import pyarrow  # noqa: F401
        except ImportError as e:
            return fail(f"python -m sgp.sweep: {e}: install Dask and pyarrow with "
                        "`pip install 'dask[distributed]==2026.11.0' pyarrow==26.0.1` "
                        "(or `pip install ./client/python[sweep]`)", RUNTIME)
    try:
        cfg = load(args.config)
    except SweepConfigError as e:
        return fail(f"error: {e}", BAD_INPUT)
    print(f"sweep: {cfg.designs} designs x {len(cfg.motions)} motions "
          f"({sum(len(m.t) for m in cfg.motions)} samples) + {cfg.workspace.points} workspace poses each, "
          f"chunks of {cfg.chunk}", file=sys.stderr)
    try:
        result = run(cfg, scheduler=args.scheduler, serial=args.serial, workers=args.workers,
                     progress=None if args.quiet else sys.stderr)
    except (SweepRunError, IncompleteTable) as e:
        return fail(f"error: {e}", RUNTIME)
    try:
        paths = result.write(args.out)
    except OSError as e:
        return fail(f"error: cannot write {args.out}: {e}", RUNTIME)
    c = result.table.columns
    i = result.info
    print(f"sweep: {cfg.designs} designs in {i.seconds:.2f} s ({1e3 * i.seconds / max(cfg.designs, 1):.2f} ms per design, "
          f"{i.mode}, {i.workers} worker(s)); {sum(c['valid'])} valid, {sum(c['limits_ok'])} within every limit, "
          f"{sum(c['pareto'])} on the Pareto front; wrote {', '.join(paths)}", file=sys.stderr)
    return OK


if __name__ == "__main__":
    sys.exit(main())
