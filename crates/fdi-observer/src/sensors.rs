//! Sensors `y = C x + v + d`: measurement noise of a given level and the sensor faults of
//! thesis Section 3.1.1 (bias, drift, loss of accuracy, freezing), each from its onset.
//!
//! The caller passes the random number generator, so a Monte Carlo trial seeds one stream
//! and gets the same noise every time.

use crate::linalg::{Dense, SparseRows};
use crate::FdiError;
use faer::MatRef;
use ftc_core::injection::{
    check_parameter, param, refuse_unknown, FaultParameter, KindError, ParameterDefault, ANY,
};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// What a faulty sensor does from `t_F` on (Section 3.1.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SensorFaultKind {
    /// `y_i = C_i x + d`, constant `d`.
    Bias {
        /// The offset `d`, in the unit of the output (rad, rad/s, m/s, ...).
        value: f64,
    },
    /// `y_i = C_i x + λ (t - t_F)` (the thesis's `d_i = λ_i t` counted from the onset).
    Drift {
        /// The drift rate `λ`, the output's unit per second.
        rate: f64,
    },
    /// `y_i = C_i x + d(t)`, `|d(t)| <= bound`: a uniform draw in `[-bound, bound]` each sample.
    LossOfAccuracy {
        /// The bound on `|d(t)|`, >= 0, in the unit of the output.
        bound: f64,
    },
    /// `y_i(t) = y_i(t_F)`: the reading freezes.
    Freezing,
}

/// The sensor fault kinds by TOML name, with their parameters.
pub const SENSOR_FAULT_KINDS: &[(&str, &[FaultParameter])] = &[
    ("bias", &[param("value", ANY, ParameterDefault::Required)]),
    ("drift", &[param("rate", ANY, ParameterDefault::Required)]),
    (
        "loss_of_accuracy",
        &[param(
            "bound",
            (0.0, f64::INFINITY),
            ParameterDefault::Required,
        )],
    ),
    ("freezing", &[]),
];

impl SensorFaultKind {
    /// The kind's TOML name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Bias { .. } => "bias",
            Self::Drift { .. } => "drift",
            Self::LossOfAccuracy { .. } => "loss_of_accuracy",
            Self::Freezing => "freezing",
        }
    }

    /// The parameters of the kind called `kind` in TOML.
    pub fn parameters_of(kind: &str) -> Option<(&'static str, &'static [FaultParameter])> {
        SENSOR_FAULT_KINDS.iter().find(|(n, _)| *n == kind).copied()
    }

    /// Builds the kind called `kind` from named values (`given`: the names the caller has,
    /// refused when the kind does not take them), checked against [`SENSOR_FAULT_KINDS`].
    pub fn from_parameters(
        kind: &str,
        given: &[&str],
        value: impl Fn(&str) -> Option<f64>,
    ) -> Result<Self, KindError> {
        let (name, table) = Self::parameters_of(kind).ok_or_else(|| KindError::UnknownKind {
            what: "a sensor fault",
            kind: kind.to_string(),
            known: SENSOR_FAULT_KINDS
                .iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(", "),
        })?;
        refuse_unknown(name, table, given)?;
        let need = |p: &'static str| -> Result<f64, KindError> {
            let v = value(p).ok_or(KindError::Missing {
                kind: name,
                parameter: p,
            })?;
            if let Some(spec) = table.iter().find(|q| q.name == p) {
                check_parameter(spec, v)?;
            }
            Ok(v)
        };
        Ok(match name {
            "bias" => Self::Bias {
                value: need("value")?,
            },
            "drift" => Self::Drift {
                rate: need("rate")?,
            },
            "loss_of_accuracy" => Self::LossOfAccuracy {
                bound: need("bound")?,
            },
            _ => Self::Freezing,
        })
    }
}

/// A sensor fault on output `output` (0-based) from `start_time` (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorFault {
    /// The faulty measurement, a row of `C` (0-based).
    pub output: usize,
    /// The onset `t_F`, s: the fault acts at samples with `t >= start_time`.
    pub start_time: f64,
    /// What the sensor does from the onset (in TOML, `kind = "..."` and its parameters
    /// beside `output` and `start_time`).
    #[serde(flatten)]
    pub kind: SensorFaultKind,
}

/// `C`, the noise standard deviations and the sensor faults.
#[derive(Debug, Clone)]
pub struct SensorModel {
    c: SparseRows,
    noise_std: Vec<f64>,
    faults: Vec<SensorFault>,
    frozen: Vec<Option<f64>>,
}

impl SensorModel {
    /// `noise_std`: one standard deviation per output (white Gaussian, sampled), or empty
    /// for noise-free measurements.
    pub fn new(
        c: MatRef<'_, f64>,
        noise_std: Vec<f64>,
        faults: Vec<SensorFault>,
    ) -> Result<Self, FdiError> {
        let p = c.nrows();
        if !noise_std.is_empty() && noise_std.len() != p {
            return Err(FdiError::InvalidParameter {
                name: "noise_std".into(),
                value: noise_std.len() as f64,
                reason: format!("needs one value per output ({p}) or none"),
            });
        }
        if let Some((k, &v)) = noise_std
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
        {
            return Err(FdiError::InvalidParameter {
                name: format!("noise_std[{k}]"),
                value: v,
                reason: "must be >= 0".into(),
            });
        }
        for (k, f) in faults.iter().enumerate() {
            if f.output >= p {
                return Err(FdiError::InvalidParameter {
                    name: format!("sensor_faults[{k}].output"),
                    value: f.output as f64,
                    reason: format!("the sensors have {p} outputs (0-based index)"),
                });
            }
            let value = match f.kind {
                SensorFaultKind::Bias { value } => value,
                SensorFaultKind::Drift { rate } => rate,
                SensorFaultKind::LossOfAccuracy { bound } => {
                    if bound < 0.0 {
                        f64::NAN
                    } else {
                        bound
                    }
                }
                SensorFaultKind::Freezing => 0.0,
            };
            if !value.is_finite() || !f.start_time.is_finite() {
                return Err(FdiError::InvalidParameter {
                    name: format!("sensor_faults[{k}]"),
                    value,
                    reason: "values must be finite (and a loss-of-accuracy bound >= 0)".into(),
                });
            }
        }
        let n_faults = faults.len();
        Ok(Self {
            c: Dense::from_faer(c).sparse_rows(),
            noise_std,
            faults,
            frozen: vec![None; n_faults],
        })
    }

    /// `p`, the number of measurements (rows of `C`).
    pub fn output_dim(&self) -> usize {
        self.c.rows()
    }

    /// Writes `y(t)` for state `x` (deviation coordinates).
    pub fn measure<R: Rng + ?Sized>(&mut self, t: f64, x: &[f64], rng: &mut R, y: &mut [f64]) {
        self.c.mul_vec(x, y);
        for (yi, &s) in y.iter_mut().zip(&self.noise_std) {
            if s > 0.0 {
                *yi += s * standard_normal(rng);
            }
        }
        for (f, frozen) in self.faults.iter().zip(self.frozen.iter_mut()) {
            if t < f.start_time {
                continue;
            }
            let yi = &mut y[f.output];
            match f.kind {
                SensorFaultKind::Bias { value } => *yi += value,
                SensorFaultKind::Drift { rate } => *yi += rate * (t - f.start_time),
                SensorFaultKind::LossOfAccuracy { bound } => {
                    *yi += bound * (2.0 * rng.random::<f64>() - 1.0)
                }
                SensorFaultKind::Freezing => *yi = *frozen.get_or_insert(*yi),
            }
        }
    }

    /// Forgets the frozen readings, so the model can measure a new flight from `t = 0`.
    pub fn reset(&mut self) {
        self.frozen.iter_mut().for_each(|f| *f = None);
    }
}

/// One standard normal draw (Box-Muller; rand_distr is not a workspace dependency).
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    // u1 in (0, 1] so that ln(u1) is finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn each_sensor_fault_acts_from_its_onset() {
        let c = faer::Mat::<f64>::identity(4, 4);
        let mut s = SensorModel::new(
            c.as_ref(),
            vec![],
            vec![
                SensorFault {
                    output: 0,
                    start_time: 1.0,
                    kind: SensorFaultKind::Bias { value: 0.5 },
                },
                SensorFault {
                    output: 1,
                    start_time: 1.0,
                    kind: SensorFaultKind::Drift { rate: 2.0 },
                },
                SensorFault {
                    output: 2,
                    start_time: 1.0,
                    kind: SensorFaultKind::LossOfAccuracy { bound: 0.1 },
                },
                SensorFault {
                    output: 3,
                    start_time: 1.0,
                    kind: SensorFaultKind::Freezing,
                },
            ],
        )
        .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut y = [0.0; 4];
        s.measure(0.5, &[1.0, 1.0, 1.0, 1.0], &mut rng, &mut y);
        assert_eq!(y, [1.0; 4]);
        s.measure(1.0, &[1.0, 1.0, 1.0, 7.0], &mut rng, &mut y);
        assert_eq!((y[0], y[1], y[3]), (1.5, 1.0, 7.0));
        for k in 0..100 {
            s.measure(2.0, &[1.0, 1.0, 1.0, 3.0], &mut rng, &mut y);
            assert_eq!((y[0], y[1], y[3]), (1.5, 3.0, 7.0), "sample {k}");
            assert!((y[2] - 1.0).abs() <= 0.1);
        }
    }

    #[test]
    fn noise_has_the_requested_standard_deviation() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = standard_normal(&mut rng);
            s1 += z;
            s2 += z * z;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // 5 sigma of the sample mean and variance estimators.
        assert!(mean.abs() < 5.0 / (n as f64).sqrt());
        assert!((var - 1.0).abs() < 5.0 * (2.0 / n as f64).sqrt());
    }
}
