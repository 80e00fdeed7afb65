//! Checks of single numbers read from a user's file or flags, with errors that name the key
//! and show the value the way a person reads it ([`num`]).

use thiserror::Error;

/// A number as a person reads it: plain, or in exponent form when very large or small.
pub fn num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && a.is_finite() && !(1e-6..1e9).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A value outside what its key allows.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ValueError {
    /// Outside `[lo, hi]` (NaN is never inside).
    #[error("{key} = {}: must be in [{}, {}]", num(*value), num(*lo), num(*hi))]
    OutOfRange {
        /// The key path of the value, e.g. `simulation.dt`.
        key: String,
        /// The value given.
        value: f64,
        /// Smallest value allowed.
        lo: f64,
        /// Largest value allowed.
        hi: f64,
    },
    /// Not finite, or not `> 0` (`strict`) / `>= 0`; `unit` is shown after the bound.
    #[error("{key} = {}: must be finite and {} 0{unit}", num(*value), if *strict { ">" } else { ">=" })]
    NotPositive {
        /// The key path of the value.
        key: String,
        /// The value given.
        value: f64,
        /// `true`: must be `> 0`; `false`: `>= 0`.
        strict: bool,
        /// Unit shown after the bound (with its leading space, or empty), e.g. ` s`.
        unit: String,
    },
    /// NaN or an infinity (TOML reads `nan` and `inf`).
    #[error("{key} = {}: must be a finite number", num(*value))]
    NotFinite {
        /// The key path of the value.
        key: String,
        /// The value given.
        value: f64,
    },
}

/// `value` if `lo <= value <= hi`.
pub fn in_range(key: &str, value: f64, lo: f64, hi: f64) -> Result<f64, ValueError> {
    if value >= lo && value <= hi {
        Ok(value)
    } else {
        Err(ValueError::OutOfRange {
            key: key.into(),
            value,
            lo,
            hi,
        })
    }
}

/// A finite `value > 0` (`strict`) or `>= 0`, with `unit` named in the error.
pub fn positive(key: &str, value: f64, strict: bool, unit: &str) -> Result<f64, ValueError> {
    let ok = value.is_finite() && if strict { value > 0.0 } else { value >= 0.0 };
    if ok {
        Ok(value)
    } else {
        Err(ValueError::NotPositive {
            key: key.into(),
            value,
            strict,
            unit: unit.into(),
        })
    }
}

/// A finite `value`.
pub fn finite(key: &str, value: f64) -> Result<f64, ValueError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ValueError::NotFinite {
            key: key.into(),
            value,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_name_the_key_and_the_bound() {
        assert_eq!(in_range("a.eps", 0.5, 0.0, 1.0), Ok(0.5));
        assert_eq!(
            in_range("a.eps", f64::NAN, 0.0, 1.0)
                .unwrap_err()
                .to_string(),
            "a.eps = NaN: must be in [0, 1]"
        );
        assert_eq!(
            positive("dt", 0.0, true, " s").unwrap_err().to_string(),
            "dt = 0: must be finite and > 0 s"
        );
        assert!(positive("dt", 0.0, false, " s").is_ok());
        assert_eq!(
            finite("x0[1]", f64::INFINITY).unwrap_err().to_string(),
            "x0[1] = inf: must be a finite number"
        );
        assert_eq!(num(2.5e12), "2.5e12");
        assert_eq!(num(0.25), "0.25");
    }
}
