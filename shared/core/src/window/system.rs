//! The window solver's platform system, by sample lane: its right-hand
//! side, the Gauss-Jordan elimination with every lane's own pivots, and the
//! condition number, forces and outcomes (`crate::substructure::solve` and
//! `crate::inverse6`, step by step).

use super::motion::LimbLanes;
use super::pack::{Mask, F};
use super::{solution_slot, ChunkLanes, Outcome, N};
use crate::platform::{Platform, LIMBS};
use crate::status::{SolveError, MAX_CONDITION};

/// The right-hand side of the platform system [N; N] (the moment rows
/// divided by the radius), as `substructure::solve` sums it (in limb order,
/// from -0.0 as `Iterator::sum` does).
#[inline(always)]
pub(super) fn right_hand_side(model: &Platform, c: &mut ChunkLanes) {
    let (pl, limbs) = (&c.platform, &c.limbs);
    let (m, g) = (model.mass(), model.gravity());
    let inv_radius = 1.0 / model.radius();
    let sum = |f: fn(&LimbLanes) -> F| {
        let mut acc = F::splat(-0.0);
        for l in limbs {
            acc = acc + f(l);
        }
        acc
    };
    let [ax, ay, az] = pl.a;
    let [mx, my, mz] = pl.moment;
    c.rhs = [
        m * ax - sum(|l| l.ft[0]),
        m * ay - sum(|l| l.ft[1]),
        m * (az + g) - sum(|l| l.ft[2]),
        (mx - sum(|l| l.torque[0])) * inv_radius,
        (my - sum(|l| l.torque[1])) * inv_radius,
        (mz - sum(|l| l.torque[2])) * inv_radius,
    ];
}

/// Gauss-Jordan in place with partial pivoting, every lane its own pivots
/// (`Inverse6::compute`, step by step); `c.rhs` takes the same row swaps and
/// becomes `Inverse6::solve`'s P b.
#[inline(always)]
pub(super) fn invert(c: &mut ChunkLanes) {
    c.singular = Mask::NONE;
    eliminate::<0>(c);
    eliminate::<1>(c);
    eliminate::<2>(c);
    eliminate::<3>(c);
    eliminate::<4>(c);
    eliminate::<5>(c);
}

/// Step `K` of [`invert`]: turns column K of the pivot row's matrix into
/// column K of the inverse, in place, lane by lane.
#[inline(always)]
pub(super) fn eliminate<const K: usize>(c: &mut ChunkLanes) {
    let (x, rhs) = (&mut c.x, &mut c.rhs);
    // The pivot row: the first strictly larger |value| below row K.
    let mut p = F::splat(K as f64);
    let mut max = x[K][K].abs();
    for i in K + 1..N {
        let v = x[i][K].abs();
        let larger = v.gt_lanes(max);
        max = larger.select(v, max);
        p = larger.select(F::splat(i as f64), p);
    }
    c.singular = c.singular | !(max.gt(0.0) & max.is_finite());
    // Swap rows p and K, lane by lane (at most one i is p); a row no lane
    // takes is left alone.
    for i in K + 1..N {
        let here = p.eq(i as f64);
        if here.any() {
            for col in 0..N {
                let (a, b) = (x[K][col], x[i][col]);
                x[K][col] = here.select(b, a);
                x[i][col] = here.select(a, b);
            }
            let (a, b) = (rhs[K], rhs[i]);
            rhs[K] = here.select(b, a);
            rhs[i] = here.select(a, b);
        }
    }
    let s = 1.0 / x[K][K];
    // Row K / pivot, with s where the pivot was.
    x[K][K] = F::splat(1.0);
    let mut pk = x[K];
    for v in pk.iter_mut() {
        *v = *v * s;
    }
    x[K] = pk;
    // Every other row loses its column-K multiple of row K; its column K
    // becomes -m s.
    for i in 0..N {
        if i != K {
            let mi = x[i][K];
            x[i][K] = F::ZERO;
            for col in 0..N {
                x[i][col] = x[i][col] - mi * pk[col];
            }
        }
    }
}

/// The condition number, the axial forces X (P b), tau and lambda, and each
/// lane's outcome into `out` (its first failure in the single solve's
/// order); returns how many solved.
#[inline(always)]
pub(super) fn finish(c: &ChunkLanes, out: &mut [Outcome]) -> usize {
    let (limbs, x, pb) = (&c.limbs, &c.x, &c.rhs);
    // ||system||_1 ||X||_1 (`substructure::solve`, `inverse6::norm1`).
    let system_norm = limbs.iter().fold(F::ZERO, |worst, l| worst.max(l.column_sum));
    let mut sums = [F::ZERO; N];
    for row in x {
        for col in 0..N {
            sums[col] = sums[col] + row[col].abs();
        }
    }
    let mut inverse_norm = F::ZERO;
    for s in sums {
        inverse_norm = inverse_norm.max(s);
    }
    let condition = system_norm * inverse_norm;
    let ill = condition.is_nan() | condition.gt(MAX_CONDITION);

    // X (P b), summed from -0.0 (`Inverse6::solve`).
    let mut axial = [F::splat(-0.0); N];
    for r in 0..N {
        for col in 0..N {
            axial[r] = axial[r] + x[r][col] * pb[col];
        }
    }
    let mut tau = [F::ZERO; LIMBS];
    let mut lambda = [F::ZERO; 3 * LIMBS];
    for i in 0..LIMBS {
        let l = &limbs[i];
        tau[i] = l.gen_z + axial[i];
        for k in 0..3 {
            lambda[3 * i + k] = l.ft[k] + l.u[k] * axial[i];
        }
    }
    let mut finite = Mask::ALL;
    for i in 0..LIMBS {
        let fin = lambda[3 * i].is_finite() & lambda[3 * i + 1].is_finite() & lambda[3 * i + 2].is_finite();
        finite = finite & fin & tau[i].is_finite();
    }

    let mut solved = 0;
    for (j, o) in out.iter_mut().enumerate() {
        let failure = if let Some(e) = c.status[j] {
            Some(e)
        } else if c.singular.lane(j) {
            Some(SolveError::SingularPose { condition: f64::INFINITY })
        } else if ill.lane(j) {
            Some(SolveError::SingularPose { condition: condition.0[j] })
        } else if !finite.lane(j) {
            Some(SolveError::NonFiniteResult)
        } else {
            None
        };
        if let Some(e) = failure {
            *o = Err(e);
            continue;
        }
        solved += 1;
        let sol = solution_slot(o);
        sol.condition = condition.0[j];
        for i in 0..LIMBS {
            (sol.tau[i], sol.d[i], sol.d_dot[i]) = (tau[i].0[j], limbs[i].d.0[j], limbs[i].d_dot.0[j]);
        }
        for k in 0..3 * LIMBS {
            sol.lambda[k] = lambda[k].0[j];
        }
    }
    solved
}
