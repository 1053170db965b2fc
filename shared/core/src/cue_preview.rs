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
    /// Per sample, the four references.
    values: Vec<[f64; 4]>,
    /// Per sample, the integral of the linearly interpolated references
    /// from the first sample to it (the trapezoidal sums; m/s or rad).
    integral: Vec<[f64; 4]>,
    dt: f64,
}

impl Preview {
    /// The preview of the references `values` (one per sample, uniform at
    /// step `dt`, s; at least one). Allocates (once per drive).
    pub fn new(values: Vec<[f64; 4]>, dt: f64) -> Self {
        let mut integral = Vec::with_capacity(values.len());
        let mut acc = [0.0; 4];
        for (j, v) in values.iter().enumerate() {
            if j > 0 {
                let prev = &values[j - 1];
                for a in 0..4 {
                    acc[a] += 0.5 * dt * (prev[a] + v[a]);
                }
            }
            integral.push(acc);
        }
        Self { values, integral, dt }
    }

    /// The samples.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Reference `axis` at `frac` (in [0, 1]) of the way from sample `m` to
    /// `m + 1` (the last sample held beyond the end).
    fn value(&self, axis: usize, m: usize, frac: f64) -> f64 {
        let last = self.values.len() - 1;
        if m >= last {
            return self.values[last][axis];
        }
        let (v0, v1) = (self.values[m][axis], self.values[m + 1][axis]);
        v0 + frac * (v1 - v0)
    }

    /// The integral of reference `axis` from the first sample to `frac` of
    /// the way from sample `m` to `m + 1` (the last sample held beyond the end).
    fn integral(&self, axis: usize, m: usize, frac: f64) -> f64 {
        let last = self.values.len() - 1;
        if m >= last {
            return self.integral[last][axis] + ((m - last) as f64 + frac) * self.dt * self.values[last][axis];
        }
        let (v0, v1) = (self.values[m][axis], self.values[m + 1][axis]);
        self.integral[m][axis] + self.dt * frac * (v0 + 0.5 * frac * (v1 - v0))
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

/// Where the MPC's move blocks lie ahead of now, for the preview: each
/// block's ends clamped at the preview, and the weights of the causal
/// prediction beyond it (constants of the horizon, the preview and T_r).
#[derive(Debug, Clone)]
pub struct PreviewBlocks {
    blocks: usize,
    /// min(a_k, P) and min(b_k, P): the ends of block k's previewed part.
    start: [Ahead; MAX_BLOCKS],
    end: [Ahead; MAX_BLOCKS],
    /// 1 / tau_k (1/s).
    inv_len: [f64; MAX_BLOCKS],
    /// Beyond P: the weight of the slow part r_s and of rho(P) in the block's mean.
    slow_weight: [f64; MAX_BLOCKS],
    edge_weight: [f64; MAX_BLOCKS],
    /// P.
    edge: Ahead,
}

impl PreviewBlocks {
    /// The blocks of an MPC with `blocks` move blocks over `horizon` (s) at
    /// step `dt` (s) previewing `preview` (s, > 0) with T_r = `reference_time` (s).
    pub fn new(blocks: usize, horizon: f64, dt: f64, preview: f64, reference_time: f64) -> Self {
        let mut pb = Self {
            blocks,
            start: [Ahead::default(); MAX_BLOCKS],
            end: [Ahead::default(); MAX_BLOCKS],
            inv_len: [0.0; MAX_BLOCKS],
            slow_weight: [0.0; MAX_BLOCKS],
            edge_weight: [0.0; MAX_BLOCKS],
            edge: Ahead::new(preview, dt),
        };
        let mut a = 0.0;
        for (k, tau) in block_lengths(blocks, horizon, dt).into_iter().enumerate() {
            let b = a + tau;
            pb.start[k] = Ahead::new(a.min(preview), dt);
            pb.end[k] = Ahead::new(b.min(preview), dt);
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

    /// Into `out[..blocks]`: reference `axis` of `preview` per block, at
    /// sample `now`, with slow part `slow` (see the module doc).
    pub fn references(&self, preview: &Preview, now: usize, axis: usize, slow: f64, out: &mut [f64; MAX_BLOCKS]) {
        let at = |p: &Ahead| preview.integral(axis, now + p.samples, p.frac);
        let edge = preview.value(axis, now + self.edge.samples, self.edge.frac);
        for (k, r) in out.iter_mut().enumerate().take(self.blocks) {
            *r = (at(&self.end[k]) - at(&self.start[k])) * self.inv_len[k]
                + self.slow_weight[k] * slow
                + self.edge_weight[k] * edge;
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
        let p = Preview::new(values, dt);
        let (horizon, blocks, preview, tr, slow) = (4.0, 6, 1.5, 1.0, 0.3);
        let pb = PreviewBlocks::new(blocks, horizon, dt, preview, tr);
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
        for now in [0, 17, 250, 299] {
            let mut out = [0.0; MAX_BLOCKS];
            pb.references(&p, now, 0, slow, &mut out);
            let t_now = now as f64 * dt;
            let edge = interp(t_now + preview);
            let rho = |t: f64| {
                if t <= preview {
                    interp(t_now + t)
                } else {
                    slow + (edge - slow) * (-(t - preview) / tr).exp()
                }
            };
            let mut a = 0.0;
            for (k, &tau) in lens.iter().enumerate() {
                let steps = 200_000;
                let h = tau / steps as f64;
                let want = (0..steps).map(|i| rho(a + (i as f64 + 0.5) * h)).sum::<f64>() * h / tau;
                assert!((out[k] - want).abs() < 1e-6, "now {now} block {k}: {} vs {want}", out[k]);
                a += tau;
            }
            // A constant reference is its own mean over the previewed part.
            let mut c = [0.0; MAX_BLOCKS];
            pb.references(&p, now, 1, 1.0, &mut c);
            assert!(c[..blocks].iter().all(|v| (v - 1.0).abs() < 1e-12), "{c:?}");
        }
    }
}
