"""``python -m sgp``: the Python client's command line.

``python -m sgp solve --trajectory FILE.csv [--service S] [--out FILE|-]``
solves a trajectory through a running ``sgpd`` and writes the same CSV as
``sgp solve`` (byte for byte, when the daemon serves the same platform).
``--case N`` plays one of the paper's seven trajectories instead.
``--platform tsai2000|FILE.toml|HASH`` (a built-in name or a platform file,
as ``sgp``'s ``--platform``, or a content hash) refuses a daemon that serves
another platform (by content hash, at connect; exit 4, naming both).

Exit codes as ``sgp``: 0 all samples solved, 1 some infeasible (written with
their status), 2 bad usage or input, 4 the daemon could not be reached, went
away or did not answer.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import sys
from typing import IO, Iterator, Sequence

from ._exit import BAD_INPUT, INFEASIBLE, OK, RUNTIME, fail
from ._wire import DEFAULT_SERVICE, MAX_IN_FLIGHT
from .batch import DEFAULT_DEPTH, solve_samples
from .client import Client, WaitMode, quiet_iceoryx2
from .csvio import read_trajectory
from ._sgp import Platform
from .errors import PlatformError, SgpError, TrajectoryError
from .identity import PlatformId
from .trajectory import CASE_SAMPLES, Case, Sample


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sgp", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("solve", help="solve a trajectory through sgpd, write the sgp solve CSV")
    src = s.add_mutually_exclusive_group(required=True)
    src.add_argument("--trajectory", metavar="FILE.csv", help="a trajectory CSV in the reference format")
    src.add_argument("--case", type=int, choices=range(1, 8), metavar="1..7",
                     help="one of the paper's seven trajectories (Table 1)")
    s.add_argument("--samples", type=int, metavar="N",
                   help=f"samples over the case's period (default {CASE_SAMPLES}), "
                        "or the first N rows of the file (default: all)")
    s.add_argument("--service", default=DEFAULT_SERVICE, help="the daemon's service name")
    s.add_argument("--platform", metavar="tsai2000|FILE.toml|HASH",
                   help="require the daemon to serve this platform: a built-in name (tsai2000), a "
                        "platform TOML file, or a content hash (64 hex digits); default: any daemon")
    s.add_argument("--out", default="-", metavar="FILE.csv|-", help="output CSV file, or - for stdout")
    s.add_argument("--wait", default=WaitMode.SPIN.value, choices=[m.value for m in WaitMode],
                   help="how to wait for each answer (default: spin)")
    s.add_argument("--timeout-ms", type=float, default=1000.0, help="how long to wait for each answer")
    s.add_argument("--depth", type=int, default=DEFAULT_DEPTH, choices=range(1, MAX_IN_FLIGHT + 1),
                   metavar=f"1..{MAX_IN_FLIGHT}", help="requests kept in flight")
    return p


@contextlib.contextmanager
def _output(path: str) -> Iterator[IO[str]]:
    if path == "-":
        yield sys.stdout
        sys.stdout.flush()
    else:
        with open(path, "w", newline="", encoding="utf-8") as f:
            yield f


def _required(arg: str | None) -> PlatformId | None:
    """``--platform``: a content hash, else what ``sgp --platform`` takes (a
    built-in name or a platform TOML file, validated as sgp does)."""
    if arg is None:
        return None
    try:
        return PlatformId.of(arg)
    except ValueError:
        model = Platform.load(arg)
        return PlatformId(model.name, model.hash)


def _solve(a: argparse.Namespace) -> int:
    if a.samples is not None and a.samples < 1:
        return fail("error: --samples must be >= 1", BAD_INPUT)
    try:
        required = _required(a.platform)
    except PlatformError as e:
        return fail(f"error: --platform {a.platform}: {e}", BAD_INPUT)
    with contextlib.ExitStack() as stack:
        samples: Iterator[Sample]
        if a.case is not None:
            case = Case(a.case)
            title = f"case {case.number}, {case.title}"
            samples = iter(case.samples(a.samples or CASE_SAMPLES))
        else:
            title = a.trajectory
            try:
                f = stack.enter_context(open(a.trajectory, newline="", encoding="utf-8"))
            except OSError as e:
                return fail(f"error: {a.trajectory}: cannot read: {e.strerror}", BAD_INPUT)
            samples = read_trajectory(f, a.trajectory)
            if a.samples is not None:
                samples = itertools.islice(samples, a.samples)
        client = stack.enter_context(Client(a.service, a.wait, require_platform=required))
        try:
            out = stack.enter_context(_output(a.out))
        except OSError as e:
            return fail(f"error: {a.out}: {e.strerror}", RUNTIME)
        summary = solve_samples(client, samples, out, timeout=a.timeout_ms / 1e3, depth=a.depth)
    print(title, file=sys.stderr)
    print(summary, file=sys.stderr)
    return INFEASIBLE if summary.failed else OK


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit code."""
    a = _parser().parse_args(argv)
    quiet_iceoryx2()
    try:
        if a.command == "solve":
            return _solve(a)
    except TrajectoryError as e:
        return fail(f"error: {e}", BAD_INPUT)
    except SgpError as e:
        return fail(f"error: {e}", RUNTIME)
    except BrokenPipeError:
        # The reader went away (`... | head`): stop quietly, as sgp does.
        return OK
    raise AssertionError(f"unknown command {a.command}")  # argparse allows only the above


if __name__ == "__main__":
    sys.exit(main())
