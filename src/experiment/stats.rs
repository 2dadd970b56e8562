//! Statistics for comparing conditions: Wilson score intervals for rates
//! and McNemar's exact test for paired yes/no outcomes.

use statrs::distribution::{Binomial, ContinuousCDF, DiscreteCDF, Normal, StudentsT};

/// A proportion with its Wilson score interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RateInterval {
    /// Successes / trials (0 when there are no trials).
    pub rate: f64,
    /// Lower end of the interval.
    pub lower: f64,
    /// Upper end of the interval.
    pub upper: f64,
}

/// A mean with its Student-t interval and the number of values it rests on.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeanInterval {
    /// The mean (0 without values).
    pub mean: f64,
    /// Lower end of the interval (the mean itself for one value).
    pub lower: f64,
    /// Upper end.
    pub upper: f64,
    /// Independent values.
    pub n: usize,
}

/// The mean of `values` (taken as independent) with its two-sided Student-t
/// interval at confidence `level`.
pub fn mean_interval(values: &[f64], level: f64) -> MeanInterval {
    let n = values.len();
    if n == 0 {
        return MeanInterval::default();
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return MeanInterval {
            mean,
            lower: mean,
            upper: mean,
            n,
        };
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .map(|d| d.inverse_cdf(0.5 + level / 2.0))
        .unwrap_or(f64::NAN);
    let half = t * (var / n as f64).sqrt();
    MeanInterval {
        mean,
        lower: mean - half,
        upper: mean + half,
        n,
    }
}

/// Wilson score interval for `successes` out of `trials` at confidence
/// `level` (e.g. 0.95). Unlike the normal approximation it stays inside
/// [0, 1] and is sensible at 0 and `trials` successes.
pub fn wilson_interval(successes: u64, trials: u64, level: f64) -> RateInterval {
    if trials == 0 {
        return RateInterval {
            rate: 0.0,
            lower: 0.0,
            upper: 1.0,
        };
    }
    let n = trials as f64;
    let p = successes as f64 / n;
    let z = Normal::standard().inverse_cdf(0.5 + level / 2.0);
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z / (1.0 + z2 / n) * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    // At 0 and n successes the ends are exactly 0 and 1; rounding would leave a crumb.
    let lower = if successes == 0 {
        0.0
    } else {
        (centre - half).max(0.0)
    };
    let upper = if successes >= trials {
        1.0
    } else {
        (centre + half).min(1.0)
    };
    RateInterval {
        rate: p,
        lower,
        upper,
    }
}

/// Result of McNemar's exact test on paired outcomes.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct McNemar {
    /// Pairs where only the first condition had the event.
    pub only_first: u64,
    /// Pairs where only the second condition had the event.
    pub only_second: u64,
    /// Two-sided exact p-value.
    pub p_value: f64,
}

/// McNemar's exact test: under the null hypothesis the discordant pairs
/// split as Binomial(b + c, 1/2); the two-sided p-value is
/// `min(1, 2 P(X <= min(b, c)))`.
pub fn mcnemar_exact(pairs: impl IntoIterator<Item = (bool, bool)>) -> McNemar {
    let (mut b, mut c) = (0u64, 0u64);
    for (first, second) in pairs {
        match (first, second) {
            (true, false) => b += 1,
            (false, true) => c += 1,
            _ => {}
        }
    }
    let n = b + c;
    let p_value = if n == 0 {
        1.0
    } else {
        let binom = Binomial::new(0.5, n).expect("p = 0.5 is a valid probability");
        (2.0 * binom.cdf(b.min(c))).min(1.0)
    };
    McNemar {
        only_first: b,
        only_second: c,
        p_value,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_a_worked_example() {
        // 8 of 20 at 95%: the textbook Wilson interval is about [0.219, 0.613].
        let w = wilson_interval(8, 20, 0.95);
        assert!((w.rate - 0.4).abs() < 1e-12);
        assert!((w.lower - 0.2188).abs() < 5e-4, "{w:?}");
        assert!((w.upper - 0.6134).abs() < 5e-4, "{w:?}");
    }

    #[test]
    fn wilson_is_sensible_at_the_edges() {
        let zero = wilson_interval(0, 10, 0.95);
        assert_eq!(zero.lower, 0.0);
        assert!(zero.upper > 0.2 && zero.upper < 0.35, "{zero:?}");
        let all = wilson_interval(10, 10, 0.95);
        assert_eq!(all.upper, 1.0);
        assert!(all.lower > 0.65);
    }

    #[test]
    fn mcnemar_exact_p_values() {
        // b = 0, c = 6: p = 2 / 2^6 = 0.03125.
        let pairs =
            std::iter::repeat_n((false, true), 6).chain(std::iter::repeat_n((true, true), 4));
        let m = mcnemar_exact(pairs);
        assert_eq!((m.only_first, m.only_second), (0, 6));
        assert!((m.p_value - 0.03125).abs() < 1e-12);
        // Balanced discordance is no evidence.
        let m = mcnemar_exact([(true, false), (false, true)]);
        assert!((m.p_value - 1.0).abs() < 1e-12);
        assert_eq!(mcnemar_exact([(true, true), (false, false)]).p_value, 1.0);
    }

    #[test]
    fn a_mean_interval_is_the_t_interval() {
        let m = mean_interval(&[1.0, 2.0, 3.0, 4.0], 0.95);
        assert_eq!((m.mean, m.n), (2.5, 4));
        // s = 1.291, t(3) = 3.182: half-width 2.054.
        assert!(
            (m.upper - m.mean - 3.182446 * 1.290994 / 2.0).abs() < 1e-4,
            "{m:?}"
        );
        assert_eq!(mean_interval(&[], 0.95).n, 0);
        assert_eq!(mean_interval(&[5.0], 0.95).lower, 5.0);
    }
}
