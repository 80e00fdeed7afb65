//! The linearized closed loop of a campaign's aircraft with each gain of its bank, at the trim
//! point: its eigenvalues and its slowest mode.
//!
//! A campaign judges flights of finite length, and a mode that doubles in 400 s looks settled
//! in a 60 s window. The eigenvalues of the linearized closed loop say it directly: the
//! Jacobians `A = ∂f/∂x`, `B = ∂f/∂u` of the flown plant (for the nonlinear B747 the whole
//! actuated aircraft, 18 states: the ten thesis states, the four surfaces' positions and the
//! four engines' thrusts) at zero deviation from trim, by central differences with Richardson
//! extrapolation ([`b747_dynamics::linearize::jacobian`]), closed with `u = K x` on the leading
//! states, `A_cl = A + B [K 0]`. Each gain is also closed over the aircraft with the fault it
//! was designed for (the column of each failed input scaled by `1 - eps_max`), the case it is
//! switched on for.

use b747_dynamics::linearize::{jacobian, StepControl};
use faer::Mat;
use fdi_observer::BankedGain;
use ftc_core::plant::Plant;
use serde::Serialize;
use thiserror::Error;

/// One eigenvalue `re + i im` (1/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Eigenvalue {
    /// Real part: the decay (negative) or growth (positive) rate, 1/s.
    pub re: f64,
    /// Imaginary part: the angular frequency, rad/s (the pair's positive member is listed).
    pub im: f64,
}

/// The closed loop of one gain of the bank, linearized at the trim point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GainSpectrum {
    /// The gain's name in the bank.
    pub name: String,
    /// Largest real part of `eig(A + B [K 0])` on the healthy aircraft, 1/s (negative:
    /// asymptotically stable at trim).
    pub max_real_part: f64,
    /// The eigenvalue with that real part: the slowest (or fastest-growing) mode.
    pub slowest: Eigenvalue,
    /// `ln 2 / |re|` of the slowest mode, s: the time it takes to halve (stable) or to double
    /// (unstable). Infinite on the imaginary axis.
    pub slowest_time: f64,
    /// The same largest real part with the faults the gain was designed for at their worst
    /// (`None` for a gain designed for none, the nominal).
    pub designed_fault_max_real_part: Option<f64>,
    /// Every eigenvalue of the healthy closed loop, the upper half plane only, by real part
    /// from the largest.
    pub eigenvalues: Vec<Eigenvalue>,
}

impl GainSpectrum {
    /// `at trim, nominal: max Re λ = -0.0550 1/s (-0.0550 ± 0.0000i, halves in 12.6 s); with its
    /// design fault -0.0400`.
    pub fn line(&self) -> String {
        let time = if self.max_real_part < 0.0 {
            "halves"
        } else {
            "doubles"
        };
        let mut s = format!(
            "closed loop at trim, {}: max Re λ = {:.4} 1/s ({:.4} ± {:.4}i, {time} in {:.3} s)",
            self.name, self.max_real_part, self.slowest.re, self.slowest.im, self.slowest_time
        );
        if let Some(f) = self.designed_fault_max_real_part {
            s.push_str(&format!("; with its design fault {f:.4}"));
        }
        s
    }
}

/// One line over a whole bank: its least stable gain at trim, healthy and with the gains'
/// design faults (`None` for an empty bank).
pub fn bank_line(bank: &[GainSpectrum]) -> Option<String> {
    let worst = bank
        .iter()
        .max_by(|a, b| a.max_real_part.total_cmp(&b.max_real_part))?;
    let faulty = bank
        .iter()
        .filter_map(|g| g.designed_fault_max_real_part.map(|f| (f, &g.name)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let mut s = format!(
        "closed loop at trim (linearized, {} gains): max Re λ = {:.4} 1/s ({}, slowest mode {} in {:.3} s)",
        bank.len(),
        worst.max_real_part,
        worst.name,
        if worst.max_real_part < 0.0 { "halves" } else { "doubles" },
        worst.slowest_time
    );
    if let Some((f, name)) = faulty {
        s.push_str(&format!("; with their design faults {f:.4} ({name})"));
    }
    Some(s)
}

/// Why the closed-loop spectra could not be computed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SpectrumError {
    /// A gain that does not fit the plant.
    #[error("gain `{name}` is {rows} x {cols}; the plant has {inputs} inputs and {states} states (the gain acts on the leading states)")]
    Shape {
        /// The gain's name.
        name: String,
        /// Its rows (one per input).
        rows: usize,
        /// Its columns (one per state it reads).
        cols: usize,
        /// The plant's inputs.
        inputs: usize,
        /// The plant's states.
        states: usize,
    },
    /// A gain designed for an input the plant does not have.
    #[error("gain `{name}` was designed for input {input}; the plant has {inputs} inputs")]
    NoSuchInput {
        /// The gain's name.
        name: String,
        /// The input it was designed to lose (0-based).
        input: usize,
        /// The plant's inputs.
        inputs: usize,
    },
    /// The linearization is not finite (the plant is not defined at the trim point).
    #[error("the plant's Jacobian at the trim point is not finite")]
    NotFinite,
    /// The eigenvalue solver did not converge.
    #[error("the eigenvalues of the closed loop of `{name}` did not converge")]
    Eigen {
        /// The gain's name.
        name: String,
    },
}

/// The linearized closed loop of `plant` about zero deviation (its trim) with every gain of
/// `bank`. `x_typical` and `u_typical` are the sizes below which a state or an input counts
/// as zero when the difference step is chosen (e.g. 0.1 rad, 100 m/s; see
/// [`jacobian`]).
pub fn bank_spectra(
    plant: &dyn Plant,
    x_typical: &[f64],
    u_typical: &[f64],
    bank: &[BankedGain],
) -> Result<Vec<GainSpectrum>, SpectrumError> {
    let (n, m) = (plant.state_dim(), plant.input_dim());
    let j = jacobian(
        |x, u, xdot| plant.derivative(0.0, x, u, xdot),
        &vec![0.0; n],
        &vec![0.0; m],
        x_typical,
        u_typical,
        StepControl::default(),
    );
    let finite =
        |a: &Mat<f64>| (0..a.nrows()).all(|i| (0..a.ncols()).all(|k| a[(i, k)].is_finite()));
    if !finite(&j.a) || !finite(&j.b) {
        return Err(SpectrumError::NotFinite);
    }
    bank.iter()
        .map(|gain| {
            let (rows, cols) = (gain.k.nrows(), gain.k.ncols());
            if rows != m || cols > n {
                return Err(SpectrumError::Shape {
                    name: gain.name.clone(),
                    rows,
                    cols,
                    inputs: m,
                    states: n,
                });
            }
            let healthy = closed_loop_eigenvalues(&j.a, &j.b, gain, &[])?;
            let faults: Vec<(usize, f64)> = gain
                .designed_for
                .iter()
                .map(|f| (f.input, f.eps_max))
                .collect();
            if let Some(&(input, _)) = faults.iter().find(|(input, _)| *input >= m) {
                return Err(SpectrumError::NoSuchInput {
                    name: gain.name.clone(),
                    input,
                    inputs: m,
                });
            }
            let designed_fault_max_real_part = if faults.is_empty() {
                None
            } else {
                let faulty = closed_loop_eigenvalues(&j.a, &j.b, gain, &faults)?;
                Some(faulty[0].re)
            };
            let slowest = healthy[0];
            Ok(GainSpectrum {
                name: gain.name.clone(),
                max_real_part: slowest.re,
                slowest,
                slowest_time: std::f64::consts::LN_2 / slowest.re.abs(),
                designed_fault_max_real_part,
                eigenvalues: healthy,
            })
        })
        .collect()
}

/// `eig(A + B diag(1 - eps) [K 0])`, upper half plane, by real part from the largest.
fn closed_loop_eigenvalues(
    a: &Mat<f64>,
    b: &Mat<f64>,
    gain: &BankedGain,
    faults: &[(usize, f64)],
) -> Result<Vec<Eigenvalue>, SpectrumError> {
    let (n, m) = (a.nrows(), b.ncols());
    let effectiveness = |input: usize| {
        faults
            .iter()
            .filter(|(i, _)| *i == input)
            .fold(1.0, |e, (_, eps)| e * (1.0 - eps))
    };
    let k = &gain.k;
    let acl = Mat::from_fn(n, n, |r, c| {
        let feedback: f64 = if c < k.ncols() {
            (0..m)
                .map(|i| b[(r, i)] * effectiveness(i) * k[(i, c)])
                .sum()
        } else {
            0.0
        };
        a[(r, c)] + feedback
    });
    let values = acl.eigenvalues().map_err(|_| SpectrumError::Eigen {
        name: gain.name.clone(),
    })?;
    let mut list: Vec<Eigenvalue> = values
        .iter()
        .filter(|z| z.im >= 0.0)
        .map(|z| Eigenvalue { re: z.re, im: z.im })
        .collect();
    list.sort_by(|x, y| y.re.total_cmp(&x.re));
    Ok(list)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fdi_observer::DesignedFor;
    use ftc_core::LinearModel;

    /// A damped oscillator `x'' = -2 x - 3 x' + 4 u` (poles -1, -2) with `u = K x`.
    fn oscillator() -> LinearModel {
        LinearModel::new(
            ["x", "v"],
            ["f"],
            faer::mat![[0.0, 1.0], [-2.0, -3.0]],
            faer::mat![[0.0], [4.0]],
        )
        .unwrap()
    }

    #[test]
    fn the_closed_loop_of_a_linear_plant_has_the_poles_of_a_plus_bk() {
        // K = [0.25, 0]: A + BK = [[0, 1], [-1, -3]], poles (-3 ± sqrt 5) / 2, the slowest
        // -0.381966 (closed form). With the input at half effectiveness: [[0, 1], [-1.5, -3]],
        // poles (-3 ± sqrt 3) / 2, the slowest -0.633975.
        let model = oscillator();
        let gain = BankedGain::new(
            "k",
            faer::mat![[0.25, 0.0]].as_ref(),
            vec![DesignedFor {
                input: 0,
                eps_max: 0.5,
            }],
            "test",
        );
        let s = &bank_spectra(&model, &[1.0; 2], &[1.0], &[gain]).unwrap()[0];
        let slow = (-3.0 + 5f64.sqrt()) / 2.0;
        assert!((s.max_real_part - slow).abs() < 1e-9, "{s:?}");
        assert!((s.eigenvalues[1].re - (-3.0 - 5f64.sqrt()) / 2.0).abs() < 1e-9);
        assert!((s.slowest_time - std::f64::consts::LN_2 / -slow).abs() < 1e-6);
        let faulty = s.designed_fault_max_real_part.unwrap();
        assert!(
            (faulty - (-3.0 + 3f64.sqrt()) / 2.0).abs() < 1e-9,
            "{faulty}"
        );
    }

    #[test]
    fn a_gain_of_the_wrong_shape_is_refused_with_its_sizes() {
        let model = oscillator();
        let gain = BankedGain::new("wide", faer::mat![[1.0, 0.0, 0.0]].as_ref(), vec![], "test");
        let e = bank_spectra(&model, &[1.0; 2], &[1.0], &[gain]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "gain `wide` is 1 x 3; the plant has 1 inputs and 2 states (the gain acts on the leading states)"
        );
    }
}
