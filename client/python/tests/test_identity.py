"""``sgp.platform_hash`` (the platform's content hash from its TOML file,
standard library only) against ``sgp platform --json`` of the real binary."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

import sgp
from sgp.identity import canonical_bytes

from .conftest import DATA, run_sgp

#: The pinned hashes of ``sgp-platform-sha256-v1`` (as in shared/core/tests/identity.rs).
PINNED = {
    "tsai2000.toml": "2a4bcacadc4927a48836732d9568dc3ec1d0d6ded4f49487d0023b5e10d0a27d",
    "desk6.toml": "fd5b9b67bd4cc3d94014b1a059c01b945ad8231be8b1f578fdf25bd88da9dcd6",
}

STROKE = "stroke = [0.12, 0.3]\n"
HOME = "\n[home]\npose = [0.001, -0.002, 0.2, 0.01, -0.02, 0.03]\n"


def desk6() -> str:
    return (DATA / "desk6.toml").read_text()


def with_stroke(text: str) -> str:
    out = text.replace("\n[joints]", f"{STROKE}\n[joints]", 1)
    assert out != text
    return out


def respelled(text: str) -> str:
    """Another name, a format key, integers for floats, the payload: the same platform."""
    out = (text.replace('name = "desk6"', 'format = 1\nname = "another name"  # comment', 1)
               .replace("mass = 3.0", "mass = 3", 1)
               .replace("[0.0005, -0.0007, 0.02]", "[0.0005, -0.0007, 2e-2]", 1))
    assert out.count("mass = 3\n") == 1
    return out + "\n[payload]\nmass = 0.6\n"


def nearly_symmetric(text: str) -> str:
    """An inertia asymmetric within the tolerance: the hash is of 0.5 * (a + b)."""
    a = 0.001
    b = math.nextafter(math.nextafter(math.nextafter(a, 1.0), 1.0), 1.0)
    assert 0.5 * (a + b) not in (a, b)
    out = text.replace("[0.001, 0.014, -0.0007]", f"[{b!r}, 0.014, -0.0007]", 1)
    assert out != text
    return out


VARIANTS = {
    "tsai2000": lambda: (DATA / "tsai2000.toml").read_text(),
    "desk6": desk6,
    "desk6_stroke": lambda: with_stroke(desk6()),
    "desk6_home": lambda: desk6() + HOME,
    "desk6_stroke_home": lambda: with_stroke(desk6()) + HOME,
    "desk6_respelled": lambda: respelled(desk6()),
    "desk6_nearly_symmetric": lambda: nearly_symmetric(desk6()),
    "tsai2000_limits": lambda: (DATA / "tsai2000_limits.toml").read_text(),
    "desk6_limits": lambda: (DATA / "desk6_limits.toml").read_text(),
    "desk6_force_max": lambda: desk6() + "\n[limits]\nforce_max = 25\nspherical_axis = [0.1, 0.2, 3]\n",
    "tsai2000_cue": lambda: (DATA / "tsai2000_cue.toml").read_text(),
    "desk6_cueing_empty": lambda: desk6() + "\n[cueing]\n",
    "desk6_cueing_defaults": lambda: desk6() + "\n[cueing]\ngain = 1\nmargin = 0.05\nhead = [0, 0, 0]\ngovernor_rounds = 3\n",
    "desk6_cueing_keys": lambda: desk6() + HOME + "\n[cueing]\nalgorithm = \"classical\"\ngain = 0.5\n"
    "head = [0, 0, 0.3]\nhorizon_points = 8\ntilt_rate_max = 0.1\nneutral = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0]\n",
    "desk6_cueing_mpc_keys": lambda: desk6() + "\n[cueing]\nreach = 1.5\nslow_time = 4\nreference_time = 0.5\n"
    "washout_position = 0.25\nwashout_velocity = 0\naccel_weight = 0.002\ntilt_accel_weight = 0.02\npreview = 2\n"
    "slope_time = 0.75\nslope_filter = 0.1\n",
    "tsai2000_integers": lambda: (DATA / "tsai2000.toml").read_text().replace("gravity = 9.8", "gravity = 10", 1)
    .replace("cylinder_com = 0.5", "cylinder_com = 1", 1),
}


def rust_report(path: Path) -> dict:
    out = run_sgp("platform", "--platform", str(path), "--json")
    assert out.returncode == 0, out.stderr.decode()
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("platforms")
    paths = {}
    for name, make in VARIANTS.items():
        paths[name] = d / f"{name}.toml"
        paths[name].write_text(make())
    return paths


@pytest.mark.parametrize("name", list(VARIANTS))
def test_the_hash_is_the_hash_of_sgp_platform(files: dict[str, Path], name: str) -> None:
    report = rust_report(files[name])
    assert report["scheme"] == sgp.HASH_SCHEME == "sgp-platform-sha256-v1"
    assert sgp.platform_hash(files[name]) == report["hash"], name
    assert sgp.platform_hash(str(files[name])) == report["hash"], name


def test_the_reference_files_have_their_pinned_hashes() -> None:
    for file, want in PINNED.items():
        assert sgp.platform_hash(DATA / file) == want, file
        assert rust_report(DATA / file)["hash"] == want, file


def test_what_changes_an_answer_changes_the_hash_and_nothing_else(files: dict[str, Path]) -> None:
    h = {name: sgp.platform_hash(p) for name, p in files.items()}
    assert h["desk6_respelled"] == h["desk6"]
    assert h["desk6_cueing_defaults"] == h["desk6_cueing_empty"], "a default written out is the default"
    distinct = ["desk6", "desk6_stroke", "desk6_home", "desk6_stroke_home", "desk6_nearly_symmetric",
                "tsai2000", "tsai2000_integers", "tsai2000_limits", "desk6_limits", "desk6_force_max",
                "tsai2000_cue", "desk6_cueing_empty", "desk6_cueing_keys"]
    assert len({h[n] for n in distinct}) == len(distinct), h


def test_the_byte_string_has_the_documented_length(files: dict[str, Path]) -> None:
    import tomllib

    def length(name: str) -> int:
        with open(files[name], "rb") as f:
            return len(canonical_bytes(tomllib.load(f)))

    assert length("desk6") == 481
    assert length("desk6_stroke") == 481 + 16
    assert length("desk6_home") == 481 + 48
    assert length("desk6_stroke_home") == 545
    # [limits] is appended only when present: 1 + (1 + 16) + 3 * (1 + 8) + 48 + (1 + 8).
    assert length("desk6_limits") == 481 + 16 + 102
    assert length("desk6_force_max") == 481 + 1 + 17 + 3 + 48 + 1
    # [cueing] likewise: 1 + 1 + (1 or 49) + (16 + 7 + 1 + 2) * 8.
    assert length("desk6_cueing_empty") == 481 + 211
    assert length("desk6_cueing_keys") == 481 + 48 + 259


@pytest.mark.parametrize("edit,message", [
    (lambda t: t.replace("mass = 3.0", 'mass = "3.0"', 1), "`platform.mass` must be a number"),
    (lambda t: t.replace("gravity = 9.81", "gravity = true", 1), "`gravity` must be a number"),
    (lambda t: t.replace("gravity = 9.81", "gravity = nan", 1), "`gravity` is not a finite number"),
    (lambda t: t.replace("piston_com = 0.05\n", "", 1), "missing key `limb.piston_com`"),
    (lambda t: t.replace("  [0.14815325108927066, -0.023465169756034628, 0.0],\n", "", 1),
     "`joints.base` must list exactly 6 joints"),
    (lambda t: t + "\n[home]\npose = [0.0, 0.0, 0.2]\n", "`home.pose` must be a list of 6 numbers"),
])
def test_a_malformed_file_is_a_value_error(tmp_path: Path, edit, message: str) -> None:
    path = tmp_path / "bad.toml"
    text = edit(desk6())
    assert text != desk6()
    path.write_text(text)
    with pytest.raises(ValueError, match=re.escape(message)):
        sgp.platform_hash(path)
    assert run_sgp("platform", "--platform", str(path)).returncode == 2


def test_the_snippet_of_docs_wire_md_computes_the_same_hash(files: dict[str, Path]) -> None:
    page = (DATA.parent.parent / "docs" / "wire.md").read_text()
    section = page.split("## Platform identity", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    ns: dict = {}
    exec(code, ns)
    for name, path in files.items():
        assert ns["platform_hash"](path) == sgp.platform_hash(path), name
    for file, want in PINNED.items():
        assert f"`{want}`" in section, file
