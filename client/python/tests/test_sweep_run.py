"""Design sweeps run (``sgp.sweep``, ``sgp sweep``): the one-process run
against Dask's (bit for bit), a worker killed mid-sweep (the table complete,
no design twice, the lost chunks re-run elsewhere), each design's figures
against the ``sgp`` command line's own routes (``sgp solve`` substructure and
dense, ``sgp workspace``), the Pareto front by brute force, the page in
headless Chromium, and the command line's exit codes."""

from __future__ import annotations

import csv
import io
import json
import math
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import sgp
import sgp.sweep
from sgp.csvio import write_trajectory
from sgp.sweep.designs import Layout, build, design_spec, design_values, toml_text

from .conftest import REPO, SGP, die_with_parent, run_sgp

# The small sweep (12 designs x 3 motions, a 9 x 9 x 2 workspace grid) as text.
SMALL = (Path(__file__).parent / "data" / "sweep_small.toml").read_text()


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> sgp.sweep.SweepConfig:
    d = tmp_path_factory.mktemp("sweep")
    (d / "sweep.toml").write_text(SMALL)
    return sgp.sweep.load(d / "sweep.toml")


@pytest.fixture(scope="module")
def serial(small: sgp.sweep.SweepConfig, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("serial")
    sgp.sweep.run(small, serial=True).write(out)
    return out


def read_csv(path: Path) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(path.read_text())))


def same_outputs(a: Path, b: Path) -> None:
    """The two runs' tables, bit for bit: the CSV byte for byte, the
    Parquet tables column by column (floats by their bits, NaN included)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    assert (a / "designs.csv").read_bytes() == (b / "designs.csv").read_bytes()
    ta, tb = pq.read_table(a / "designs.parquet"), pq.read_table(b / "designs.parquet")
    assert ta.schema == tb.schema and ta.num_rows == tb.num_rows
    for name in ta.column_names:
        ca, cb = ta.column(name), tb.column(name)
        if pa.types.is_floating(ca.type):
            assert np.array_equal(ca.to_numpy().view(np.uint64), cb.to_numpy().view(np.uint64)), name
        else:
            assert ca.to_pylist() == cb.to_pylist(), name


def test_dask_gives_the_one_process_table_bit_for_bit(small, serial: Path, tmp_path: Path) -> None:
    result = sgp.sweep.run(small, workers=2, progress=None)
    paths = result.write(tmp_path)
    assert [Path(p).name for p in paths] == list(sgp.sweep.OUTPUTS)
    same_outputs(serial, tmp_path)
    info = json.loads((tmp_path / "sweep.json").read_text())
    assert info["mode"] == "dask" and info["workers"] == 2 and info["designs"] == 12
    assert sorted(c["start"] for c in info["chunks"]) == list(range(0, 12, 2))
    # Both workers took part.
    assert len({c["pid"] for c in info["chunks"]}) == 2


def test_the_table_holds_what_it_says(serial: Path) -> None:
    rows = read_csv(serial / "designs.csv")
    assert [int(r["design"]) for r in rows] == list(range(12))
    assert all(r["valid"] == "true" and r["samples"] == str(3 * 41) for r in rows)
    import pyarrow.parquet as pq

    t = pq.read_table(serial / "designs.parquet")
    assert t.num_rows == 12 and t.column_names == list(rows[0].keys())
    # CSV numbers read back to the Parquet values, bit for bit.
    for name in ("peak_tau", "workspace_share", "worst_condition", "peak_speed"):
        assert [float(r[name]) for r in rows] == t.column(name).to_pylist()
    # A heavier payload needs more force, the same speeds and lengths.
    for a, b in zip(rows[0::2], rows[1::2]):
        assert float(b["peak_tau"]) > float(a["peak_tau"])
        assert (a["peak_speed"], a["d_min"], a["d_max"]) == (b["peak_speed"], b["d_min"], b["d_max"])
    assert {r["limits_broken"] for r in rows} == {"", "force_limit", "speed_limit", "force_limit+speed_limit"}
    assert all((r["limits_ok"] == "true") == (r["limits_broken"] == "" and r["failed"] == "0") for r in rows)


def test_a_design_whose_motion_fails_in_places(small: sgp.sweep.SweepConfig) -> None:
    """Samples without an answer are counted, the first one named, and left
    out of every figure (the figures of the solved rows, from a direct
    ``sgp.inverse``); the outputs reused from the design before hold no
    stale rows."""
    import dataclasses

    from sgp.sweep.evaluate import _prepare, evaluate

    prep = _prepare(small)
    model = build(small, Layout.of(small), 0)[1]
    assert model is not None
    whole = evaluate(small, prep, model)
    assert whole["failed"] == 0
    x = prep.x.copy()
    x[5, 2] = math.nan  # non_finite_input
    x[7, 4] = math.pi / 2  # pitch_singular
    broken = dataclasses.replace(prep, x=x)
    row = evaluate(small, broken, model)
    n = len(x)
    warnings, d, d_dot, cond = np.empty(n, np.uint32), np.empty((n, 6)), np.empty((n, 6)), np.empty(n)
    tau, _, status = sgp.inverse(model, x, prep.xd, prep.xdd, t=prep.t, warnings=warnings, limbs=(d, d_dot, cond))
    ok = status == 0
    assert list(np.flatnonzero(~ok)) == [5, 7]
    name, i = prep.motion_of[5]
    assert row["failed"] == 2 and row["first_failure"] == f"{name}[{i}]: non_finite_input"
    assert row["peak_tau"] == float(np.abs(tau[ok]).max())
    assert row["peak_speed"] == float(np.abs(d_dot[ok]).max())
    assert (row["d_min"], row["d_max"]) == (float(d[ok].min()), float(d[ok].max()))
    assert row["worst_condition"] == float(cond[ok].max()) and not row["limits_ok"]
    broken = int(np.bitwise_or.reduce(warnings[ok]))
    assert row["limits_broken"] == "+".join(name for name, bit in sgp._sgp.LIMIT_BITS if broken & bit)
    # The design after it, on the whole motion again: as before, bit for bit.
    assert evaluate(small, prep, model) == whole


def test_the_figures_name_their_limb_see_retracting_limbs_and_singular_poses(small: sgp.sweep.SweepConfig) -> None:
    """The peak force's limb is the limb of the largest |tau| (from a direct
    ``sgp.inverse``); the peak speed is of |d'|, the same when the rates are
    negated (the same forces, every d' of the other sign); a singular pose
    among the samples makes the worst condition infinite."""
    import dataclasses

    from sgp.sweep.evaluate import _prepare, evaluate

    prep = _prepare(small)
    model = build(small, Layout.of(small), 0)[1]
    assert model is not None
    row = evaluate(small, prep, model)
    tau, _, status = sgp.inverse(model, prep.x, prep.xd, prep.xdd, t=prep.t)
    assert (status == 0).all()
    assert row["peak_tau_limb"] == int(np.argmax(np.abs(tau))) % 6 + 1
    # Rates off the motion's own by a drift (each sample is solved on its
    # own): its fastest limb then extends faster than any retracts, or the
    # other way round, which the motion's own symmetric rates never show.
    drifted = dataclasses.replace(prep, xd=prep.xd + np.array([0.3, 0.0, 0.2, 0.0, 0.0, 0.0]))
    n = len(prep.t)
    d_dot = np.empty((n, 6))
    sgp.inverse(model, drifted.x, drifted.xd, drifted.xdd, t=prep.t, limbs=(np.empty((n, 6)), d_dot, np.empty(n)))
    assert float(d_dot.max()) != float(-d_dot.min()), "the drift leaves the rates symmetric: the test misses its case"
    forwards = evaluate(small, drifted, model)
    backwards = evaluate(small, dataclasses.replace(drifted, xd=-drifted.xd), model)
    assert forwards["peak_speed"] == backwards["peak_speed"] == float(np.abs(d_dot).max())
    assert forwards["peak_tau"] == backwards["peak_tau"]
    assert forwards["peak_tau_limb"] == backwards["peak_tau_limb"]
    # A singular pose: the platform level at the height where the system
    # loses rank, found along a vertical line through the first pose.
    line = np.repeat(prep.x[:1], 4001, axis=0)
    line[:, 2] = np.linspace(0.0, 2.0, 4001)
    line[:, 3:] = 0.0
    rest = np.zeros_like(line)
    _, _, st = sgp.inverse(model, line, rest, rest)
    singular = np.flatnonzero(st == sgp._sgp.STATUS_NAMES.index("singular_pose"))
    assert len(singular) > 0, "no singular pose on the line: the test misses its case"
    x = prep.x.copy()
    x[3] = line[singular[0]]
    row = evaluate(small, dataclasses.replace(prep, x=x), model)
    assert row["failed"] == 1 and row["first_failure"].endswith(": singular_pose"), row["first_failure"]
    assert row["worst_condition"] == math.inf


def test_each_design_against_the_command_line(small, serial: Path, tmp_path: Path) -> None:
    """The sweep's figures of two designs from `sgp solve` (the substructure
    route, bit for bit; the dense 24x24 route to rounding) and `sgp
    workspace` (the same classification, the same count)."""
    rows = read_csv(serial / "designs.csv")
    layout = Layout.of(small)
    for i in (0, 9):
        spec = design_spec(small, layout, design_values(small, i))
        plat = tmp_path / f"design{i}.toml"
        plat.write_text(toml_text(spec))
        assert sgp.Platform.from_toml(plat).hash == rows[i]["hash"] == build(small, layout, i)[1].hash
        for solver in ("substructure", "dense"):
            peak = 0.0
            for m in small.motions:
                traj = tmp_path / f"{m.name}.csv"
                with open(traj, "w") as f:
                    write_trajectory(f, [sgp.Sample(*s) for s in zip(m.t, m.x, m.xd, m.xdd)])
                out = run_sgp("solve", "--platform", str(plat), "--trajectory", str(traj), "--solver", solver,
                              "--out", "-")
                assert out.returncode == 0, out.stderr.decode()
                sol = read_csv_text(out.stdout.decode())
                peak = max(peak, max(abs(float(r[f"tau{k}"])) for r in sol for k in range(1, 7)))
            want = float(rows[i]["peak_tau"])
            if solver == "substructure":
                assert peak == want
            else:
                assert abs(peak - want) <= 1e-12 * want
        g = small.workspace
        out = run_sgp("workspace", "--platform", str(plat), "--x", f"{g.x[0]!r},{g.x[-1]!r}",
                      "--y", f"{g.y[0]!r},{g.y[-1]!r}", "--grid", f"{len(g.x)},{len(g.y)}",
                      "--z", ",".join(repr(z) for z in g.z), "--out", str(tmp_path / f"ws{i}"))
        assert out.returncode == 0, out.stderr.decode()
        cells = read_csv(tmp_path / f"ws{i}" / "position.csv")
        assert len(cells) == g.points
        share = sum(c["class"] == "reachable" for c in cells) / len(cells)
        assert share == float(rows[i]["workspace_share"])


def test_the_worst_condition_by_the_single_solver(small, serial: Path) -> None:
    """The condition number depends on the pose alone: the workspace
    classification's single solve of the motions' poses gives the window
    solver's worst condition back, bit for bit."""
    rows = read_csv(serial / "designs.csv")
    layout = Layout.of(small)
    for i in range(small.designs):
        model = build(small, layout, i)[1]
        worst = max(float(sgp.workspace.classify(model, np.array(m.x))[1].max()) for m in small.motions)
        assert worst == float(rows[i]["worst_condition"]), i


def read_csv_text(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def test_the_pareto_front_by_brute_force(serial: Path) -> None:
    rows = read_csv(serial / "designs.csv")
    eligible = [r["valid"] == "true" and r["failed"] == "0" for r in rows]
    pts = [(float(r["peak_tau"]), float(r["workspace_share"])) for r in rows]
    for i, (c, g) in enumerate(pts):
        dominated = any(c2 <= c and g2 >= g and (c2 < c or g2 > g) for (c2, g2), e in zip(pts, eligible) if e)
        assert (rows[i]["pareto"] == "true") == (eligible[i] and not dominated), (i, pts[i])
    assert any(r["pareto"] == "true" for r in rows)
    from sgp.sweep.table import pareto

    # Ties are all on the front; NaN and ineligible points never.
    assert pareto([1.0, 1.0, 2.0, math.nan, 0.5], [0.5, 0.5, 0.9, 1.0, 1.0], [True, True, True, True, False]) == \
        [True, True, True, False, False]


def test_a_worker_killed_mid_sweep(small, serial: Path, tmp_path: Path) -> None:
    """SIGKILL of the worker with the most tasks, right after the first chunk
    came back: its chunks are re-run by the other worker (or its restarted
    self), the table is complete, no design twice, equal to the one-process
    run bit for bit."""
    import distributed

    heavy = sgp.sweep.config.parse(
        SMALL.replace("count = 9 }", "count = 101 }").replace("chunk = 2", "chunk = 1"), "heavy.toml")
    ref = sgp.sweep.run(heavy, serial=True)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        pids = client.run(os.getpid)
        lost: dict[str, object] = {}

        def on_chunk(chunk: sgp.sweep.ChunkResult) -> None:
            if lost:
                return
            processing = client.processing()
            victim = max(processing, key=lambda a: len(processing[a]))
            lost.update(pid=pids[victim], keys=set(processing[victim]))
            os.kill(pids[victim], signal.SIGKILL)

        result = sgp.sweep.run(heavy, client=client, on_chunk=on_chunk)
    assert lost["keys"], "the killed worker had no task in hand"
    chunk_pid = {f"sgp-sweep-{heavy.token[:12]}-{c['start']}": c["pid"] for c in result.info.chunks}
    rerun = [k for k in lost["keys"] if chunk_pid[k] != lost["pid"]]
    assert rerun, f"no chunk of the killed worker was re-run: {lost}"
    assert result.table.columns["design"] == list(range(heavy.designs))
    a, b = tmp_path / "ref", tmp_path / "killed"
    ref.write(a)
    result.write(b)
    same_outputs(a, b)


def chromium() -> str:
    c = os.environ.get("SGP_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    if not c:
        pytest.fail("Chromium not found: the sweep page's browser test needs it. Install Debian's `chromium` "
                    "(apt-get install -y -qq chromium; scripts/test.sh does this) or set SGP_CHROMIUM")
    return c


def check_page(page: Path, shot: Path) -> dict:
    script = REPO / "client" / "cli" / "tests" / "browser" / "check_page.py"
    out = subprocess.run([sys.executable, str(script), chromium(), str(page), str(shot), "1366", "900"],
                         capture_output=True, timeout=90, preexec_fn=die_with_parent)
    assert out.returncode == 0, out.stderr.decode()
    return json.loads(out.stdout)


def problems(report: dict) -> list[str]:
    found = []
    if len(report["svgs"]) != 1:
        found.append(f"{len(report['svgs'])} SVGs")
    for s in report["svgs"]:
        if not (s["width"] > 0 and s["height"] > 0 and s["shapes"] > 12):
            found.append(f"SVG rendered {s['width']} x {s['height']} with {s['shapes']} shapes")
    found += [f"logged: {e}" for e in report["errors"]]
    if report["page_width"] > 1366:
        found.append(f"page {report['page_width']} px wide")
    return found


def test_the_page_renders_in_a_real_browser(serial: Path, tmp_path: Path) -> None:
    page = serial / "pareto.html"
    html = page.read_text()
    assert html.count("<circle") == 12 and "<path d=" in html and "The Pareto front" in html
    report = check_page(page, tmp_path / "pareto.png")
    assert problems(report) == []
    assert (tmp_path / "pareto.png").stat().st_size > 20_000
    # The same checks catch a broken page.
    start = html.index("<svg")
    end = html.index("</svg>") + len("</svg>")
    broken = tmp_path / "broken.html"
    broken.write_text(html[:start] + '<svg width="0" height="0"></svg>'
                      + html[end:].replace("</body>", "<script>console.error('broken on purpose')</script></body>"))
    found = problems(check_page(broken, tmp_path / "broken.png"))
    assert any(p.startswith("SVG rendered 0 x 0") for p in found), found
    assert any("broken on purpose" in p for p in found), found


def sgp_sweep(*args: str, env: dict[str, str] | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run([str(SGP), "sweep", *args], capture_output=True, timeout=120, preexec_fn=die_with_parent,
                          env={**os.environ, **(env or {})}, cwd=cwd)


def test_the_command_line(small, serial: Path, tmp_path: Path) -> None:
    cfg = Path(small.origin)
    out = sgp_sweep("--config", str(cfg), "--out", str(tmp_path / "a"), "--serial", "--python", sys.executable)
    assert out.returncode == 0, out.stderr.decode()
    err = out.stderr.decode()
    assert "sweep [" in err and "12/12 designs (100 %)" in err and "on the Pareto front" in err
    same_outputs(serial, tmp_path / "a")
    # The interpreter from SGP_PYTHON, on Dask.
    out = sgp_sweep("--config", str(cfg), "--out", str(tmp_path / "b"), "--workers", "1", "--quiet",
                    env={"SGP_PYTHON": sys.executable})
    assert out.returncode == 0, out.stderr.decode()
    assert "sweep [" not in out.stderr.decode()
    same_outputs(serial, tmp_path / "b")


def test_the_command_lines_errors(small, tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.replace("cases = [1, 3, 6]", "cases = [1, 3, 9]"))
    out = sgp_sweep("--config", str(bad), "--out", str(tmp_path / "x"), "--python", sys.executable)
    assert out.returncode == 2 and f"{bad}:10: `motions.cases[2]`: must be 1..7, not 9" in out.stderr.decode()
    out = sgp_sweep("--config", str(tmp_path / "absent.toml"), "--out", str(tmp_path / "x"))
    assert out.returncode == 2 and "absent.toml: cannot read" in out.stderr.decode()
    out = sgp_sweep("--config", str(bad), "--out", "x", "--scheduler", "localhost:8786")
    assert out.returncode == 2 and "expected tcp://HOST:PORT" in out.stderr.decode()
    # An interpreter without the package (run elsewhere than client/python,
    # whose sgp/ it would import): exit 4 and the install command.
    bare = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(bare)], check=True, timeout=60)
    out = sgp_sweep("--config", str(small.origin), "--out", str(tmp_path / "x"), "--python",
                    str(bare / "bin" / "python"), cwd=tmp_path)
    assert out.returncode == 4
    assert "has no module `sgp`" in out.stderr.decode() and "pip install './client/python[sweep]'" in \
        out.stderr.decode()
    # One with (a stand-in of) the package but not Dask: the Dask install command.
    site = Path(subprocess.run([str(bare / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               capture_output=True, text=True, check=True, timeout=30, cwd=tmp_path).stdout.strip())
    (site / "sgp" / "sweep").mkdir(parents=True)
    for stub in ("__init__.py", "_sgp.py", "sweep/__init__.py"):
        (site / "sgp" / stub).write_text("")
    out = sgp_sweep("--config", str(small.origin), "--out", str(tmp_path / "x"), "--python",
                    str(bare / "bin" / "python"), cwd=tmp_path)
    assert out.returncode == 4
    assert "has no module `distributed`" in out.stderr.decode(), out.stderr.decode()
    assert "pip install 'dask[distributed]==2026.11.0' pyarrow==26.0.1" in out.stderr.decode()
    out = sgp_sweep("--config", str(small.origin), "--out", str(tmp_path / "x"), "--python", "/nonexistent/python")
    assert out.returncode == 4 and "cannot run the Python interpreter `/nonexistent/python`" in out.stderr.decode()
    # No scheduler there: exit 4, named.
    out = sgp_sweep("--config", str(small.origin), "--out", str(tmp_path / "x"), "--python", sys.executable,
                    "--scheduler", "tcp://127.0.0.1:9")
    assert out.returncode == 4 and "no Dask scheduler at tcp://127.0.0.1:9" in out.stderr.decode()
