//! Sensor faults told from actuator faults: a generalized observer scheme of nullspace
//! residuals on Theorem 1's observer, its design figures, and the reconstruction of an
//! excluded sensor.
//!
//! ## The residuals
//! Theorem 1's observer error `e = y - C x̂` obeys, in state coordinates `e_x = C⁺ e`,
//! `α e_x = α/(s+α) [(sI - A) x_m - B u]` with `x_m = C⁺ y` the measured state: the
//! *equation error* of every state row, filtered at `α`. An actuator fault `f_j` enters it
//! as `b_j f_j`, a sensor fault `d_i` on output `i` as `(sI - A) g_i d_i` with `g_i = C⁺ e_i`.
//! A constant row vector `w` with `w' b_j = 0` hides actuator `j` from `w' α e_x`; with
//! `w' g_i = 0` and `w' A g_i = 0` it hides sensor `i`. Residual `k` of the bank
//! ([`SensorIsolationDesign::sensors`]) is the vector `r_k = α N_k' D e_x`, `N_k` an
//! orthonormal basis of the left nullspace of `D [b_j (decoupled inputs), g_k, A g_k]`:
//! it does not see the decoupled actuators nor sensor `k`, and sees every other sensor
//! whose signature leaves that nullspace (the structure matrix says which). `D` divides each
//! state equation by its largest coefficient in `A` (the altitude equation's is the 232 m/s
//! of `h' = V (θ - α)`), so that every row reads in the units of the kinematic ones.
//!
//! Decoupling every actuator (the default) also hides the actuators' lag behind their
//! command, most of the model mismatch on the nonlinear aircraft (docs/fdi.md); on the
//! B747 the four surfaces and the engines span the six dynamic rows, so these residuals are
//! combinations of the four kinematic equations (`φ, θ, ψ, h`), and the sensors that only the
//! dynamic rows read (`V`, `β`) are not seen.
//!
//! ## Decision
//! Each residual's norm, first-order filtered, is compared with its threshold (persistence
//! and hysteresis as in (3.8)). A sensor fault on `i` leaves `r_i` quiet and raises others;
//! an actuator fault raises none. `decision_time` after the first raise the bank names the
//! monitored sensor whose own residual stayed quiet and whose structure column covers every
//! raised residual; of several, the one with the fewest residuals that should have seen it
//! and stayed quiet, then the quietest. Sensors with identical columns form a group
//! (on the B747, `p` and `φ`: both only enter the `φ` equation); within a group, a member
//! whose reconstruction (below) reads no other member's sensor is named when its reading
//! departs from that reconstruction by half the smallest fault a residual sees, and
//! otherwise the member whose reading departs most from its reconstruction.
//!
//! With [`StructureRule::Steady`] a quiet residual that sees a sensor only while the fault
//! changes counts against it only when it stayed near zero (a drift shows there at a share of
//! the threshold); with a [`FrozenTest`] a reading that has not moved for the test's window,
//! alone among the monitored ones, is named when an actuator verdict asks
//! ([`SensorIsolator::name_frozen`]) or an episode is decided. After a position sensor names
//! an effector the bank stands down ([`SensorIsolator::stand_down`]).
//!
//! ## Reconstruction
//! For each monitored sensor `i` a one-state observer integrates state `i`'s own model row
//! from the other measurements: `x̂_i' = A_i x̃ + B_i u` with `x̃` the measured state whose
//! entry `i` is `x̂_i` (exact zero-order hold of the scalar `A_ii`). It runs from the start;
//! once sensor `i` is excluded, the loop feeds its estimate to the gains and to Theorem 1's
//! observer in place of the reading. For a kinematic state (`φ = ∫ p + tan θ r`) this is the
//! kinematics; for a rate, the linear model's moment equation.

use crate::linalg::{Columns, Dense};
use crate::FdiError;
use faer::MatRef;
use serde::Serialize;

/// What the sensor-isolation bank watches and how it decides.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorIsolationDesign {
    /// Monitored outputs (rows of `C`, 0-based): one residual each.
    pub sensors: Vec<usize>,
    /// Inputs the residuals are decoupled from (0-based); columns of zero norm are skipped.
    pub decoupled_inputs: Vec<usize>,
    /// Threshold on the filtered residual norm, one per monitored sensor.
    pub thresholds: Vec<f64>,
    /// How long, s, a residual must stay above its threshold before it counts as raised.
    pub persistence: f64,
    /// Time constant, s, of the first-order filter on each residual; 0 = none.
    pub filter_time_constant: f64,
    /// Time, s, from the first raise to the decision.
    pub decision_time: f64,
    /// Standard deviation of each output's white measurement noise (empty: none), for the
    /// design figures.
    pub noise_std: Vec<f64>,
    /// Which quiet residuals count against a candidate sensor ([`StructureRule`]).
    pub structure: StructureRule,
    /// The frozen-reading test (none: not flown).
    pub frozen: Option<FrozenTest>,
}

/// Which residuals that stayed quiet count against naming a sensor (the "missed" count of
/// the decision).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StructureRule {
    /// Every residual that sees the sensor at some frequency (the weak structure).
    #[default]
    Weak,
    /// Residuals that see the sensor at steady state, and those that see it only while it
    /// changes whose ratio stayed below [`CHANGE_SEEN`] through the episode: a slow fault
    /// (a drift) shows in the second kind at a fraction of the threshold, or not at all.
    Steady,
}

/// With [`StructureRule::Steady`]: a residual that sees a sensor only while the fault
/// changes counts against that sensor when its ratio `‖r̄‖ / T` stayed below this through
/// the episode. A drift `λ t` shows there as the constant `λ` times the residual's gain
/// (the θ drift of docs/fdi.md: 0.58 of the threshold), the steady part of another sensor's
/// fault not at all.
pub const CHANGE_SEEN: f64 = 0.25;

/// The frozen-reading test: a monitored reading that has moved by at most `tolerance` over
/// the last `window` s is named frozen when an alarm asks the bank (an episode of its own
/// residuals, or an actuator verdict of Theorem 1's residuals).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrozenTest {
    /// How long, s, the reading must have stayed within `tolerance` (> 0).
    pub window: f64,
    /// The largest change, in the output's unit, that still counts as no change (>= 0; a
    /// noisy sensor needs a few noise standard deviations).
    pub tolerance: f64,
}

/// A sensor named faulty by the bank.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorVerdict {
    /// The output excluded (row of `C`, 0-based).
    pub output: usize,
    /// When the first residual of this episode was raised, s.
    pub detect_time: f64,
    /// When the decision was taken, s.
    pub time: f64,
}

/// The design figures of one residual (a Theorem 1 actuator channel or a sensor residual).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualFigures {
    /// `aileron` for a Theorem 1 channel, `not_p` for the residual that hides sensor `p`.
    pub name: String,
    /// Rows of the residual vector (1 for a Theorem 1 channel).
    pub dimension: usize,
    /// The faults it is decoupled from by construction (names).
    pub decoupled: Vec<String>,
    /// Per fault (the report's `faults` order): 1 when the fault reaches the residual at
    /// some frequency (the weak structure), 0 when it does not.
    pub structure: Vec<u8>,
    /// Per fault: the norm of the residual's steady response to a unit constant fault (the
    /// structure at frequency 0; a sensor bias whose row `A g_i` the residual does not read
    /// shows only while it changes, and has 0 here).
    pub dc_gain: Vec<f64>,
    /// Per fault: `‖R_f‖_∞`, the largest gain over frequency from the fault to the filtered
    /// residual.
    pub sensitivity: Vec<f64>,
    /// J1: the smallest `‖R_f‖_∞` over the faults the residual sees (how weakly it sees
    /// the weakest); `None` when it sees none.
    pub j1: Option<f64>,
    /// Standard deviation of the filtered residual (its norm, `sqrt E‖r̄‖²`) under the
    /// modelled white sensor noise; `None` without noise or without a filter.
    pub noise_rms: Option<f64>,
    /// J2, the fault-to-noise gap: `j1 / noise_rms`.
    pub j2: Option<f64>,
    /// The threshold on this residual (the lowest level for a Theorem 1 channel).
    pub threshold: f64,
}

/// The figures of a residual bank, what `summary.json` and the text report carry.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IsolationReport {
    /// Fault names: every input (actuator), then every output (`sensor:p`).
    pub faults: Vec<String>,
    /// The residuals: Theorem 1's channels, then the sensor residuals.
    pub residuals: Vec<ResidualFigures>,
    /// Per fault: the smallest constant fault that leaves a steady residual at a threshold
    /// (and at least 5 noise standard deviations), over the residuals that see it at
    /// frequency 0, in the fault's unit; `None` when no residual sees it at steady state.
    pub smallest_detectable: Vec<Option<f64>>,
    /// Faults whose structure columns are equal (groups of more than one: not isolable from
    /// each other by these residuals), and faults no residual sees.
    pub groups: Vec<Vec<String>>,
    /// Faults no residual sees at any frequency.
    pub undetectable: Vec<String>,
    /// The α of Theorem 1's observer the residuals share, rad/s.
    pub alpha: f64,
    /// The residual filter's time constant, s.
    pub filter_time_constant: f64,
}

impl IsolationReport {
    /// The figures as text: the structure matrix (weak: `1` seen, `.` not; `0` where seen
    /// only while the fault changes), J1 and J2 per residual, then the groups.
    pub fn lines(&self) -> Vec<String> {
        let mut v = vec![format!(
            "residual bank (alpha {} 1/s, filter {} s): structure over faults {}",
            self.alpha,
            self.filter_time_constant,
            self.faults.join(" ")
        )];
        for r in &self.residuals {
            let cells: String = r
                .structure
                .iter()
                .zip(&r.dc_gain)
                .map(|(&s, &dc)| match (s, dc > 0.0) {
                    (0, _) => '.',
                    (_, true) => '1',
                    (_, false) => '0',
                })
                .collect();
            let fmt = |x: Option<f64>| x.map_or_else(|| "-".to_owned(), |x| format!("{x:.3e}"));
            v.push(format!(
                "  {:<14} dim {} [{}] J1 {} J2 {} threshold {:.3e}",
                r.name,
                r.dimension,
                cells,
                fmt(r.j1),
                fmt(r.j2),
                r.threshold
            ));
        }
        if !self.groups.is_empty() {
            v.push(format!(
                "  not isolable from each other: {}",
                self.groups
                    .iter()
                    .map(|g| g.join("+"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        if !self.undetectable.is_empty() {
            v.push(format!(
                "  seen by no residual: {}",
                self.undetectable.join(", ")
            ));
        }
        v
    }
}

/// The residual's response to the faults: `M` maps the equation error `α e_x` (state
/// coordinates) to the residual vector.
#[allow(clippy::too_many_arguments)]
fn figures(
    name: String,
    decoupled: Vec<String>,
    m: &Dense,
    a: &Dense,
    b: &Dense,
    g: &Dense,
    alpha: f64,
    tau: f64,
    noise: &NoiseModel,
    threshold: f64,
) -> ResidualFigures {
    let n = a.rows;
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let apply = |v: &[f64]| {
        let mut out = vec![0.0; m.rows];
        m.mul_vec(v, &mut out);
        out
    };
    let column = |d: &Dense, j: usize| (0..d.rows).map(|i| d.at(i, j)).collect::<Vec<f64>>();
    let mut structure = Vec::new();
    let mut dc = Vec::new();
    let mut sens = Vec::new();
    let scale = (0..m.rows)
        .flat_map(|i| (0..n).map(move |j| (i, j)))
        .map(|(i, j)| m.at(i, j).abs())
        .fold(0.0, f64::max);
    let tol = 1e-9 * scale.max(f64::MIN_POSITIVE);
    for j in 0..b.cols {
        let bj = column(b, j);
        let v = norm(&apply(&bj));
        let seen = v > tol * norm(&bj);
        structure.push(u8::from(seen));
        dc.push(if seen { v } else { 0.0 });
        sens.push(if seen { v } else { 0.0 });
    }
    let ag = a.matmul(g);
    for i in 0..g.cols {
        let gi = column(g, i);
        let agi = column(&ag, i);
        let (na, nb) = (norm(&apply(&gi)), norm(&apply(&agi)));
        let seen = na > tol * norm(&gi) || nb > tol * norm(&agi);
        structure.push(u8::from(seen));
        let (na, nb) = if seen { (na, nb) } else { (0.0, 0.0) };
        dc.push(nb);
        sens.push(sensor_hinf(na, nb, alpha, tau));
    }
    let j1 = sens
        .iter()
        .zip(&structure)
        .filter(|(_, &s)| s == 1)
        .map(|(&v, _)| v)
        .fold(None, |acc: Option<f64>, v| {
            Some(acc.map_or(v, |a| a.min(v)))
        });
    let noise_rms = noise.rms(m, a, g, alpha, tau);
    ResidualFigures {
        name,
        dimension: m.rows,
        decoupled,
        structure,
        dc_gain: dc,
        sensitivity: sens,
        j1,
        noise_rms,
        j2: match (j1, noise_rms) {
            (Some(j), Some(s)) if s > 0.0 => Some(j / s),
            _ => None,
        },
        threshold,
    }
}

/// `sup_ω |α/(iω+α)| |1/(iωτ+1)| ‖iω a - b‖` with `‖a‖ = na`, `‖b‖ = nb` (`a`, `b` real, so
/// `‖iω a - b‖² = ω² na² + nb²`): the H∞ gain from a sensor fault to a filtered residual.
/// The stationary points of `α² (x na² + nb²) / ((x + α²)(1 + τ² x))` in `x = ω²` are the
/// roots of `na² τ² x² + 2 nb² τ² x - (na² α² - nb² (1 + τ² α²)) = 0`.
pub fn sensor_hinf(na: f64, nb: f64, alpha: f64, tau: f64) -> f64 {
    let (a2, b2, al2) = (na * na, nb * nb, alpha * alpha);
    if tau <= 0.0 {
        // Decreasing in x when nb² > α² na², else rising to its limit α² na².
        return (b2.max(al2 * a2)).sqrt();
    }
    let f = |x: f64| al2 * (x * a2 + b2) / ((x + al2) * (1.0 + tau * tau * x));
    let mut best = f(0.0);
    let (qa, qb, qc) = (
        a2 * tau * tau,
        2.0 * b2 * tau * tau,
        -(a2 * al2 - b2 * (1.0 + tau * tau * al2)),
    );
    if qa > 0.0 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let x = (-qb + disc.sqrt()) / (2.0 * qa);
            if x > 0.0 {
                best = best.max(f(x));
            }
        }
    }
    best.sqrt()
}

/// White measurement noise of standard deviation `σ_i` per output, sampled every `h`: for
/// the figures it is read as continuous white noise of spectral density `σ_i² h`.
struct NoiseModel {
    std: Vec<f64>,
    h: f64,
}

impl NoiseModel {
    /// `sqrt E‖r̄‖²` of the filtered residual: output `i`'s noise reaches it as a sensor fault
    /// does, `M (s g_i - A g_i) α/(s+α) / (τ s + 1)`, whose squared magnitude integrates in
    /// closed form: `∫ dω / ((ω² + α²)(1 + τ² ω²)) = π / (α (1 + α τ))` and
    /// `∫ ω² dω / ((ω² + α²)(1 + τ² ω²)) = π / (τ (1 + α τ))` over the real line.
    fn rms(&self, m: &Dense, a: &Dense, g: &Dense, alpha: f64, tau: f64) -> Option<f64> {
        if self.std.is_empty() || self.std.iter().all(|&s| s == 0.0) || tau <= 0.0 {
            return None;
        }
        let ag = a.matmul(g);
        let i0 = std::f64::consts::PI / (alpha * (1.0 + alpha * tau));
        let i2 = std::f64::consts::PI / (tau * (1.0 + alpha * tau));
        let mut var = 0.0;
        let mut out = vec![0.0; m.rows];
        for (i, &s) in self.std.iter().enumerate().take(g.cols) {
            let gi: Vec<f64> = (0..g.rows).map(|r| g.at(r, i)).collect();
            let agi: Vec<f64> = (0..ag.rows).map(|r| ag.at(r, i)).collect();
            m.mul_vec(&gi, &mut out);
            let a2: f64 = out.iter().map(|x| x * x).sum();
            m.mul_vec(&agi, &mut out);
            let b2: f64 = out.iter().map(|x| x * x).sum();
            var +=
                s * s * self.h * alpha * alpha * (a2 * i2 + b2 * i0) / (2.0 * std::f64::consts::PI);
        }
        Some(var.sqrt())
    }
}

/// The left nullspace of `m` (`n x c`): an orthonormal basis as the rows of the result
/// (`k x n`), singular values below `1e-8 σ_max` taken as zero.
fn left_nullspace(m: &Dense) -> Result<Dense, FdiError> {
    let n = m.rows;
    if m.cols == 0 {
        return Ok(Dense::identity(n));
    }
    let svd = m.to_faer().svd().map_err(|_| FdiError::NumericalFailure {
        what: "the SVD of the decoupled fault directions",
    })?;
    let s = svd.S().column_vector();
    let smax = (0..s.nrows()).map(|i| s[i]).fold(0.0, f64::max);
    let rank = (0..s.nrows()).filter(|&i| s[i] > 1e-8 * smax).count();
    let u = svd.U();
    Ok(Dense::from_fn(n - rank, n, |r, c| u[(c, rank + r)]))
}

/// One monitored sensor's residual and reconstruction.
#[derive(Debug, Clone)]
struct Monitored {
    output: usize,
    /// Where this residual's rows start in the bank's stacked maps.
    offset: usize,
    rows: usize,
    threshold: f64,
    above_since: Option<f64>,
    raised: bool,
    /// The smallest `‖r̄‖ / T` since the episode began.
    episode_ratio: f64,
    /// The largest `‖r̄‖ / T` since the episode began.
    episode_peak: f64,
    ever_raised: bool,
    /// The reading the frozen-reading test compares with, and since when it has stayed
    /// within the tolerance of it, s.
    flat_value: f64,
    flat_since: f64,
    /// The reconstruction `x̂_i` of the state this output measures (`C = I` only).
    estimate: f64,
}

/// The sensor-isolation bank flown in the loop ([`crate::ClosedLoop::with_sensor_isolation`]).
#[derive(Debug, Clone)]
pub struct SensorIsolator {
    monitored: Vec<Monitored>,
    /// Every monitored residual's `α N' D C⁺` (mapping the output error `e = y - C x̂` to
    /// the residual vector), stacked in the order of `monitored`: one product a sample.
    maps: Columns,
    /// The stacked residuals of the last sample, before the filters, and filtered.
    raw: Vec<f64>,
    filtered: Vec<f64>,
    /// Per monitored sensor, the structure column over the monitored residuals.
    columns: Vec<Vec<bool>>,
    /// Per monitored sensor, which monitored residuals see it at steady state.
    steady_columns: Vec<Vec<bool>>,
    structure: StructureRule,
    frozen: Option<FrozenTest>,
    /// A position sensor named an effector: the bank names no sensor for the rest of the run.
    stood_down: bool,
    /// Per monitored sensor, the scale of its reconstruction discrepancy: the largest
    /// `‖R‖∞ / T` of a sensor residual that sees it.
    discrepancy_scale: Vec<f64>,
    a: Dense,
    /// Per monitored sensor `s`, the row `[A_s with A_ss = 0, B_s]` that forces its
    /// reconstruction from the other readings and the inputs `[y; u]`.
    recon_forcing: Columns,
    /// `[y; u]` of the step being reconstructed, and the forcings it gives.
    recon_input: Vec<f64>,
    forcing: Vec<f64>,
    /// `e^{A_ii h}` and `(e^{A_ii h} - 1) / A_ii` (or `h`) per monitored sensor.
    recon_step: Vec<(f64, f64)>,
    a_filter: f64,
    h: f64,
    persistence: f64,
    decision_time: f64,
    episode_start: Option<f64>,
    verdict: Option<SensorVerdict>,
    report: IsolationReport,
}

/// Entries below [`ROUNDING`] times their row's largest set to zero. A residual that
/// decouples every input is exactly zero on the state equations the inputs span (on the
/// aircraft, the six dynamic rows); the SVD's basis carries rounding there (1e-33 to 3e-16
/// of the row's largest entry on the campaigns' model), which the per-sample product need
/// not read. The design figures are computed from the basis as it came.
fn without_rounding(m: &Dense) -> Dense {
    let largest: Vec<f64> = (0..m.rows)
        .map(|i| (0..m.cols).map(|j| m.at(i, j).abs()).fold(0.0, f64::max))
        .collect();
    Dense::from_fn(m.rows, m.cols, |i, j| {
        let v = m.at(i, j);
        if v.abs() <= ROUNDING * largest[i] {
            0.0
        } else {
            v
        }
    })
}

/// What [`without_rounding`] drops, relative to the row's largest entry.
const ROUNDING: f64 = 1e-12;

/// The row scaling `D` of the equation error: each row divided by its largest `|A_ij|`.
fn row_scaling(a: &Dense) -> Vec<f64> {
    (0..a.rows)
        .map(|i| {
            let m = (0..a.cols).map(|j| a.at(i, j).abs()).fold(0.0, f64::max);
            if m > 0.0 {
                1.0 / m
            } else {
                1.0
            }
        })
        .collect()
}

impl SensorIsolator {
    /// Builds the bank for `x' = Ax + Bu`, `y = Cx` with `C = I` (every state measured, as
    /// in the campaigns), sampled every `h` s; `theorem1_rows` are the Theorem 1 channels'
    /// maps `B_S⁺` (one row each, state coordinates) with their thresholds, for the report;
    /// `input_names` and `output_names` name the faults.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        a: MatRef<'_, f64>,
        b: MatRef<'_, f64>,
        alpha: f64,
        h: f64,
        design: &SensorIsolationDesign,
        theorem1_rows: &[(usize, Vec<f64>, f64)],
        input_names: &[String],
        output_names: &[String],
    ) -> Result<Self, FdiError> {
        let n = a.nrows();
        let m = b.ncols();
        if a.ncols() != n || b.nrows() != n {
            return Err(FdiError::Shape {
                what: "A, B",
                rows: b.nrows(),
                cols: a.ncols(),
                expected_rows: n,
                expected_cols: n,
            });
        }
        if input_names.len() != m || output_names.len() != n {
            return Err(FdiError::Dimension {
                what: "fault names",
                found: input_names.len() + output_names.len(),
                expected: m + n,
            });
        }
        let bad = |name: &str, value: f64, reason: &str| FdiError::InvalidParameter {
            name: name.into(),
            value,
            reason: reason.into(),
        };
        if design.sensors.is_empty() {
            return Err(bad(
                "sensor_isolation.sensors",
                0.0,
                "name at least one sensor",
            ));
        }
        if design.thresholds.len() != design.sensors.len() {
            return Err(FdiError::ThresholdCount {
                channels: design.sensors.len(),
                thresholds: design.thresholds.len(),
            });
        }
        for (k, &s) in design.sensors.iter().enumerate() {
            if s >= n {
                return Err(bad(
                    "sensor_isolation.sensors",
                    s as f64,
                    &format!("the plant has {n} outputs (0-based index)"),
                ));
            }
            if design.sensors[..k].contains(&s) {
                return Err(bad("sensor_isolation.sensors", s as f64, "named twice"));
            }
            let t = design.thresholds[k];
            if !(t.is_finite() && t > 0.0) {
                return Err(bad(
                    &format!("sensor_isolation.thresholds[{k}]"),
                    t,
                    "must be > 0",
                ));
            }
        }
        for &j in &design.decoupled_inputs {
            if j >= m {
                return Err(FdiError::NoSuchInput {
                    input: j,
                    inputs: m,
                });
            }
        }
        for (name, v, ok) in [
            ("persistence", design.persistence, design.persistence >= 0.0),
            (
                "filter_time_constant",
                design.filter_time_constant,
                design.filter_time_constant >= 0.0,
            ),
            (
                "decision_time",
                design.decision_time,
                design.decision_time >= 0.0,
            ),
            ("dt", h, h > 0.0),
            ("alpha", alpha, alpha > 0.0),
        ] {
            if !(v.is_finite() && ok) {
                return Err(bad(&format!("sensor_isolation.{name}"), v, "out of range"));
            }
        }
        if let Some(f) = design.frozen {
            for (name, v, ok) in [
                ("frozen_window", f.window, f.window > 0.0),
                ("frozen_tolerance", f.tolerance, f.tolerance >= 0.0),
            ] {
                if !(v.is_finite() && ok) {
                    return Err(bad(
                        &format!("sensor_isolation.{name}"),
                        v,
                        if name == "frozen_window" {
                            "must be > 0 s"
                        } else {
                            "must be >= 0"
                        },
                    ));
                }
            }
        }
        if !design.noise_std.is_empty() && design.noise_std.len() != n {
            return Err(FdiError::Dimension {
                what: "noise standard deviations",
                found: design.noise_std.len(),
                expected: n,
            });
        }
        let a_d = Dense::from_faer(a);
        let b_d = Dense::from_faer(b);
        let g = Dense::identity(n);
        let d = row_scaling(&a_d);
        let tau = design.filter_time_constant;
        let noise = NoiseModel {
            std: design.noise_std.clone(),
            h,
        };
        let fault_names: Vec<String> = input_names
            .iter()
            .cloned()
            .chain(output_names.iter().map(|o| format!("sensor:{o}")))
            .collect();
        let mut residuals = Vec::new();
        for (input, row, threshold) in theorem1_rows {
            let mr = Dense::from_fn(1, n, |_, j| row[j]);
            let decoupled = (0..m)
                .filter(|&j| {
                    j != *input
                        && (0..n).map(|i| row[i] * b_d.at(i, j)).sum::<f64>().abs()
                            <= 1e-9
                                * (0..n).map(|i| row[i].abs()).sum::<f64>()
                                * (0..n).map(|i| b_d.at(i, j).abs()).sum::<f64>()
                })
                .map(|j| input_names[j].clone())
                .collect();
            residuals.push(figures(
                input_names[*input].clone(),
                decoupled,
                &mr,
                &a_d,
                &b_d,
                &g,
                alpha,
                tau,
                &noise,
                *threshold,
            ));
        }
        let unit_columns: Vec<Vec<f64>> = design
            .decoupled_inputs
            .iter()
            .filter_map(|&j| {
                let c: Vec<f64> = (0..n).map(|i| b_d.at(i, j)).collect();
                let nn = c.iter().map(|x| x * x).sum::<f64>().sqrt();
                (nn > 0.0).then(|| c.iter().map(|x| x / nn).collect())
            })
            .collect();
        let mut monitored = Vec::new();
        let mut maps = Vec::new();
        let mut stacked = Dense::zeros(0, n);
        for (k, &s) in design.sensors.iter().enumerate() {
            let mut cols: Vec<Vec<f64>> = unit_columns.clone();
            cols.push((0..n).map(|i| if i == s { 1.0 } else { 0.0 }).collect());
            let acol: Vec<f64> = (0..n).map(|i| a_d.at(i, s)).collect();
            let an = acol.iter().map(|x| x * x).sum::<f64>().sqrt();
            if an > 0.0 {
                cols.push(acol.iter().map(|x| x / an).collect());
            }
            // Left nullspace of D [cols].
            let mat = Dense::from_fn(n, cols.len(), |i, j| d[i] * cols[j][i]);
            let basis = left_nullspace(&mat)?;
            if basis.rows == 0 {
                return Err(bad(
                    "sensor_isolation.sensors",
                    s as f64,
                    &format!(
                        "no residual hides sensor {} and the {} decoupled inputs: their directions span all {n} state equations",
                        output_names[s],
                        design.decoupled_inputs.len()
                    ),
                ));
            }
            // N' D, in state coordinates; the loop gives it α e with C = I.
            let nd = Dense::from_fn(basis.rows, n, |r, c| basis.at(r, c) * d[c]);
            let mut decoupled: Vec<String> = design
                .decoupled_inputs
                .iter()
                .map(|&j| input_names[j].clone())
                .collect();
            decoupled.push(format!("sensor:{}", output_names[s]));
            residuals.push(figures(
                format!("not_{}", output_names[s]),
                decoupled,
                &nd,
                &a_d,
                &b_d,
                &g,
                alpha,
                tau,
                &noise,
                design.thresholds[k],
            ));
            monitored.push(Monitored {
                output: s,
                offset: stacked.rows,
                rows: nd.rows,
                threshold: design.thresholds[k],
                above_since: None,
                raised: false,
                episode_ratio: f64::INFINITY,
                episode_peak: 0.0,
                ever_raised: false,
                flat_value: f64::NAN,
                flat_since: 0.0,
                estimate: 0.0,
            });
            stacked = stacked.stacked(&without_rounding(&nd.scaled(alpha)));
            maps.push(nd);
        }
        let recon_forcing = Dense::from_fn(design.sensors.len(), n + b_d.cols, |k, j| {
            let s = design.sensors[k];
            match j {
                _ if j == s => 0.0,
                _ if j < n => a_d.at(s, j),
                _ => b_d.at(s, j - n),
            }
        });
        let first_sensor_residual = theorem1_rows.len();
        let columns = design
            .sensors
            .iter()
            .map(|&s| {
                (0..design.sensors.len())
                    .map(|k| residuals[first_sensor_residual + k].structure[m + s] == 1)
                    .collect()
            })
            .collect();
        let steady_columns = design
            .sensors
            .iter()
            .map(|&s| {
                (0..design.sensors.len())
                    .map(|k| {
                        // Relative to the residual's gain for the sensor: a row the
                        // residual reads only through rounding (1e-19 of it) is not seen.
                        let r = &residuals[first_sensor_residual + k];
                        r.dc_gain[m + s] > 1e-9 * r.sensitivity[m + s]
                    })
                    .collect()
            })
            .collect();
        let smallest_detectable = (0..m + n)
            .map(|f| {
                residuals
                    .iter()
                    .filter(|r| r.dc_gain[f] > 0.0)
                    .map(|r| r.threshold.max(5.0 * r.noise_rms.unwrap_or(0.0)) / r.dc_gain[f])
                    .fold(None, |acc: Option<f64>, v| {
                        Some(acc.map_or(v, |a| a.min(v)))
                    })
            })
            .collect();
        let mut groups: Vec<Vec<String>> = Vec::new();
        let mut undetectable = Vec::new();
        let column_of = |f: usize| residuals.iter().map(|r| r.structure[f]).collect::<Vec<_>>();
        let mut seen = vec![false; m + n];
        for f in 0..m + n {
            let cf = column_of(f);
            if cf.iter().all(|&x| x == 0) {
                undetectable.push(fault_names[f].clone());
                continue;
            }
            if seen[f] {
                continue;
            }
            let same: Vec<usize> = (f..m + n).filter(|&g| column_of(g) == cf).collect();
            for &g in &same {
                seen[g] = true;
            }
            if same.len() > 1 {
                groups.push(same.iter().map(|&g| fault_names[g].clone()).collect());
            }
        }
        let recon_step = design
            .sensors
            .iter()
            .map(|&s| {
                let aii = a_d.at(s, s);
                let e = (aii * h).exp();
                (
                    e,
                    if aii != 0.0 {
                        (aii * h).exp_m1() / aii
                    } else {
                        h
                    },
                )
            })
            .collect();
        Ok(Self {
            // Per sensor, the largest ‖R‖∞ / T over the sensor residuals: a discrepancy of 1
            // in these units raises the residual that sees this sensor best.
            discrepancy_scale: design
                .sensors
                .iter()
                .map(|&s| {
                    residuals[first_sensor_residual..]
                        .iter()
                        .map(|r| r.sensitivity[m + s] / r.threshold)
                        .fold(0.0, f64::max)
                })
                .collect(),
            monitored,
            raw: vec![0.0; stacked.rows],
            filtered: vec![0.0; stacked.rows],
            maps: stacked.columns(),
            columns,
            steady_columns,
            structure: design.structure,
            frozen: design.frozen,
            stood_down: false,
            a: a_d,
            recon_input: vec![0.0; recon_forcing.cols],
            forcing: vec![0.0; recon_forcing.rows],
            recon_forcing: recon_forcing.columns(),
            recon_step,
            a_filter: if tau > 0.0 { (-h / tau).exp() } else { 0.0 },
            h,
            persistence: design.persistence,
            decision_time: design.decision_time,
            episode_start: None,
            verdict: None,
            report: IsolationReport {
                faults: fault_names,
                residuals,
                smallest_detectable,
                groups,
                undetectable,
                alpha,
                filter_time_constant: tau,
            },
        })
    }

    /// The outputs whose error the per-sample residual product reads (ascending): a bank
    /// that decouples every input reads only the equations the inputs do not span, once
    /// the basis's rounding there is dropped.
    pub fn outputs_read(&self) -> &[usize] {
        self.maps.used_columns()
    }

    /// The design figures.
    pub fn report(&self) -> &IsolationReport {
        &self.report
    }

    /// The monitored outputs, in residual order.
    pub fn sensors(&self) -> impl Iterator<Item = usize> + '_ {
        self.monitored.iter().map(|m| m.output)
    }

    /// The verdict of this run, once taken.
    pub fn verdict(&self) -> Option<SensorVerdict> {
        self.verdict
    }

    /// An alarm episode is under way (a residual was raised and no decision taken yet):
    /// the loop holds actuator verdicts meanwhile, since a sensor fault also moves Theorem
    /// 1's residuals.
    pub fn alarm(&self) -> bool {
        self.episode_start.is_some() && self.verdict.is_none() && !self.stood_down
    }

    /// Back to the state before the first sample.
    pub fn reset(&mut self) {
        for m in &mut self.monitored {
            m.above_since = None;
            m.raised = false;
            m.episode_ratio = f64::INFINITY;
            m.episode_peak = 0.0;
            m.ever_raised = false;
            m.flat_value = f64::NAN;
            m.flat_since = 0.0;
            m.estimate = 0.0;
        }
        self.filtered.iter_mut().for_each(|v| *v = 0.0);
        self.episode_start = None;
        self.verdict = None;
        self.stood_down = false;
    }

    /// Starts the reconstructions at the first measurement (`C = I`).
    pub fn start(&mut self, y: &[f64]) {
        for m in &mut self.monitored {
            m.estimate = y[m.output];
        }
    }

    /// Advances each reconstruction over the step that ended at this sample, with `u` held
    /// and the measured state `y` (`C = I`) of the step's start.
    pub fn reconstruct(&mut self, y_start: &[f64], u: &[f64]) {
        // The forcing of x̂_s' = A_ss x̂_s + (A_s x̃ - A_ss x̃_s) + B_s u, held over the step.
        let n = self.a.cols;
        self.recon_input[..n].copy_from_slice(&y_start[..n]);
        self.recon_input[n..].copy_from_slice(u);
        self.recon_forcing
            .mul_vec(&self.recon_input, &mut self.forcing);
        for ((m, &(decay, gain)), &forcing) in self
            .monitored
            .iter_mut()
            .zip(&self.recon_step)
            .zip(&self.forcing)
        {
            m.estimate = decay * m.estimate + gain * forcing;
        }
    }

    /// The reconstruction of output `output` (`None` when it is not monitored).
    pub fn estimate(&self, output: usize) -> Option<f64> {
        self.monitored
            .iter()
            .find(|m| m.output == output)
            .map(|m| m.estimate)
    }

    /// One sample: `e = y - C x̂` of Theorem 1's observer at time `t`; returns the verdict
    /// when this sample decides one.
    pub fn update(&mut self, t: f64, e: &[f64], y: &[f64]) -> Option<SensorVerdict> {
        if self.verdict.is_some() || self.stood_down {
            return None;
        }
        let a = self.a_filter;
        let tol = crate::supervisor::TIME_TOLERANCE;
        if let Some(f) = self.frozen {
            for m in &mut self.monitored {
                let v = y[m.output];
                // The first reading (NaN before it) starts the comparison; a NaN reading is
                // never still.
                if v.is_nan() || m.flat_value.is_nan() || (v - m.flat_value).abs() > f.tolerance {
                    m.flat_value = v;
                    m.flat_since = t;
                }
            }
        }
        self.maps.mul_vec(e, &mut self.raw);
        // Every residual's filter in one loop over the stacked rows (it vectorizes), then
        // each residual's norm over its own rows.
        for (f, r) in self.filtered.iter_mut().zip(&self.raw) {
            *f = a * *f + (1.0 - a) * r;
        }
        for m in &mut self.monitored {
            let mut norm2 = 0.0;
            for f in &self.filtered[m.offset..m.offset + m.rows] {
                norm2 += *f * *f;
            }
            let ratio = norm2.sqrt() / m.threshold;
            if ratio >= 1.0 {
                let since = *m.above_since.get_or_insert(t);
                if t - since >= self.persistence - tol {
                    m.raised = true;
                }
            } else {
                m.above_since = None;
                if ratio < 0.5 {
                    m.raised = false;
                }
            }
            if self.episode_start.is_some() {
                m.episode_ratio = m.episode_ratio.min(ratio);
                m.episode_peak = m.episode_peak.max(ratio);
                m.ever_raised |= m.raised;
            }
        }
        let any = self.monitored.iter().any(|m| m.raised);
        match self.episode_start {
            None if any => {
                self.episode_start = Some(t);
                for m in &mut self.monitored {
                    m.ever_raised = m.raised;
                    m.episode_ratio = f64::INFINITY;
                    m.episode_peak = 0.0;
                }
                None
            }
            Some(start) if t - start >= self.decision_time - tol => {
                let verdict = self.decide(start, t, y);
                if verdict.is_none() {
                    // Nothing explains the pattern: start over once every residual is down.
                    if !any {
                        self.episode_start = None;
                    }
                }
                self.verdict = verdict;
                verdict
            }
            _ => None,
        }
    }

    /// With the frozen-reading test: the monitored output whose reading has stayed within
    /// the tolerance for the test's window at `t`, when exactly one has (several flat
    /// readings name none: the aircraft is at rest, or the tolerance is too wide).
    pub fn frozen_reading(&self, t: f64) -> Option<usize> {
        let f = self.frozen?;
        let tol = crate::supervisor::TIME_TOLERANCE;
        let mut flat = self
            .monitored
            .iter()
            .filter(|m| m.flat_value.is_finite() && t - m.flat_since >= f.window - tol);
        let first = flat.next()?;
        flat.next().is_none().then_some(first.output)
    }

    /// An actuator verdict asks the bank (the loop calls this while one waits, or as it
    /// comes): with the frozen-reading test, a frozen reading ([`Self::frozen_reading`]) is
    /// named at `t`, and the loop then excludes it as any other verdict. `None` when the
    /// bank has named a sensor already, has stood down, or no reading is frozen.
    pub fn name_frozen(&mut self, t: f64) -> Option<SensorVerdict> {
        if self.verdict.is_some() || self.stood_down {
            return None;
        }
        let output = self.frozen_reading(t)?;
        let verdict = SensorVerdict {
            output,
            detect_time: self.episode_start.unwrap_or(t),
            time: t,
        };
        self.verdict = Some(verdict);
        Some(verdict)
    }

    /// A position sensor named an effector: the bank names no sensor for the rest of the
    /// run (a large deflection leaves the kinematic residuals' linear model, which they
    /// would read as a sensor; one fault at a time is what the decision assumes).
    pub fn stand_down(&mut self) {
        self.stood_down = true;
    }

    /// Whether the bank has stood down ([`Self::stand_down`]).
    pub fn stood_down(&self) -> bool {
        self.stood_down
    }

    fn decide(&self, start: f64, t: f64, y: &[f64]) -> Option<SensorVerdict> {
        // A frozen reading explains whatever the residuals show.
        if let Some(output) = self.frozen_reading(t) {
            return Some(SensorVerdict {
                output,
                detect_time: start,
                time: t,
            });
        }
        let raised: Vec<bool> = self.monitored.iter().map(|m| m.ever_raised).collect();
        let candidates: Vec<usize> = (0..self.monitored.len())
            .filter(|&k| {
                !raised[k]
                    && raised
                        .iter()
                        .zip(&self.columns[k])
                        .all(|(&r, &sees)| !r || sees)
            })
            .collect();
        // Fewest residuals that should have seen the sensor and stayed quiet, then the
        // quietest own residual; within a group of equal columns, the reading that departs
        // most from its reconstruction.
        let missed = |k: usize| {
            raised
                .iter()
                .zip(&self.columns[k])
                .enumerate()
                .filter(|&(j, (&r, &sees))| {
                    j != k
                        && sees
                        && !r
                        && match self.structure {
                            StructureRule::Weak => true,
                            // Seen only while the fault changes: a slow fault shows there
                            // below the threshold, so only a residual that stayed near zero
                            // counts against it.
                            StructureRule::Steady => {
                                self.steady_columns[k][j]
                                    || self.monitored[j].episode_peak < CHANGE_SEEN
                            }
                        }
                })
                .count()
        };
        let quietest = candidates.iter().copied().min_by(|&i, &j| {
            missed(i).cmp(&missed(j)).then(
                self.monitored[i]
                    .episode_ratio
                    .total_cmp(&self.monitored[j].episode_ratio),
            )
        })?;
        // `|y_k - x̂_k|` in units of the smallest fault on sensor k that raises a residual.
        let discrepancy = |k: usize| {
            let m = &self.monitored[k];
            (y[m.output] - m.estimate).abs() * self.discrepancy_scale[k]
        };
        let group: Vec<usize> = candidates
            .iter()
            .copied()
            .filter(|&k| self.columns[k] == self.columns[quietest])
            .collect();
        // A member whose reconstruction reads no other member's sensor (p's moment equation
        // does not read phi; phi's kinematics read p) is tested on its own: its reading
        // departs from its reconstruction (by at least half the smallest fault a residual
        // sees) when it is the faulty one, and agrees when another member is.
        let reads = |k: usize, j: usize| {
            self.a
                .at(self.monitored[k].output, self.monitored[j].output)
                != 0.0
        };
        let independent = group
            .iter()
            .copied()
            .find(|&k| group.iter().all(|&j| j == k || !reads(k, j)));
        let largest = |members: &mut dyn Iterator<Item = usize>| {
            members.max_by(|&i, &j| discrepancy(i).total_cmp(&discrepancy(j)))
        };
        let chosen = match independent {
            Some(k) if group.len() > 1 => {
                if discrepancy(k) >= 0.5 {
                    k
                } else {
                    largest(&mut group.iter().copied().filter(|&j| j != k)).unwrap_or(k)
                }
            }
            _ => largest(&mut group.iter().copied()).unwrap_or(quietest),
        };
        Some(SensorVerdict {
            output: self.monitored[chosen].output,
            detect_time: start,
            time: t,
        })
    }

    /// The number of rows of each monitored residual, in order.
    pub fn residual_dimensions(&self) -> Vec<usize> {
        self.monitored.iter().map(|m| m.rows).collect()
    }

    /// The sample time the bank was built for, s.
    pub fn dt(&self) -> f64 {
        self.h
    }
}
