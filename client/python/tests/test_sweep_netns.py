"""A design sweep across hosts for real: a Dask scheduler and two workers,
each in its own network namespace with its own address, joined by veth
pairs to a bridge in this (the client's) namespace; the sweep from here
through the scheduler's address, its table equal bit for bit to the
one-process run, every chunk computed by one of the two remote workers.

Needs root (``ip netns add``; CI runs as root). Without it the test fails,
saying so, unless ``SGP_NO_NETNS=1`` is set, which skips it explicitly. The
namespaces, links and processes are removed whatever happens.
"""

from __future__ import annotations

import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Iterator

import pytest

import sgp
import sgp.sweep

from .conftest import die_with_parent
from .test_sweep_run import SMALL, same_outputs

PORT = 8786


def ip(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=30)


class Netns:
    """A bridge here and namespaces behind it: ``add(name, address)``."""

    def __init__(self, tag: str, subnet: str) -> None:
        self.tag, self.subnet = tag, subnet
        self.bridge = f"sgb{tag}"
        self.names: list[str] = []
        self.links: list[str] = [self.bridge]
        ip("link", "add", self.bridge, "type", "bridge")
        ip("addr", "add", f"{subnet}.1/24", "dev", self.bridge)
        ip("link", "set", self.bridge, "up")

    def add(self, role: str, host: int) -> tuple[str, str]:
        ns = f"sgp-sweep-{self.tag}-{role}"
        here, there = f"sgh{self.tag}{role[0]}{host}", f"sgn{self.tag}{role[0]}{host}"
        ip("netns", "add", ns)
        self.names.append(ns)
        ip("link", "add", here, "type", "veth", "peer", "name", there)
        self.links.append(here)
        ip("link", "set", there, "netns", ns)
        ip("link", "set", here, "master", self.bridge)
        ip("link", "set", here, "up")
        address = f"{self.subnet}.{host}"
        ip("-n", ns, "addr", "add", f"{address}/24", "dev", there)
        ip("-n", ns, "link", "set", there, "up")
        ip("-n", ns, "link", "set", "lo", "up")
        return ns, address

    def close(self) -> None:
        for ns in self.names:
            ip("netns", "del", ns, check=False)
        for link in self.links:
            ip("link", "del", link, check=False)


class Process:
    """A child in a namespace whose stderr is read by a thread, so that the
    test waits for the line that says it is ready."""

    def __init__(self, ns: str, args: list[str], log: Path) -> None:
        self.log = open(log, "w")
        self.lines: queue.Queue[str] = queue.Queue()
        self.proc = subprocess.Popen(["ip", "netns", "exec", ns, *args], stdout=self.log, stderr=subprocess.PIPE,
                                     text=True, preexec_fn=die_with_parent)
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.log.write(line)
            self.log.flush()
            self.lines.put(line)

    def wait_for(self, needle: str, timeout: float = 60.0) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.5)
            except queue.Empty:
                if self.proc.poll() is not None:
                    raise RuntimeError(f"exited with {self.proc.returncode} before `{needle}`")
                continue
            if needle in line:
                return line
        raise RuntimeError(f"no `{needle}` within {timeout} s")

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout=10)
        self.log.close()


@pytest.fixture
def hosts(tmp_path: Path) -> Iterator[tuple[str, list[int]]]:
    """A scheduler and two workers on three 'hosts'; yields the scheduler's
    address and the workers' pids."""
    if os.environ.get("SGP_NO_NETNS") == "1":
        pytest.skip("SGP_NO_NETNS=1: the network-namespace test is skipped on request")
    if os.geteuid() != 0:
        pytest.fail("the sweep's network-namespace test needs root (ip netns add); run as root, as CI does, "
                    "or set SGP_NO_NETNS=1 to skip it explicitly")
    tag = f"{os.getpid() % 10000:04d}"
    subnet = f"10.{200 + os.getpid() % 50}.{os.getpid() % 250}"
    net = Netns(tag, subnet)
    procs: list[Process] = []
    try:
        ns_s, addr_s = net.add("sched", 2)
        scheduler = f"tcp://{addr_s}:{PORT}"
        s = Process(ns_s, [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", addr_s, "--port",
                           str(PORT), "--no-dashboard"], tmp_path / "scheduler.log")
        procs.append(s)
        s.wait_for(f"Scheduler at:")
        workers = []
        for k, host in ((1, 3), (2, 4)):
            ns_w, addr_w = net.add(f"w{k}", host)
            w = Process(ns_w, [sys.executable, "-m", "distributed.cli.dask_worker", scheduler, "--host", addr_w,
                               "--nthreads", "1", "--nworkers", "1", "--no-nanny", "--no-dashboard",
                               "--name", f"w{k}"], tmp_path / f"worker{k}.log")
            procs.append(w)
            w.wait_for("Registered to:")
            workers.append(w.proc)
        yield scheduler, [w.pid for w in workers]
    finally:
        for p in reversed(procs):
            p.stop()
        net.close()


def test_a_sweep_across_three_namespaces_equals_the_one_process_run(hosts, tmp_path: Path) -> None:
    import distributed

    scheduler, worker_pids = hosts
    (tmp_path / "sweep.toml").write_text(SMALL.replace("chunk = 2", "chunk = 1"))
    cfg = sgp.sweep.load(tmp_path / "sweep.toml")
    with distributed.Client(scheduler, timeout="20s") as client:
        info = client.scheduler_info()
        addresses = sorted(w.split("//")[1].split(":")[0] for w in info["workers"])
        assert addresses == [f"{scheduler.split('//')[1].rsplit('.', 1)[0]}.{h}" for h in (3, 4)]
        # The workers' own pids: `ip netns exec` runs the worker as its child.
        remote_pids = set(client.run(os.getpid).values())
        result = sgp.sweep.run(cfg, client=client)
    assert result.info.scheduler == scheduler and result.info.workers == 2
    pids = {c["pid"] for c in result.info.chunks}
    assert pids <= remote_pids and len(pids) == 2, (pids, remote_pids)
    assert os.getpid() not in pids
    result.write(tmp_path / "netns")
    sgp.sweep.run(cfg, serial=True).write(tmp_path / "serial")
    same_outputs(tmp_path / "serial", tmp_path / "netns")
    # The namespaces are real: the scheduler's address is not one of ours.
    ours = subprocess.run(["ip", "-o", "addr"], capture_output=True, text=True, check=True).stdout
    assert f"inet {scheduler.split('//')[1].split(':')[0]}/" not in ours
