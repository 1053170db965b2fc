//! A run's peaks and when they occur: the one mechanism of the command
//! line's summaries and report (`sgp solve`, `sgp simulate`, `sgp demo`,
//! `sgp report`).

/// The largest (or smallest) value seen and the time (s) it occurs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// The value.
    pub value: f64,
    /// When (s).
    pub t: f64,
}

impl Peak {
    /// Before any value, for [`Peak::max`]: every value is larger.
    pub const LOW: Peak = Peak { value: f64::NEG_INFINITY, t: f64::NAN };
    /// Before any value, for [`Peak::min`]: every value is smaller.
    pub const HIGH: Peak = Peak { value: f64::INFINITY, t: f64::NAN };

    /// Keeps `value` at `t` if it is larger (the first of equal ones stays).
    pub fn max(&mut self, value: f64, t: f64) {
        if value > self.value {
            *self = Peak { value, t };
        }
    }

    /// Keeps `value` at `t` if it is smaller (the first of equal ones stays).
    pub fn min(&mut self, value: f64, t: f64) {
        if value < self.value {
            *self = Peak { value, t };
        }
    }
}

/// The value of the largest magnitude seen, with its sign, and the time
/// (s) it occurs: a limb's peak force, which pushes or pulls. None before
/// the first value; the first of equal magnitudes stays; NaN is passed over.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LargestMagnitude(Option<(f64, f64)>);

impl LargestMagnitude {
    /// Keeps `value` at `t` if its magnitude is larger.
    pub fn add(&mut self, value: f64, t: f64) {
        if !value.is_nan() && self.0.is_none_or(|(v, _)| value.abs() > v.abs()) {
            self.0 = Some((value, t));
        }
    }

    /// The signed value and its time (s), if any was seen.
    pub fn get(&self) -> Option<(f64, f64)> {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_magnitude_keeps_its_sign_and_its_first_time() {
        let mut p = LargestMagnitude::default();
        assert_eq!(p.get(), None);
        p.add(f64::NAN, 0.0);
        assert_eq!(p.get(), None, "NaN is no value");
        for (v, t) in [(0.0, 0.5), (3.0, 1.0), (-5.0, 2.0), (4.0, 3.0), (f64::NAN, 3.5), (5.0, 4.0), (-5.0, 5.0)] {
            p.add(v, t);
        }
        assert_eq!(p.get(), Some((-5.0, 2.0)));
        // The first value is kept even when it is zero.
        let mut z = LargestMagnitude::default();
        z.add(0.0, 7.0);
        z.add(-0.0, 8.0);
        assert_eq!(z.get(), Some((0.0, 7.0)));
    }

    #[test]
    fn the_largest_and_the_smallest_keep_their_first_time() {
        let (mut hi, mut lo) = (Peak::LOW, Peak::HIGH);
        for (v, t) in [(1.0, 0.0), (-2.0, 1.0), (3.0, 2.0), (-2.0, 3.0), (3.0, 4.0)] {
            hi.max(v, t);
            lo.min(v, t);
        }
        assert_eq!((hi, lo), (Peak { value: 3.0, t: 2.0 }, Peak { value: -2.0, t: 1.0 }));
        assert!(Peak::LOW.t.is_nan() && Peak::HIGH.value == f64::INFINITY);
    }
}
