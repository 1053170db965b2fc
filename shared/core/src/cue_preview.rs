//! The sgp cueing algorithm's preview (`docs/cueing.md` section 5): when the
//! whole drive is known ahead (`sgp cue --input` or `--maneuver`, offline),
//! the reference each MPC axis tracks over its horizon is the vehicle's
//! actual future instead of the causal prediction.
//!
//! Per move block k, spanning [a_k, b_k] seconds ahead of now (the blocks of
//! [`crate::cue_mpc::block_lengths`]), the reference is the **mean over the
//! block** of the reference signal rho (the exact integral of the samples
//! linearly interpolated, over the block's length tau_k = b_k - a_k):
//!
//! ```text
//! r_k = 1 / tau_k  integral_{a_k}^{b_k} rho(t) dt
//! ```
//!
//! with rho(t) the vehicle's future (the last sample held beyond the end of
//! the input) for t up to the preview P, and beyond P the causal prediction
//! made there: rho(t) = r_s + (rho(P) - r_s) e^(-(t - P) / T_r) (r_s the slow
//! part now; the same form as the causal reference of `cue_mpc`, started at
//! P instead of now). A block after P thus gets
//! r_s (tau' - E) / tau_k + rho(P) E / tau_k over its part tau' beyond P,
//! E = T_r (e^(-(a' - P) / T_r) - e^(-(b_k - P) / T_r)), a' = max(a_k, P):
//! constants per block, computed once. The running integral of every
//! reference over the whole drive is computed once ([`Preview::new`]), so a
//! step costs two look-ups per block and axis and allocates nothing.

use crate::cue_mpc::block_lengths;
use crate::cue_params::MAX_BLOCKS;

/// The axes' references (the sgp algorithm's four: fx, fy, fz - g times
/// the gain, m/s^2, and the yaw rate times the gain, rad/s) over a whole
/// drive, with their running integrals.
#[derive(Debug, Clone)]
pub struct Preview {
    /// Per sample, the four references (0..4) and the integrals (4..8,
    /// m/s or rad) of the linearly interpolated references from the first
    /// sample to it (the trapezoidal sums): one cache line per sample.
    rows: Vec<[f64; 8]>,
    dt: f64,
}

impl Preview {
    /// The preview of the references `values` (one per sample, uniform at
    /// step `dt`, s; at least one). Allocates (once per drive).
    pub fn new(values: &[[f64; 4]], dt: f64) -> Self {
        let mut rows = Vec::with_capacity(values.len());
        let mut acc = [0.0; 4];
        for (j, v) in values.iter().enumerate() {
            if j > 0 {
                let prev = &values[j - 1];
                for a in 0..4 {
                    acc[a] += 0.5 * dt * (prev[a] + v[a]);
                }
            }
            rows.push([v[0], v[1], v[2], v[3], acc[0], acc[1], acc[2], acc[3]]);
        }
        Self { rows, dt }
    }

    /// The samples.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// The four references and their integrals from the first sample, at
    /// `frac` (in [0, 1)) of the way from sample `m` to `m + 1` (the last
    /// sample held beyond the end).
    fn at(&self, m: usize, frac: f64) -> ([f64; 4], [f64; 4]) {
        let last = self.rows.len() - 1;
        let (mut value, mut integral) = ([0.0; 4], [0.0; 4]);
        if m >= last {
            let r = &self.rows[last];
            let ahead = ((m - last) as f64 + frac) * self.dt;
            for a in 0..4 {
                value[a] = r[a];
                integral[a] = r[4 + a] + ahead * r[a];
            }
        } else {
            let (r0, r1) = (&self.rows[m], &self.rows[m + 1]);
            for a in 0..4 {
                let slope = r1[a] - r0[a];
                value[a] = r0[a] + frac * slope;
                integral[a] = r0[4 + a] + self.dt * frac * (r0[a] + 0.5 * frac * slope);
            }
        }
        (value, integral)
    }
}

/// A time ahead of now as whole samples and a fraction of the next one.
#[derive(Debug, Clone, Copy, Default)]
struct Ahead {
    samples: usize,
    frac: f64,
}

impl Ahead {
    fn new(seconds: f64, dt: f64) -> Self {
        let steps = seconds / dt;
        let samples = steps.floor();
        Self { samples: samples as usize, frac: steps - samples }
    }
}

/// Where the MPC's move blocks lie ahead of now, for the preview: the
/// blocks' ends clamped at the preview, and the weights of the causal
/// prediction beyond it (constants of the horizon, the preview and T_r).
#[derive(Debug, Clone)]
pub struct PreviewBlocks {
    blocks: usize,
    /// min(b_k, P) for the ends b_0 = 0, b_1, ..., b_blocks: block k's
    /// previewed part is [ends[k], ends[k + 1]]; the last is P itself when
    /// P is within the horizon.
    ends: [Ahead; MAX_BLOCKS + 1],
    /// 1 / tau_k (1/s).
    inv_len: [f64; MAX_BLOCKS],
    /// Beyond P: the weight of the slow part r_s and of rho(P) in the block's mean.
    slow_weight: [f64; MAX_BLOCKS],
    edge_weight: [f64; MAX_BLOCKS],
}

impl PreviewBlocks {
    /// The blocks of an MPC with `blocks` move blocks over `horizon` (s) at
    /// step `dt` (s) previewing `preview` (s, > 0) with T_r = `reference_time` (s).
    pub fn new(blocks: usize, horizon: f64, dt: f64, preview: f64, reference_time: f64) -> Self {
        let mut pb = Self {
            blocks,
            ends: [Ahead::default(); MAX_BLOCKS + 1],
            inv_len: [0.0; MAX_BLOCKS],
            slow_weight: [0.0; MAX_BLOCKS],
            edge_weight: [0.0; MAX_BLOCKS],
        };
        let mut a = 0.0;
        for (k, tau) in block_lengths(blocks, horizon, dt).into_iter().enumerate() {
            let b = a + tau;
            pb.ends[k + 1] = Ahead::new(b.min(preview), dt);
            pb.inv_len[k] = 1.0 / tau;
            if b > preview {
                let from = a.max(preview);
                let decay = |t: f64| (-(t - preview) / reference_time).exp();
                let e = reference_time * (decay(from) - decay(b));
                pb.edge_weight[k] = e / tau;
                pb.slow_weight[k] = (b - from - e) / tau;
            }
            a = b;
        }
        pb
    }

    /// The blocks.
    pub fn blocks(&self) -> usize {
        self.blocks
    }

    /// Into `out[axis][..blocks]`: the four references of `preview` per
    /// block, at sample `now`, with slow parts `slow` (see the module doc).
    pub fn references(&self, preview: &Preview, now: usize, slow: &[f64; 4], out: &mut [[f64; MAX_BLOCKS]; 4]) {
        let at = |p: &Ahead| preview.at(now + p.samples, p.frac);
        // The last end's value is rho(P) (or the horizon's end's when P is
        // beyond it, where no block weighs it).
        let (mut edge, mut before) = at(&self.ends[0]);
        for k in 0..self.blocks {
            let (value, after) = at(&self.ends[k + 1]);
            for a in 0..4 {
                out[a][k] = (after[a] - before[a]) * self.inv_len[k];
            }
            (edge, before) = (value, after);
        }
        for (a, row) in out.iter_mut().enumerate() {
            for k in 0..self.blocks {
                row[k] += self.slow_weight[k] * slow[a] + self.edge_weight[k] * edge[a];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The block means against a fine quadrature of the interpolated
    /// signal and the causal tail, the ends held past the input.
    #[test]
    fn block_means_are_the_integrals() {
        let dt = 0.02;
        let signal = |t: f64| (1.3 * t).sin() + 0.1 * t;
        let n = 300;
        let values: Vec<[f64; 4]> = (0..n).map(|j| [signal(j as f64 * dt), 1.0, 0.0, -2.0]).collect();
        let p = Preview::new(&values, dt);
        let (horizon, blocks, tr) = (4.0, 6, 1.0);
        let slow = [0.3, 1.0, 0.0, 0.5];
        let lens = block_lengths(blocks, horizon, dt);
        let interp = |t: f64| {
            let s = t / dt;
            let m = s.floor() as usize;
            if m + 1 >= n {
                signal((n - 1) as f64 * dt)
            } else {
                let f = s - m as f64;
                signal(m as f64 * dt) * (1.0 - f) + signal((m + 1) as f64 * dt) * f
            }
        };
        for preview in [1.5, 4.0, 6.0] {
            let pb = PreviewBlocks::new(blocks, horizon, dt, preview, tr);
            for now in [0, 17, 250, 299] {
                let mut out = [[0.0; MAX_BLOCKS]; 4];
                pb.references(&p, now, &slow, &mut out);
                let t_now = now as f64 * dt;
                let edge = interp(t_now + preview);
                let rho = |t: f64| {
                    if t <= preview {
                        interp(t_now + t)
                    } else {
                        slow[0] + (edge - slow[0]) * (-(t - preview) / tr).exp()
                    }
                };
                let mut a = 0.0;
                for (k, &tau) in lens.iter().enumerate() {
                    let steps = 200_000;
                    let h = tau / steps as f64;
                    let want = (0..steps).map(|i| rho(a + (i as f64 + 0.5) * h)).sum::<f64>() * h / tau;
                    assert!(
                        (out[0][k] - want).abs() < 1e-6,
                        "P {preview} now {now} block {k}: {} vs {want}",
                        out[0][k]
                    );
                    a += tau;
                }
                // A constant reference (and slow part) is its own mean; the
                // tail of -2 decays toward the slow part 0.5.
                assert!(out[1][..blocks].iter().all(|v| (v - 1.0).abs() < 1e-12), "{:?}", out[1]);
                assert!(out[3][..blocks].iter().all(|v| (-2.0 - 1e-12..=0.5).contains(v)), "{:?}", out[3]);
            }
        }
    }
}
