//! The oracle FDI: detection and isolation declared at given times, no residuals.
//!
//! The Monte Carlo of thesis Section 5.4 does not fly a detector: it treats the FDI
//! mechanism's detection-and-isolation delay `t_d` (Definition 5.2) as one of the uncertain
//! parameters and declares the failed actuator found at `t_F + t_d`. [`OracleFdi`] is that
//! mechanism in the [`crate::ClosedLoop`]: each [`Declaration`] becomes a threshold crossing
//! and an isolation verdict at the first sample at or after its time, and the supervisor
//! takes it from there (switching delay, improper switches). Without residuals the gains act
//! on the true state.

use crate::detection::{Detection, DetectorEvents, IsolationVerdict};
use crate::FdiError;
use serde::Serialize;

/// Samples within this of a declaration's time count as at it (sample times are `k dt`,
/// rounded).
pub const TIME_TOLERANCE: f64 = 1e-9;

/// "Actuator `input` is faulty", declared at `time` with the intensity `eps` (if known).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Declaration {
    /// The actuator found faulty (input index, 0-based).
    pub input: usize,
    /// When detection and isolation are declared, s: the fault time `t_F` plus the
    /// detection-and-isolation delay `t_d` of Definition 5.2.
    pub time: f64,
    /// The loss of effectiveness `ε` in `[0, 1]` the FDI reports, handed to the supervisor's
    /// selection; `None` makes the supervisor assume the worst (`ε = 1`).
    pub eps: Option<f64>,
}

/// Declarations issued in time order as the loop reaches them.
#[derive(Debug, Clone, PartialEq)]
pub struct OracleFdi {
    declarations: Vec<Declaration>,
    next: usize,
}

impl OracleFdi {
    /// Checks each declaration (input of a plant with `inputs` inputs, finite time `>= 0`,
    /// `eps` in `[0, 1]`) and orders them by time.
    pub fn new(mut declarations: Vec<Declaration>, inputs: usize) -> Result<Self, FdiError> {
        for d in &declarations {
            if d.input >= inputs {
                return Err(FdiError::NoSuchInput {
                    input: d.input,
                    inputs,
                });
            }
            if !(d.time.is_finite() && d.time >= 0.0) {
                return Err(FdiError::InvalidParameter {
                    name: "declaration time".into(),
                    value: d.time,
                    reason: "must be a finite time >= 0 s".into(),
                });
            }
            if let Some(e) = d.eps {
                if !(0.0..=1.0).contains(&e) {
                    return Err(FdiError::InvalidParameter {
                        name: "declaration eps".into(),
                        value: e,
                        reason: "a loss of effectiveness is in [0, 1]".into(),
                    });
                }
            }
        }
        declarations.sort_by(|a, b| a.time.total_cmp(&b.time));
        Ok(Self {
            declarations,
            next: 0,
        })
    }

    /// The declarations, in time order.
    pub fn declarations(&self) -> &[Declaration] {
        &self.declarations
    }

    /// Rewinds to the start of a flight: every declaration is due again.
    pub fn reset(&mut self) {
        self.next = 0;
    }

    /// The declarations due at sample `t`, as the detector would report them. A verdict's
    /// `time` is the declared time, not the sample's, so that the supervisor's delays count
    /// from it.
    pub fn update(&mut self, t: f64, events: &mut DetectorEvents) {
        events.detections.clear();
        events.verdicts.clear();
        while let Some(d) = self.declarations.get(self.next) {
            if d.time > t + TIME_TOLERANCE {
                break;
            }
            self.next += 1;
            events.detections.push(Detection {
                input: d.input,
                time: d.time,
                level: 1,
                escalation: false,
            });
            events.verdicts.push(IsolationVerdict {
                input: d.input,
                detect_time: d.time,
                time: d.time,
                level: 1,
                eps: d.eps,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn declarations_come_out_at_the_first_sample_at_or_after_their_time() {
        let mut o = OracleFdi::new(
            vec![
                Declaration {
                    input: 2,
                    time: 0.35,
                    eps: Some(0.5),
                },
                Declaration {
                    input: 1,
                    time: 0.1,
                    eps: None,
                },
            ],
            4,
        )
        .unwrap();
        let mut ev = DetectorEvents::default();
        let mut seen = vec![];
        for k in 0..=50 {
            let t = k as f64 * 0.01;
            o.update(t, &mut ev);
            for v in &ev.verdicts {
                seen.push((k, v.input, v.time));
            }
        }
        // 0.1 is sample 10 (10 * 0.01 = 0.1 to rounding); 0.35 is sample 35.
        assert_eq!(seen, vec![(10, 1, 0.1), (35, 2, 0.35)]);
        o.reset();
        o.update(1.0, &mut ev);
        assert_eq!(ev.verdicts.len(), 2);
        assert!(OracleFdi::new(
            vec![Declaration {
                input: 4,
                time: 0.0,
                eps: None
            }],
            4
        )
        .is_err());
    }
}
