//! The thesis's Matlab listing (Appendix B) against Theorem 5 as printed.
//!
//! The listing scales the rudder column by the remaining effectiveness
//! (`Bft(:,3) = B(:,3)*fp`) and its fault LMI uses `(Bft - B)F`, which at fp = 0.9 keeps only
//! a tenth of the rudder column and no other control. Since A0 has two zero eigenvalues (ψ,
//! h) and the altitude is not reached through the rudder, that LMI has no strict margin: the
//! max-margin problem built here (same scaling and objective as the crate's designs) has
//! t* ≈ 0, while Theorem 5 on the same data has t* ≈ 4e-8 (`theorem5_b747.rs`).

use crate::common;

use common::{b747, identity};
use faer::{Mat, Side};
use lmi_synthesis::{BlockMatrix, LinExpr, MatExpr, SdpProblem, SdpStatus, SolverOptions};

#[test]
fn the_listings_fault_lmi_has_no_strict_margin() {
    let model = b747();
    let (n, m) = (10, 8);
    let u = model.uncertainty.as_ref().unwrap();
    let (e1, f1, e2, f2) = (
        u.e1.as_ref().unwrap(),
        u.f1.as_ref().unwrap(),
        u.e2.as_ref().unwrap(),
        u.f2.as_ref().unwrap(),
    );
    // T = X_w^(-1/2) from the worst-case ARE (rudder at 10 % effectiveness), as the designs do.
    let mut b_min = model.b.clone();
    for i in 0..n {
        b_min[(i, 2)] *= 0.1;
    }
    let x = riccati::solve_care(
        model.a.as_ref(),
        b_min.as_ref(),
        identity(n).as_ref(),
        identity(m).as_ref(),
    )
    .unwrap()
    .x;
    let evd = x.self_adjoint_eigen(Side::Lower).unwrap();
    let f = |p: f64| {
        let mut out = Mat::<f64>::zeros(n, n);
        for k in 0..n {
            let l = evd.S()[k].powf(p);
            for j in 0..n {
                for i in 0..n {
                    out[(i, j)] += evd.U()[(i, k)] * l * evd.U()[(j, k)];
                }
            }
        }
        out
    };
    let (t, t_inv) = (f(-0.5), f(0.5));
    let a = &t_inv * &model.a * &t;
    let b = &t_inv * &model.b;
    let (e1s, f1s, e2s) = (&t_inv * e1, f1 * &t, &t_inv * e2);
    let qh = t.clone();
    // The listing's fault terms: (Bft - B) = B(:,3)(fp - 1) e3', (Cft - F2) = F2(:,3)(fp - 1) e3'.
    let fp = 0.9;
    let mut bd = Mat::<f64>::zeros(n, m);
    let mut cd = Mat::<f64>::zeros(f2.nrows(), m);
    for i in 0..n {
        bd[(i, 2)] = b[(i, 2)] * (fp - 1.0);
    }
    for i in 0..f2.nrows() {
        cd[(i, 2)] = f2[(i, 2)] * (fp - 1.0);
    }
    let (k1, k2) = (e1.ncols(), e2.ncols());
    let mut p = SdpProblem::new();
    let y = p.symmetric(n);
    let fv = p.full(m, n);
    let s1 = p.diagonal(k1);
    let s2 = p.diagonal(k2);
    let tm = p.scalar();
    let margin = LinExpr::var(tm);
    let common = MatExpr::left_mul(a.as_ref(), &y)
        .unwrap()
        .plus_transpose()
        .unwrap()
        .add(&s1.congruence(e1s.as_ref()).unwrap())
        .unwrap()
        .add(&s2.congruence(e2s.as_ref()).unwrap())
        .unwrap();
    let bf = MatExpr::left_mul(bd.as_ref(), &fv).unwrap();
    let theta = common.add(&bf.plus_transpose().unwrap()).unwrap();
    let mut blk = BlockMatrix::square(&[n, k1, k2, n, m]);
    blk.set(0, 0, theta).unwrap();
    blk.set_sym(1, 0, MatExpr::left_mul(f1s.as_ref(), &y).unwrap())
        .unwrap();
    blk.set_sym(2, 0, MatExpr::left_mul(cd.as_ref(), &fv).unwrap())
        .unwrap();
    blk.set_sym(3, 0, MatExpr::left_mul(qh.as_ref(), &y).unwrap())
        .unwrap();
    blk.set_sym(4, 0, fv.clone()).unwrap();
    blk.set(1, 1, s1.neg()).unwrap();
    blk.set(2, 2, s2.neg()).unwrap();
    blk.set(3, 3, MatExpr::identity(n).neg()).unwrap();
    blk.set(4, 4, MatExpr::identity(m).neg()).unwrap();
    p.lmi_le("listing fault LMI", &blk.build(), &margin)
        .unwrap();
    p.lmi_ge("Y", &y, &margin).unwrap();
    p.lmi_ge("S1", &s1, &margin).unwrap();
    p.lmi_ge("S2", &s2, &margin).unwrap();
    p.maximize(margin.clone()).unwrap();
    // The designs' solve policy (a numerical stall is solved again with the other
    // equilibration), so that the comparison with Theorem 5 is like for like.
    let sol = p.solve_resilient(&SolverOptions::default()).unwrap();
    eprintln!(
        "listing fault LMI: status {}, t* = {:e}",
        sol.status,
        sol.scalar(tm)
    );
    // Measured: solved, t* = -1.0e-9, i.e. zero to solver accuracy: the listing's LMI
    // certifies nothing. Theorem 5's margin on the same data is 4e-8.
    assert_eq!(sol.status, SdpStatus::Solved);
    assert!(sol.scalar(tm) < 1e-9, "t* = {:e}", sol.scalar(tm));
}
