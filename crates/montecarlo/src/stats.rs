//! Statistics of a campaign: the empirical robustness integral, exact binomial confidence
//! intervals, and how many trials an accuracy needs.
//!
//! Each cell of a robustness profile is a Bernoulli experiment ("this flight is stable and
//! safe" or not), so its estimate `k / N` gets a Clopper-Pearson interval: exact in the sense
//! that its coverage is never below the nominal level, whatever the true rate.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a statistic cannot be computed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum StatsError {
    /// No trials, or more successes than trials.
    #[error(
        "{successes} successes out of {trials} trials: need successes <= trials and trials >= 1"
    )]
    Counts {
        /// The successes `k` given.
        successes: u64,
        /// The trials `N` given.
        trials: u64,
    },
    /// A confidence level or an accuracy outside `(0, 1)`.
    #[error("{what} = {value} must lie strictly between 0 and 1")]
    Probability {
        /// `"confidence"` or `"accuracy"`.
        what: &'static str,
        /// The value given.
        value: f64,
    },
}

/// A two-sided confidence interval for a Bernoulli rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower end in `[0, 1]` (0 when there is no success).
    pub lower: f64,
    /// Upper end in `[0, 1]` (1 when every trial succeeded).
    pub upper: f64,
    /// Nominal coverage, e.g. 0.95.
    pub confidence: f64,
}

/// The Clopper-Pearson interval for `successes` out of `trials` at `confidence` (e.g. 0.95):
/// `lower` solves `P(X >= k | p) = α/2` and `upper` solves `P(X <= k | p) = α/2`, i.e. the
/// `α/2` and `1 - α/2` quantiles of `Beta(k, n - k + 1)` and `Beta(k + 1, n - k)`.
///
/// ```
/// let ci = montecarlo::stats::clopper_pearson(50, 50, 0.95).unwrap();
/// assert_eq!(ci.upper, 1.0);
/// assert!((ci.lower - 0.025f64.powf(1.0 / 50.0)).abs() < 1e-12); // (α/2)^(1/n) when k = n
/// ```
pub fn clopper_pearson(
    successes: u64,
    trials: u64,
    confidence: f64,
) -> Result<Interval, StatsError> {
    if trials == 0 || successes > trials {
        return Err(StatsError::Counts { successes, trials });
    }
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(StatsError::Probability {
            what: "confidence",
            value: confidence,
        });
    }
    let alpha = 1.0 - confidence;
    let (k, n) = (successes as f64, trials as f64);
    let lower = if successes == 0 {
        0.0
    } else {
        beta_quantile(alpha / 2.0, k, n - k + 1.0)
    };
    let upper = if successes == trials {
        1.0
    } else {
        beta_quantile(1.0 - alpha / 2.0, k + 1.0, n - k)
    };
    Ok(Interval {
        lower,
        upper,
        confidence,
    })
}

/// Trials needed so that the empirical rate is within `accuracy` of the true one with
/// probability at least `confidence`, whatever that rate: the additive Chernoff (Hoeffding)
/// bound `N >= ln(2 / δ) / (2 ε²)`, `δ = 1 - confidence`. It needs no assumption on the
/// distribution, which is why it is the usual sample-size rule of randomized robustness
/// analysis (Tempo, Calafiore, Dabbene).
///
/// ```
/// // 5 % accuracy with 95 % confidence: 738 flights per cell.
/// assert_eq!(montecarlo::stats::chernoff_sample_size(0.05, 0.95).unwrap(), 738);
/// ```
pub fn chernoff_sample_size(accuracy: f64, confidence: f64) -> Result<u64, StatsError> {
    if !(accuracy > 0.0 && accuracy < 1.0) {
        return Err(StatsError::Probability {
            what: "accuracy",
            value: accuracy,
        });
    }
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(StatsError::Probability {
            what: "confidence",
            value: confidence,
        });
    }
    let delta = 1.0 - confidence;
    Ok(((2.0 / delta).ln() / (2.0 * accuracy * accuracy)).ceil() as u64)
}

/// The accuracy that `trials` flights buy at `confidence` by the same bound:
/// `ε = sqrt(ln(2/δ) / (2N))`.
pub fn chernoff_accuracy(trials: u64, confidence: f64) -> Result<f64, StatsError> {
    if trials == 0 {
        return Err(StatsError::Counts {
            successes: 0,
            trials,
        });
    }
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(StatsError::Probability {
            what: "confidence",
            value: confidence,
        });
    }
    Ok(((2.0 / (1.0 - confidence)).ln() / (2.0 * trials as f64)).sqrt())
}

/// `p` with `I_p(a, b) = q`, by bisection on the regularized incomplete beta function
/// (monotone in `p`), to full double precision.
fn beta_quantile(q: f64, a: f64, b: f64) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if regularized_incomplete_beta(mid, a, b) < q {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// `I_x(a, b)` by its continued fraction (modified Lentz), using the symmetry
/// `I_x(a, b) = 1 - I_{1-x}(b, a)` where the fraction converges slowly.
pub(crate) fn regularized_incomplete_beta(x: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if x >= 1.0 {
        return 1.0;
    }
    let ln_front = ln_gamma(a + b) - ln_gamma(a) - ln_gamma(b) + a * x.ln() + b * (1.0 - x).ln();
    if x < (a + 1.0) / (a + b + 2.0) {
        (ln_front.exp() * beta_continued_fraction(x, a, b) / a).clamp(0.0, 1.0)
    } else {
        (1.0 - ln_front.exp() * beta_continued_fraction(1.0 - x, b, a) / b).clamp(0.0, 1.0)
    }
}

fn beta_continued_fraction(x: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    for m in 1..10_000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < 1e-16 {
            break;
        }
    }
    h
}

/// `ln Γ(x)` for `x > 0` (Lanczos, g = 7, nine terms; relative error about 1e-15).
pub(crate) fn ln_gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        // Reflection: Γ(x) Γ(1 - x) = π / sin(πx).
        return (std::f64::consts::PI / (std::f64::consts::PI * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let mut sum = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        sum += c / (x + i as f64);
    }
    let t = x + G + 0.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_matches_factorials() {
        let mut fact = 1.0f64;
        for n in 1..30u32 {
            // Γ(n + 1) = n!
            fact *= n as f64;
            let rel = (ln_gamma(n as f64 + 1.0) - fact.ln()).abs() / fact.ln().max(1.0);
            assert!(rel < 1e-14, "n = {n}: {rel:e}");
        }
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-14);
    }

    #[test]
    fn incomplete_beta_with_integer_parameters_is_a_binomial_tail() {
        // I_p(k, n - k + 1) = P(X >= k), X ~ Bin(n, p).
        let (n, p) = (20u32, 0.3f64);
        let pmf = |j: u32| {
            let ln_choose = ln_gamma(n as f64 + 1.0)
                - ln_gamma(j as f64 + 1.0)
                - ln_gamma((n - j) as f64 + 1.0);
            (ln_choose + j as f64 * p.ln() + (n - j) as f64 * (1.0 - p).ln()).exp()
        };
        for k in 1..=n {
            let tail: f64 = (k..=n).map(pmf).sum();
            let ib = regularized_incomplete_beta(p, k as f64, (n - k + 1) as f64);
            assert!((tail - ib).abs() < 1e-13, "k = {k}: {tail} vs {ib}");
        }
    }

    #[test]
    fn bad_counts_and_probabilities_are_refused_with_their_values() {
        assert_eq!(
            clopper_pearson(6, 5, 0.95).unwrap_err().to_string(),
            "6 successes out of 5 trials: need successes <= trials and trials >= 1"
        );
        assert_eq!(
            chernoff_sample_size(0.05, 1.0).unwrap_err().to_string(),
            "confidence = 1 must lie strictly between 0 and 1"
        );
        assert!(chernoff_accuracy(0, 0.9).is_err());
    }
}
