"""The native module's contract on arrays and errors: out= arrays filled in
place (np.shares_memory), bad arrays refused with TypeError / ValueError
naming the argument (never a crash), NaN as a status, bad platform files as
the sgp.errors class of their kind (file, line, key), the GIL released
while a batch runs."""

from __future__ import annotations

import re
import threading
import time

import numpy as np
import pytest

import sgp

from .conftest import DATA
from .native_data import platform, trajectory

HOME = np.array([-1.5, 0.0, 1.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def model() -> sgp.Platform:
    return sgp.Platform.preset("tsai2000")


def poses(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = np.tile(HOME, (n, 1))
    return x, np.zeros((n, 6)), np.zeros((n, 6))


def test_out_arrays_are_filled_in_place_and_returned(model: sgp.Platform) -> None:
    x, xd, xdd = poses(100)
    out = (np.full((100, 6), 5.0), np.full((100, 18), 5.0), np.full(100, 9, np.uint32))
    got = sgp.inverse(model, x, xd, xdd, out=out)
    for g, o in zip(got, out):
        assert g is o and np.shares_memory(g, o)
    assert (out[2] == 0).all() and not np.isin(out[0], [5.0]).any()
    # A view into a bigger buffer is written where it lies.
    buf = np.zeros((100, 30))
    tau, _, _ = sgp.inverse(model, x, xd, xdd, out=(buf[:, 2:8], np.empty((100, 18)), np.empty(100, np.uint32)))
    assert np.shares_memory(tau, buf) and tau.base is buf
    assert (buf[:, :2] == 0).all() and (buf[:, 8:] == 0).all()
    assert np.array_equal(buf[:, 2:8], sgp.inverse(model, x, xd, xdd)[0])
    # Two outputs in the columns of one buffer are refused: rust-numpy's
    # borrow check compares address ranges, which interleave.
    with pytest.raises(ValueError, match="output `lam` shares memory"):
        sgp.inverse(model, x, xd, xdd, out=(buf[:, 2:8], buf[:, 10:28], np.empty(100, np.uint32)))
    # Rows of one buffer do not overlap: accepted.
    rows = np.zeros((200, 18))
    tau, lam, _ = sgp.inverse(model, x, xd, xdd, out=(rows[:100, :6], rows[100:], np.empty(100, np.uint32)))
    assert np.shares_memory(tau, rows) and np.shares_memory(lam, rows)
    # Every call with out=: the same arrays back.
    for call, args, outs in [
        (sgp.forward, (x, xd, tau), (np.empty((100, 6)), np.empty((100, 18)), np.empty(100, np.uint32))),
        (sgp.limits.check, (x, xd, xdd), (np.empty(100, np.uint32), np.empty(100, np.uint32))),
        (sgp.workspace.classify, (x,), (np.empty(100, np.uint32), np.empty(100))),
    ]:
        got = call(model, *args, out=outs)
        assert all(g is o for g, o in zip(got, outs)), call
    d = np.full((3, 6), 1.25)
    outs = (np.empty((3, 6)), np.empty((3, 6)), np.empty((3, 6)), np.empty(3, np.uint32), np.empty(3, np.uint32))
    assert all(g is o for g, o in zip(sgp.fk(model, d, out=outs), outs))


def test_inputs_are_not_copied_or_changed(model: sgp.Platform) -> None:
    x, xd, xdd = poses(10)
    x.flags.writeable = False           # read-only inputs are fine
    before = x.copy()
    sgp.inverse(model, x, xd, xdd)
    assert np.array_equal(x, before)


BAD = [
    # (what, x, error, message)
    ("a list", [[0.0] * 6], TypeError, r"`x` must be a numpy array of float64 with shape \(N, 6\), not list"),
    ("float32", np.zeros((3, 6), np.float32), TypeError, r"not an array of float32"),
    ("int", np.zeros((3, 6), np.int64), TypeError, r"not an array of int64"),
    ("big-endian", np.zeros((3, 6), ">f8"), TypeError, r"`x` must be a numpy array of float64"),
    ("1-D", np.zeros(6), ValueError, r"`x` must have shape \(N, 6\), not \(6,\)"),
    ("5 columns", np.zeros((3, 5)), ValueError, r"not \(3, 5\)"),
    ("3-D", np.zeros((3, 6, 1)), ValueError, r"not \(3, 6, 1\)"),
    ("None", None, TypeError, r"not NoneType"),
    ("misaligned", np.frombuffer(b"\0" * (8 * 18 + 1), np.float64, 18, 1).reshape(3, 6), ValueError, "not aligned"),
]


@pytest.mark.parametrize("what,x,error,message", BAD, ids=[b[0] for b in BAD])
def test_bad_arrays_are_refused_naming_the_argument(model: sgp.Platform, what: str, x: object, error: type,
                                                    message: str) -> None:
    _, xd, xdd = poses(3)
    with pytest.raises(error, match=message):
        sgp.inverse(model, x, xd, xdd)
    with pytest.raises(error, match=message.replace("`x`", "`xd`").replace(r"\(N, 6\)", r"\(3, 6\)")):
        sgp.forward(model, np.zeros((3, 6)), x, xd) if "`x`" in message else sgp.forward(model, x, xd, xd)


def test_bad_outputs_and_arguments_are_refused(model: sgp.Platform) -> None:
    x, xd, xdd = poses(4)
    good = (np.empty((4, 6)), np.empty((4, 18)), np.empty(4, np.uint32))
    with pytest.raises(ValueError, match=r"`xd` must have shape \(4, 6\), not \(5, 6\)"):
        sgp.inverse(model, x, np.zeros((5, 6)), xdd)
    with pytest.raises(ValueError, match=r"`xdd` must have shape \(4, 6\), not \(5, 6\)"):
        sgp.inverse(model, x, xd, np.zeros((5, 6)))
    with pytest.raises(ValueError, match=r"`t` must have shape \(4,\)"):
        sgp.inverse(model, x, xd, xdd, t=np.zeros(3))
    with pytest.raises(ValueError, match=r"`out` must be a tuple of 3 arrays \(tau, lam, status\), not 2"):
        sgp.inverse(model, x, xd, xdd, out=good[:2])
    with pytest.raises(TypeError, match=r"`out` must be a tuple of 3 arrays"):
        sgp.inverse(model, x, xd, xdd, out=5)
    with pytest.raises(TypeError, match=r"`status` must be a numpy array of uint32"):
        sgp.inverse(model, x, xd, xdd, out=(good[0], good[1], np.empty(4, np.int64)))
    with pytest.raises(ValueError, match=r"`lam` must have shape \(4, 18\), not \(4, 6\)"):
        sgp.inverse(model, x, xd, xdd, out=(good[0], np.empty((4, 6)), good[2]))
    ro = np.empty((4, 6))
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="output `tau` is read-only"):
        sgp.inverse(model, x, xd, xdd, out=(ro, good[1], good[2]))
    # An output that is an input, or two outputs that overlap: refused, not raced.
    with pytest.raises(ValueError, match="output `tau` shares memory with another argument"):
        sgp.inverse(model, x, xd, xdd, out=(x, good[1], good[2]))
    both = np.empty((4, 24))
    with pytest.raises(ValueError, match="output `lam` shares memory"):
        sgp.inverse(model, x, xd, xdd, out=(both[:, :6], both[:, 2:20], good[2]))
    for threads in (0, 5000):
        with pytest.raises(ValueError, match="`threads` must be 1 to 1024"):
            sgp.inverse(model, x, xd, xdd, threads=threads)
    with pytest.raises(TypeError):
        sgp.inverse("tsai2000", x, xd, xdd)
    with pytest.raises(ValueError, match="`threads` > 1 needs `cold=True`"):
        sgp.fk(model, np.full((4, 6), 1.25), threads=2)
    with pytest.raises(ValueError, match="not both"):
        sgp.fk(model, np.full((4, 6), 1.25), cold=True, guess=tuple(HOME))
    with pytest.raises(ValueError, match="`max_condition` must be a number >= 1"):
        sgp.workspace.classify(model, x, max_condition=float("nan"))


def test_empty_batches_are_empty(model: sgp.Platform) -> None:
    tau, lam, status = sgp.inverse(model, *poses(0))
    assert tau.shape == (0, 6) and lam.shape == (0, 18) and status.shape == (0,)


def test_nan_and_unreachable_samples_get_a_status_and_nan(model: sgp.Platform) -> None:
    x, xd, xdd = poses(6)
    x[1, 2] = np.nan                 # non_finite_input
    x[3, 4] = np.pi / 2              # pitch_singular
    xdd[4, 0] = np.inf               # non_finite_input
    tau, lam, status = sgp.inverse(model, x, xd, xdd)
    names = [sgp.STATUS_NAMES[s] for s in status]
    assert names[0] == "ok" and names[1] == names[4] == "non_finite_input" and names[3] == "pitch_singular"
    assert names[2] == names[5] == "ok"
    text = (DATA / "desk6.toml").read_text().replace("[limb]\n", "[limb]\nstroke = [0.1, 0.4]\n", 1)
    desk6 = sgp.Platform.parse(text, "desk6 with a stroke")
    assert desk6.stroke == (0.1, 0.4)
    far = np.array([[0.0, 0.0, 5.0, 0.0, 0.0, 0.0]])
    assert sgp.STATUS_NAMES[sgp.inverse(desk6, far, far * 0, far * 0)[2][0]] == "out_of_stroke"
    for i, name in enumerate(names):
        assert np.isnan(tau[i]).all() == (name != "ok") and np.isnan(lam[i]).all() == (name != "ok")
    # A time that is not finite fails its sample too (t is only checked).
    t = np.zeros(6)
    t[2] = np.nan
    assert [sgp.STATUS_NAMES[s] for s in sgp.inverse(model, x, xd, xdd, t=t)[2]][2] == "non_finite_input"
    # The warnings of a sample without an answer are 0, whatever the array held.
    limited = platform("tsai2000_limits")
    warnings = np.full(6, 0xFFFF, np.uint32)
    _, _, status = sgp.inverse(limited, x, xd, xdd, warnings=warnings)
    assert ((warnings == 0) | (status == 0)).all() and (warnings[status != 0] == 0).all()
    assert (warnings[status == 0] != 0xFFFF).all()
    # Forward dynamics likewise: NaN rows where a state has no answer.
    tau_in = np.zeros((6, 6))
    xdd_out, lam_out, fstatus = sgp.forward(model, x, xd, tau_in)
    for i in range(6):
        failed = fstatus[i] != 0
        assert failed == (i in (1, 3)), (i, sgp.STATUS_NAMES[fstatus[i]])
        assert np.isnan(xdd_out[i]).all() == failed and np.isnan(lam_out[i]).all() == failed


def expected_messages() -> list[tuple[str, str]]:
    rows = (DATA / "malformed" / "EXPECTED.tsv").read_text().splitlines()
    return [tuple(r.split("\t", 1)) for r in rows if r.split("\t")[0].endswith(".toml")]


@pytest.mark.parametrize("name,expected", expected_messages(), ids=[e[0] for e in expected_messages()])
def test_a_malformed_platform_file_names_file_line_and_key(name: str, expected: str) -> None:
    path = DATA / "malformed" / name
    with pytest.raises(sgp.PlatformError) as info:
        sgp.Platform.from_toml(path)
    e = info.value
    assert isinstance(e, sgp.SgpError) and isinstance(e, ValueError)
    assert str(e).startswith(f"{path}{expected}"), str(e)
    assert e.origin == str(path)
    m = re.match(r":(\d+):(\d+)?", expected)
    if expected.startswith(": cannot read"):
        assert type(e) is sgp.PlatformReadError and e.line is None
    elif m and m.group(2):
        assert type(e) is sgp.PlatformSyntaxError and (e.line, e.column) == (int(m.group(1)), int(m.group(2)))
    else:
        assert type(e) is sgp.PlatformInvalid and e.line == int(m.group(1))
        assert f"`{e.key}`" in expected


def test_platform_errors_of_every_kind() -> None:
    with pytest.raises(sgp.UnknownPlatform, match="`nope` is neither a built-in platform") as info:
        sgp.Platform.preset("nope")
    assert info.value.name == "nope" and info.value.known == ["tsai2000"]
    with pytest.raises(sgp.PlatformReadError, match="missing.toml: cannot read"):
        sgp.Platform.from_toml(DATA / "missing.toml")
    text = (DATA / "tsai2000.toml").read_text()
    with pytest.raises(sgp.PlatformFormatError) as info:
        sgp.Platform.parse("format = 7\n" + text, "f.toml")
    assert (info.value.line, info.value.key, info.value.found) == (1, "format", 7)
    with pytest.raises(sgp.PlatformSyntaxError, match="^s.toml:1:1"):
        sgp.Platform.parse("", "s.toml")


def test_the_model_knows_its_hash_and_limits() -> None:
    m = platform("desk6_limits")
    assert m.hash == sgp.platform_hash(DATA / "desk6_limits.toml")
    assert m == sgp.Platform.load(str(DATA / "desk6_limits.toml")) and m != platform("desk6")
    assert m.limits["force"] == [-30.0, 40.0] and platform("desk6").limits is None
    assert sgp.Platform.preset("tsai2000").hash == platform("tsai2000").hash
    assert repr(m).startswith("Platform(") and m.hash[:12] in repr(m)


def test_the_gil_is_released_while_a_batch_solves(model: sgp.Platform) -> None:
    """A Python thread notes the time again and again while the main thread
    solves one long batch: with the GIL held it could note none inside the
    batch (it would run only before and after)."""
    x, xd, xdd = poses(400_000)
    stamps: list[float] = []
    running = threading.Event()
    done = threading.Event()

    def note() -> None:
        running.set()
        while not done.is_set():
            stamps.append(time.perf_counter())
            time.sleep(0.0005)

    th = threading.Thread(target=note)
    th.start()
    running.wait()
    started = time.perf_counter()
    sgp.inverse(model, x, xd, xdd)
    ended = time.perf_counter()
    done.set()
    th.join()
    # The middle of the batch, away from the switch interval (5 ms) at either end.
    inside = [s for s in stamps if started + 0.02 < s < ended - 0.02]
    assert ended - started > 0.1, f"the batch took only {ended - started:.3f} s: too short to tell"
    assert len(inside) >= 10, f"{len(inside)} notes in the middle {ended - started - 0.04:.3f} s of the batch"
