//! The cue publisher example runs a short drive through a real sgpd at
//! 1 kHz (a maneuver, then a vehicle CSV), with no violation and no
//! refused sample; against a daemon whose rate is another it stops with
//! the daemon's `bad_time_step`, exit 1.

use std::path::PathBuf;
use std::process::Output;
use std::time::Duration;

use sgp_core::maneuver::{write_vehicle, Maneuver};
use sgp_tests::{data, output_within, scratch_dir, serial, Scope};

/// The example's binary, which `cargo test` builds beside this test.
fn publisher() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable");
    exe.ancestors()
        .skip(1)
        .take(3)
        .map(|d| d.join("examples").join("cue_publisher"))
        .find(|p| p.is_file())
        .unwrap_or_else(|| {
            panic!("no examples/cue_publisher near {}: `cargo test -p sgp-examples` builds it", exe.display())
        })
}

fn run(scope: &Scope, args: &[&str]) -> Output {
    let mut cmd = scope.command(&publisher());
    cmd.args(["--service", &scope.service]).args(args);
    output_within(cmd, "cue_publisher", Duration::from_secs(120))
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn the_cue_publisher_replays_a_short_drive_at_1_khz() {
    let _serial = serial("cue-publisher", 240);
    let scope = Scope::new("cue-publisher");
    let platform = data("tsai2000_cue.toml").display().to_string();
    let daemon = scope.daemon(&["--platform", &platform, "--cue-rate", "1000"]);
    let out = run(&scope, &["--platform", &platform, "--maneuver", "lane_change", "--duration", "1.5"]);
    let t = text(&out);
    assert!(out.status.success(), "{}\n{t}", out.status);
    assert!(t.contains("lane_change at 1000 Hz") && t.contains("1500 cycles in"), "{t}");
    assert!(t.contains(", violations 0, governed "), "{t}");
    assert!(t.contains("cue_publisher: 1500 cycles; round trip from the due time (us): p50"), "{t}");
    assert!(t.contains("0 lost, 0 mis-routed, 0 failed status"), "{t}");

    // A vehicle CSV: the braking maneuver's first 0.4 s written out.
    let csv = scratch_dir("examples", "cue").join("braking.csv");
    let motion = Maneuver::Braking.samples(9.8, 0.001);
    write_vehicle(std::fs::File::create(&csv).unwrap(), &motion.samples[..400]).unwrap();
    let out = run(&scope, &["--input", csv.to_str().unwrap()]);
    let t = text(&out);
    assert!(out.status.success() && t.contains("400 cycles in") && t.contains("violations 0"), "{t}");
    // Another rate than the daemon's: the second sample is refused.
    let out = run(&scope, &["--maneuver", "braking", "--rate", "500", "--duration", "0.1"]);
    let t = text(&out);
    assert_eq!(out.status.code(), Some(1), "{t}");
    assert!(t.contains("cycle 1 (t = 0.002 s): the daemon refused the sample: bad_time_step"), "{t}");
    daemon.stop();
}
