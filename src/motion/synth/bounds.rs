//! Allowed ranges of numbers read from files, and the ranges shared by
//! synthetic scripts and scenarios (times, places, angles).
//!
//! Every number a user writes is checked against a [`Bounds`] before it
//! sizes anything, so that `seconds = 1e20` is a message naming the key and
//! the range instead of an allocation the kernel kills.

use std::fmt;

/// An allowed range of a number: its ends, whether each end is allowed, and
/// what the number is (the unit or a short description).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Whether `lo` itself is allowed.
    pub lo_included: bool,
    /// Whether `hi` itself is allowed.
    pub hi_included: bool,
    /// What the number is, as it reads after "expected" (e.g. `seconds`).
    pub what: &'static str,
}

impl Bounds {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64, what: &'static str) -> Self {
        Bounds {
            lo,
            hi,
            lo_included: true,
            hi_included: true,
            what,
        }
    }

    /// `(lo, hi]`: for quantities that must be positive.
    pub const fn above(lo: f64, hi: f64, what: &'static str) -> Self {
        Bounds {
            lo_included: false,
            ..Self::closed(lo, hi, what)
        }
    }

    /// `[lo, hi)`.
    pub const fn below(lo: f64, hi: f64, what: &'static str) -> Self {
        Bounds {
            hi_included: false,
            ..Self::closed(lo, hi, what)
        }
    }

    /// `(lo, hi)`.
    pub const fn open(lo: f64, hi: f64, what: &'static str) -> Self {
        Bounds {
            lo_included: false,
            hi_included: false,
            ..Self::closed(lo, hi, what)
        }
    }

    /// Whether `v` is in the range (NaN never is).
    pub fn contains(&self, v: f64) -> bool {
        let above_lo = if self.lo_included {
            v >= self.lo
        } else {
            v > self.lo
        };
        let below_hi = if self.hi_included {
            v <= self.hi
        } else {
            v < self.hi
        };
        above_lo && below_hi
    }

    /// `Ok` if `v` is in the range, else `"<v>: expected <what> in <range>"`.
    pub fn check(&self, v: f64) -> Result<(), String> {
        if self.contains(v) {
            Ok(())
        } else {
            Err(format!("{}: expected {self}", short(v)))
        }
    }

    /// Checks every value of `values`; the error is the first bad one's
    /// index and [`Bounds::check`]'s message.
    pub fn check_all(&self, values: &[f64]) -> Result<(), (usize, String)> {
        for (i, &v) in values.iter().enumerate() {
            self.check(v).map_err(|e| (i, e))?;
        }
        Ok(())
    }
}

impl fmt::Display for Bounds {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} in {}{}, {}{}",
            self.what,
            if self.lo_included { '[' } else { '(' },
            short(self.lo),
            short(self.hi),
            if self.hi_included { ']' } else { ')' }
        )
    }
}

/// A number as a message shows it: plain when it reads well, else in
/// exponent form (`1e308`, not 309 digits).
pub fn short(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-4..1e12).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Longest duration anywhere in a script or a scenario: an hour, seconds.
pub const MAX_SECONDS: f64 = 3600.0;

/// A duration: positive, at most an hour.
pub const DURATION_S: Bounds = Bounds::above(0.0, MAX_SECONDS, "seconds");

/// A time span that may be zero (a start, a hold, a jitter), seconds.
pub const SPAN_S: Bounds = Bounds::closed(0.0, MAX_SECONDS, "seconds");

/// A signed time shift, seconds.
pub const SHIFT_S: Bounds = Bounds::closed(-MAX_SECONDS, MAX_SECONDS, "seconds");

/// A coordinate of a place in the world (people, robots, objects, goals),
/// metres from the origin.
pub const COORDINATE_M: Bounds = Bounds::closed(-100.0, 100.0, "metres");

/// A heading, yaw or turn, degrees.
pub const ANGLE_DEG: Bounds = Bounds::closed(-360.0, 360.0, "degrees");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_and_nan() {
        assert!(DURATION_S.contains(3600.0) && !DURATION_S.contains(0.0));
        assert!(!DURATION_S.contains(f64::NAN) && !DURATION_S.contains(f64::INFINITY));
        assert!(SPAN_S.contains(0.0));
        assert!(Bounds::open(-0.2, 0.2, "metres").contains(0.1));
        assert!(!Bounds::below(0.0, 1.0, "").contains(1.0));
    }

    #[test]
    fn messages_name_the_value_and_the_range() {
        assert_eq!(
            DURATION_S.check(1e20).unwrap_err(),
            "1e20: expected seconds in (0, 3600]"
        );
        assert_eq!(
            COORDINATE_M.check_all(&[0.0, f64::NAN]).unwrap_err(),
            (1, "NaN: expected metres in [-100, 100]".to_string())
        );
        assert_eq!(short(4294967297.0), "4294967297");
        assert_eq!(short(1e308), "1e308");
        assert_eq!(short(-0.35), "-0.35");
        assert_eq!(short(1e-300), "1e-300");
    }
}
