"""Forward dynamics, forward kinematics and windows (wire v2) through the
real daemon, compared bit for bit (the repr of every float) with the offline
``sgp forward`` / ``sgp fk`` output and with single-sample answers."""

from __future__ import annotations

import csv
import io
import math
import os
import signal
import tempfile
from pathlib import Path
from typing import Any, Sequence

import pytest

import sgp
from sgp.trajectory import Case

from .conftest import DATA, run_sgp

WINDOW = sgp.WINDOW

# (name, platform file or None for the built-in tsai2000, input file)
FD_FILES = [("case1", None, "fd/case1_fd.csv"), ("p1", "desk6.toml", "fd/p1_fd.csv")]
FK_FILES = [("case1", None, "case1_kin.csv"), ("p1", "desk6.toml", "p1_kin.csv")]

POSE = ["x", "y", "z", "phi_x", "phi_y", "phi_z"]
RATE = ["vx", "vy", "vz", "dphi_x", "dphi_y", "dphi_z"]
ACC = ["ax", "ay", "az", "ddphi_x", "ddphi_y", "ddphi_z"]
LAMBDA = [f"{c}{i}" for i in range(1, 7) for c in ("fx", "fy", "fz")]


def read_csv(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def floats(row: dict[str, str], names: Sequence[str]) -> list[float]:
    return [float(row[n]) for n in names]


def reprs(values: Sequence[float]) -> list[str]:
    """Bit-for-bit comparison: repr round-trips every double (and tells -0.0 from 0.0)."""
    return [repr(float(v)) for v in values]


def offline(*args: str) -> list[dict[str, str]]:
    out = run_sgp(*args)
    assert out.returncode == 0, out.stderr.decode()
    return read_csv(out.stdout.decode())


def platform_args(platform: str | None) -> tuple[str | None, list[str]]:
    plat = str(DATA / platform) if platform else None
    return plat, (["--platform", plat] if plat else [])


def chunks(items: Sequence[Any], n: int) -> list[Sequence[Any]]:
    return [items[k:k + n] for k in range(0, len(items), n)]


def against_offline(start_daemon, command: str, flag: str, name: str, platform: str | None, path: str,
                    read_inputs: Any) -> tuple[list[dict[str, str]], list[Any], list[str], Any]:
    """The rows ``sgp command flag path`` writes offline, the inputs read
    from ``path`` (as many), the platform's CLI args, and a daemon serving
    the same platform."""
    plat, args = platform_args(platform)
    want = offline(command, flag, str(DATA / path), *args)
    inputs = read_inputs(path)
    assert len(want) == len(inputs) > 0
    return want, inputs, args, start_daemon(f"{command}-{name}", platform=plat)


def check_row(got: Any, want: dict[str, str], where: str, fields: list[tuple[str, list[str]]]) -> bool:
    """``got``'s status and t are those of the offline row ``want``, and,
    when solved, each of its ``fields`` is bit for bit the row's ``columns``;
    returns whether it was solved."""
    assert str(got.status) == want["status"], where
    assert repr(got.t) == repr(float(want["t"])), where
    if got.ok:
        for field, columns in fields:
            assert reprs(getattr(got, field)) == reprs(floats(want, columns)), f"{where}: {field}"
    return got.ok


def check_singles(c: sgp.Client, inputs: Sequence[Any], want: list[dict[str, str]], call: Any, check: Any,
                  where: str) -> None:
    """``inputs`` one sample at a time, ``call(c, *row)``, each answer as
    ``check`` says against its row of ``want``."""
    for k, row in enumerate(inputs):
        check(call(c, *row), want[k], f"{where} row {k + 1}")


def check_windows(c: sgp.Client, kind: str, inputs: Sequence[Any], want: list[dict[str, str]], check: Any,
                  cls: type, where: str) -> None:
    """``inputs`` in windows of WINDOW (a last, shorter one), each answer of
    type ``cls`` and as ``check`` says against its row of ``want``."""
    k = 0
    for window in chunks(inputs, WINDOW):
        answers = c.call_window(kind, window)
        assert len(answers) == len(window)
        for got in answers:
            assert isinstance(got, cls)
            check(got, want[k], f"{where} row {k + 1}, windowed")
            k += 1
    assert k == len(inputs)


# -- forward dynamics ---------------------------------------------------------


def fd_inputs(path: str) -> list[tuple[float, list[float], list[float], list[float]]]:
    rows = read_csv((DATA / path).read_text())
    return [(float(r["t"]), floats(r, POSE), floats(r, RATE), floats(r, [f"tau{i}" for i in range(1, 7)]))
            for r in rows]


def check_fd(got: sgp.ForwardSolution, want: dict[str, str], where: str) -> None:
    if check_row(got, want, where, [("xdd", ACC), ("lambda_", LAMBDA)]):
        assert math.isfinite(got.condition) and math.isfinite(got.mass_condition), where


@pytest.mark.parametrize("name,platform,path", FD_FILES, ids=[f[0] for f in FD_FILES])
def test_forward_dynamics_matches_the_offline_forward(start_daemon, name: str, platform: str | None,
                                                      path: str) -> None:
    want, inputs, _, d = against_offline(start_daemon, "forward", "--input", name, platform, path, fd_inputs)
    with sgp.Client(d.service, "spin") as c:
        check_singles(c, inputs, want, lambda c, t, x, xd, tau: c.forward((t, x, xd), tau), check_fd, name)
        check_windows(c, "forward", inputs, want, check_fd, sgp.ForwardSolution, name)
        # skip_lambda: the same x'', lambda zero
        t, x, xd, tau = inputs[0]
        lean = c.forward(sgp.Sample(t, x, xd, [0.0] * 6), tau, skip_lambda=True)
        assert reprs(lean.xdd) == reprs(floats(want[0], ACC)) and lean.lambda_ == (0.0,) * 18


def test_forward_dynamics_failures_are_statuses(start_daemon) -> None:
    d = start_daemon("fd-bad")
    t, x, xd, tau = fd_inputs("fd/case1_fd.csv")[0]
    with sgp.Client(d.service, "spin") as c:
        bad = c.forward((t, x, xd), [tau[0], math.nan, *tau[2:]])
        assert bad.status is sgp.Status.NON_FINITE_INPUT and not bad.ok
        assert bad.xdd == (0.0,) * 6 and 13 <= bad.detail_index <= 18  # a column of tau
        assert c.forward((t, x, xd), tau).ok


# -- forward kinematics -------------------------------------------------------


def fk_inputs(path: str) -> list[tuple[float, list[float], list[float], list[float]]]:
    rows = read_csv((DATA / path).read_text())
    return [(float(r["t"]), floats(r, [f"d{i}" for i in range(1, 7)]),
             floats(r, [f"dot_d{i}" for i in range(1, 7)]), floats(r, [f"ddot_d{i}" for i in range(1, 7)]))
            for r in rows]


def check_fk(got: sgp.FkSolution, want: dict[str, str], where: str) -> None:
    if check_row(got, want, where, [("x", POSE), ("xd", RATE), ("xdd", ACC)]):
        assert got.iterations == int(want["iterations"]), where
        assert got.residual < 1e-9, where


@pytest.mark.parametrize("name,platform,path", FK_FILES, ids=[f[0] for f in FK_FILES])
def test_forward_kinematics_matches_the_offline_fk(start_daemon, name: str, platform: str | None,
                                                   path: str) -> None:
    warm, inputs, args, d = against_offline(start_daemon, "fk", "--lengths", name, platform, path, fk_inputs)
    # warm: each row from the previous answer (the daemon keeps it per client)
    with sgp.Client(d.service, "spin") as c:
        check_singles(c, inputs, warm, sgp.Client.fk, check_fk, name)
    # warm, in windows: a new client starts cold, then each window from the last answer
    with sgp.Client(d.service, "hybrid") as c:
        check_windows(c, "fk", inputs, warm, check_fk, sgp.FkSolution, name)
    # cold: every row from the default start
    cold = offline("fk", "--lengths", str(DATA / path), "--cold", *args)
    with sgp.Client(d.service, "spin") as c:
        check_singles(c, inputs, cold, lambda c, *row: c.fk(*row, start="cold"), check_fk, f"{name}, cold,")
    # a guess for the first row, then warm; windows of 7 this time
    guess = floats(warm[0], POSE)
    guessed = offline("fk", "--lengths", str(DATA / path), "--guess", ",".join(repr(v) for v in guess), *args)
    with sgp.Client(d.service, "spin") as c:
        c.fk(*inputs[-1])  # a previous answer the guess must override
        k = 0
        for n, window in enumerate(chunks(inputs, 7)):
            for got in c.call_window("fk", window, start=tuple(guess) if n == 0 else "previous"):
                check_fk(got, guessed[k], f"{name} row {k + 1}, guessed")
                k += 1


def fk_warm_start(c: Any) -> list:
    """Case 1's first twelve rows as fk inputs, the first five asked through
    ``c`` (a local or a remote client) from the previous answer, each checked
    against the offline chain."""
    inputs = fk_inputs("case1_kin.csv")[:12]
    warm = offline("fk", "--lengths", str(DATA / "case1_kin.csv"))
    for k in range(5):
        check_fk(c.fk(*inputs[k]), warm[k], f"row {k + 1}")
    return inputs


def fk_cold_chain(first: int, n: int) -> list[dict[str, str]]:
    """The offline chain of case 1's rows ``first`` (1-based) to
    ``first + n - 1``, started cold at ``first``."""
    path = Path(tempfile.mkdtemp()) / "rows.csv"
    header = (DATA / "case1_kin.csv").read_text().splitlines()
    path.write_text("\n".join([header[0], *header[first:first + n]]) + "\n")
    return offline("fk", "--lengths", str(path))


def check_restarted_chain(c: Any, inputs: list) -> None:
    """After :func:`fk_warm_start` through ``c`` (a local or a remote client)
    and a daemon restarted with nothing in flight: rows 6 to 8, each from
    the previous answer, are the offline chain started cold at row 6 (the
    new daemon had no warm start for this client), and ``server_changes``
    is 1 after each."""
    for k, (row, want) in enumerate(zip(inputs[5:8], fk_cold_chain(6, 3))):
        check_fk(c.fk(*row), want, f"row {k + 6} after the restart")
        assert c.server_changes == 1, f"row {k + 6}"


def test_forward_kinematics_after_a_timeout_starts_cold(start_daemon) -> None:
    """After a request timed out (the daemon stopped), ``'previous'`` starts
    cold: the next answers are the cold chain's, not the warm one's."""
    d = start_daemon("fk-timeout")
    with sgp.Client(d.service, "spin") as c:
        inputs = fk_warm_start(c)
        os.kill(d.proc.pid, signal.SIGSTOP)
        try:
            with pytest.raises(sgp.RequestTimeout):
                c.fk(*inputs[5], timeout=0.1)
        finally:
            os.kill(d.proc.pid, signal.SIGCONT)
        # The chain from row 7 on, started cold at row 7.
        for k, (row, want) in enumerate(zip(inputs[6:9], fk_cold_chain(7, 3))):
            check_fk(c.fk(*row), want, f"row {k + 7} after the timeout")


def test_a_daemon_restarted_between_two_requests_is_counted(start_daemon) -> None:
    """A daemon killed and restarted between two requests, none in flight:
    the next request reaches the new daemon with no error, ``server_changes``
    counts it, and its answers are the chain started cold there (it had no
    warm start for this client); a reconnect is not counted."""
    d = start_daemon("fk-restart-between")
    with sgp.Client(d.service, "spin") as c:
        inputs = fk_warm_start(c)
        assert c.server_changes == 0
        d.kill()
        d.start()
        check_restarted_chain(c, inputs)
        c.reconnect()
        c.fk(*inputs[8])
        assert c.server_changes == 1


def test_forward_kinematics_lengths_only_and_bad_starts(start_daemon) -> None:
    inputs = fk_inputs("case1_kin.csv")[:5]
    d = start_daemon("fk-lengths")
    with sgp.Client(d.service, "spin") as c:
        t, dd, _, _ = inputs[0]
        only = c.fk(t, dd)  # rates None: zeros, so the pose's rates are zero
        assert only.ok and only.xd == (0.0,) * 6 and only.xdd == (0.0,) * 6
        full = c.fk(*inputs[0], start="cold")
        assert full.x == c.fk(t, dd, start="cold").x
        with pytest.raises(ValueError):
            c.fk(t, dd, start="sometimes")
        with pytest.raises(ValueError):
            c.fk(t, dd, start=(0.0,) * 5)
        bad = c.fk(t, dd, start=(0.0, 0.0, math.nan, 0.0, 0.0, 0.0))
        assert bad.status is sgp.Status.NON_FINITE_INPUT and 19 <= bad.detail_index <= 24  # the guess
        assert c.fk(t, dd, start="cold").ok


# -- windows ------------------------------------------------------------------


def same_answer(a: Any, b: Any) -> bool:
    """Equal but for seq and service time (repr: NaN and -0.0 compare too)."""
    strip = lambda s: repr(s._replace(seq=0, service_ns=0))  # noqa: E731
    return strip(a) == strip(b)


@pytest.mark.parametrize("wait", ["spin", "event"])
def test_a_window_is_answered_in_one_request_as_single_samples_are(start_daemon, wait: str) -> None:
    d = start_daemon("window")
    samples = Case(2).samples(3 * WINDOW + 5)
    with sgp.Client(d.service, wait) as c:
        single = [c.solve(s.t, s.x, s.xd, s.xdd) for s in samples]
        assert all(s.ok for s in single)
        for n in (1, 2, 7, WINDOW):
            seq_before = c._next_seq
            answers = c.call_window("inverse", samples[:n])
            assert c._next_seq == seq_before + 1, "one request per window"
            assert len(answers) == n
            assert len({a.seq for a in answers}) == 1 and answers[0].service_ns > 0
            for k, a in enumerate(answers):
                assert isinstance(a, sgp.Solution)
                assert same_answer(a, single[k]), f"window of {n}, sample {k}"
        # every sample, in windows, pipelined: MAX_IN_FLIGHT windows at once
        seqs = [c.submit_window(sgp.Kind.INVERSE, w) for w in chunks(samples, WINDOW)]
        assert c.in_flight == seqs
        got = [a for seq in seqs for a in c.wait_window(seq)]
        assert len(got) == len(samples)
        assert all(same_answer(a, b) for a, b in zip(got, single))
        # skip_lambda in a window
        lean = c.call_window(1, samples[:3], skip_lambda=True)
        assert [a.tau for a in lean] == [s.tau for s in single[:3]]
        assert all(a.lambda_ == (0.0,) * 18 for a in lean)
        # a one-sample window through submit_window and wait
        seq = c.submit_window("inverse", samples[:1])
        assert same_answer(c.wait(seq), single[0])
        raw_seq = c.submit_window("fk", [(0.0, [1.2] * 6, None, None)], start="cold")
        raw = c.wait_response(raw_seq)
        assert raw.kind == sgp.Kind.FK and raw.seq == raw_seq
        # misuse
        with pytest.raises(ValueError):
            c.call_window("inverse", [])
        with pytest.raises(ValueError):
            c.call_window("inverse", samples[:WINDOW + 1])
        with pytest.raises(ValueError):
            c.call_window("sideways", samples[:1])
        with pytest.raises(ValueError):
            c.call_window("inverse", [(0.0, [0.0] * 6, [0.0] * 6)])
        with pytest.raises(TypeError):
            c.call_window("inverse", [(0.0, ["a"] * 6, [0.0] * 6, [0.0] * 6)])
        assert same_answer(c.call_window("inverse", samples[:1])[0], single[0])  # loans were released


def test_a_window_with_a_failing_sample_answers_the_others(start_daemon) -> None:
    d = start_daemon("window-bad")
    samples = list(Case(1).samples(5))
    bad = samples[2]
    samples[2] = sgp.Sample(bad.t, [bad.x[0], bad.x[1], bad.x[2], bad.x[3], bad.x[4], math.nan], bad.xd, bad.xdd)
    with sgp.Client(d.service, "spin") as c:
        answers = c.call_window("inverse", samples)
        assert [str(a.status) for a in answers] == ["ok", "ok", "non_finite_input", "ok", "ok"]
        for k in (0, 1, 3, 4):
            s = samples[k]
            assert same_answer(answers[k], c.solve(s.t, s.x, s.xd, s.xdd))
