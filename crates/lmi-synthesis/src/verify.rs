//! Checks of a design that do not trust the solver: eigenvalues of every LMI block matrix
//! rebuilt with dense arithmetic from the returned variables, and closed-loop spectra over a
//! fault grid and uncertainty samples.

use crate::linalg::{eigenvalues, frobenius, max_real_part, sym_eigenvalues};
use crate::LmiError;
use faer::{Mat, MatRef};
use ftc_core::fault::faulty_input_matrix;
use ftc_core::ActuatorFault;

/// One structured uncertainty `Δ = (Δ1, Δ2)` of the norm-bounded model
/// `A0 + E1 Δ1 F1`, `B0 + E2 Δ2 F2` (square, `k1 x k1` and `k2 x k2`).
///
/// Samples come from the caller (the `lft-uncertainty` sampler and vertex enumerator);
/// `Δ = 0` (the nominal model) is always checked in addition.
#[derive(Debug, Clone, PartialEq)]
pub struct DeltaSample {
    /// `Δ1`, `k1 x k1` (`k1` the columns of `E1`).
    pub delta1: Mat<f64>,
    /// `Δ2`, `k2 x k2` (`k2` the columns of `E2`).
    pub delta2: Mat<f64>,
    /// Where it came from (e.g. "vertex", "random"), for reports.
    pub origin: String,
}

/// Eigenvalue check of one LMI block at the returned point.
#[derive(Debug, Clone, PartialEq)]
pub struct LmiBlockCheck {
    /// Which inequality, e.g. "(4.24) at eps = [0.9]".
    pub name: String,
    /// Order of the block.
    pub size: usize,
    /// `true` for `M ⪯ 0` / `M ≺ 0` blocks, `false` for `M ⪰ 0` / `M ≻ 0` blocks.
    pub negative: bool,
    /// Largest eigenvalue for negative blocks, smallest for positive ones.
    pub extreme_eigenvalue: f64,
    /// Distance to the boundary in the required direction (`-λ_max` or `λ_min`).
    pub margin: f64,
    /// Roundoff allowance `64 · n · ε_mach · ‖M‖_F` for that eigenvalue.
    pub tolerance: f64,
    /// Strict blocks need `margin > tolerance`; non-strict ones `margin > -tolerance`.
    pub strict: bool,
    /// The block satisfies its claim (`margin > tolerance`, or `> -tolerance` when not strict).
    pub holds: bool,
}

impl LmiBlockCheck {
    /// Checks `M ≺ 0` (`negative`) or `M ≻ 0`, strictly or not.
    pub fn of(
        name: impl Into<String>,
        m: MatRef<'_, f64>,
        negative: bool,
        strict: bool,
    ) -> Result<Self, LmiError> {
        let name = name.into();
        let ev = sym_eigenvalues(m, &name)?;
        let n = m.nrows();
        let (extreme, margin) = if negative {
            let l = ev.last().copied().unwrap_or(f64::NAN);
            (l, -l)
        } else {
            let l = ev.first().copied().unwrap_or(f64::NAN);
            (l, l)
        };
        let tolerance = 64.0 * n as f64 * f64::EPSILON * frobenius(m);
        let holds = if strict {
            margin > tolerance
        } else {
            margin > -tolerance
        };
        Ok(Self {
            name,
            size: n,
            negative,
            extreme_eigenvalue: extreme,
            margin,
            tolerance,
            strict,
            holds,
        })
    }
}

/// How many Δ samples the designs draw for their spectrum check (from the
/// `lft-uncertainty` model of the `LinearModel`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DeltaSampling {
    /// Vertices of the scalar-parameter box: all of them when there are at most this many,
    /// otherwise this many with random signs.
    pub vertices: usize,
    /// Uniform draws from the box.
    pub random: usize,
    /// Seed of the ChaCha8 stream (the same seed gives the same samples).
    pub seed: u64,
}

impl Default for DeltaSampling {
    fn default() -> Self {
        Self {
            vertices: 16,
            random: 16,
            seed: 1,
        }
    }
}

/// Δ samples of `model`'s norm-bounded uncertainty (none without one), drawn with
/// `lft-uncertainty`: box vertices (`origin = "vertex"` when all are enumerated,
/// `"random vertex"` otherwise) and uniform draws (`"random"`).
pub fn delta_samples(
    model: &ftc_core::LinearModel,
    sampling: &DeltaSampling,
) -> Result<Vec<DeltaSample>, LmiError> {
    use rand::{Rng, SeedableRng};
    if model.uncertainty.is_none() {
        return Ok(Vec::new());
    }
    let lft_err = |e: lft_uncertainty::LftError| LmiError::Uncertainty(e.to_string());
    let nb = lft_uncertainty::NormBoundedModel::from_linear_model(model).map_err(lft_err)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(sampling.seed);
    let mut out = Vec::new();
    let k = nb.n_scalar_parameters();
    if k < 63 && (1usize << k) <= sampling.vertices {
        for v in nb.scalar_vertices(sampling.vertices).map_err(lft_err)? {
            out.push(DeltaSample {
                delta1: nb.delta1().scalar_delta(&v.delta1).map_err(lft_err)?,
                delta2: nb.delta2().scalar_delta(&v.delta2).map_err(lft_err)?,
                origin: "vertex".into(),
            });
        }
    } else {
        let k1 = nb.delta1().n_scalar_parameters();
        let k2 = nb.delta2().n_scalar_parameters();
        for _ in 0..sampling.vertices {
            let mut sign = || if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            let s1: Vec<f64> = (0..k1).map(|_| sign()).collect();
            let s2: Vec<f64> = (0..k2).map(|_| sign()).collect();
            out.push(DeltaSample {
                delta1: nb.delta1().scalar_delta(&s1).map_err(lft_err)?,
                delta2: nb.delta2().scalar_delta(&s2).map_err(lft_err)?,
                origin: "random vertex".into(),
            });
        }
    }
    for _ in 0..sampling.random {
        let s = nb.sample(&mut rng).map_err(lft_err)?;
        out.push(DeltaSample {
            delta1: s.delta1,
            delta2: s.delta2,
            origin: "random".into(),
        });
    }
    Ok(out)
}

/// The closed-loop spectrum over a fault grid and uncertainty samples.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectrumCheck {
    /// Points per faulty actuator on `[0, ε_max]` (ends included).
    pub fault_grid_points: usize,
    /// Models checked: Δ cases (`Δ = 0` included) for norm-bounded designs, polytope
    /// vertices for polytopic ones.
    pub model_cases: usize,
    /// Of which from the caller's Δ sampler (vertices and random draws of the Δ box).
    pub model_cases_from_sampler: usize,
    /// Closed loops checked: fault grid points times model cases.
    pub cases: usize,
    /// Largest real part of the closed-loop eigenvalues over all cases (1/s).
    pub max_real_part: f64,
    /// The `ε` (one per faulty actuator) of the worst case.
    pub worst_eps: Vec<f64>,
    /// Index of the worst model: for Δ cases 0 is `Δ = 0` and `k` is sample `k - 1`; for a
    /// polytope the vertex index.
    pub worst_model_case: usize,
    /// `max_real_part < 0`: every case checked is stable.
    pub stable: bool,
    /// The closed-loop eigenvalues of the first model case (`Δ = 0`, or the first vertex) at
    /// every point of the fault grid: `(ε, eigenvalues)`. Thesis Figure 4.4 plots these.
    pub first_model_spectra: Vec<(Vec<f64>, Vec<faer::c64>)>,
}

/// The tensor grid over `Π [0, ε_i,max]` with `points` values per actuator (ends included).
pub(crate) fn fault_grid(faults: &[ActuatorFault], points: usize) -> Vec<Vec<f64>> {
    let points = points.max(2);
    let total = points.pow(faults.len() as u32);
    (0..total)
        .map(|mut index| {
            faults
                .iter()
                .map(|f| {
                    let step = index % points;
                    index /= points;
                    f.eps_max * step as f64 / (points - 1) as f64
                })
                .collect()
        })
        .collect()
}

/// The `2^k` corners of the fault box (duplicates removed when some `ε_max = 0`).
pub(crate) fn fault_vertices(faults: &[ActuatorFault]) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = Vec::new();
    for mask in 0..(1usize << faults.len()) {
        let v: Vec<f64> = faults
            .iter()
            .enumerate()
            .map(|(k, f)| if mask >> k & 1 == 1 { f.eps_max } else { 0.0 })
            .collect();
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

pub(crate) fn losses(faults: &[ActuatorFault], eps: &[f64]) -> Vec<(usize, f64)> {
    faults.iter().zip(eps).map(|(f, &e)| (f.input, e)).collect()
}

/// The uncertain plant matrices `(A(Δ), B(Δ))` for a sample (`None`: `Δ = 0`).
pub(crate) fn perturbed(
    model: &ftc_core::LinearModel,
    sample: Option<&DeltaSample>,
) -> (Mat<f64>, Mat<f64>) {
    let mut a = model.a.clone();
    let mut b = model.b.clone();
    if let (Some(s), Some(u)) = (sample, &model.uncertainty) {
        if let (Some(e1), Some(f1)) = (&u.e1, &u.f1) {
            a += e1 * &s.delta1 * f1;
        }
        if let (Some(e2), Some(f2)) = (&u.e2, &u.f2) {
            b += e2 * &s.delta2 * f2;
        }
    }
    (a, b)
}

/// Checks the shapes of the caller's Δ samples against the model.
pub(crate) fn check_samples(
    model: &ftc_core::LinearModel,
    samples: &[DeltaSample],
) -> Result<(), LmiError> {
    let (k1, k2) = match &model.uncertainty {
        None => (0, 0),
        Some(u) => (
            u.e1.as_ref().map_or(0, |e| e.ncols()),
            u.e2.as_ref().map_or(0, |e| e.ncols()),
        ),
    };
    for (index, s) in samples.iter().enumerate() {
        for (which, d, k) in [(1, &s.delta1, k1), (2, &s.delta2, k2)] {
            if d.nrows() != k || d.ncols() != k {
                return Err(LmiError::SampleShape {
                    index,
                    which,
                    rows: d.nrows(),
                    cols: d.ncols(),
                    expected: k,
                });
            }
        }
    }
    Ok(())
}

/// Largest number of closed-loop cases a spectrum check will test.
pub(crate) const MAX_SPECTRUM_CASES: usize = 200_000;

/// Refuses grids that would take too long (and cannot overflow).
pub(crate) fn check_sweep_size(
    faults: usize,
    grid_points: usize,
    models: usize,
) -> Result<(), LmiError> {
    let cases = (grid_points.max(2) as u128)
        .checked_pow(faults as u32)
        .and_then(|c| c.checked_mul(models as u128))
        .unwrap_or(u128::MAX);
    if cases > MAX_SPECTRUM_CASES as u128 {
        return Err(LmiError::SweepTooLarge {
            cases,
            max: MAX_SPECTRUM_CASES,
        });
    }
    Ok(())
}

/// `max Re eig(A(Δ) + B(Δ)(I - Σ e_i e_i' ε_i) K)` over the grid and samples.
pub(crate) fn closed_loop_spectrum(
    model: &ftc_core::LinearModel,
    k: MatRef<'_, f64>,
    faults: &[ActuatorFault],
    grid_points: usize,
    samples: &[DeltaSample],
) -> Result<SpectrumCheck, LmiError> {
    check_sweep_size(faults.len(), grid_points, samples.len() + 1)?;
    let grid = fault_grid(faults, grid_points);
    let mut out = SpectrumCheck {
        fault_grid_points: grid_points.max(2),
        model_cases: samples.len() + 1,
        model_cases_from_sampler: samples.len(),
        cases: 0,
        max_real_part: f64::NEG_INFINITY,
        worst_eps: vec![],
        worst_model_case: 0,
        stable: false,
        first_model_spectra: vec![],
    };
    let cases = std::iter::once(None).chain(samples.iter().map(Some));
    for (d_index, sample) in cases.enumerate() {
        let (a, b) = perturbed(model, sample);
        for eps in &grid {
            let bf = faulty_input_matrix(b.as_ref(), &losses(faults, eps));
            let acl = &a + &bf * k;
            let ev = eigenvalues(acl.as_ref(), "closed loop")?;
            let re = max_real_part(&ev);
            out.cases += 1;
            if re > out.max_real_part {
                out.max_real_part = re;
                out.worst_eps = eps.clone();
                out.worst_model_case = d_index;
            }
            if d_index == 0 {
                out.first_model_spectra.push((eps.clone(), ev));
            }
        }
    }
    out.stable = out.max_real_part < 0.0;
    Ok(out)
}

/// The smallest margin over the blocks, and whether every block holds.
pub(crate) fn summarize(blocks: &[LmiBlockCheck]) -> (f64, bool) {
    let min = blocks
        .iter()
        .map(|b| b.margin)
        .fold(f64::INFINITY, f64::min);
    (min, blocks.iter().all(|b| b.holds))
}

/// What the certificate `X = Y⁻¹` of a stabilizing design bounds: the LQ cost from `x0`,
/// `x0' Y⁻¹ x0`, or for every unit initial state, `λ_max(Y⁻¹) = 1 / λ_min(Y)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CertificateBound {
    /// The bound: `x0' Y⁻¹ x0`, or `λ_max(Y⁻¹)` without `x0`.
    pub value: f64,
    /// `"x0'Y^-1x0"` or `"lambda_max(Y^-1)"`.
    pub kind: &'static str,
}

/// The cost bound of certificate `y` (symmetric positive definite) from `x0`, or over
/// every unit initial state without one.
pub fn certificate_bound(
    y: MatRef<'_, f64>,
    x0: Option<&[f64]>,
) -> Result<CertificateBound, LmiError> {
    let n = y.nrows();
    match x0 {
        Some(x0) => {
            if x0.len() != n {
                return Err(LmiError::InitialStateLength {
                    expected: n,
                    found: x0.len(),
                });
            }
            let yinv = crate::linalg::inverse(y);
            let value = (0..n)
                .map(|i| (0..n).map(|j| x0[i] * yinv[(i, j)] * x0[j]).sum::<f64>())
                .sum();
            Ok(CertificateBound {
                value,
                kind: "x0'Y^-1x0",
            })
        }
        None => {
            let ev = sym_eigenvalues(y, "Y")?;
            Ok(CertificateBound {
                value: 1.0 / ev[0],
                kind: "lambda_max(Y^-1)",
            })
        }
    }
}
