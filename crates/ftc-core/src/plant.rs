//! The seam between a simulated aircraft and everything that flies it.
//!
//! A [`Plant`] is `xdot = f(t, x, u)`: the linear Appendix B model and the nonlinear B747 of
//! `b747-dynamics` both implement it, so the closed loop of `fdi-observer` and the campaigns
//! of `montecarlo` run either one through the same code.

use crate::model::LinearModel;

/// A continuous-time system `xdot = f(t, x, u)` with a fixed number of states and inputs.
///
/// `derivative` is called millions of times in a campaign, so it writes into a caller-owned
/// slice instead of allocating. Implementations may assume `x.len() == state_dim()`,
/// `u.len() == input_dim()` and `xdot.len() == state_dim()`; callers check that once, up front.
pub trait Plant: Send + Sync {
    /// Number of states `n`.
    fn state_dim(&self) -> usize;
    /// Number of inputs `m`.
    fn input_dim(&self) -> usize;
    /// Writes `f(t, x, u)` into `xdot`.
    fn derivative(&self, t: f64, x: &[f64], u: &[f64], xdot: &mut [f64]);
}

impl Plant for LinearModel {
    fn state_dim(&self) -> usize {
        self.a.nrows()
    }

    fn input_dim(&self) -> usize {
        self.b.ncols()
    }

    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], xdot: &mut [f64]) {
        for (i, out) in xdot.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (j, xj) in x.iter().enumerate() {
                acc += self.a[(i, j)] * xj;
            }
            for (j, uj) in u.iter().enumerate() {
                acc += self.b[(i, j)] * uj;
            }
            *out = acc;
        }
    }
}

#[cfg(all(test, feature = "toml"))]
mod tests {
    use super::*;

    #[test]
    fn linear_model_derivative_is_ax_plus_bu() {
        let model = LinearModel::from_toml_str(
            r#"
name = "t"
states = [{ name = "x", unit = "m" }, { name = "v", unit = "m/s" }]
inputs = [{ name = "f", unit = "N" }]
[nominal]
A = [[0.0, 1.0], [-2.0, -3.0]]
B = [[0.0], [4.0]]
"#,
        )
        .unwrap();
        let mut xdot = [0.0; 2];
        model.derivative(0.0, &[1.0, 2.0], &[0.5], &mut xdot);
        assert_eq!(xdot, [2.0, -2.0 - 6.0 + 2.0]);
        assert_eq!((model.state_dim(), model.input_dim()), (2, 1));
    }
}
