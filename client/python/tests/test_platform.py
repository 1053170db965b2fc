"""The platform's identity on the service (docs/wire.md, "Services",
service attributes): two real daemons serving tsai2000 and desk6, clients
that require one or the other, ``sgpd --echo``, and ``python -m sgp solve
--platform``."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import pytest

import sgp
from sgp.trajectory import Case

from .conftest import DATA, python_sgp, run_sgp

TSAI_HASH = "2a4bcacadc4927a48836732d9568dc3ec1d0d6ded4f49487d0023b5e10d0a27d"
DESK_HASH = "fd5b9b67bd4cc3d94014b1a059c01b945ad8231be8b1f578fdf25bd88da9dcd6"
TSAI = "tsai2000 (2a4bcacadc49)"
DESK = "desk6 (fd5b9b67bd4c)"
SAMPLE = Case(1).sample(0.3)


def test_a_platform_id_is_a_file_or_a_hash() -> None:
    assert sgp.platform_id(DATA / "desk6.toml") == sgp.PlatformId("desk6", DESK_HASH)
    assert str(sgp.platform_id(DATA / "tsai2000.toml")) == TSAI
    assert str(sgp.PlatformId.of(DESK_HASH.upper())) == "platform fd5b9b67bd4c"
    with pytest.raises(ValueError, match="not a platform hash"):
        sgp.PlatformId.of("fd5b9b67")
    with pytest.raises(ValueError, match="not a platform hash"):
        sgp.Client("sgp-pytest/unused", require_platform="desk6")


def test_a_client_requiring_a_platform_connects_only_to_a_daemon_serving_it(start_daemon) -> None:
    tsai = start_daemon("tsai", wait="spin")
    desk = start_daemon("desk", wait="spin", platform=str(DATA / "desk6.toml"))

    # Any client reads what the daemon serves.
    with sgp.Client(tsai.service, "spin") as c:
        assert c.platform == sgp.PlatformId("tsai2000", TSAI_HASH)
        assert c.serves == "physics"
    # Requiring the right one connects (by hash, or by id), and it answers.
    with sgp.Client(tsai.service, "spin", require_platform=TSAI_HASH) as c:
        assert c.solve(SAMPLE.t, SAMPLE.x, SAMPLE.xd, SAMPLE.xdd, timeout=2.0).ok
    with sgp.Client(desk.service, "spin", require_platform=sgp.platform_id(DATA / "desk6.toml")) as c:
        assert c.platform == sgp.PlatformId("desk6", DESK_HASH)

    # Requiring the other is refused at once, naming both.
    for daemon, served, required in (
        (tsai, sgp.PlatformId("tsai2000", TSAI_HASH), sgp.platform_id(DATA / "desk6.toml")),
        (desk, sgp.PlatformId("desk6", DESK_HASH), sgp.platform_id(DATA / "tsai2000.toml")),
    ):
        started = time.monotonic()
        with pytest.raises(sgp.PlatformMismatch) as e:
            sgp.Client(daemon.service, "spin", connect_timeout=5.0, require_platform=required)
        assert time.monotonic() - started < 2.0
        assert type(e.value) is sgp.PlatformMismatch
        assert (e.value.service, e.value.served, e.value.required) == (daemon.service, served, required)
        assert f"serves {served}, not {required}, which this client requires" in str(e.value)
    # A bare hash: the message shows its short form.
    with pytest.raises(sgp.PlatformMismatch, match=r"serves tsai2000 \(2a4bcacadc49\), not platform fd5b9b67bd4c"):
        sgp.Client(tsai.service, "spin", require_platform=DESK_HASH)

    # python -m sgp solve --platform: the same refusal, exit 4, no output.
    out = python_sgp("solve", "--case", "1", "--service", tsai.service, "--platform", str(DATA / "desk6.toml"))
    assert out.returncode == 4, out.stderr
    assert f"serves {TSAI}, not {DESK}".encode() in out.stderr, out.stderr
    assert out.stdout == b""
    out = python_sgp("solve", "--case", "1", "--samples", "5", "--service", tsai.service, "--platform", TSAI_HASH)
    assert out.returncode == 0, out.stderr
    # The built-in name, as sgp's --platform takes it; an unknown name exits 2.
    out = python_sgp("solve", "--case", "1", "--samples", "5", "--service", tsai.service, "--platform", "tsai2000")
    assert out.returncode == 0, out.stderr
    out = python_sgp("solve", "--case", "1", "--service", tsai.service, "--platform", "desk6")
    assert out.returncode == 2 and b"--platform desk6:" in out.stderr, out.stderr
    assert b"tsai2000" in out.stderr, out.stderr
    out = python_sgp("solve", "--case", "1", "--service", desk.service, "--platform", "tsai2000")
    assert out.returncode == 4 and f"serves {DESK}, not {TSAI}".encode() in out.stderr, out.stderr


def test_the_echo_server_claims_no_platform(start_daemon) -> None:
    echo = start_daemon("echo", wait="spin", extra=("--echo",))
    with sgp.Client(echo.service, "spin") as c:
        assert c.platform is None
        assert c.serves == "echo"
    with pytest.raises(sgp.PlatformUnknown) as e:
        sgp.Client(echo.service, "spin", require_platform=TSAI_HASH)
    assert isinstance(e.value, sgp.PlatformMismatch) and e.value.served is None
    assert "sgpd --echo" in str(e.value) and "this client requires platform 2a4bcacadc49" in str(e.value)


def test_sgp_iox2_root_gives_a_world_of_its_own(start_daemon, tmp_path, monkeypatch, request) -> None:
    """``SGP_IOX2_ROOT`` as in the Rust processes: a daemon started with it
    is reached by a client with the same value, and by no other, under the
    same service name (its files are under that root, its shared memory
    under a prefix of its own)."""
    # Short: iceoryx2's events are Unix sockets under the root, whose paths
    # may have 108 bytes at most (pytest's tmp_path is too long for that).
    root = Path(tempfile.mkdtemp(prefix="sgp-py-iox2-", dir="/tmp"))
    request.addfinalizer(lambda: shutil.rmtree(root, ignore_errors=True))
    monkeypatch.setenv("SGP_IOX2_ROOT", str(root))
    d = start_daemon("root", wait="spin")
    with sgp.Client(d.service, "spin") as c:
        assert c.solve(SAMPLE.t, SAMPLE.x, SAMPLE.xd, SAMPLE.xdd, timeout=2.0).ok
    assert any(root.iterdir()), "the daemon's iceoryx2 files are not under the root"
    # The Rust command line agrees (the same root, the same prefix).
    out = run_sgp("solve", "--remote", "--service", d.service, "--case", "1")
    assert out.returncode == 0, out.stderr.decode()
    monkeypatch.setenv("SGP_IOX2_ROOT", str(tmp_path / "another"))
    with pytest.raises(sgp.NoDaemon):
        sgp.Client(d.service, "spin", connect_timeout=0.2)
    monkeypatch.delenv("SGP_IOX2_ROOT")
    with pytest.raises(sgp.NoDaemon):
        sgp.Client(d.service, "spin", connect_timeout=0.2)
    monkeypatch.setenv("SGP_IOX2_ROOT", "relative/dir")
    with pytest.raises(sgp.ConnectFailed, match="SGP_IOX2_ROOT='relative/dir' is not an absolute"):
        sgp.Client(d.service, "spin", connect_timeout=0.2)
