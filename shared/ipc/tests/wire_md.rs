//! The facts `docs/wire.md` states in prose, computed from the code and
//! checked against the values the page writes (the layout, kind, status and
//! attribute tables are held to the code by the unit tests of `wire/layout.rs`,
//! `attributes.rs` and `stats_wire.rs`): the detail of a header that cannot
//! be read, which flags each kind reads, the guess, failed samples' `extra`
//! and `iterations`, the echo's answer, the state page's name and its
//! prefix under `SGP_IOX2_ROOT`, the inertia's symmetry tolerance, the
//! limits' "strictly outside", the cold start's level pose and the type
//! names of the slices.

use iceoryx2::prelude::ZeroCopySend;
use sgp_core::forward_kinematics::{default_guess, FkError, FK_MAX_ITERATIONS};
use sgp_core::limits::{self, LimitKind};
use sgp_core::platform::INERTIA_SYMMETRY_TOLERANCE;
use sgp_core::platform_file::load_platform_file;
use sgp_core::{substructure, Platform, Sample, Status, Workspace};
use sgp_ipc::handler::{handle_into, Echo, Physics};
use sgp_ipc::service::{config_in, DEFAULT_SERVICE};
use sgp_ipc::state::{segment_name_in, STATE_MAGIC, STATE_SLOTS};
use sgp_ipc::wire::{flags, header_problem, Kind, RequestHeader, SampleIn, SampleOut, WINDOW};

const DOC: &str = include_str!("../../../docs/wire.md");

/// Whether the page says `text` (line breaks and runs of spaces as one space).
fn doc_says(text: &str) {
    let flat = |s: &str| s.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(flat(DOC).contains(&flat(text)), "docs/wire.md does not say `{text}`");
}

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(name)
}

fn tsai() -> Platform {
    Platform::preset("tsai2000").unwrap()
}

/// The answers of `physics` to `samples` under `header` (client 1).
fn answer(physics: &mut Physics, header: &RequestHeader, samples: &[SampleIn]) -> (u32, u32, Vec<SampleOut>) {
    let mut out = vec![SampleOut::default(); samples.len()];
    let head = handle_into(physics, 1, header, samples, &mut out);
    (head.status, head.detail_index, out)
}

/// A pose of case 2 that every kind solves.
fn sample() -> Sample {
    Sample { t: 0.25, x: [0.01, -0.02, 1.0, 0.02, -0.01, 0.03], xd: [0.1; 6], xdd: [0.2; 6] }
}

/// Its limb lengths, rates and accelerations (an fk sample).
fn fk_sample(model: &Platform) -> SampleIn {
    let mut ws = Workspace::new(model);
    substructure::solve(model, &mut ws, &sample()).unwrap();
    let sol = ws.solution();
    SampleIn { t: 0.25, a: sol.d, b: sol.d_dot, c: [0.0; 6] }
}

#[test]
fn the_detail_index_of_a_header_that_cannot_be_read() {
    let ok = RequestHeader { kind: Kind::Inverse.code(), ..Default::default() };
    // Unknown flag bits come first, whatever the kind: they are the detail.
    let h = RequestHeader { kind: 9, flags: 1 << 7 | flags::SKIP_LAMBDA, ..ok };
    assert_eq!(header_problem(&h, 1), Some(128));
    doc_says("kind 9 with flags 129 (`SKIP_LAMBDA` and bit 7) gets `detail_index` 128");
    // Both FK start flags: the two bits, 6, on any kind.
    let both = flags::FK_GUESS | flags::FK_COLD;
    assert_eq!(both, 6);
    for kind in [1, 3, 9] {
        assert_eq!(header_problem(&RequestHeader { kind, flags: both, ..ok }, 1), Some(6), "kind {kind}");
    }
    doc_says("`FK_GUESS | FK_COLD` gets 6 on every kind");
    // An unknown kind with known flags, no samples, more than WINDOW: 0.
    assert_eq!(header_problem(&RequestHeader { kind: 9, ..ok }, 1), Some(0));
    assert_eq!(header_problem(&ok, 0), Some(0));
    assert_eq!(header_problem(&ok, WINDOW + 1), Some(0));
    doc_says(&format!("A request of more than `WINDOW` = {WINDOW} samples"));
}

#[test]
fn flags_of_other_kinds_are_accepted_and_ignored() {
    let model = tsai();
    let mut physics = Physics::new(model.clone(), 4);
    let s = SampleIn::inverse(&sample());
    let plain = RequestHeader { kind: Kind::Inverse.code(), ..Default::default() };
    let (_, _, want) = answer(&mut physics, &plain, &[s]);
    // The fk flags and a guess full of NaN, and CUE_RESET, on an inverse request.
    for f in [flags::FK_GUESS, flags::FK_COLD, flags::CUE_RESET] {
        let h = RequestHeader { flags: f, guess: [f64::NAN; 6], ..plain };
        let (status, _, got) = answer(&mut physics, &h, &[s]);
        assert_eq!(status, 0, "flags {f}");
        assert_eq!(format!("{:?}", got[0]), format!("{:?}", want[0]), "flags {f}");
    }
    doc_says("`FK_GUESS` or `FK_COLD` on an `inverse`, `forward` or `cue` request");
}

#[test]
fn a_bad_guess_fails_the_first_sample_only_and_after_the_lengths() {
    let model = tsai();
    let mut physics = Physics::new(model.clone(), 4);
    let s = fk_sample(&model);
    let h = RequestHeader {
        kind: Kind::Fk.code(),
        flags: flags::FK_GUESS,
        guess: [0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0],
        ..Default::default()
    };
    let (status, _, out) = answer(&mut physics, &h, &[s, s, s]);
    assert_eq!(status, 0);
    assert_eq!((out[0].status(), out[0].detail_index), (Some(Status::NonFiniteInput), 21));
    assert_eq!(out[1].status(), Some(Status::Ok), "the next sample starts as without a guess");
    assert_eq!(out[2].status(), Some(Status::Ok));
    // A length too short is reported before the guess.
    let mut short = s;
    short.a[2] = 0.0;
    let (_, _, out) = answer(&mut physics, &h, &[short]);
    assert_eq!((out[0].status(), out[0].detail_index), (Some(Status::LimbTooShort), 3));
    doc_says("the guess is read after the lengths");
}

#[test]
fn failed_samples_have_extra_nan_and_no_iterations() {
    let e = FkError::NotConverged { iterations: FK_MAX_ITERATIONS, residual: 0.25 };
    let out = SampleOut::fk(1.0, Err(&e));
    assert_eq!((out.status(), out.detail_index, out.detail_value), (Some(Status::NotConverged), 50, 0.25));
    assert_eq!(out.iterations, 0);
    assert!(out.extra.is_nan() && out.condition.is_nan());
    let e = FkError::SingularJacobian { condition: 2e6, iterations: 7 };
    let out = SampleOut::fk(1.0, Err(&e));
    assert_eq!((out.detail_index, out.iterations, out.condition), (7, 0, 2e6));
    assert!(out.extra.is_nan());
    doc_says("a failed sample's `extra` is NaN and its `iterations` 0");
    doc_says(&format!("within {FK_MAX_ITERATIONS} steps"));
}

#[test]
fn the_echo_answers_nan_in_condition_extra_and_detail_value() {
    let h = RequestHeader { seq: 3, tag: 4, kind: 9, flags: 1 << 9, ..Default::default() };
    let s = SampleIn { t: 0.5, ..Default::default() };
    let mut out = [SampleOut::default()];
    let head = handle_into(&mut Echo, 1, &h, &[s], &mut out);
    assert_eq!((head.seq, head.tag, head.kind, head.status, head.count), (3, 4, 9, 0, 1));
    let o = out[0];
    assert!(o.condition.is_nan() && o.extra.is_nan() && o.detail_value.is_nan());
    assert_eq!((o.status, o.detail_index, o.iterations, o.warnings, o.t), (0, 0, 0, 0, 0.5));
    assert!(o.a.iter().chain(&o.b).chain(&o.c).chain(&o.lambda).all(|&v| v == 0.0));
    doc_says("`condition`, `detail_value` and `extra` NaN");
}

#[test]
fn the_state_page_name_and_the_prefix_under_a_root() {
    let default = iceoryx2::config::Config::default();
    assert_eq!(default.global.prefix.to_string(), "iox2_");
    let name = segment_name_in(&default, DEFAULT_SERVICE);
    doc_says(&format!("`{name}`"));
    let rooted = config_in("/tmp/sgp-iox2/test-42");
    let prefix = rooted.global.prefix.to_string();
    doc_says(&format!("`{prefix}`"));
    let name = segment_name_in(&rooted, DEFAULT_SERVICE);
    doc_says(&format!("`{name}`"));
    assert_eq!(name, name.to_lowercase(), "lowercase hex digits");
    assert_eq!(STATE_MAGIC.to_le_bytes(), *b"sgpstat2");
    doc_says(&format!("k < {STATE_SLOTS}"));
}

#[test]
fn the_inertia_symmetry_tolerance() {
    assert_eq!(INERTIA_SYMMETRY_TOLERANCE, 1e-12);
    doc_says("abs(m[r][c] - m[c][r]) <= 1e-12 max abs(m)");
    // An off-diagonal pair 0.5e-12 max apart is accepted, 1e-11 max refused.
    let spec = load_platform_file(&data("desk6.toml")).unwrap().spec();
    let skewed = |d: f64| {
        let mut spec = spec.clone();
        let max = spec.platform_inertia.iter().flatten().fold(0f64, |a, v| a.max(v.abs()));
        spec.platform_inertia[0][1] += d * max;
        Platform::new(&spec)
    };
    assert!(skewed(0.5e-12).is_ok());
    assert!(skewed(1e-11).is_err());
}

#[test]
fn a_limit_is_broken_strictly_outside() {
    let model = load_platform_file(&data("tsai2000_limits.toml")).unwrap();
    let lim = *model.limits().unwrap();
    let [lo, hi] = lim.force.unwrap();
    let mut ws = Workspace::new(&model);
    let x = [-1.5, 0.0, 1.1, 0.0, 0.0, 0.0];
    substructure::solve(&model, &mut ws, &Sample { t: 0.0, x, xd: [0.0; 6], xdd: [0.0; 6] }).unwrap();
    let mut sol = *ws.solution();
    let clear = limits::check(&model, &x, &sol);
    assert!(clear.is_clear(), "{clear:?}");
    sol.tau[1] = hi;
    sol.tau[2] = lo;
    sol.d_dot[3] = -lim.speed.unwrap();
    assert!(limits::check(&model, &x, &sol).is_clear(), "at the limit is within it");
    sol.tau[1] = f64::from_bits(hi.to_bits() + 1);
    let c = limits::check(&model, &x, &sol);
    assert_eq!(c.flags, LimitKind::Force.bit());
    assert_eq!(c.first.map(|b| (b.limb, b.value)), Some((2, sol.tau[1])));
    doc_says("exactly at a limit is within it");
}

#[test]
fn the_cold_start_without_a_home_is_the_level_pose_above_the_base_centroid() {
    let model = tsai();
    let d = fk_sample(&model).a;
    let g = default_guess(&model, &d);
    let (mut a, mut b) = ([0.0; 3], [0.0; 3]);
    for i in 0..6 {
        for k in 0..3 {
            a[k] += model.base_joint(i)[k] / 6.0;
            b[k] += model.platform_joint(i)[k] / 6.0;
        }
    }
    assert_eq!(&g[3..], &[0.0; 3], "level");
    assert!((g[0] - (a[0] - b[0])).abs() < 1e-15 && (g[1] - (a[1] - b[1])).abs() < 1e-15);
    // Its mean square length is the lengths' mean square.
    let mean_sq = |x: &[f64; 6]| {
        (0..6)
            .map(|i| {
                let p = nalgebra::Vector3::new(x[0], x[1], x[2]) + model.platform_joint(i) - model.base_joint(i);
                p.norm_squared()
            })
            .sum::<f64>()
            / 6.0
    };
    let want = d.iter().map(|v| v * v).sum::<f64>() / 6.0;
    assert!((mean_sq(&g) - want).abs() < 1e-12 * want, "{} vs {want}", mean_sq(&g));
    doc_says("the centroid of the platform joints straight above the centroid of the base joints");
}

#[test]
fn a_slice_carries_its_element_type_name() {
    let name = unsafe { <SampleIn as ZeroCopySend>::type_name() };
    assert_eq!(name, "sgp.SampleIn.v2");
    doc_says("A slice's type name is its element's");
}
