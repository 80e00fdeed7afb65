//! Filling the bank with `riccati` designs, and the eigenvalue check of a gain under faults.
//!
//! Thin adapters: the numerics (CARE, the worst-case ARE of Theorems 2/3 and its sweep) are
//! `riccati`'s; this module only attaches the metadata the supervisor selects on.

use crate::supervisor::{BankedGain, DesignedFor};
use crate::{DesignFailure, FdiError};
use faer::{Mat, MatRef};
use ftc_core::fault::faulty_input_matrix;
use ftc_core::ActuatorFault;
use riccati::SweepOptions;

/// The nominal LQR gain `K_n = -R⁻¹B'X` (thesis (4.3)-(4.4)).
pub fn nominal_gain(
    name: &str,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
) -> Result<BankedGain, FdiError> {
    let sol = riccati::lqr(a, b, q, r).map_err(|e| FdiError::Design {
        name: name.into(),
        source: Box::new(e.into()),
    })?;
    let mut g = BankedGain::new(name, sol.k.as_ref(), vec![], "riccati::lqr (thesis (4.4))");
    g.verified_max_real_part = Some(sol.report.max_closed_loop_real_part);
    Ok(g)
}

/// Theorem 2 (one actuator) or Theorem 3 (several) from `riccati`, verified by its sweep
/// over the fault box; a design whose verification fails is an error.
pub fn reconfigurable_gain(
    name: &str,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    q: MatRef<'_, f64>,
    r: MatRef<'_, f64>,
    faults: &[ActuatorFault],
    sweep: &SweepOptions,
) -> Result<BankedGain, FdiError> {
    let d = riccati::reconfigurable_design(a, b, q, r, faults, sweep).map_err(|e| {
        FdiError::Design {
            name: name.into(),
            source: Box::new(e.into()),
        }
    })?;
    if !d.verification.passed {
        return Err(FdiError::Design {
            name: name.into(),
            source: Box::new(DesignFailure::NotVerified {
                max_real_part: d.verification.max_real_part,
                max_lemma2_eigenvalue: d.verification.max_lemma2_eigenvalue,
            }),
        });
    }
    let theorem = if faults.len() == 1 {
        "Theorem 2"
    } else {
        "Theorem 3"
    };
    let mut g = BankedGain::new(
        name,
        d.k.as_ref(),
        faults
            .iter()
            .map(|f| DesignedFor {
                input: f.input,
                eps_max: f.eps_max,
            })
            .collect(),
        format!("riccati::reconfigurable_design ({theorem})"),
    );
    g.verified_max_real_part = Some(d.verification.max_real_part);
    Ok(g)
}

/// Largest real part of `eig(A + B (I - Σ e_i e_i' ε_i) K)`.
pub fn closed_loop_max_real_part(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    k: MatRef<'_, f64>,
    losses: &[(usize, f64)],
) -> Result<f64, FdiError> {
    let bf = faulty_input_matrix(b, losses);
    let acl: Mat<f64> = a + &bf * k;
    let ev = acl.eigenvalues().map_err(|_| FdiError::NumericalFailure {
        what: "the eigenvalues of A + BK",
    })?;
    Ok(ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max))
}
