//! TOPP-RA's passes on the grid of a [`RetimeWorkspace`] (step 2 of
//! [`super`]'s method, `docs/retime.md`): each interval's constraints as
//! half-planes in (s'', s'^2), their projection onto s'^2 (Newton steps on
//! the range of admissible s'', the exact elimination as the fallback), the
//! backward pass (the controllable sets) and the forward pass (the largest
//! admissible s''), and the binding constraint of each interval.

use super::{Binding, RetimeError, RetimeWorkspace, ACTIVE, X_CAP};
use crate::platform::LIMBS;

/// A constraint p u + q x <= r on (s'', s'^2).
#[derive(Debug, Clone, Copy, Default)]
struct Half {
    p: f64,
    q: f64,
    r: f64,
    /// What it bounds (for the binding constraint).
    binding: Binding,
}

/// The most constraints an interval has: two ends x six limbs x two sides,
/// and the next controllable set's two.
const MAX_HALVES: usize = 2 * LIMBS * 2 + 2;

/// The constraints of interval i (points i and i + 1 under one s'' = u,
/// with x_{i+1} = x + 2 h u) on (u, x = s'^2 at point i), each point's
/// force range less its margin, and, when `next` is given, x_{i+1} within
/// the next controllable set [lo, hi]; without `next` only point i's own
/// force constraints (the maximum-velocity curve). Returns how many were
/// written.
fn interval_halves(rws: &RetimeWorkspace, i: usize, next: Option<(f64, f64)>, out: &mut [Half; MAX_HALVES]) -> usize {
    let mut n = 0;
    let ends: &[usize] = if next.is_some() { &[0, 1] } else { &[0] };
    for &end in ends {
        let k = i + end;
        let Some([lo, hi]) = rws.limits_at(k).0 else { break };
        let h = if end == 1 { 2.0 * (rws.s[i + 1] - rws.s[i]) } else { 0.0 };
        for j in 0..LIMBS {
            let (a, b, c) = (rws.a[k][j], rws.b[k][j], rws.c[k][j]);
            // tau = (a + 2 h b) u + b x + c at point i + 1, a u + b x + c at point i.
            let p = a + h * b;
            out[n] = Half { p, q: b, r: hi - c, binding: Binding::ForceMax(j as u8) };
            out[n + 1] = Half { p: -p, q: -b, r: c - lo, binding: Binding::ForceMin(j as u8) };
            n += 2;
        }
    }
    if let Some((lo, hi)) = next {
        let h2 = 2.0 * (rws.s[i + 1] - rws.s[i]);
        out[n] = Half { p: h2, q: 1.0, r: hi, binding: Binding::None };
        out[n + 1] = Half { p: -h2, q: -1.0, r: -lo, binding: Binding::None };
        n += 2;
    }
    n
}

/// The projection onto x of {(u, x): every half, x in [lo, hi]}; None
/// when it is empty. For each x the halves admit u in [L(x), U(x)], L the
/// largest of the lower bounds on u and U the smallest upper bound, so
/// g(x) = U(x) - L(x) is concave and piecewise linear and the projection
/// is {g >= 0}: each end is found by Newton steps on g from the end of
/// [lo, hi] inwards (the active pair's line is a majorant of g, so a step
/// never passes the root), typically two or three steps of O(m), each
/// step's root computed as Fourier-Motzkin's elimination computes that
/// pair's bound ([`project_exact`], O(m^2), is the fallback after
/// [`NEWTON_STEPS`]).
fn project(halves: &[Half], mut lo: f64, mut hi: f64) -> Option<(f64, f64)> {
    for h in halves.iter().filter(|h| h.p == 0.0) {
        if h.q > 0.0 {
            hi = hi.min(h.r / h.q);
        } else if h.q < 0.0 {
            lo = lo.max(h.r / h.q);
        } else if h.r < -1e-12 * h.r.abs() {
            return None;
        }
    }
    let tol = 1e-12 * (1.0 + lo.abs().max(hi.abs()));
    if lo > hi + tol {
        return None;
    }
    let top = match edge(halves, hi, lo, -1.0) {
        Edge::At(x) => x,
        Edge::Empty => return None,
        Edge::Undecided => return project_exact(halves, lo, hi),
    };
    let bottom = match edge(halves, lo, top, 1.0) {
        Edge::At(x) => x,
        Edge::Empty => return None,
        Edge::Undecided => return project_exact(halves, lo, hi),
    };
    Some((bottom, top.max(bottom)))
}

/// Newton steps on g before [`project`] falls back to the exact elimination.
const NEWTON_STEPS: usize = 32;

/// Where [`edge`] ended.
enum Edge {
    /// The first feasible x.
    At(f64),
    /// No feasible x between the start and the stop.
    Empty,
    /// Not found within [`NEWTON_STEPS`].
    Undecided,
}

/// From x = `start` towards `stop` (`dir` -1: leftwards, +1: rightwards),
/// the first x at which some u satisfies every half with p != 0.
fn edge(halves: &[Half], start: f64, stop: f64, dir: f64) -> Edge {
    let mut x = start;
    for step in 0..NEWTON_STEPS {
        let (mut up, mut down) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut ku, mut kd) = (0, 0);
        for (k, h) in halves.iter().enumerate() {
            if h.p > 0.0 {
                let b = (h.r - h.q * x) / h.p;
                if b < up {
                    (up, ku) = (b, k);
                }
            } else if h.p < 0.0 {
                let b = (h.r - h.q * x) / h.p;
                if b > down {
                    (down, kd) = (b, k);
                }
            }
        }
        let g = up - down;
        // No bound on one side (g = +inf), or within rounding of g = 0.
        if g.is_nan() {
            // Infinite bounds on both sides: the elimination decides.
            return Edge::Undecided;
        }
        let infeasible = g < -1e-12 * up.abs().max(down.abs()).max(1.0);
        if !infeasible {
            return Edge::At(x);
        }
        if step > 0 && x == stop {
            return Edge::Empty;
        }
        // d/dx of the active pair's (r_u - q_u x)/p_u - (r_d - q_d x)/p_d.
        let (hu, hd) = (&halves[ku], &halves[kd]);
        let slope = hd.q / hd.p - hu.q / hu.p;
        let inwards = slope * dir > 0.0;
        if !inwards {
            return Edge::Empty;
        }
        // The pair's root, computed from its coefficients as the elimination
        // computes its bound (not as x - g / slope: x may be 1e12 and the
        // root 10).
        let next = (hd.r * hu.p - hu.r * hd.p) / (hd.q * hu.p - hu.q * hd.p);
        x = if (next - stop) * dir >= 0.0 { stop } else { next };
    }
    Edge::Undecided
}

/// The projection onto x of {(u, x): every half, x in [lo, hi]}, by
/// Fourier-Motzkin elimination of u (every pair of an upper and a lower
/// bound on u): exact, O(m^2); the check of [`project`] in the tests, and
/// its fallback.
fn project_exact(halves: &[Half], mut lo: f64, mut hi: f64) -> Option<(f64, f64)> {
    let mut tighten = |alpha: f64, beta: f64, scale: f64| -> bool {
        if alpha > 0.0 {
            hi = hi.min(beta / alpha);
        } else if alpha < 0.0 {
            lo = lo.max(beta / alpha);
        } else if beta < -1e-12 * scale {
            return false;
        }
        true
    };
    for h in halves {
        if h.p == 0.0 && !tighten(h.q, h.r, h.r.abs()) {
            return None;
        }
    }
    for up in halves.iter().filter(|h| h.p > 0.0) {
        for down in halves.iter().filter(|h| h.p < 0.0) {
            let alpha = down.q * up.p - up.q * down.p;
            let beta = down.r * up.p - up.r * down.p;
            if !tighten(alpha, beta, (down.r * up.p).abs() + (up.r * down.p).abs()) {
                return None;
            }
        }
    }
    // Rounding may cross an interval that is a single point.
    let tol = 1e-12 * (1.0 + lo.abs().max(hi.abs()));
    if lo > hi + tol {
        return None;
    }
    Some((lo, hi.max(lo)))
}

/// The largest s'' that the halves admit at x, the constraint that gives
/// it, and the smallest.
fn largest_u(halves: &[Half], x: f64) -> (f64, Binding, f64) {
    let (mut up, mut which, mut down) = (f64::INFINITY, Binding::None, f64::NEG_INFINITY);
    for h in halves {
        let bound = (h.r - h.q * x) / h.p;
        if h.p > 0.0 && bound < up {
            up = bound;
            which = h.binding;
        } else if h.p < 0.0 && bound > down {
            down = bound;
        }
    }
    (up, which, down)
}

/// TOPP-RA on the coefficients in `rws` under `rws.limits` less the
/// margins.
pub(super) fn topp_ra(rws: &mut RetimeWorkspace) -> Result<(), RetimeError> {
    let n = rws.n;
    let mut halves = [Half::default(); MAX_HALVES];
    // The speed limit's bound on s'^2, and the maximum-velocity curve.
    for i in 0..n {
        let mut cap = X_CAP;
        if let Some(v) = rws.limits_at(i).1 {
            for j in 0..LIMBS {
                let d = rws.ds[i][j];
                if d != 0.0 {
                    cap = cap.min(v * v / (d * d));
                }
            }
        }
        rws.x_speed[i] = cap;
        let k = interval_halves(rws, i, None, &mut halves);
        rws.mvc[i] = project(&halves[..k], 0.0, cap).map_or(-1.0, |(_, hi)| hi);
    }
    let infeasible = |rws: &RetimeWorkspace, index: usize, why| {
        // Name the first point that admits no motion at all, if one comes
        // before the point where the backward pass failed.
        let first = rws.mvc[..=index].iter().position(|&m| m < 0.0);
        match first {
            Some(i) => {
                RetimeError::Infeasible { index: i, s: rws.s[i], why: "its force limits admit no s'' at any speed" }
            }
            None => RetimeError::Infeasible { index, s: rws.s[index], why },
        }
    };
    // Backward: K_{N-1} = {0} (at rest at the end), K_i from K_{i+1}.
    rws.k_lo[n - 1] = 0.0;
    rws.k_hi[n - 1] = 0.0;
    for i in (0..n - 1).rev() {
        let k = interval_halves(rws, i, Some((rws.k_lo[i + 1], rws.k_hi[i + 1])), &mut halves);
        match project(&halves[..k], 0.0, rws.x_speed[i]) {
            Some((lo, hi)) => (rws.k_lo[i], rws.k_hi[i]) = (lo, hi),
            None => return Err(infeasible(rws, i, "the end cannot be reached at rest from here")),
        }
    }
    if rws.k_lo[0] > 0.0 {
        return Err(infeasible(rws, 0, "the path cannot start from rest"));
    }
    // Forward: from rest, the largest s'' that stays controllable.
    rws.x[0] = 0.0;
    rws.t[0] = 0.0;
    for i in 0..n - 1 {
        let k = interval_halves(rws, i, Some((rws.k_lo[i + 1], rws.k_hi[i + 1])), &mut halves);
        let x = rws.x[i];
        let (up, which, _) = largest_u(&halves[..k], x);
        let h = rws.s[i + 1] - rws.s[i];
        let next = (x + 2.0 * h * up).clamp(rws.k_lo[i + 1], rws.k_hi[i + 1]);
        rws.x[i + 1] = next;
        rws.u[i] = (next - x) / (2.0 * h);
        rws.binding[i] = which;
        let speeds = x.sqrt() + next.sqrt();
        if speeds == 0.0 {
            return Err(infeasible(rws, i, "the limits admit no motion here"));
        }
        rws.t[i + 1] = rws.t[i] + 2.0 * h / speeds;
    }
    // The binding constraint by slack, where the forward pass was bounded
    // by the next set (its constraint is one of the ends').
    for i in 0..n - 1 {
        rws.binding[i] = tightest(rws, i);
    }
    Ok(())
}

/// The constraint of interval i with the least slack at its timing, if
/// within [`ACTIVE`].
fn tightest(rws: &RetimeWorkspace, i: usize) -> Binding {
    let u = rws.u[i];
    let mut best = (ACTIVE, Binding::None);
    for (k, x) in [(i, rws.x[i]), (i + 1, rws.x[i + 1])] {
        let (force, speed) = rws.limits_at(k);
        if let Some([lo, hi]) = force {
            let scale = lo.abs().max(hi.abs());
            for j in 0..LIMBS {
                let tau = rws.a[k][j] * u + rws.b[k][j] * x + rws.c[k][j];
                for (slack, b) in
                    [((hi - tau) / scale, Binding::ForceMax(j as u8)), ((tau - lo) / scale, Binding::ForceMin(j as u8))]
                {
                    if slack <= best.0 {
                        best = (slack, b);
                    }
                }
            }
        }
        if let Some(v) = speed {
            for j in 0..LIMBS {
                let slack = (v - rws.ds[k][j].abs() * x.sqrt()) / v;
                if slack <= best.0 {
                    best = (slack, Binding::Speed(j as u8));
                }
            }
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (no dependency for one test).
    fn lcg(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*state >> 11) as f64) / ((1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn the_newton_projection_is_the_exact_elimination() {
        let mut state = 7u64;
        let (mut nonempty, mut empty) = (0, 0);
        for _ in 0..20_000 {
            let m = 2 + ((lcg(&mut state) + 1.0) * 12.0) as usize;
            let halves: Vec<Half> = (0..m)
                .map(|_| {
                    let zero = lcg(&mut state) > 0.8;
                    Half {
                        p: if zero { 0.0 } else { lcg(&mut state) * 10f64.powf(lcg(&mut state) * 3.0) },
                        q: lcg(&mut state),
                        r: lcg(&mut state) + 0.3,
                        binding: Binding::None,
                    }
                })
                .collect();
            // Often the cap itself, as where no speed limit bounds s'^2.
            let hi = if lcg(&mut state) > 0.0 { X_CAP } else { (lcg(&mut state) + 1.0) * 5.0 };
            let (a, b) = (project(&halves, 0.0, hi), project_exact(&halves, 0.0, hi));
            match (a, b) {
                (Some((l1, h1)), Some((l2, h2))) => {
                    nonempty += 1;
                    let tol = 1e-9 * (1.0 + h2.abs());
                    assert!((l1 - l2).abs() <= tol && (h1 - h2).abs() <= tol, "{halves:?}: {a:?} vs {b:?}");
                }
                (None, None) => empty += 1,
                // A set that is a point within rounding may be called empty by one of them.
                (Some((l, h)), None) | (None, Some((l, h))) => assert!(h - l <= 1e-9, "{halves:?}: {a:?} vs {b:?}"),
            }
        }
        assert!(nonempty > 2_000 && empty > 2_000, "{nonempty} {empty}");
    }
}
