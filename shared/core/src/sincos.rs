//! The sines and cosines of the three RPY angles at once, branch-free on
//! ordinary angles: forward kinematics' trigonometry
//! ([`crate::rotation::RpyTrig::new_lanes`]; the inverse solve keeps
//! `f64::sin_cos`, [`crate::rotation::RpyTrig::new`]).
//!
//! Why not `f64::sin_cos`: it is a library call per angle (glibc's `sincos`,
//! about 100 instructions each with its branches, three per sample, and
//! forward kinematics evaluates about six iterates per call); here the three
//! angles are the lanes of one loop, which the compiler runs on SIMD
//! registers (AVX2: one register; SSE2: two), about 40 instructions for all
//! three (callgrind, `scripts/instructions-report.sh`).
//!
//! The method is fdlibm's (musl's `__rem_pio2`, `__sin`, `__cos`):
//! - reduction: n = round(x 2/pi), y = x - n pi/2 with pi/2 split in three
//!   (pio2_1 + pio2_2 + pio2_2t, the first two of 33 significant bits, so
//!   that n pio2_1 and n pio2_2 are exact and x - n pio2_1 exact by
//!   Sterbenz), the rounding error of the second subtraction carried: y
//!   good to about 118 bits, so that an angle near a multiple of pi/2 keeps
//!   its small sine's or cosine's relative accuracy;
//! - the kernels: minimax polynomials on [-pi/4, pi/4] (fdlibm's
//!   coefficients, error below one unit in the last place), with the
//!   quadrant n mod 4 choosing which and with which sign.
//!
//! An angle beyond [`REDUCTION_LIMIT`] (or NaN or infinite) sends all three
//! to `f64::sin_cos` instead (NaN and infinities give NaN there too).
//! The result is within one unit in the last place of the exact value
//! (`tests` below hold it to the library's within one unit in the last
//! place over a sweep of angles); every build (portable, AVX2) does the same
//! operations in the same order (no FMA), so every build gives the same
//! bits.

/// 2/pi.
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;
/// The first 33 bits of pi/2. (The constants are fdlibm's decimals, which
/// read back to its doubles: clippy's excessive_precision does not apply.)
#[allow(clippy::excessive_precision)]
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
/// The next 33 bits of pi/2.
#[allow(clippy::excessive_precision)]
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
/// pi/2 - PIO2_1 - PIO2_2.
#[allow(clippy::excessive_precision)]
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
/// 1.5 * 2^52: (v + TOINT) - TOINT rounds v to an integer (to nearest, ties
/// to even) for |v| < 2^51, and the low mantissa bits of v + TOINT are that
/// integer mod 4.
const TOINT: f64 = 1.5 / f64::EPSILON;

/// The largest |angle| (rad) the one-step reduction takes; larger ones go to
/// `f64::sin_cos` (an RPY angle of a pose is within a few turns of zero).
pub const REDUCTION_LIMIT: f64 = 64.0;

/// fdlibm's `__kernel_sin` coefficients S1..S6.
#[allow(clippy::excessive_precision)]
const SIN_COEFFS: [f64; 6] = [
    -1.666_666_666_666_663_243_48e-1,
    8.333_333_333_322_489_461_24e-3,
    -1.984_126_982_985_794_931_34e-4,
    2.755_731_370_707_006_767_89e-6,
    -2.505_076_025_340_686_341_95e-8,
    1.589_690_995_211_550_102_21e-10,
];

/// fdlibm's `__kernel_cos` coefficients C1..C6.
#[allow(clippy::excessive_precision)]
const COS_COEFFS: [f64; 6] = [
    4.166_666_666_666_660_190_37e-2,
    -1.388_888_888_887_410_957_49e-3,
    2.480_158_728_947_672_941_78e-5,
    -2.755_731_435_139_066_330_35e-7,
    2.087_572_321_298_174_827_90e-9,
    -1.135_964_755_778_819_482_65e-11,
];

/// (sin, cos) of each of the three angles `x` (rad), by the AVX2 build
/// where the CPU has it (std caches the answer: a load and a bit test),
/// else the portable one: the same bits.
///
/// Both builds are functions of their own, not inlined into the solves: so
/// inlined into the forward-kinematics build, the compiler chose an encoding
/// (`vmovq` between registers xmm8-15) that valgrind 3.19 (Debian 12's,
/// which `scripts/instructions-report.sh` runs) does not decode (see
/// `crate::inverse6::Inverse6::compute`).
#[inline(always)]
pub fn sin_cos3(x: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    #[cfg(target_arch = "x86_64")]
    if crate::lanes::Simd::Avx2.available() {
        // SAFETY: this CPU has AVX2.
        return unsafe { sin_cos3_avx2(x) };
    }
    sin_cos3_portable(x)
}

/// [`sin_cos3`]'s AVX2 build.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
fn sin_cos3_avx2(x: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    sin_cos3_lanes(x)
}

/// [`sin_cos3`]'s portable build.
#[inline(never)]
pub fn sin_cos3_portable(x: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    sin_cos3_lanes(x)
}

/// The body of [`sin_cos3`], inlined into each build.
#[inline(always)]
fn sin_cos3_lanes(x: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let ok = x.iter().fold(true, |ok, v| ok & (v.abs() <= REDUCTION_LIMIT));
    if !ok {
        return library(x);
    }
    // Four lanes (one AVX2 register), the fourth a copy of the first,
    // hidden from the optimizer (one store and load): seen through, the
    // copy is merged with the first lane and the rest is done lane by lane.
    let a = std::hint::black_box([x[0], x[1], x[2], x[0]]);
    let [s1, s2, s3, s4, s5, s6] = SIN_COEFFS;
    let [c1, c2, c3, c4, c5, c6] = COS_COEFFS;
    let mut sin = [0.0; 4];
    let mut cos = [0.0; 4];
    for j in 0..4 {
        let shifted = a[j] * INV_PIO2 + TOINT;
        let n = shifted - TOINT;
        // n mod 4: the low bits of the mantissa of `shifted`.
        let q = shifted.to_bits() & 3;
        // x - n pio2_1 (exact), then the next part with its rounding error
        // carried (musl's second round, taken always: no branch).
        let r = a[j] - n * PIO2_1;
        let w = n * PIO2_2;
        let t = r - w;
        let w = n * PIO2_2T - ((r - t) - w);
        let y = t - w;
        // The kernels (musl's __sin and __cos with no tail).
        let z = y * y;
        let w = z * z;
        let r = s2 + z * (s3 + z * s4) + z * w * (s5 + z * s6);
        let v = z * y;
        let s = y + v * (s1 + z * r);
        // sin(y) has the sign of y on [-pi/4, pi/4] (and sin(+-0) is +-0):
        // a bit operation where a test would make a branch.
        let s = s.copysign(y);
        let rc = z * (c1 + z * (c2 + z * c3)) + w * w * (c4 + z * (c5 + z * c6));
        let hz = 0.5 * z;
        let one_hz = 1.0 - hz;
        let c = one_hz + (((1.0 - one_hz) - hz) + z * rc);
        // Quadrant q: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s), by
        // bit masks (no branch): swap when q is odd, the sign bit flipped
        // when bit 1 of q (sin) or of q + 1 (cos) is set.
        let swap = (q & 1).wrapping_neg();
        let (sb, cb) = (s.to_bits(), c.to_bits());
        let sv = (sb & !swap) | (cb & swap);
        let cv = (cb & !swap) | (sb & swap);
        sin[j] = f64::from_bits(sv ^ ((q & 2) << 62));
        cos[j] = f64::from_bits(cv ^ (((q + 1) & 2) << 62));
    }
    // The fourth lane kept too (else it is dropped, and the other three
    // run as two lanes and one).
    let (sin, cos) = std::hint::black_box((sin, cos));
    ([sin[0], sin[1], sin[2]], [cos[0], cos[1], cos[2]])
}

/// `f64::sin_cos` of each angle: large, NaN or infinite ones.
#[cold]
#[inline(never)]
fn library(x: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let sc = x.map(f64::sin_cos);
    (sc.map(|p| p.0), sc.map(|p| p.1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Units in the last place between `a` and `b` (same sign assumed near
    /// zero: both are compared as ordered integers).
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |v: f64| {
            let bits = v.to_bits() as i64;
            if bits < 0 {
                i64::MIN - bits
            } else {
                bits
            }
        };
        key(a).abs_diff(key(b))
    }

    /// Within one unit in the last place of the library's sin and cos (glibc's
    /// are correctly rounded in nearly every case, so this is within about
    /// one unit of the exact value), over a dense sweep of the reduction's
    /// range, the quadrant boundaries and tiny angles; signed zeros kept.
    #[test]
    fn matches_the_library_within_one_ulp() {
        let mut angles = Vec::new();
        let steps = 200_000;
        for k in 0..=steps {
            angles.push(-REDUCTION_LIMIT + 2.0 * REDUCTION_LIMIT * k as f64 / steps as f64);
        }
        for q in -40..=40 {
            let b = q as f64 * std::f64::consts::FRAC_PI_4;
            for e in [0.0, 1e-15, -1e-15, 1e-9, -1e-9, 1e-4, -1e-4] {
                angles.push(b + e);
            }
        }
        for e in -320..0 {
            angles.push(10f64.powi(e));
            angles.push(-(10f64.powi(e)));
        }
        let mut worst = 0;
        for chunk in angles.chunks(3) {
            let x = [chunk[0], chunk[chunk.len() / 2], chunk[chunk.len() - 1]];
            let (s, c) = sin_cos3(x);
            for k in 0..3 {
                let (ws, wc) = x[k].sin_cos();
                let d = ulps(s[k], ws).max(ulps(c[k], wc));
                assert!(d <= 1, "sin_cos({:e}) = ({:e}, {:e}), library ({ws:e}, {wc:e})", x[k], s[k], c[k]);
                worst = worst.max(d);
            }
        }
        println!("worst {worst} ulp over {} angles", angles.len());
        // Every build, the same bits.
        for chunk in angles.chunks(3).step_by(7) {
            let x = [chunk[0], chunk[chunk.len() / 2], chunk[chunk.len() - 1]];
            let (a, b) = (sin_cos3(x), sin_cos3_portable(x));
            assert_eq!((a.0.map(f64::to_bits), a.1.map(f64::to_bits)), (b.0.map(f64::to_bits), b.1.map(f64::to_bits)));
        }
        let (s, c) = sin_cos3([0.0, -0.0, 1e-300]);
        assert_eq!(s.map(f64::to_bits), [0.0f64.to_bits(), (-0.0f64).to_bits(), 1e-300f64.to_bits()]);
        assert_eq!(c, [1.0; 3]);
    }

    #[test]
    fn large_and_non_finite_angles_take_the_library() {
        let x = [1e6, f64::NAN, 0.5];
        let (s, c) = sin_cos3(x);
        assert_eq!((s[0], c[0]), 1e6f64.sin_cos());
        assert!(s[1].is_nan() && c[1].is_nan());
        assert_eq!((s[2], c[2]), 0.5f64.sin_cos());
        let (s, c) = sin_cos3([f64::INFINITY, 0.0, 0.0]);
        assert!(s[0].is_nan() && c[0].is_nan());
        assert_eq!((s[1], c[1]), (0.0, 1.0));
    }
}
