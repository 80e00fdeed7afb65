//! Closed-loop spectra over a fault grid: what a design's verification computes and the
//! eigenvalue map (thesis Figure 4.4) draws.

use serde::Serialize;

/// The closed-loop poles at one point of the fault grid.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpectrumPoint {
    /// The loss of effectiveness of each faulty actuator.
    pub eps: Vec<f64>,
    /// The poles, `[re, im]`.
    pub poles: Vec<[f64; 2]>,
}
