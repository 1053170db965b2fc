//! `sgp_core::cue_fidelity::fidelity`, the metric `sgp cue` reports, on
//! series whose answers are known in closed form: whole periods of sines at
//! the lag frequencies, so that every sum the metric takes is exact up to
//! rounding (an RMS of a constant, a lag of a phase shift, a correlation of
//! a scaled copy, of a series and its quadrature).

use sgp_core::cue_fidelity::{fidelity, Delivered, LAG_FREQUENCIES};
use sgp_core::maneuver::VehicleSample;
use std::f64::consts::PI;

/// Time step (s) and samples: 8 s, whole periods at 0.5 and 1 Hz.
const DT: f64 = 0.01;
const N: usize = 800;

/// The vehicle: offsets, a 0.5 Hz and a 1 Hz component on x and y (m/s^2),
/// a yaw rate (rad/s).
fn vehicle() -> Vec<VehicleSample> {
    let (w1, w2) = (2.0 * PI * LAG_FREQUENCIES[0], 2.0 * PI * LAG_FREQUENCIES[1]);
    (0..N)
        .map(|k| {
            let t = k as f64 * DT;
            VehicleSample {
                t,
                f: [
                    1.5 + 2.0 * (w1 * t).sin() + 0.8 * (w2 * t).sin(),
                    -0.4 + 1.0 * (w1 * t).cos() + 0.5 * (w2 * t).cos(),
                    9.81,
                ],
                w: [0.0, 0.0, 0.3 * (w1 * t).sin()],
            }
        })
        .collect()
}

/// The vehicle as delivered by `f(t, vehicle sample)`.
fn delivered(v: &[VehicleSample], f: impl Fn(&VehicleSample) -> Delivered) -> Vec<Delivered> {
    v.iter().map(f).collect()
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol * (1.0 + b.abs()), "{what}: {a} against {b}");
}

#[test]
fn a_faithful_copy_scores_perfectly() {
    let v = vehicle();
    let d = delivered(&v, |s| Delivered { f: s.f, omega: s.w });
    let m = fidelity(&v, &d);
    assert_eq!(m.rmse_xy, 0.0);
    assert_eq!(m.yaw_rate_rmse, 0.0);
    close(m.correlation_xy, 1.0, 1e-14, "correlation");
    for (lag, hz) in m.lag_deg.iter().zip(LAG_FREQUENCIES) {
        close(*lag, 0.0, 1e-12, &format!("lag at {hz} Hz"));
    }
}

#[test]
fn the_rms_errors_are_those_of_the_differences() {
    let v = vehicle();
    let w1 = 2.0 * PI * LAG_FREQUENCIES[0];
    // x and y off by a rotating error of magnitude 0.25: (d - v)^2 summed
    // over x and y is 0.0625 at every sample, so rmse_xy (the mean over
    // samples and both axes) is 0.25 / sqrt(2); the yaw rate off by a
    // constant 0.07 rad/s, and a 0.5 Hz sine of 0.2 on top (its mean square
    // over whole periods is 0.02).
    let d = delivered(&v, |s| {
        let (sn, cs) = (w1 * s.t).sin_cos();
        Delivered { f: [s.f[0] + 0.25 * cs, s.f[1] + 0.25 * sn, s.f[2]], omega: [0.0, 0.0, s.w[2] + 0.07 + 0.2 * sn] }
    });
    let m = fidelity(&v, &d);
    close(m.rmse_xy, 0.25 / 2f64.sqrt(), 1e-13, "rmse_xy");
    close(m.yaw_rate_rmse, (0.07f64 * 0.07 + 0.02).sqrt(), 1e-13, "yaw rate rmse");
}

#[test]
fn the_correlation_sees_scale_sign_and_quadrature() {
    let v = vehicle();
    // A scaled copy with another offset: correlation 1; its negative: -1.
    let scaled = delivered(&v, |s| Delivered { f: [0.5 * s.f[0] - 3.0, 0.5 * s.f[1] + 1.0, s.f[2]], omega: s.w });
    close(fidelity(&v, &scaled).correlation_xy, 1.0, 1e-13, "scaled copy");
    let negated = delivered(&v, |s| Delivered { f: [-s.f[0], -s.f[1], s.f[2]], omega: s.w });
    close(fidelity(&v, &negated).correlation_xy, -1.0, 1e-13, "negated copy");
    // Every component a quarter period late (sin -> -cos, cos -> sin):
    // orthogonal over whole periods, correlation 0.
    let (w1, w2) = (2.0 * PI * LAG_FREQUENCIES[0], 2.0 * PI * LAG_FREQUENCIES[1]);
    let quadrature = delivered(&v, |s| {
        let t = s.t;
        Delivered {
            f: [-2.0 * (w1 * t).cos() - 0.8 * (w2 * t).cos(), 1.0 * (w1 * t).sin() + 0.5 * (w2 * t).sin(), s.f[2]],
            omega: s.w,
        }
    });
    let c = fidelity(&v, &quadrature).correlation_xy;
    assert!(c.abs() < 1e-12, "quadrature: {c}");
    // A vehicle without lateral content has no correlation.
    let still: Vec<VehicleSample> = v.iter().map(|s| VehicleSample { f: [1.0, 2.0, s.f[2]], ..*s }).collect();
    assert!(fidelity(&still, &scaled).correlation_xy.is_nan());
}

#[test]
fn the_lags_are_the_phase_shifts_at_their_frequencies() {
    let v = vehicle();
    let (w1, w2) = (2.0 * PI * LAG_FREQUENCIES[0], 2.0 * PI * LAG_FREQUENCIES[1]);
    // The 0.5 Hz components 30 deg late (and halved), the 1 Hz ones 75 deg
    // late (and doubled), other offsets: the lag at each frequency is its
    // shift, whatever the other component and the offsets do.
    let (p1, p2) = (30f64.to_radians(), 75f64.to_radians());
    let d = delivered(&v, |s| {
        let t = s.t;
        Delivered {
            f: [
                0.2 + 1.0 * (w1 * t - p1).sin() + 1.6 * (w2 * t - p2).sin(),
                0.9 + 0.5 * (w1 * t - p1).cos() + 1.0 * (w2 * t - p2).cos(),
                s.f[2],
            ],
            omega: s.w,
        }
    });
    let m = fidelity(&v, &d);
    close(m.lag_deg[0], 30.0, 1e-10, "lag at 0.5 Hz");
    close(m.lag_deg[1], 75.0, 1e-10, "lag at 1 Hz");
    // Ahead instead of behind: negative lags.
    let ahead = delivered(&v, |s| {
        let t = s.t;
        Delivered {
            f: [
                2.0 * (w1 * t + p1).sin() + 0.8 * (w2 * t + p2).sin(),
                (w1 * t + p1).cos() + 0.5 * (w2 * t + p2).cos(),
                s.f[2],
            ],
            omega: s.w,
        }
    });
    let m = fidelity(&v, &ahead);
    close(m.lag_deg[0], -30.0, 1e-10, "lead at 0.5 Hz");
    close(m.lag_deg[1], -75.0, 1e-10, "lead at 1 Hz");
    // No content at a frequency: no lag there.
    let only_slow: Vec<VehicleSample> =
        v.iter().map(|s| VehicleSample { f: [2.0 * (w1 * s.t).sin(), (w1 * s.t).cos(), s.f[2]], ..*s }).collect();
    let m = fidelity(&only_slow, &d);
    close(m.lag_deg[0], 30.0, 1e-10, "lag at 0.5 Hz without 1 Hz content");
    assert!(m.lag_deg[1].is_nan(), "lag at 1 Hz without content: {}", m.lag_deg[1]);
}
