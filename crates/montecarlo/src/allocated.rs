//! The fault-tolerant servo loop flown beside the bank: an LQI regulator with integral
//! action on the outputs of straight flight asks for virtual controls, and
//! `control_allocation`'s [`WlsAllocator`] distributes them over every effector (the four
//! surfaces and the four engines) within their position and rate limits. No gain is
//! redesigned on a fault; what changes is the allocator's model of the effectors.
//!
//! - Virtual controls `v`: the roll, pitch and yaw accelerations and the rate of speed
//!   (the `p, q, r, V` rows of the design model's `B`), so `v = B_v u` with `B_v` those
//!   four rows: the moments and thrust the eight inputs give, the engines' differential
//!   thrust included.
//! - The allocator works on each effector in units of its half travel (the surfaces' Table
//!   A.1 range, the engines' `[0, T_max(h)]`), so `W_u = I` there asks every effector for
//!   the same share of its authority, and `u_d` = trim (deviation 0).
//! - The regulator is designed on the loop it flies: while no effector saturates, the
//!   WLS answer is linear, `u = P v` with `P = S (W_u² + γ B_n'B_n)⁻¹ γ B_n'` (`B_n = B_v S`),
//!   so the plant sees `B P`, and the LQI is the CARE of `(A_a, B_a) = ([A 0; C 0], [B P;
//!   0])` with `C` picking `ψ, h, V`. Its closed-loop spectrum is rechecked by a dense
//!   eigenvalue solve, and [`ServoDesign::sweep`] gives the spectrum under each effector's
//!   loss with the allocator fixed (passive) and told (oracle).
//! - Anti-windup by conditional integration: an integrator step is skipped whenever the
//!   allocator leaves part of `v` unattained (an effector at a position or rate limit).
//!   Why: it needs no tuning gain, and back-calculation would need the map from the
//!   unattained `v` back to three integrators through a 4 x 3 block of `K`, which the
//!   four-by-three shape does not invert.
//! - Passive: the allocator's model never changes (Alwi and Edwards' fixed allocation).
//!   Oracle: at its isolation the failed effector's true fault enters the model: a loss of
//!   effectiveness weakens its column, and a fault that holds it (stuck, stuck at,
//!   hard-over, floating, an engine failure) makes it stuck at the position the fault drives
//!   it to, its contribution moved to the right-hand side. Faults that add to a working
//!   effector (abrupt, drift, oscillatory) leave the model as it is. Estimated: told at the
//!   same time which effector failed, not where it sits; its stuck position is the
//!   [`crate::offset`] observer's estimate, every sample.
//! - Bumpless transfer: at an isolation the demand starts at what the last command gives by
//!   the new model and returns to the regulator's with `transfer_time`; in the estimated
//!   variant every later move of the estimated position is transferred the same way.
//! - Re-weighting at an isolation: when the linear loop with the effectors' lags is not
//!   stable for the new model, each virtual control that now costs more of the effectors'
//!   travel than healthy is weighted down in `W_v` (the roll demand without the aileron).
//! - Engagement prefilter: the reference for `ψ, h, V` starts where the aircraft is at the
//!   first sample and returns to trim with `reference_time`.
//! - Airframe damage (`[campaign.damage]`): the oracle and estimated variants switch, at the
//!   damage's declaration, to the same design made on the damaged aircraft's own
//!   linearization at its trim ([`DamagedServo`], [`DamageSwitch`]). Why: the intact model's
//!   gain does not hold an aircraft whose lateral motion diverges without its fin.

use crate::flight::FlightError;
use b747_dynamics::{input, state, N_INPUTS, N_STATES};
use control_allocation::{EffectorState, Problem, WlsAllocator};
use faer::Mat;
use fdi_observer::ControlLaw;
use ftc_core::injection::ActuatorFaultKind;
use ftc_core::model::LinearModel;
use serde::{Deserialize, Serialize};

/// The states integrated: heading, altitude and airspeed define straight, level flight.
pub const INTEGRATED: [usize; 3] = [state::PSI, state::H, state::V];
/// The rows of `B` that are the virtual controls: `ṗ, q̇, ṙ, V̇`.
pub const VIRTUAL_ROWS: [usize; 4] = [state::P, state::Q, state::R, state::V];
const NV: usize = VIRTUAL_ROWS.len();
const NZ: usize = INTEGRATED.len();
const NA: usize = N_STATES + NZ;

/// Whether the allocator hears of the faults.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AllocationMode {
    /// Fixed as before any fault, no FDI.
    Passive,
    /// Told the true fault at its isolation time.
    Oracle,
    /// Told which effector failed at the oracle's isolation time, not where it sits: a
    /// stuck or failed effector's position is the [`crate::offset`] observer's estimate.
    Estimated,
}

impl AllocationMode {
    /// The controller's name in the campaign's cells (`lqi_passive`, `lqi_oracle`).
    pub fn controller_name(self) -> &'static str {
        match self {
            AllocationMode::Passive => "lqi_passive",
            AllocationMode::Oracle => "lqi_oracle",
            AllocationMode::Estimated => "lqi_estimated",
        }
    }
}

/// `[campaign.allocated]`: the servo design and which allocations fly; each adds one
/// controller to every fault level's cells.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AllocatedSpec {
    /// The variants flown (default both, passive first).
    #[serde(default = "default_modes")]
    pub allocation: Vec<AllocationMode>,
    /// LQR weights on the integrals of `ψ` (rad s), `h` (m s) and `V` (m): with the
    /// campaign's `q_diag` on the ten states they are the augmented `Q`.
    #[serde(default = "default_integral_weights")]
    pub integral_weights: [f64; 3],
    /// LQR weights on the virtual controls `ṗ, q̇, ṙ` (rad/s²) and `V̇` (m/s²).
    #[serde(default = "default_virtual_weights")]
    pub virtual_weights: [f64; 4],
    /// The allocator's `γ` (default 1e6, QCAT's).
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// The allocator's `W_u` diagonal, one per effector in Appendix B order (elevator,
    /// aileron, rudder, stabilizer, engines 1-4), on the half-travel units.
    #[serde(default = "default_effector_weights")]
    pub effector_weights: [f64; N_INPUTS],
    /// Bumpless transfer at an isolation: the demand jumps to what the effectors were
    /// giving (by the new model) and returns to the regulator's with this time constant, s
    /// (0: no transfer, the demand is the regulator's at once).
    #[serde(default = "default_transfer_time")]
    pub transfer_time: f64,
    /// Engagement prefilter: the regulator's reference for `ψ, h, V` starts where the
    /// aircraft is at its first sample and returns to trim with this time constant, s (0:
    /// the reference is trim from the first sample).
    #[serde(default = "default_reference_time")]
    pub reference_time: f64,
    /// The offset observer of the `estimated` variant.
    #[serde(default)]
    pub estimator: crate::offset::EstimatorSpec,
    /// `[campaign.allocated.damaged]`: the design on the damaged aircraft's own model that
    /// the oracle and estimated variants switch to when `[campaign.damage]` strikes
    /// ([`DamagedServo`]).
    #[serde(default, skip_serializing_if = "DamagedSpec::is_default")]
    pub damaged: DamagedSpec,
}

/// `[campaign.allocated.damaged]`: the servo design on the damaged aircraft, each key
/// replacing the intact design's for it (absent: the intact design's value).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DamagedSpec {
    /// `false`: the oracle and estimated variants keep the intact design after the damage
    /// (default `true` with `[campaign.damage]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub redesign: Option<bool>,
    /// The LQR weights on the ten states (default the campaign's `q_diag`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q_diag: Option<Vec<f64>>,
    /// As `integral_weights` of the intact design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub integral_weights: Option<[f64; 3]>,
    /// As `virtual_weights` of the intact design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub virtual_weights: Option<[f64; 4]>,
    /// As `effector_weights` of the intact design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effector_weights: Option<[f64; N_INPUTS]>,
}

impl DamagedSpec {
    /// Nothing given: every key the intact design's (and not serialized, so that the plans
    /// of campaigns without the table keep their fingerprints).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Whether the oracle and estimated variants switch at the damage.
    pub fn redesign(&self) -> bool {
        self.redesign.unwrap_or(true)
    }
}

fn default_modes() -> Vec<AllocationMode> {
    vec![AllocationMode::Passive, AllocationMode::Oracle]
}
/// Why these: an integral error of 0.1 rad s of heading, 30 m s of altitude or 3 m of
/// speed weighs as much as a 0.01 rad/s² acceleration demand; the integrators then settle
/// in tens of seconds, slower than the short-period and Dutch-roll modes they sit on.
fn default_integral_weights() -> [f64; 3] {
    [1e-2, 1e-5, 1e-3]
}
/// Why the yaw weight is 10: without the rudder the yaw acceleration left (differential
/// thrust, the ailerons' adverse yaw) is a fraction of the rudder's; with weight 1 a rudder
/// stuck at 10 deg drives the oracle loop into a 10 s limit cycle with engines 3 and 4 at
/// idle and engine 1 at full thrust, with 10 the same flight settles
/// (`cargo test --release --workspace --test integration -- --ignored explore --nocapture`,
/// with `VW=1,1,1,1` for the other).
///
/// Why the pitch weight is 0.1: a stiffer pitch loop holds the attitude through the seconds
/// a jammed elevator is not yet isolated (with 1 a 16 deg jam drives the passive loop to
/// -0.17..2.38 g, with 0.1 to 0.58..1.66 g, `jam_sweep` with `VW=1,1,10,1`).
fn default_virtual_weights() -> [f64; 4] {
    [1.0, 0.1, 10.0, 1.0]
}
/// Why 3 s: at an isolation the oracle model moves the stuck elevator's moment to the
/// right-hand side at once, while the loop, flown passive until then, already leans on
/// the stabilizer; without the transfer a 16 deg jam isolated 3 s late dips the load factor
/// to 0.06 g, with it to 0.54 g (`jam_sweep` in `tests/allocated.rs`, with `TT=0`).
fn default_transfer_time() -> f64 {
    3.0
}
/// Why the stabilizer's is 0.5: the weight decides how the unsaturated allocator shares the
/// pitch demand between the two pitch surfaces before an isolation, and whichever takes
/// most of it takes the pitch loop's gain with it when it fails. With 1 the elevator takes
/// most, and `elevator_jam_allocated`'s oracle saves 44 of 55 recoverable jams (`jam_sweep`
/// with `EW=1,1,1,1,1,1,1,1` flies single jams). With 0.3 the stabilizer takes most: a runaway of it
/// near the trim limit (-8.6 to -9.1 deg) leaves the elevator at under 2 deg for the first
/// 0.2 s, the load factor dips below 0 g about 0.9 s after onset, before or just after the
/// oracle's isolation, and `recover_stabilizer_runaway_allocated`'s oracle saves 37 of 41
/// (`trace_stabilizer_runaway` in `tests/allocated.rs`). At 0.5 both hold: 55 of 55 and 39
/// of 41 (at 0.7 the jam's oracle is back to 52 of 55). Not lower than 0.2: the passive
/// loop still has to fly with the stabilizer lost, and its linear loop is unstable at 0.1
/// (+0.037 1/s) and stable at 0.2, 0.3 and 0.5 (`ServoDesign::sweep`).
fn default_effector_weights() -> [f64; N_INPUTS] {
    [1.0, 1.0, 1.0, 0.5, 1.0, 1.0, 1.0, 1.0]
}
/// Why 10 s: from the drawn initial deviation of Figures 5.7/5.8 (h +9.8 m, V -1.8 m/s) the
/// regulator's answer to the altitude and speed errors at once pitched the nose down to
/// -0.03 g within 0.9 s (the safe set ends at 0 g); with the errors zeroed the same flight
/// stays within 0.65..1.08 g. Flown from a reference that starts at the aircraft's
/// altitude and speed the errors grow over seconds, and every servo cell of
/// `fig5_7_allocated` and `fig5_8_allocated` is 50 of 50 (docs/allocation.md).
fn default_reference_time() -> f64 {
    10.0
}
fn default_gamma() -> f64 {
    control_allocation::DEFAULT_GAMMA
}

impl Default for AllocatedSpec {
    fn default() -> Self {
        Self {
            allocation: default_modes(),
            integral_weights: default_integral_weights(),
            virtual_weights: default_virtual_weights(),
            gamma: default_gamma(),
            effector_weights: default_effector_weights(),
            transfer_time: default_transfer_time(),
            reference_time: default_reference_time(),
            estimator: Default::default(),
            damaged: DamagedSpec::default(),
        }
    }
}

/// One point of [`ServoDesign::sweep`]: the linear loop's slowest mode with effector
/// `input` at `loss`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SweepPoint {
    /// The effector (Appendix B order).
    pub input: usize,
    /// Loss of effectiveness, thesis (3.2).
    pub loss: f64,
    /// Largest real part with the allocator as before the fault.
    pub passive_max_real_part: f64,
    /// Largest real part with the allocator told the loss.
    pub oracle_max_real_part: f64,
}

/// The LQI gain on the allocated loop, verified, and the allocator it was designed with.
#[derive(Debug, Clone)]
pub struct ServoDesign {
    /// `v = K [x; z]`, 4 x 13: the ten thesis states (deviations) and the integrals of
    /// `ψ, h, V`.
    pub k: Mat<f64>,
    /// The unsaturated allocator's map `u = P v`, 8 x 4.
    pub p: Mat<f64>,
    /// Each effector's unit in the allocator (half its travel), Appendix B order.
    pub scale: Vec<f64>,
    /// The CARE's closed-loop poles' largest real part.
    pub max_real_part: f64,
    /// The same by a dense eigenvalue solve of `A_a + B_a K` (the check).
    pub checked_max_real_part: f64,
    /// The CARE's relative residual.
    pub care_residual: f64,
    /// The allocator problem in scaled units (every effector healthy).
    pub problem: Problem,
    a: Mat<f64>,
    b: Mat<f64>,
    gamma: f64,
    transfer_time: f64,
    reference_time: f64,
    /// The offset observers, one per effector (empty unless `estimated` flies; `None` for
    /// an effector the design's model has held or lost).
    pub observers: Vec<Option<crate::offset::OffsetObserver>>,
    lag: Vec<f64>,
}

/// Deviation limits and rates of the eight effectors about a trim.
#[derive(Debug, Clone)]
pub struct EffectorLimits {
    /// Lowest deviation from trim, input units.
    pub lower: Vec<f64>,
    /// Highest deviation from trim, input units.
    pub upper: Vec<f64>,
    /// Rate limit (input units per second); `None` for an engine (its lag is not a rate).
    pub rate: Vec<Option<f64>>,
    /// Time constant of each effector's first-order lag, s (the offset observer's model of
    /// what the other effectors give).
    pub lag: Vec<f64>,
}

impl EffectorLimits {
    /// The B747's Table A.1 surfaces and its engines' `[0, T_max(h)]`, about `u_trim`.
    pub fn b747(ac: &b747_dynamics::Aircraft, u_trim: &[f64], altitude: f64) -> Self {
        let mut lower = Vec::with_capacity(N_INPUTS);
        let mut upper = Vec::with_capacity(N_INPUTS);
        let mut rate = Vec::with_capacity(N_INPUTS);
        let mut lag = Vec::with_capacity(N_INPUTS);
        for (i, ut) in u_trim.iter().enumerate().take(N_INPUTS) {
            let (lo, hi) = b747_dynamics::recover::input_limits(ac, i, altitude);
            lower.push(lo - ut);
            upper.push(hi - ut);
            rate.push((i < input::ENGINE1).then(|| ac.actuators[i].rate));
            lag.push(if i < input::ENGINE1 {
                ac.actuators[i].time_constant
            } else {
                ac.engines.time_constant
            });
        }
        Self {
            lower,
            upper,
            rate,
            lag,
        }
    }
}

fn invalid(what: String, value: f64, reason: &'static str) -> FlightError {
    FlightError::Invalid {
        what,
        value,
        reason,
    }
}

/// `(W_u² + γ B_n'W_v²B_n)⁻¹ γ B_n'W_v²` times `S`: the WLS answer without active bounds
/// for the columns scaled by `effectiveness` (the oracle's weakened model).
fn allocator_map(
    bv: &Mat<f64>,
    scale: &[f64],
    effectiveness: &[f64],
    w_u: &[f64],
    w_v: &[f64; NV],
    gamma: f64,
) -> Mat<f64> {
    let m = bv.ncols();
    let bn = Mat::from_fn(NV, m, |i, j| bv[(i, j)] * scale[j] * effectiveness[j]);
    // W_v² B_n: the rows weighted.
    let wbn = Mat::from_fn(NV, m, |i, j| w_v[i] * w_v[i] * bn[(i, j)]);
    let w2 = Mat::from_fn(m, m, |i, j| if i == j { w_u[i] * w_u[i] } else { 0.0 });
    let h: Mat<f64> = w2 + bn.transpose() * &wbn * gamma;
    let rhs: Mat<f64> = wbn.transpose() * gamma;
    let pn = solve(h, rhs);
    Mat::from_fn(m, NV, |j, i| scale[j] * pn[(j, i)])
}

/// `H⁻¹ R` by Gaussian elimination with partial pivoting (`H = I + γ B'B` is symmetric
/// positive definite, so no pivot vanishes).
fn solve(mut h: Mat<f64>, mut r: Mat<f64>) -> Mat<f64> {
    let n = h.nrows();
    for c in 0..n {
        let piv = (c..n)
            .max_by(|&i, &j| h[(i, c)].abs().total_cmp(&h[(j, c)].abs()))
            .unwrap_or(c);
        for j in 0..n {
            let t = h[(c, j)];
            h[(c, j)] = h[(piv, j)];
            h[(piv, j)] = t;
        }
        for j in 0..r.ncols() {
            let t = r[(c, j)];
            r[(c, j)] = r[(piv, j)];
            r[(piv, j)] = t;
        }
        for i in c + 1..n {
            let f = h[(i, c)] / h[(c, c)];
            for j in c..n {
                h[(i, j)] -= f * h[(c, j)];
            }
            for j in 0..r.ncols() {
                r[(i, j)] -= f * r[(c, j)];
            }
        }
    }
    for c in (0..n).rev() {
        for j in 0..r.ncols() {
            let mut s = r[(c, j)];
            for k in c + 1..n {
                s -= h[(c, k)] * r[(k, j)];
            }
            r[(c, j)] = s / h[(c, c)];
        }
    }
    r
}

fn augmented(a: &Mat<f64>, b_eff: &Mat<f64>) -> (Mat<f64>, Mat<f64>) {
    let aa = Mat::from_fn(NA, NA, |i, j| {
        if i < N_STATES && j < N_STATES {
            a[(i, j)]
        } else if i >= N_STATES && j == INTEGRATED[i - N_STATES] {
            1.0
        } else {
            0.0
        }
    });
    let ba = Mat::from_fn(
        NA,
        NV,
        |i, j| if i < N_STATES { b_eff[(i, j)] } else { 0.0 },
    );
    (aa, ba)
}

fn max_real_part(m: &Mat<f64>) -> Result<f64, FlightError> {
    let ev = m
        .eigenvalues()
        .map_err(|_| FlightError::Model("the eigenvalues of the LQI closed loop".into()))?;
    Ok(ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max))
}

/// The linear loop with the effectors' first-order lags, states `[x; z; u]`: `ẋ = A x + B E
/// u` (`E` the columns' `effectiveness`, zero for a held or lost effector: what it pushes is
/// constant), `ż = C x` (the integrals of [`INTEGRATED`]) and `τ u̇ = S P_n K [x; z] - u`,
/// for `a` (10 x 10), `b` (10 x 8), the allocator's unsaturated map `pn` (scaled units,
/// 8 x 4) and the regulator `k` (4 x 13).
fn lagged_loop(
    a: impl Fn(usize, usize) -> f64,
    b: impl Fn(usize, usize) -> f64,
    effectiveness: &[f64],
    scale: &[f64],
    pn: &Mat<f64>,
    k: impl Fn(usize, usize) -> f64,
    lag: &[f64],
) -> Mat<f64> {
    const N: usize = NA + N_INPUTS;
    // G = S P_n K: the command of each effector per augmented state.
    let g = |j: usize, c: usize| -> f64 {
        scale[j] * (0..NV).map(|i| pn[(j, i)] * k(i, c)).sum::<f64>()
    };
    Mat::from_fn(N, N, |r, c| {
        if r < N_STATES {
            if c < N_STATES {
                a(r, c)
            } else if c >= NA {
                b(r, c - NA) * effectiveness[c - NA]
            } else {
                0.0
            }
        } else if r < NA {
            if c == INTEGRATED[r - N_STATES] {
                1.0
            } else {
                0.0
            }
        } else {
            let j = r - NA;
            let tau = lag[j].max(1e-6);
            let own = if c == r { -1.0 / tau } else { 0.0 };
            own + if c < NA { g(j, c) / tau } else { 0.0 }
        }
    })
}

impl ServoDesign {
    /// The servo's state feedback on the effectors, `u = P K [x; z]` (8 x 13, input units):
    /// the unsaturated allocator's map times the regulator, a gain of the design model
    /// augmented with the integrals of [`INTEGRATED`] (`LinearModel::with_integrators`),
    /// whose certified margin `[[analyses]]` computes.
    pub fn effector_gain(&self) -> Mat<f64> {
        &self.p * &self.k
    }

    /// Designs the LQI on `model` (10 states, 8 inputs) with the campaign's `q_diag` and the
    /// spec's weights, and the allocator for `limits`, sample time `dt`. Refused, naming the
    /// key, for weights that are not positive and finite, and when the CARE fails or the
    /// closed loop is not stable by its eigenvalues.
    pub fn new(
        model: &LinearModel,
        q_diag: &[f64],
        spec: &AllocatedSpec,
        limits: &EffectorLimits,
        dt: f64,
    ) -> Result<Self, FlightError> {
        Self::design(model, q_diag, spec, limits, dt, &[1.0; N_INPUTS])
    }

    /// [`ServoDesign::new`] for the loop with each effector's column scaled by
    /// `effectiveness` (0 for one held or lost): the plant sees `B E P_E`, with `P_E` the
    /// allocator's map for that model.
    fn design(
        model: &LinearModel,
        q_diag: &[f64],
        spec: &AllocatedSpec,
        limits: &EffectorLimits,
        dt: f64,
        effectiveness: &[f64; N_INPUTS],
    ) -> Result<Self, FlightError> {
        for (i, &w) in spec.integral_weights.iter().enumerate() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(invalid(
                    format!("allocated.integral_weights[{i}]"),
                    w,
                    "an LQR weight must be finite and >= 0",
                ));
            }
        }
        for (i, &w) in spec.virtual_weights.iter().enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(invalid(
                    format!("allocated.virtual_weights[{i}]"),
                    w,
                    "an LQR input weight must be finite and > 0",
                ));
            }
        }
        if !(spec.gamma.is_finite() && spec.gamma > 0.0) {
            return Err(invalid(
                "allocated.gamma".into(),
                spec.gamma,
                "must be finite and > 0",
            ));
        }
        for (i, &w) in spec.effector_weights.iter().enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(invalid(
                    format!("allocated.effector_weights[{i}]"),
                    w,
                    "an allocator weight must be finite and > 0",
                ));
            }
        }
        if !(spec.transfer_time.is_finite() && spec.transfer_time >= 0.0) {
            return Err(invalid(
                "allocated.transfer_time".into(),
                spec.transfer_time,
                "must be finite and >= 0 s",
            ));
        }
        if !(spec.reference_time.is_finite() && spec.reference_time >= 0.0) {
            return Err(invalid(
                "allocated.reference_time".into(),
                spec.reference_time,
                "must be finite and >= 0 s",
            ));
        }
        if spec.allocation.is_empty() {
            return Err(invalid(
                "allocated.allocation".into(),
                0.0,
                "name at least one of \"passive\", \"oracle\", \"estimated\"",
            ));
        }
        if let Some(i) =
            (1..spec.allocation.len()).find(|&i| spec.allocation[..i].contains(&spec.allocation[i]))
        {
            return Err(invalid(
                format!("allocated.allocation[{i}]"),
                i as f64,
                "each variant at most once",
            ));
        }
        if model.n_states() != N_STATES || model.n_inputs() != N_INPUTS || q_diag.len() != N_STATES
        {
            return Err(FlightError::Model(format!(
                "the allocated loop needs the 10-state, 8-input B747 model and 10 q_diag values, got {} states, {} inputs, {} weights",
                model.n_states(),
                model.n_inputs(),
                q_diag.len()
            )));
        }
        let scale: Vec<f64> = (0..N_INPUTS)
            .map(|j| 0.5 * (limits.upper[j] - limits.lower[j]))
            .collect();
        if let Some(j) = (0..N_INPUTS).find(|&j| !(scale[j].is_finite() && scale[j] > 0.0)) {
            return Err(FlightError::Model(format!(
                "effector {j} has the travel [{}, {}] about trim: the allocator needs a range",
                limits.lower[j], limits.upper[j]
            )));
        }
        let a = model.a.clone();
        let b = model.b.clone();
        let bv = Mat::from_fn(NV, N_INPUTS, |i, j| b[(VIRTUAL_ROWS[i], j)]);
        let p = allocator_map(
            &bv,
            &scale,
            effectiveness,
            &spec.effector_weights,
            &[1.0; NV],
            spec.gamma,
        );
        let b_fault = Mat::from_fn(N_STATES, N_INPUTS, |i, j| b[(i, j)] * effectiveness[j]);
        let b_eff: Mat<f64> = &b_fault * &p;
        let (aa, ba) = augmented(&a, &b_eff);
        let q = Mat::from_fn(NA, NA, |i, j| {
            if i != j {
                0.0
            } else if i < N_STATES {
                q_diag[i]
            } else {
                spec.integral_weights[i - N_STATES]
            }
        });
        let r = Mat::from_fn(
            NV,
            NV,
            |i, j| {
                if i == j {
                    spec.virtual_weights[i]
                } else {
                    0.0
                }
            },
        );
        let sol = riccati::lqr(aa.as_ref(), ba.as_ref(), q.as_ref(), r.as_ref()).map_err(|e| {
            FlightError::Design {
                name: "lqi".into(),
                source: e.into(),
            }
        })?;
        let acl: Mat<f64> = &aa + &ba * &sol.k;
        let checked = max_real_part(&acl)?;
        // NaN is not stable either.
        if checked.is_nan() || checked >= 0.0 {
            return Err(FlightError::Design {
                name: "lqi".into(),
                source: fdi_observer::DesignFailure::NotVerified {
                    max_real_part: checked,
                    max_lemma2_eigenvalue: f64::NAN,
                },
            });
        }
        // The allocator in scaled units: B_n = B_v S, limits / S.
        let bn = Mat::from_fn(NV, N_INPUTS, |i, j| bv[(i, j)] * scale[j]);
        let lo: Vec<f64> = (0..N_INPUTS).map(|j| limits.lower[j] / scale[j]).collect();
        let hi: Vec<f64> = (0..N_INPUTS).map(|j| limits.upper[j] / scale[j]).collect();
        // An engine has no rate limit: 1e3 half-travels per second never binds.
        let rate: Vec<f64> = (0..N_INPUTS)
            .map(|j| limits.rate[j].map_or(1e3, |r| r / scale[j]))
            .collect();
        let neg: Vec<f64> = rate.iter().map(|r| -r).collect();
        let problem = Problem::new(bn.as_ref(), &lo, &hi)
            .and_then(|p| p.with_weights(&spec.effector_weights, &[1.0; NV]))
            .and_then(|p| p.with_gamma(spec.gamma))
            .and_then(|p| p.with_rate_limits(&neg, &rate, dt))
            .map_err(|e| FlightError::Model(format!("the allocator: {e}")))?;
        let observers = if spec.allocation.contains(&AllocationMode::Estimated) {
            // An effector whose column the design's model does not have (the damaged
            // aircraft's rudder, its derivatives gone) pushes nothing an observer could
            // see: it has none. A held one (an engine out) keeps its observer: the
            // estimated variant's position of it is the observer's.
            let norm = |j: usize| {
                (0..N_STATES)
                    .map(|i| (b[(i, j)] * scale[j]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            };
            let largest = (0..N_INPUTS).map(norm).fold(0.0, f64::max);
            (0..N_INPUTS)
                .map(|j| {
                    if norm(j) <= 1e-9 * largest {
                        return Ok(None);
                    }
                    crate::offset::OffsetObserver::design(&a, &b, j, scale[j], &spec.estimator, dt)
                        .map(Some)
                })
                .collect::<Result<Vec<_>, _>>()?
        } else {
            Vec::new()
        };
        Ok(Self {
            k: sol.k,
            p,
            scale,
            max_real_part: sol.report.max_closed_loop_real_part,
            checked_max_real_part: checked,
            care_residual: sol.report.relative_residual,
            problem,
            a,
            b,
            gamma: spec.gamma,
            transfer_time: spec.transfer_time,
            reference_time: spec.reference_time,
            observers,
            lag: limits.lag.clone(),
        })
    }

    /// The linear loop's slowest mode with each effector at each of `losses`: with the
    /// allocator fixed (passive) and with its column weakened in the allocator (oracle).
    pub fn sweep(&self, losses: &[f64]) -> Result<Vec<SweepPoint>, FlightError> {
        let bv = Mat::from_fn(NV, N_INPUTS, |i, j| self.b[(VIRTUAL_ROWS[i], j)]);
        let mut out = Vec::with_capacity(N_INPUTS * losses.len());
        for input in 0..N_INPUTS {
            for &loss in losses {
                let mut eff = [1.0; N_INPUTS];
                eff[input] = 1.0 - loss;
                let bf = Mat::from_fn(N_STATES, N_INPUTS, |i, j| self.b[(i, j)] * eff[j]);
                let closed = |p: &Mat<f64>| -> Result<f64, FlightError> {
                    let b_eff: Mat<f64> = &bf * p;
                    let (aa, ba) = augmented(&self.a, &b_eff);
                    max_real_part(&(&aa + &ba * &self.k))
                };
                let oracle_p = allocator_map(
                    &bv,
                    &self.scale,
                    &eff,
                    self.problem.w_u(),
                    &[1.0; NV],
                    self.gamma,
                );
                out.push(SweepPoint {
                    input,
                    loss,
                    passive_max_real_part: closed(&self.p)?,
                    oracle_max_real_part: closed(&oracle_p)?,
                });
            }
        }
        Ok(out)
    }

    /// The law of one flight.
    pub fn law(&self, mode: AllocationMode, dt: f64) -> AllocatedLaw {
        AllocatedLaw {
            k: (0..NV)
                .map(|i| (0..NA).map(|j| self.k[(i, j)]).collect())
                .collect(),
            allocator: WlsAllocator::new(self.problem.clone()),
            pn: (0..N_INPUTS)
                .map(|j| {
                    let mut row = [0.0; NV];
                    for (i, r) in row.iter_mut().enumerate() {
                        *r = self.p[(j, i)] / self.scale[j];
                    }
                    row
                })
                .collect(),
            bn: (0..NV)
                .map(|i| {
                    let mut row = [0.0; N_INPUTS];
                    for (j, r) in row.iter_mut().enumerate() {
                        *r = self.problem.b(i, j);
                    }
                    row
                })
                .collect(),
            gamma: self.gamma,
            w_v: [1.0; NV],
            healthy_cost: {
                let mut c = [0.0; NV];
                for (i, ci) in c.iter_mut().enumerate() {
                    *ci = (0..N_INPUTS)
                        .map(|j| (self.p[(j, i)] / self.scale[j]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                }
                c
            },
            lagged_max_real_part: f64::NAN,
            lag: self.lag.clone(),
            stuck: [None; N_INPUTS],
            effectiveness: [1.0; N_INPUTS],
            v_free: [0.0; NV],
            scale: self.scale.clone(),
            mode,
            dt,
            z: [0.0; NZ],
            xa: [0.0; NA],
            v: [0.0; NV],
            u_n: [0.0; N_INPUTS],
            u_prev_n: [0.0; N_INPUTS],
            error: None,
            frozen_samples: 0,
            solves: 0,
            observers: self.observers.clone(),
            a_rows: (0..N_STATES)
                .map(|i| {
                    let mut row = [0.0; N_STATES];
                    for (j, r) in row.iter_mut().enumerate() {
                        *r = self.a[(i, j)];
                    }
                    row
                })
                .collect(),
            b_cols: (0..N_INPUTS)
                .map(|j| {
                    let mut col = [0.0; N_STATES];
                    for (i, c) in col.iter_mut().enumerate() {
                        *c = self.b[(i, j)];
                    }
                    col
                })
                .collect(),
            estimate: None,
            pending: None,
            lag_step: self
                .lag
                .iter()
                .map(|&tau| if tau > 0.0 { (dt / tau).min(1.0) } else { 1.0 })
                .collect(),
            u_lagged: [0.0; N_INPUTS],
            x_last: [0.0; N_STATES],
            bump: [0.0; NV],
            bump_decay: if self.transfer_time > 0.0 {
                (-dt / self.transfer_time).exp()
            } else {
                0.0
            },
            reference: [0.0; NZ],
            reference_decay: if self.reference_time > 0.0 {
                (-dt / self.reference_time).exp()
            } else {
                0.0
            },
            engaged: false,
            x_offset: [0.0; N_STATES],
            u_offset: [0.0; N_INPUTS],
            transfer_pending: false,
        }
    }
}

/// The servo design on the damaged aircraft's own model, which the oracle and estimated
/// variants switch to when the damage is declared ([`DamageSwitch`]): the aircraft of
/// `[campaign.damage]` with the campaign's faults at their final values, trimmed by the
/// recoverability trim ([`b747_dynamics::recover::recoverability`]), linearized there
/// ([`b747_dynamics::trim::linearize`]), and the LQI and allocator designed on that model as
/// the intact ones are on theirs ([`ServoDesign`]), with the faulty effectors' columns as
/// the faults leave them. Verified as the intact design (the CARE, its closed loop by a
/// dense eigenvalue solve) and, besides, with the effectors' first-order lags: a design
/// whose lagged loop is not stable is refused.
#[derive(Debug, Clone)]
pub struct DamagedServo {
    /// The design on the damaged model (its allocator about the damaged trim).
    pub design: ServoDesign,
    /// The damaged trim's states less the flight's (healthy) trim's.
    pub x_offset: [f64; N_STATES],
    /// The damaged trim's inputs less the healthy trim's.
    pub u_offset: [f64; N_INPUTS],
    /// The effectors whose isolation declares the damage: those the faults strike.
    pub inputs: Vec<usize>,
    /// What the campaign's report says of the design.
    pub report: DamagedServoReport,
}

/// The design on the damaged aircraft, as the campaign's report gives it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DamagedServoReport {
    /// The damaged aircraft's trim: the ten thesis states.
    pub trim_x: [f64; N_STATES],
    /// Its eight inputs (surfaces rad, engines in thrust units).
    pub trim_u: [f64; N_INPUTS],
    /// The open loop's unstable modes at that trim (the recoverability's PBH test, on the
    /// rigid-body states): `[re, im]`, 1/s and rad/s.
    pub open_loop_unstable: Vec<[f64; 2]>,
    /// The linearization's truncation-error estimate.
    pub linearization_error: f64,
    /// The CARE's closed-loop poles' largest real part, 1/s.
    pub max_real_part: f64,
    /// The same by a dense eigenvalue solve of `A_a + B_a K`.
    pub checked_max_real_part: f64,
    /// The CARE's relative residual.
    pub care_residual: f64,
    /// The largest real part of the loop with the effectors' lags (surfaces 0.05 s, engines
    /// 1.5 s), 1/s: the loop the aircraft flies.
    pub lagged_max_real_part: f64,
    /// The eigenvalues of that lagged loop, upper half plane, by real part from the largest.
    pub lagged_eigenvalues: Vec<crate::spectrum::Eigenvalue>,
    /// The intact design's regulator and allocator (told the faults) on the damaged model
    /// with the same lags: what flew before the switch.
    pub intact_lagged_max_real_part: f64,
    /// The weights the design used: `q_diag`, `integral_weights`, `virtual_weights`,
    /// `effector_weights`.
    pub q_diag: Vec<f64>,
    /// See `q_diag`.
    pub integral_weights: [f64; 3],
    /// See `q_diag`.
    pub virtual_weights: [f64; 4],
    /// See `q_diag`.
    pub effector_weights: [f64; N_INPUTS],
}

impl DamagedServoReport {
    /// The report's lines: the design's spectrum beside the intact design's on the same
    /// model.
    pub fn lines(&self) -> Vec<String> {
        let open: Vec<String> = self
            .open_loop_unstable
            .iter()
            .map(|[re, im]| format!("{re:+.4} ± {im:.4}i"))
            .collect();
        let slowest = self.lagged_eigenvalues.first().copied();
        vec![
            format!(
                "servo on the damaged aircraft: open loop at its trim unstable {} 1/s; LQI max Re λ = {:.4} 1/s (dense check {:.4}); with the effectors' lags {:.4} 1/s ({:.4} ± {:.4}i)",
                if open.is_empty() { "nowhere".to_string() } else { open.join(", ") },
                self.max_real_part,
                // The CARE residual is in the JSON only: at rounding level it differs
                // between arithmetic paths, and the text line is compared across them.
                self.checked_max_real_part,
                self.lagged_max_real_part,
                slowest.map_or(f64::NAN, |e| e.re),
                slowest.map_or(f64::NAN, |e| e.im),
            ),
            format!(
                "servo on the damaged aircraft: the intact design's loop on the damaged model with the lags max Re λ = {:+.4} 1/s",
                self.intact_lagged_max_real_part
            ),
        ]
    }
}

fn damaged_invalid(what: String, value: f64, reason: &'static str) -> FlightError {
    invalid(format!("allocated.damaged.{what}"), value, reason)
}

impl DamagedServo {
    /// Designs the servo on `damaged` (the aircraft of `[campaign.damage]`) with `faults` at
    /// their final values, at `speed` (m/s), `altitude` (m), flight-path angle `gamma`
    /// (rad); `x_trim`, `u_trim` the flight's healthy trim, `q_diag` the campaign's, `spec`
    /// with its `damaged` table, `intact` the intact design (for the report's comparison).
    /// Refused, with the numbers, when the damaged aircraft has no trim or one its
    /// effectors cannot stabilize, when the CARE fails, and when the loop with the
    /// effectors' lags is not stable.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        damaged: &b747_dynamics::Aircraft,
        faults: &[(usize, ActuatorFaultKind)],
        (speed, altitude, gamma): (f64, f64, f64),
        x_trim: &[f64],
        u_trim: &[f64],
        q_diag: &[f64],
        spec: &AllocatedSpec,
        intact: &ServoDesign,
        dt: f64,
    ) -> Result<Self, FlightError> {
        let d = &spec.damaged;
        if let Some(q) = &d.q_diag {
            if q.len() != N_STATES {
                return Err(damaged_invalid(
                    "q_diag".into(),
                    q.len() as f64,
                    "needs 10 values, one per state",
                ));
            }
            if let Some((i, &w)) = q
                .iter()
                .enumerate()
                .find(|(_, w)| !(w.is_finite() && **w >= 0.0))
            {
                return Err(damaged_invalid(
                    format!("q_diag[{i}]"),
                    w,
                    "an LQR weight must be finite and >= 0",
                ));
            }
        }
        for (i, &w) in d.integral_weights.iter().flatten().enumerate() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(damaged_invalid(
                    format!("integral_weights[{i}]"),
                    w,
                    "an LQR weight must be finite and >= 0",
                ));
            }
        }
        for (i, &w) in d.virtual_weights.iter().flatten().enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(damaged_invalid(
                    format!("virtual_weights[{i}]"),
                    w,
                    "an LQR input weight must be finite and > 0",
                ));
            }
        }
        for (i, &w) in d.effector_weights.iter().flatten().enumerate() {
            if !(w.is_finite() && w > 0.0) {
                return Err(damaged_invalid(
                    format!("effector_weights[{i}]"),
                    w,
                    "an allocator weight must be finite and > 0",
                ));
            }
        }
        let mut own = spec.clone();
        if let Some(w) = d.integral_weights {
            own.integral_weights = w;
        }
        if let Some(w) = d.virtual_weights {
            own.virtual_weights = w;
        }
        if let Some(w) = d.effector_weights {
            own.effector_weights = w;
        }
        let q: Vec<f64> = d.q_diag.clone().unwrap_or_else(|| q_diag.to_vec());
        let refuse = |m: String| FlightError::DamagedDesign(m);
        let rec = b747_dynamics::recover::recoverability(damaged, speed, altitude, gamma, faults)?;
        let trim = match (&rec.trim, rec.recoverable) {
            (Some(t), true) => t.clone(),
            _ => {
                return Err(refuse(format!(
                    "the damaged aircraft with the campaign's faults at V = {speed} m/s, h = {altitude} m: {}",
                    rec.message.as_deref().unwrap_or("not recoverable")
                )))
            }
        };
        let point = b747_dynamics::TrimPoint {
            x: trim.x,
            u: trim.u,
            residual: trim.residual,
            iterations: trim.iterations,
        };
        let lin = b747_dynamics::trim::linearize(damaged, &point);
        let model = lin
            .to_linear_model(
                "damaged".into(),
                "the damaged aircraft at its recovery trim".into(),
            )
            .map_err(|e| FlightError::Model(e.to_string()))?;
        let limits = EffectorLimits::b747(damaged, &trim.u, altitude);
        let mut eff = [1.0; N_INPUTS];
        for (i, kind) in faults {
            if let Some(e) = eff.get_mut(*i) {
                *e = match kind {
                    ActuatorFaultKind::LossOfEffectiveness { eps } => 1.0 - eps,
                    ActuatorFaultKind::Stuck
                    | ActuatorFaultKind::StuckAt { .. }
                    | ActuatorFaultKind::HardOver { .. }
                    | ActuatorFaultKind::Floating
                    | ActuatorFaultKind::EngineFailure { .. } => 0.0,
                    _ => 1.0,
                };
            }
        }
        let design = ServoDesign::design(&model, &q, &own, &limits, dt, &eff).map_err(|e| {
            refuse(format!(
                "the LQI on the damaged aircraft's model at its trim: {e}"
            ))
        })?;
        let lagged_of =
            |k: &Mat<f64>, p: &Mat<f64>, scale: &[f64]| -> Result<Vec<faer::c64>, FlightError> {
                let pn = Mat::from_fn(N_INPUTS, NV, |j, i| p[(j, i)] / scale[j]);
                let m = lagged_loop(
                    |r, c| model.a[(r, c)],
                    |r, j| model.b[(r, j)],
                    &eff,
                    scale,
                    &pn,
                    |i, c| k[(i, c)],
                    &limits.lag,
                );
                m.eigenvalues().map_err(|_| {
                    FlightError::Model("the eigenvalues of the lagged servo loop".into())
                })
            };
        let ev = lagged_of(&design.k, &design.p, &design.scale)?;
        let lagged = ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
        let mut lagged_eigenvalues: Vec<crate::spectrum::Eigenvalue> = ev
            .iter()
            .filter(|z| z.im >= 0.0)
            .map(|z| crate::spectrum::Eigenvalue { re: z.re, im: z.im })
            .collect();
        lagged_eigenvalues.sort_by(|a, b| b.re.total_cmp(&a.re));
        if lagged.is_nan() || lagged >= 0.0 {
            let w = lagged_eigenvalues.first().copied();
            return Err(refuse(format!(
                "the LQI on the damaged aircraft's model is stable without the effectors' lags (max Re λ = {:.4} 1/s) and not with them (surfaces {} s, engines {} s): max Re λ = {:+.4} 1/s ({:+.4} ± {:.4}i); virtual_weights {:?} set what the regulator asks of the effectors",
                design.checked_max_real_part,
                limits.lag[0],
                limits.lag[input::ENGINE1],
                lagged,
                w.map_or(f64::NAN, |e| e.re),
                w.map_or(f64::NAN, |e| e.im),
                own.virtual_weights
            )));
        }
        let bv = Mat::from_fn(NV, N_INPUTS, |i, j| intact.b[(VIRTUAL_ROWS[i], j)]);
        let intact_p = allocator_map(
            &bv,
            &intact.scale,
            &eff,
            intact.problem.w_u(),
            &[1.0; NV],
            intact.gamma,
        );
        let intact_lagged = lagged_of(&intact.k, &intact_p, &intact.scale)?
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut inputs: Vec<usize> = faults.iter().map(|(i, _)| *i).collect();
        inputs.sort_unstable();
        inputs.dedup();
        let report = DamagedServoReport {
            trim_x: trim.x,
            trim_u: trim.u,
            open_loop_unstable: rec
                .stability
                .as_ref()
                .map(|s| s.unstable_modes.iter().map(|m| [m.re, m.im]).collect())
                .unwrap_or_default(),
            linearization_error: lin.max_relative_error_estimate,
            max_real_part: design.max_real_part,
            checked_max_real_part: design.checked_max_real_part,
            care_residual: design.care_residual,
            lagged_max_real_part: lagged,
            lagged_eigenvalues,
            intact_lagged_max_real_part: intact_lagged,
            q_diag: q,
            integral_weights: own.integral_weights,
            virtual_weights: own.virtual_weights,
            effector_weights: own.effector_weights,
        };
        Ok(Self {
            design,
            x_offset: std::array::from_fn(|i| trim.x[i] - x_trim.get(i).copied().unwrap_or(0.0)),
            u_offset: std::array::from_fn(|j| trim.u[j] - u_trim.get(j).copied().unwrap_or(0.0)),
            inputs,
            report,
        })
    }

    /// The law of one flight on this design, about the damaged trim.
    pub fn law(&self, mode: AllocationMode, dt: f64) -> AllocatedLaw {
        let mut l = self.design.law(mode, dt);
        l.x_offset = self.x_offset;
        l.u_offset = self.u_offset;
        l
    }
}

/// The intact design's law until the damage is declared, the damaged design's from then on
/// ([`ControlLaw`]): the switch is the first isolation, at or after the damage's onset, of
/// an effector the damage's faults strike; the damaged law takes over with a bumpless
/// transfer ([`AllocatedLaw::take_over`]) and then hears that isolation as its own.
pub struct DamageSwitch {
    intact: AllocatedLaw,
    damaged: AllocatedLaw,
    onset: f64,
    inputs: Vec<usize>,
    switched_at: Option<f64>,
}

impl DamageSwitch {
    /// `intact` until an isolation of one of `inputs` at or after `onset` (s), `damaged`
    /// from then on.
    pub fn new(
        intact: AllocatedLaw,
        damaged: AllocatedLaw,
        onset: f64,
        inputs: Vec<usize>,
    ) -> Self {
        Self {
            intact,
            damaged,
            onset,
            inputs,
            switched_at: None,
        }
    }

    /// When the damaged design took over (none yet).
    pub fn switched_at(&self) -> Option<f64> {
        self.switched_at
    }

    /// The law flying now.
    pub fn active(&self) -> &AllocatedLaw {
        if self.switched_at.is_some() {
            &self.damaged
        } else {
            &self.intact
        }
    }

    fn active_mut(&mut self) -> &mut AllocatedLaw {
        if self.switched_at.is_some() {
            &mut self.damaged
        } else {
            &mut self.intact
        }
    }
}

impl ControlLaw for DamageSwitch {
    fn reset(&mut self) {
        self.intact.reset();
        self.damaged.reset();
        self.switched_at = None;
    }

    fn isolated(
        &mut self,
        t: f64,
        input: usize,
        fault: Option<&ActuatorFaultKind>,
        applied: &[f64],
    ) {
        if self.switched_at.is_none() && t >= self.onset && self.inputs.contains(&input) {
            self.damaged.take_over(&self.intact);
            self.switched_at = Some(t);
        }
        self.active_mut().isolated(t, input, fault, applied);
    }

    fn command(&mut self, t: f64, x: &[f64], u_prev: &[f64], u: &mut [f64]) -> Result<(), String> {
        self.active_mut().command(t, x, u_prev, u)
    }
}

/// The servo regulator and the allocator in one flight's loop ([`ControlLaw`]).
pub struct AllocatedLaw {
    k: Vec<Vec<f64>>,
    allocator: WlsAllocator,
    /// The unsaturated WLS answer in scaled units, `u_n = P_n v` (8 rows of 4), for the
    /// model as it is now.
    pn: Vec<[f64; NV]>,
    /// `B_n` (4 rows of 8), for the residual of that answer.
    bn: Vec<[f64; N_INPUTS]>,
    /// `γ` of the allocator, for `P_n` of a changed model.
    gamma: f64,
    /// The allocator's `W_v` diagonal now.
    w_v: [f64; NV],
    /// Per virtual control, the norm of its column of the healthy `P_n`: the share of the
    /// effectors' travel (half-travels) one unit of it costs.
    healthy_cost: [f64; NV],
    /// What [`AllocatedLaw::lagged_mode`] reads.
    lagged_max_real_part: f64,
    /// Each effector's lag time constant, s.
    lag: Vec<f64>,
    /// Per effector: `Some(position)` when the model holds it stuck (scaled units).
    stuck: [Option<f64>; N_INPUTS],
    /// Each effector's column factor in the model (1 healthy, `1 - loss`, 0 lost or stuck).
    effectiveness: [f64; N_INPUTS],
    /// `v` after the stuck effectors' contribution is moved to the right-hand side.
    v_free: [f64; NV],
    scale: Vec<f64>,
    mode: AllocationMode,
    dt: f64,
    z: [f64; NZ],
    xa: [f64; NA],
    v: [f64; NV],
    u_n: [f64; N_INPUTS],
    u_prev_n: [f64; N_INPUTS],
    /// An isolation the allocator refused, reported at the next command.
    error: Option<String>,
    /// Samples whose integration the anti-windup skipped.
    pub frozen_samples: usize,
    /// Samples the active-set solver was called for (the others took `P_n v`).
    pub solves: usize,
    /// The bumpless transfer's offset added to `K [x; z]`, decaying by `bump_decay` per
    /// sample.
    bump: [f64; NV],
    bump_decay: f64,
    /// The engagement prefilter's reference for `ψ, h, V` (deviations from trim): the
    /// regulator and the integrators see `x - reference`.
    reference: [f64; NZ],
    /// Its per-sample factor, `exp(-dt / reference_time)` (0: trim at once).
    reference_decay: f64,
    /// Whether the first sample since the reset has set `reference`.
    engaged: bool,
    observers: Vec<Option<crate::offset::OffsetObserver>>,
    /// `A` (10 rows) and `B`'s columns (8 of 10), physical units, for the observer.
    a_rows: Vec<[f64; N_STATES]>,
    b_cols: Vec<[f64; N_STATES]>,
    /// The running offset estimate of the last effector isolated with one.
    estimate: Option<crate::offset::OffsetEstimate>,
    /// An isolation whose estimate starts at the next sample: the effector and the first
    /// guess (allocator units).
    pending: Option<(usize, f64)>,
    /// The states of the last sample, for the observer's Euler step.
    x_last: [f64; N_STATES],
    /// Per effector `dt / τ`: the Euler step of its first-order lag.
    lag_step: Vec<f64>,
    /// Where each effector is by its lag (input units, deviations): the commands through
    /// the first-order lags, what the observer takes the other effectors to give. Why: the
    /// engines lag 1.5 s behind their commands; taking the command for the thrust drives
    /// the estimate of a 6 deg rudder hard-over around a limit cycle (0.07..0.41
    /// half-travels against the true 0.25) with the differential thrust.
    u_lagged: [f64; N_INPUTS],
    /// The design's trim less the flight's (zero for the intact design; the damaged trim's
    /// states and inputs less the healthy ones for a [`DamagedServo`]): the law regulates
    /// `x - x_offset` and commands `x_offset`'s inputs `u_offset` plus its own.
    x_offset: [f64; N_STATES],
    u_offset: [f64; N_INPUTS],
    /// Taken over from another design ([`AllocatedLaw::take_over`]): the next sample sets
    /// the bumpless transfer's offset from this regulator's own demand.
    transfer_pending: bool,
}

/// An unattained virtual control above this (rad/s² or m/s², times its `W_v`) is a
/// saturation: a fully attained demand leaves only the `1/γ` part of the WLS trade-off,
/// far below it.
const UNATTAINED_TOLERANCE: f64 = 1e-4;

impl AllocatedLaw {
    /// `u_n = P_n v`, and whether it lies within every effector's position and rate bounds
    /// of this sample.
    fn unsaturated(&mut self) -> bool {
        let p = self.allocator.problem();
        let (lo, hi) = (p.u_min(), p.u_max());
        let rates = p.rates();
        for (i, (f, v)) in self.v_free.iter_mut().zip(&self.v).enumerate() {
            let pushed: f64 = (0..N_INPUTS)
                .filter_map(|j| self.stuck[j].map(|pos| self.bn[i][j] * pos))
                .sum();
            *f = v - pushed;
        }
        let mut inside = true;
        for j in 0..N_INPUTS {
            if let Some(pos) = self.stuck[j] {
                // Removed from the allocation: the solver answers its position.
                self.u_n[j] = pos;
                continue;
            }
            let u: f64 = self.pn[j]
                .iter()
                .zip(&self.v_free)
                .map(|(a, b)| a * b)
                .sum();
            self.u_n[j] = u;
            let (mut l, mut h) = (lo[j], hi[j]);
            if let Some(r) = rates {
                l = l.max(self.u_prev_n[j] + r.rate_min[j] * r.dt);
                h = h.min(self.u_prev_n[j] + r.rate_max[j] * r.dt);
            }
            inside &= u >= l && u <= h;
        }
        inside
    }

    /// The allocator's model changed: `P_n` of the remaining columns (a stuck or lost
    /// effector's column is zero in it, a weakened one scaled), and which are stuck where.
    fn model_changed(&mut self) {
        let states = self.allocator.problem().states();
        for ((stuck, eff), state) in self
            .stuck
            .iter_mut()
            .zip(self.effectiveness.iter_mut())
            .zip(states)
        {
            (*stuck, *eff) = match *state {
                EffectorState::Stuck { position } => (Some(position), 0.0),
                s => (None, s.effectiveness()),
            };
        }
        let bn = Mat::from_fn(NV, N_INPUTS, |i, j| self.bn[i][j]);
        let w_u = self.allocator.problem().w_u().to_vec();
        let ones = [1.0; NV];
        let mut pn = allocator_map(
            &bn,
            &[1.0; N_INPUTS],
            &self.effectiveness,
            &w_u,
            &ones,
            self.gamma,
        );
        let mut w_v = ones;
        if self.effectiveness != [1.0; N_INPUTS] {
            let lagged = self.lagged_max_real_part(&pn);
            self.lagged_max_real_part = lagged;
            // NaN (a failed eigenvalue solve) is not stable either.
            if lagged.is_nan() || lagged >= 0.0 {
                // A virtual control that now costs `c` times its healthy share of the
                // effectors' travel is weighted `1 / c²`: the allocator gives up what only a
                // large, slow combination could give (the roll acceleration without the
                // aileron: the rudder's own rolling moment with its yaw cancelled by 77
                // half-travels of differential thrust per rad/s², behind the engines' 1.5 s
                // lag) and the regulator's other channels carry the loop.
                for (i, w) in w_v.iter_mut().enumerate() {
                    let cost = (0..N_INPUTS)
                        .map(|j| pn[(j, i)] * pn[(j, i)])
                        .sum::<f64>()
                        .sqrt();
                    if cost > self.healthy_cost[i] {
                        *w = (self.healthy_cost[i] / cost).powi(2);
                    }
                }
                pn = allocator_map(
                    &bn,
                    &[1.0; N_INPUTS],
                    &self.effectiveness,
                    &w_u,
                    &w_v,
                    self.gamma,
                );
                self.lagged_max_real_part = self.lagged_max_real_part(&pn);
            }
        } else {
            self.lagged_max_real_part = f64::NAN;
        }
        if w_v != self.w_v {
            // The allocator of the new weights, with the effector states it has.
            let problem = self.allocator.problem().clone().with_weights(&w_u, &w_v);
            match problem {
                Ok(p) => {
                    self.allocator = WlsAllocator::new(p);
                    self.w_v = w_v;
                }
                Err(e) => self.error = Some(format!("the allocator's weights {w_v:?}: {e}")),
            }
        }
        for (j, row) in self.pn.iter_mut().enumerate() {
            for (i, r) in row.iter_mut().enumerate() {
                *r = pn[(j, i)];
            }
        }
    }

    /// The linear loop's slowest mode with the effectors' first-order lags, the allocator's
    /// unsaturated map `pn` (scaled units) and the plant's columns as the model has them
    /// (stuck and lost ones zero: what they push is constant): `[x; z; u]` with
    /// `τ u̇ = S P_n K [x; z] - u`. NaN when the eigenvalue solve fails.
    fn lagged_max_real_part(&self, pn: &Mat<f64>) -> f64 {
        let m = lagged_loop(
            |r, c| self.a_rows[r][c],
            |r, j| self.b_cols[j][r],
            &self.effectiveness,
            &self.scale,
            pn,
            |i, c| self.k[i][c],
            &self.lag,
        );
        max_real_part(&m).unwrap_or(f64::NAN)
    }

    /// Virtual control `i` that the last command gives by the model as it is now.
    fn given(&self, i: usize) -> f64 {
        (0..N_INPUTS)
            .map(|j| match self.stuck[j] {
                Some(pos) => self.bn[i][j] * pos,
                None => self.bn[i][j] * self.effectiveness[j] * self.u_n[j],
            })
            .sum()
    }

    /// Takes over the flight from `from` (another design's law of the same flight, at the
    /// same sample): the integrals, the reference and the effector model (each state as
    /// `from` has it, a stuck position moved to this design's trim), the last command, and a
    /// running offset estimate restarted from where it stands; the next sample's demand
    /// starts at what the last command gives by this design's model and returns to this
    /// regulator's with `transfer_time`, as at an isolation.
    pub fn take_over(&mut self, from: &AllocatedLaw) {
        let du: [f64; N_INPUTS] = std::array::from_fn(|j| self.u_offset[j] - from.u_offset[j]);
        let dx: [f64; N_STATES] = std::array::from_fn(|i| self.x_offset[i] - from.x_offset[i]);
        let scale = self.scale.clone();
        let moved = move |j: usize, n: f64| (n * from.scale[j] - du[j]) / scale[j];
        self.z = from.z;
        for ((r, &f), &i) in self
            .reference
            .iter_mut()
            .zip(&from.reference)
            .zip(&INTEGRATED)
        {
            *r = f - dx[i];
        }
        self.engaged = from.engaged;
        self.frozen_samples = from.frozen_samples;
        self.solves = from.solves;
        self.u_n = std::array::from_fn(|j| moved(j, from.u_n[j]));
        self.u_prev_n = std::array::from_fn(|j| moved(j, from.u_prev_n[j]));
        self.u_lagged = std::array::from_fn(|j| from.u_lagged[j] - du[j]);
        self.x_last = std::array::from_fn(|i| from.x_last[i] - dx[i]);
        self.allocator.reset();
        let states = from.allocator.problem().states().to_vec();
        for (j, state) in states.into_iter().enumerate() {
            let p = self.allocator.problem();
            let state = match state {
                EffectorState::Stuck { position } => EffectorState::Stuck {
                    position: moved(j, position).clamp(p.u_min()[j], p.u_max()[j]),
                },
                s => s,
            };
            if let Err(e) = self.allocator.set_state(j, state) {
                self.error = Some(format!(
                    "the damaged design's allocator refused effector {j}'s state: {e}"
                ));
            }
        }
        self.model_changed();
        self.estimate = None;
        self.pending = from
            .estimate
            .as_ref()
            .map(|e| (e.input, e.offset()))
            .or(from.pending)
            .map(|(j, n)| (j, moved(j, n)));
        self.bump = [0.0; NV];
        self.transfer_pending = self.bump_decay > 0.0;
        if self.error.is_none() {
            self.error.clone_from(&from.error);
        }
    }

    /// The allocator's `W_v` diagonal now (1 unless an isolation re-weighted it).
    pub fn virtual_weights(&self) -> [f64; NV] {
        self.w_v
    }

    /// The slowest mode of the linear loop with the effectors' lags for the allocator's
    /// model after the last isolation (NaN while every effector is healthy).
    pub fn lagged_mode(&self) -> f64 {
        self.lagged_max_real_part
    }

    /// The estimated variant's observer: started at the first sample after an isolation,
    /// stepped over the last sample (its states and the commands held over it), and its
    /// offset, clamped to the effector's travel, is the allocator's stuck position.
    fn track_offset(&mut self, x: &[f64], u_prev: &[f64]) -> Result<(), String> {
        for ((l, u), s) in self.u_lagged.iter_mut().zip(u_prev).zip(&self.lag_step) {
            *l += s * (u - *l);
        }
        if let Some((j, guess)) = self.pending.take() {
            if let Some(Some(o)) = self.observers.get(j) {
                self.estimate = Some(o.start(x, guess));
            }
        } else if let Some(est) = self.estimate.as_mut() {
            let j = est.input;
            let mut bu = [0.0; N_STATES];
            let mut bj = [0.0; N_STATES];
            for k in 0..N_INPUTS {
                if k == j {
                    for (c, b) in bj.iter_mut().zip(&self.b_cols[k]) {
                        *c = b * self.scale[k];
                    }
                    continue;
                }
                // What effector k gave by the model: a stuck one its position, a weakened
                // one its share of the command.
                let uk = match self.stuck[k] {
                    Some(pos) => pos * self.scale[k],
                    None => self.effectiveness[k] * self.u_lagged[k],
                };
                for (c, b) in bu.iter_mut().zip(&self.b_cols[k]) {
                    *c += b * uk;
                }
            }
            est.step(self.dt, &self.a_rows, &self.x_last, &bu, &bj);
            let p = self.allocator.problem();
            let position = est.offset().clamp(p.u_min()[j], p.u_max()[j]);
            if self.bump_decay > 0.0 {
                // The estimate moving is the model changing, as at the isolation: the
                // demand takes the moment the estimate moved to the right-hand side, so the
                // free effectors do not jump with it, and the regulator's demand returns
                // with `transfer_time` (the oracle's transfer, spread over the estimate's
                // convergence).
                let moved = position - self.stuck[j].unwrap_or(position);
                for (b, row) in self.bump.iter_mut().zip(&self.bn) {
                    *b += row[j] * moved;
                }
            }
            self.stuck[j] = Some(position);
            self.allocator
                .set_state(j, EffectorState::Stuck { position })
                .map_err(|e| format!("the offset estimate of effector {j}: {e}"))?;
        }
        self.x_last.copy_from_slice(&x[..N_STATES]);
        Ok(())
    }

    /// The offset estimate now: the effector and its position (input units), while one
    /// runs.
    pub fn offset_estimate(&self) -> Option<(usize, f64)> {
        self.estimate
            .as_ref()
            .map(|e| (e.input, e.offset() * self.scale[e.input]))
    }

    /// The integrals of `ψ, h, V` now.
    pub fn integrals(&self) -> [f64; 3] {
        self.z
    }

    /// What the allocator's model says effector `input` can do.
    pub fn effector_state(&self, input: usize) -> Option<EffectorState> {
        self.allocator.problem().states().get(input).copied()
    }
}

impl ControlLaw for AllocatedLaw {
    fn reset(&mut self) {
        self.z = [0.0; NZ];
        self.error = None;
        self.frozen_samples = 0;
        self.solves = 0;
        self.bump = [0.0; NV];
        self.reference = [0.0; NZ];
        self.engaged = false;
        self.estimate = None;
        self.pending = None;
        self.u_lagged = [0.0; N_INPUTS];
        self.v = [0.0; NV];
        self.transfer_pending = false;
        self.allocator.reset();
        let changed = self.effectiveness != [1.0; N_INPUTS] || self.w_v != [1.0; NV];
        for j in 0..N_INPUTS {
            // Healthy is within every check: this cannot fail.
            let _ = self.allocator.set_state(j, EffectorState::Healthy);
        }
        if changed {
            self.model_changed();
        }
    }

    fn isolated(
        &mut self,
        _t: f64,
        input: usize,
        fault: Option<&ActuatorFaultKind>,
        applied: &[f64],
    ) {
        if self.mode == AllocationMode::Passive || input >= N_INPUTS {
            return;
        }
        let p = self.allocator.problem();
        let held = |u: f64| {
            let n = u / self.scale[input];
            EffectorState::Stuck {
                position: n.clamp(p.u_min()[input], p.u_max()[input]),
            }
        };
        let state = match fault {
            Some(ActuatorFaultKind::LossOfEffectiveness { eps }) => {
                EffectorState::Weakened { loss: *eps }
            }
            Some(ActuatorFaultKind::Stuck)
            | Some(ActuatorFaultKind::StuckAt { .. })
            | Some(ActuatorFaultKind::HardOver { .. })
            | Some(ActuatorFaultKind::Floating)
            | Some(ActuatorFaultKind::EngineFailure { .. })
                if self.mode == AllocationMode::Estimated =>
            {
                // Not told where it sits: the first guess is where the allocator last put
                // it; the observer takes over from the next sample.
                held(self.u_n[input] * self.scale[input])
            }
            Some(ActuatorFaultKind::Stuck)
            | Some(ActuatorFaultKind::StuckAt { .. })
            | Some(ActuatorFaultKind::HardOver { .. })
            | Some(ActuatorFaultKind::Floating)
            | Some(ActuatorFaultKind::EngineFailure { .. }) => match applied.get(input) {
                Some(&u) => held(u - self.u_offset[input]),
                None => return,
            },
            _ => return,
        };
        if self.mode == AllocationMode::Estimated {
            // An estimate running for an earlier effector stops here (its last value stays
            // the model's); this one starts at the next sample.
            self.estimate = None;
            if let EffectorState::Stuck { position } = state {
                self.pending = Some((input, position));
            }
        }
        match self.allocator.set_state(input, state) {
            Ok(()) => {
                self.model_changed();
                // Just taken over: the next sample sets the transfer from the new
                // regulator's demand, by the model as it is then.
                if self.bump_decay > 0.0 && !self.transfer_pending {
                    // What the last command gives by the new model: the demand starts
                    // there, so the moment the model learns of the fault is not a step.
                    for i in 0..NV {
                        self.bump[i] += self.given(i) - self.v[i];
                    }
                }
            }
            Err(e) => {
                self.error = Some(format!(
                    "the allocator refused effector {input}'s fault: {e}"
                ));
            }
        }
    }

    fn command(&mut self, _t: f64, x: &[f64], u_prev: &[f64], u: &mut [f64]) -> Result<(), String> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        if x.len() < N_STATES || u.len() != N_INPUTS || u_prev.len() != N_INPUTS {
            return Err(format!(
                "the allocated loop needs 10 states and 8 inputs, got {} states and {} inputs",
                x.len(),
                u.len()
            ));
        }
        // The design's own operating point: deviations from its trim.
        let mut xs = [0.0; N_STATES];
        for ((d, x), o) in xs.iter_mut().zip(x).zip(&self.x_offset) {
            *d = x - o;
        }
        let mut up = [0.0; N_INPUTS];
        for ((d, u), o) in up.iter_mut().zip(u_prev).zip(&self.u_offset) {
            *d = u - o;
        }
        let (x, u_prev) = (&xs[..], &up[..]);
        if self.mode == AllocationMode::Estimated {
            self.track_offset(x, u_prev)?;
        }
        if !self.engaged {
            // The reference starts where the aircraft is: an initial altitude or speed
            // error reaches the regulator over `reference_time`, not as a step.
            self.engaged = true;
            if self.reference_decay > 0.0 {
                for (r, &i) in self.reference.iter_mut().zip(&INTEGRATED) {
                    *r = x[i];
                }
            }
        }
        self.xa[..N_STATES].copy_from_slice(&x[..N_STATES]);
        for (r, &i) in self.reference.iter().zip(&INTEGRATED) {
            self.xa[i] -= r;
        }
        self.xa[N_STATES..].copy_from_slice(&self.z);
        if self.transfer_pending {
            // Bumpless from another design: the demand starts at what the last command
            // gives by this design's model.
            self.transfer_pending = false;
            for i in 0..NV {
                let raw: f64 = self.k[i].iter().zip(&self.xa).map(|(k, x)| k * x).sum();
                self.bump[i] = self.given(i) - raw;
            }
        }
        for ((vi, row), b) in self.v.iter_mut().zip(&self.k).zip(&mut self.bump) {
            *vi = row.iter().zip(&self.xa).map(|(k, x)| k * x).sum::<f64>() + *b;
            *b *= self.bump_decay;
        }
        for ((n, u), s) in self.u_prev_n.iter_mut().zip(u_prev).zip(&self.scale) {
            *n = u / s;
        }
        // While the unsaturated answer `P_n v` (of the model as it is now) is within the
        // sample's position and rate bounds, it is the WLS optimum (the problem is strictly
        // convex and its unconstrained minimizer is feasible): the active-set solve is
        // skipped. Otherwise the allocator solves, from its last working set.
        let fast = self.unsaturated();
        let saturated = if fast {
            let mut worst = 0.0f64;
            for ((row, v), w) in self.bn.iter().zip(&self.v).zip(&self.w_v) {
                let bu: f64 = (0..N_INPUTS)
                    .map(|j| {
                        let e = if self.stuck[j].is_some() {
                            1.0
                        } else {
                            self.effectiveness[j]
                        };
                        row[j] * e * self.u_n[j]
                    })
                    .sum();
                worst = worst.max(w * (bu - v).abs());
            }
            worst > UNATTAINED_TOLERANCE
        } else {
            self.solves += 1;
            self.allocator
                .allocate(&self.v, Some(&self.u_prev_n), &mut self.u_n)
                .map_err(|e| e.to_string())?;
            self.allocator
                .unattained()
                .iter()
                .zip(&self.w_v)
                .any(|(e, w)| w * e.abs() > UNATTAINED_TOLERANCE)
        };
        for (((u, n), s), o) in u
            .iter_mut()
            .zip(&self.u_n)
            .zip(&self.scale)
            .zip(&self.u_offset)
        {
            *u = n * s + o;
        }
        if saturated {
            self.frozen_samples += 1;
        } else {
            for ((z, &i), r) in self.z.iter_mut().zip(&INTEGRATED).zip(&self.reference) {
                *z += self.dt * (x[i] - r);
            }
        }
        for r in self.reference.iter_mut() {
            *r *= self.reference_decay;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default servo on the design model, about round Table A.1 limits.
    fn design() -> (LinearModel, ServoDesign) {
        let model = LinearModel::from_toml_str(
            b747_dynamics::calibration::APPENDIX_B_PHYSICAL_ENGINES_TOML,
        )
        .unwrap();
        let limits = EffectorLimits {
            lower: vec![-0.4, -0.35, -0.44, -0.2, -4e6, -4e6, -4e6, -4e6],
            upper: vec![0.3, 0.35, 0.44, 0.05, 8e6, 8e6, 8e6, 8e6],
            rate: vec![
                Some(0.7),
                Some(0.78),
                Some(0.87),
                Some(0.7),
                None,
                None,
                None,
                None,
            ],
            lag: vec![0.05, 0.05, 0.05, 0.05, 1.5, 1.5, 1.5, 1.5],
        };
        let q = [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4];
        let d = ServoDesign::new(&model, &q, &AllocatedSpec::default(), &limits, 0.01).unwrap();
        (model, d)
    }

    /// `[[analyses]]` certify the servo as the gain `P K` of the design model augmented with
    /// the integrators (`LinearModel::with_integrators`): that loop is the one the CARE
    /// designed, so its spectrum is the design's check, and a wrong order of the integrated
    /// states or a missing allocator map would move it.
    #[test]
    fn the_effector_gain_closes_the_designed_loop_on_the_augmented_model() {
        let (model, d) = design();
        let g = d.effector_gain();
        assert_eq!((g.nrows(), g.ncols()), (N_INPUTS, NA));
        let aug = model.with_integrators(&INTEGRATED).unwrap();
        let closed: Mat<f64> = &aug.a + &aug.b * &g;
        let worst = max_real_part(&closed).unwrap();
        assert!(worst < 0.0, "{worst}");
        assert!(
            (worst - d.checked_max_real_part).abs() < 1e-9,
            "{worst} against the design's {}",
            d.checked_max_real_part
        );
        // The same gain on the model without the integrators' rows is another loop.
        let wrong = model
            .with_integrators(&[state::V, state::H, state::PSI])
            .unwrap();
        let other = max_real_part(&(&wrong.a + &wrong.b * &g)).unwrap();
        assert!((other - worst).abs() > 1e-3, "{other} {worst}");
    }

    /// The fast path (`P_n v` inside the bounds) gives the active-set solver's answer, and
    /// a demand beyond the bounds goes to the solver.
    #[test]
    fn the_unsaturated_answer_is_the_wls_optimum() {
        let (_, d) = design();
        let mut law = d.law(AllocationMode::Passive, 0.01);
        law.reset();
        let mut reference = WlsAllocator::new(d.problem.clone());
        for (scale, solves) in [(1e-4, 0), (1e2, 1)] {
            let x: Vec<f64> = (0..N_STATES)
                .map(|i| scale * (0.3 + 0.1 * i as f64))
                .collect();
            let mut u = [0.0; N_INPUTS];
            law.command(0.0, &x, &[0.0; N_INPUTS], &mut u).unwrap();
            let mut u_ref = [0.0; N_INPUTS];
            reference
                .allocate(&law.v, Some(&[0.0; N_INPUTS]), &mut u_ref)
                .unwrap();
            for j in 0..N_INPUTS {
                let want = u_ref[j] * d.scale[j];
                assert!(
                    (u[j] - want).abs() <= 1e-9 * d.scale[j],
                    "scale {scale}, effector {j}: {} vs {want}",
                    u[j]
                );
            }
            assert_eq!(law.solves, solves, "scale {scale}");
        }
        // The oracle's model after a stuck rudder (at 0.001 rad) and a weakened aileron.
        let mut law = d.law(AllocationMode::Oracle, 0.01);
        law.reset();
        let applied = [0.0, 0.0, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0];
        law.isolated(1.0, 2, Some(&ActuatorFaultKind::Stuck), &applied);
        let weak = ActuatorFaultKind::LossOfEffectiveness { eps: 0.5 };
        law.isolated(1.0, 1, Some(&weak), &applied);
        let mut reference = WlsAllocator::new(d.problem.clone());
        let stuck = EffectorState::Stuck {
            position: 0.001 / d.scale[2],
        };
        reference.set_state(2, stuck).unwrap();
        reference
            .set_state(1, EffectorState::Weakened { loss: 0.5 })
            .unwrap();
        let x: Vec<f64> = (0..N_STATES)
            .map(|i| 1e-4 * (0.3 + 0.1 * i as f64))
            .collect();
        let mut u = [0.0; N_INPUTS];
        law.command(0.0, &x, &[0.0; N_INPUTS], &mut u).unwrap();
        let mut u_ref = [0.0; N_INPUTS];
        reference
            .allocate(&law.v, Some(&[0.0; N_INPUTS]), &mut u_ref)
            .unwrap();
        assert_eq!(law.solves, 0, "the fast path");
        for j in 0..N_INPUTS {
            let want = u_ref[j] * d.scale[j];
            assert!(
                (u[j] - want).abs() <= 1e-9 * d.scale[j],
                "effector {j}: {} vs {want}",
                u[j]
            );
        }
    }
}
