"""SWEEP.toml: every malformed file names the file, the line and the key;
defaults as docs/sweep.md says; the designs' layout and grid."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import sgp
from sgp.sweep import SweepConfigError, load
from sgp.sweep.designs import Layout, build, design_spec, design_values, fit, joints, toml_text

from .conftest import DATA

GOOD = """\
[base]
platform = "tsai2000"

[design]
base_radius = { from = 1.4, to = 1.6, count = 3 }
payload = [0.0, 0.5]

[motions]
cases = [1, 2]
samples = 51

[workspace]
x = { from = -2.0, to = -1.0, count = 5 }
y = [-0.2, 0.0, 0.2]
z = [1.0]
"""


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def error(tmp_path: Path, text: str) -> SweepConfigError:
    with pytest.raises(SweepConfigError) as e:
        load(write(tmp_path, text))
    return e.value


def test_a_good_file_and_its_defaults(tmp_path: Path) -> None:
    cfg = load(write(tmp_path, GOOD))
    assert cfg.designs == 6
    assert cfg.axes == (("base_radius", (1.4, 1.5, 1.6)), ("payload", (0.0, 0.5)))
    assert [m.name for m in cfg.motions] == ["case1", "case2"] and len(cfg.motions[0].t) == 51
    assert cfg.chunk == 25 and cfg.workers == 2 and cfg.workspace.max_condition == 1000.0
    assert cfg.workspace.orientation == (0.0, 0.0, 0.0) and cfg.workspace.points == 15
    assert cfg.limits == {}
    # The grid in C order, the first key outermost.
    assert [design_values(cfg, i) for i in (0, 1, 5)] == [
        {"base_radius": 1.4, "payload": 0.0}, {"base_radius": 1.4, "payload": 0.5},
        {"base_radius": 1.6, "payload": 0.5}]
    # The range is sgp.workspace.axis's, value for value.
    assert np.array_equal(np.array(cfg.axes[0][1]), sgp.workspace.axis(1.4, 1.6, 3))


@pytest.mark.parametrize("text,line,key,what", [
    (GOOD.replace("payload = [0.0, 0.5]", "payload = [0.0, \"heavy\"]"), 6, "design.payload[1]", "must be a number"),
    (GOOD.replace("payload = [0.0, 0.5]", "payloads = [0.0]"), 6, "design.payloads", "unknown key"),
    (GOOD.replace("count = 3", "count = 0"), 5, "design.base_radius", "must be >= 1"),
    (GOOD.replace(", count = 3 }", " }"), 5, "design.base_radius", "needs `from`, `to` and `count`"),
    (GOOD.replace("payload = [0.0, 0.5]", "payload = []"), 6, "design.payload", "empty list"),
    (GOOD.replace("cases = [1, 2]", "cases = [1, 8]"), 9, "motions.cases[1]", "must be 1..7"),
    (GOOD.replace("samples = 51", "samples = 1"), 10, "motions.samples", "must be 2..1000000"),
    (GOOD.replace("z = [1.0]", "z = [1.0]\norientation = [0, 0]"), 16, "workspace.orientation", "phi_x"),
    (GOOD.replace("z = [1.0]", ""), 12, "workspace", "`z` is missing"),
    (GOOD + "\n[run]\nchunk = -3\n", 18, "run.chunk", "must be 1..100000"),
    (GOOD + "\n[limits]\nforce_max = -5.0\n", 18, "limits.force_max", "force"),
    (GOOD + "\n[limits]\nspeed = 1.0\n", 18, "limits.speed", "unknown key"),
    (GOOD + "\n[extra]\n", 17, "extra", "unknown table"),
    (GOOD.replace('platform = "tsai2000"', 'platform = "nosuch"'), 2, "base.platform", "neither a built-in"),
    (GOOD.replace("[design]", "[design]\nbase_height = nan"), 5, "design.base_height", "finite"),
])
def test_errors_name_file_line_and_key(tmp_path: Path, text: str, line: int, key: str, what: str) -> None:
    e = error(tmp_path, text)
    assert (e.line, e.key) == (line, key), str(e)
    assert str(e).startswith(f"{tmp_path / 'sweep.toml'}:{line}: `{key}`: "), str(e)
    assert what in str(e)


def test_not_toml_and_missing_tables(tmp_path: Path) -> None:
    e = error(tmp_path, GOOD.replace("samples = 51", "samples = = 51"))
    assert e.line == 10 and "not TOML" in str(e)
    e = error(tmp_path, GOOD.replace("[motions]\ncases = [1, 2]\nsamples = 51\n", ""))
    assert "`[motions]` is missing" in str(e)
    with pytest.raises(SweepConfigError, match="cannot read"):
        load(tmp_path / "absent.toml")


def test_a_bad_trajectory_file_is_named_with_its_line(tmp_path: Path) -> None:
    rows = (DATA / "case3.csv").read_text().splitlines()
    rows[4] = rows[4].replace(",", ",x", 1)
    (tmp_path / "bad.csv").write_text("\n".join(rows) + "\n")
    e = error(tmp_path, GOOD.replace("cases = [1, 2]", 'trajectories = ["bad.csv"]'))
    assert e.key == "motions.trajectories" and e.line == 9
    assert f"{tmp_path / 'bad.csv'}:5: field `x`" in str(e)
    # A good file, relative to the configuration's directory.
    (tmp_path / "c3.csv").write_text((DATA / "case3.csv").read_text())
    cfg = load(write(tmp_path, GOOD.replace("cases = [1, 2]", 'trajectories = ["c3.csv"]')))
    assert cfg.motions[0].name == "c3" and len(cfg.motions[0].t) == 201


def test_the_layout_round_trips_and_fits_tsai2000() -> None:
    g = {"base_radius": 1.3, "platform_radius": 0.55, "base_spacing_deg": 17.0, "platform_spacing_deg": 33.0,
         "base_height": 0.05, "platform_height": -0.35}
    b, p = joints(g, (-1.2, 0.3))
    got, centre, residual = fit(b, p)
    assert residual < 1e-15 and math.dist(centre, (-1.2, 0.3)) < 1e-15
    assert all(abs(got[k] - v) < 1e-12 for k, v in g.items()), got
    spec = sgp.Platform.preset("tsai2000").spec
    got, centre, residual = fit(spec["joints"]["base"], spec["joints"]["platform"])
    # The preset's joints are the layout, written to 1 mm in the file (a
    # joint 2.3e-4 m from it, within the 0.5 mm of that rounding).
    assert residual < 5e-4 and math.dist(centre, (-1.5, 0.0)) < 1e-15
    assert abs(got["base_radius"] - 1.5075) < 1e-3 and abs(got["platform_spacing_deg"] - 28.07) < 0.01
    assert abs(got["base_spacing_deg"] - 11.42) < 0.01 and abs(got["platform_height"] + 0.4) < 1e-15


def test_desk6_needs_its_geometry_given(tmp_path: Path) -> None:
    text = GOOD.replace('"tsai2000"', f'"{DATA / "desk6.toml"}"')
    e = error(tmp_path, text)
    assert e.key == "design" and "not the symmetric layout" in str(e) and "platform_radius" in str(e)
    fixed = text + "\n[geometry]\nplatform_radius = 0.1\nbase_spacing_deg = 18.0\nplatform_spacing_deg = 40.0\n" \
        "base_height = 0.0\nplatform_height = -0.03\ncentre = [0.0, 0.0]\n"
    cfg = load(write(tmp_path, fixed))
    assert Layout.of(cfg).fixed == {"platform_radius": 0.1, "base_spacing_deg": 18.0, "platform_spacing_deg": 40.0,
                                    "base_height": 0.0, "platform_height": -0.03}


def test_invalid_designs_carry_their_reason(tmp_path: Path) -> None:
    text = GOOD.replace("base_radius = { from = 1.4, to = 1.6, count = 3 }",
                        "base_radius = [-1.0, 1.5]\nstroke_min = [0.8, 2.0]\nstroke_max = [1.9]")
    cfg = load(write(tmp_path, text))
    layout = Layout.of(cfg)
    reasons = {i: build(cfg, layout, i)[2] for i in range(cfg.designs)}
    assert reasons[0] == "design 0: base_radius = -1.0 m: must be > 0"
    assert reasons[6].startswith("design 6:") and "limb.stroke" in reasons[6]  # d_min 2.0 > d_max 1.9
    assert reasons[4] == ""
    values, model, _ = build(cfg, layout, 4)
    assert values == {"base_radius": 1.5, "stroke_min": 0.8, "stroke_max": 1.9, "payload": 0.0}
    assert model is not None and model.stroke == (0.8, 1.9)


def test_masses_and_payload_as_the_core_adds_them(tmp_path: Path) -> None:
    text = GOOD.replace("base_radius = { from = 1.4, to = 1.6, count = 3 }",
                        "cylinder_mass = [0.3]\npiston_mass = [0.05]").replace("[0.0, 0.5]", "[0.7]")
    cfg = load(write(tmp_path, text))
    spec = design_spec(cfg, Layout.of(cfg), design_values(cfg, 0))
    base = sgp.Platform.preset("tsai2000").spec
    # The joints are the base's own (no geometry swept).
    assert spec["joints"] == base["joints"]
    assert spec["platform"]["mass"] == 1.5 + 0.7 and spec["platform"]["inertia"] == base["platform"]["inertia"]
    assert spec["limb"]["cylinder_inertia"] == [i * (0.3 / 0.1) for i in base["limb"]["cylinder_inertia"]]
    assert spec["limb"]["piston_inertia"] == [i * (0.05 / 0.1) for i in base["limb"]["piston_inertia"]]
    # The payload as sgp_core's Platform::with_payload adds it: retime with
    # payload=0.7 on the base and with none on the heavier model agree.
    heavy = sgp.Platform.parse(toml_text({**spec, "limb": base["limb"]}))
    a = sgp.retime(sgp.Platform.preset("tsai2000"), case=1, force_max=40.0, payload=0.7, grid=100)
    b = sgp.retime(heavy, case=1, force_max=40.0, payload=0.0, grid=100)
    assert np.array_equal(a[4], b[4]) and a[7]["duration"] == b[7]["duration"]
