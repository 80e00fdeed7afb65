//! Time-scheduled actuator faults at the plant input (thesis Section 3.1.2 and (3.2)).
//!
//! The design-time fault model of [`crate::fault`] says *how bad* a fault may get; this module
//! says *what happens in flight*: from `start_time` on, the commanded input `u_i` of one
//! actuator is replaced by a faulty `u_F,i`. Several faults, on different actuators and at
//! different times, are one [`FaultSchedule`]. The linear closed loop of `fdi-observer` and
//! the nonlinear B747 of `b747-dynamics` both apply faults through this type, so a scenario
//! means the same thing on either plant.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What a failed actuator does from its fault's start time `t_F` on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ActuatorFaultKind {
    /// Loss of effectiveness (3.2): `u_F = (1 - eps) u`, `eps` in `[0, 1]`.
    LossOfEffectiveness {
        /// Fraction of effectiveness lost, `0` healthy, `1` no effect at all.
        eps: f64,
    },
    /// Abrupt fault of Section 3.1.2: `u_F(t) = u(t) - eps u(t_F)`, `eps` in `[-1, 1]`.
    Abrupt {
        /// Fraction of the onset command `u(t_F)` removed, in `[-1, 1]`.
        eps: f64,
    },
    /// The surface freezes where it was at `t_F`: `u_F(t) = u(t_F)`.
    Stuck,
    /// Incipient fault (a slow leak): `u_F(t) = u(t) + rate (t - t_F)`, `rate` in input units
    /// per second. (The thesis writes the slope as `u(t_F)/t_F`; a rate given directly does not
    /// depend on when the fault happens to start.)
    Drift {
        /// Slope of the added offset, input units per second (rad/s for a surface).
        rate: f64,
    },
    /// Hard-over: the surface runs to `position` and stays there.
    HardOver {
        /// Where the surface goes, in input units (rad for a surface).
        position: f64,
    },
}

/// One actuator fault with its onset.
///
/// In TOML: `input = 2`, `start_time = 35.0`, `kind = "loss_of_effectiveness"`, `eps = 0.2`.
/// (serde cannot deny unknown keys through a flattened enum; scenario loaders that need that
/// check the keys of this table themselves.)
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ScheduledFault {
    /// Index of the input it acts on, 0-based.
    pub input: usize,
    /// Onset `t_F` in seconds.
    pub start_time: f64,
    /// What the actuator does from then on.
    #[serde(flatten)]
    pub kind: ActuatorFaultKind,
}

/// Why a fault schedule cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ScheduleError {
    /// A fault names an input the plant does not have.
    #[error("fault {index}: input {input} does not exist, the plant has {inputs} inputs (0-based index)")]
    NoSuchInput {
        /// 0-based position of the fault in the schedule.
        index: usize,
        /// 0-based input it names.
        input: usize,
        /// Inputs of the plant.
        inputs: usize,
    },
    /// A fault parameter is outside its range (`eps` of a loss in `[0, 1]`, of an abrupt
    /// fault in `[-1, 1]`).
    #[error("fault {index}: {what} = {value} must be in [{min}, {max}]")]
    OutOfRange {
        /// 0-based position of the fault in the schedule.
        index: usize,
        /// The parameter's key.
        what: &'static str,
        /// The value given.
        value: f64,
        /// Smallest value allowed.
        min: f64,
        /// Largest value allowed.
        max: f64,
    },
    /// A start time, rate or position is NaN or infinite.
    #[error("fault {index}: {what} = {value} is not a finite number")]
    NotFinite {
        /// 0-based position of the fault in the schedule.
        index: usize,
        /// The key (`start_time`, `rate` or `position`).
        what: &'static str,
        /// The value given.
        value: f64,
    },
    /// Two faults act on one input (one fault per actuator is allowed).
    #[error("faults {first} and {second} both act on input {input} and overlap in time; give one fault per actuator")]
    Overlap {
        /// 0-based position of the earlier fault.
        first: usize,
        /// 0-based position of the later fault.
        second: usize,
        /// The 0-based input both act on.
        input: usize,
    },
}

/// The faults of one flight, checked, with the memory that `Stuck` and `Abrupt` need
/// (the input value at onset).
#[derive(Debug, Clone, PartialEq)]
pub struct FaultSchedule {
    faults: Vec<ScheduledFault>,
    /// `u_i(t_F)` per fault, captured the first time `apply` sees `t >= t_F`.
    onset_value: Vec<Option<f64>>,
}

impl FaultSchedule {
    /// Checks every fault against a plant with `inputs` inputs.
    pub fn new(faults: Vec<ScheduledFault>, inputs: usize) -> Result<Self, ScheduleError> {
        for (index, f) in faults.iter().enumerate() {
            if f.input >= inputs {
                return Err(ScheduleError::NoSuchInput {
                    index,
                    input: f.input,
                    inputs,
                });
            }
            let finite = |what, value: f64| {
                if value.is_finite() {
                    Ok(())
                } else {
                    Err(ScheduleError::NotFinite { index, what, value })
                }
            };
            let range = |what, value: f64, min: f64, max: f64| {
                if (min..=max).contains(&value) {
                    Ok(())
                } else {
                    Err(ScheduleError::OutOfRange {
                        index,
                        what,
                        value,
                        min,
                        max,
                    })
                }
            };
            finite("start_time", f.start_time)?;
            match f.kind {
                ActuatorFaultKind::LossOfEffectiveness { eps } => range("eps", eps, 0.0, 1.0)?,
                ActuatorFaultKind::Abrupt { eps } => range("eps", eps, -1.0, 1.0)?,
                ActuatorFaultKind::Stuck => {}
                ActuatorFaultKind::Drift { rate } => finite("rate", rate)?,
                ActuatorFaultKind::HardOver { position } => finite("position", position)?,
            }
            if let Some(first) = faults[..index].iter().position(|g| g.input == f.input) {
                return Err(ScheduleError::Overlap {
                    first,
                    second: index,
                    input: f.input,
                });
            }
        }
        let onset_value = vec![None; faults.len()];
        Ok(Self {
            faults,
            onset_value,
        })
    }

    /// No faults at all.
    pub fn healthy() -> Self {
        Self {
            faults: Vec::new(),
            onset_value: Vec::new(),
        }
    }

    /// The faults, in the order given.
    pub fn faults(&self) -> &[ScheduledFault] {
        &self.faults
    }

    /// Forgets the captured onset values, so the schedule can fly again from `t = 0`.
    pub fn reset(&mut self) {
        self.onset_value.iter_mut().for_each(|v| *v = None);
    }

    /// Overwrites `u` (the commanded inputs at time `t`) with what the actuators deliver.
    ///
    /// Call it with non-decreasing `t`: the first call at or after a fault's onset records
    /// `u_i(t_F)` for `Stuck` and `Abrupt`.
    pub fn apply(&mut self, t: f64, u: &mut [f64]) {
        for (f, onset) in self.faults.iter().zip(self.onset_value.iter_mut()) {
            if t < f.start_time || f.input >= u.len() {
                continue;
            }
            let commanded = u[f.input];
            let at_onset = *onset.get_or_insert(commanded);
            u[f.input] = match f.kind {
                ActuatorFaultKind::LossOfEffectiveness { eps } => (1.0 - eps) * commanded,
                ActuatorFaultKind::Abrupt { eps } => commanded - eps * at_onset,
                ActuatorFaultKind::Stuck => at_onset,
                ActuatorFaultKind::Drift { rate } => commanded + rate * (t - f.start_time),
                ActuatorFaultKind::HardOver { position } => position,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fault(input: usize, start_time: f64, kind: ActuatorFaultKind) -> ScheduledFault {
        ScheduledFault {
            input,
            start_time,
            kind,
        }
    }

    #[test]
    fn each_kind_changes_only_its_input_after_onset() {
        let mut s = FaultSchedule::new(
            vec![
                fault(0, 1.0, ActuatorFaultKind::LossOfEffectiveness { eps: 0.25 }),
                fault(1, 1.0, ActuatorFaultKind::Stuck),
                fault(2, 1.0, ActuatorFaultKind::Drift { rate: 0.5 }),
                fault(3, 1.0, ActuatorFaultKind::HardOver { position: -0.3 }),
                fault(4, 1.0, ActuatorFaultKind::Abrupt { eps: 0.5 }),
            ],
            6,
        )
        .unwrap();
        let mut u = [2.0; 6];
        s.apply(0.5, &mut u);
        assert_eq!(u, [2.0; 6]);
        let mut u = [2.0; 6];
        s.apply(1.0, &mut u);
        assert_eq!(u, [1.5, 2.0, 2.0, -0.3, 1.0, 2.0]);
        let mut u = [4.0; 6];
        s.apply(3.0, &mut u);
        assert_eq!(u, [3.0, 2.0, 5.0, -0.3, 3.0, 4.0]);
        s.reset();
        let mut u = [4.0; 6];
        s.apply(3.0, &mut u);
        assert_eq!(u[1], 4.0);
    }

    #[test]
    fn bad_schedules_name_the_fault_and_the_number() {
        let e = FaultSchedule::new(
            vec![fault(
                2,
                0.0,
                ActuatorFaultKind::LossOfEffectiveness { eps: 1.4 },
            )],
            8,
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "fault 0: eps = 1.4 must be in [0, 1]");
        let e = FaultSchedule::new(vec![fault(8, 0.0, ActuatorFaultKind::Stuck)], 8).unwrap_err();
        assert!(e
            .to_string()
            .contains("input 8 does not exist, the plant has 8 inputs"));
        let e = FaultSchedule::new(
            vec![
                fault(1, 0.0, ActuatorFaultKind::Stuck),
                fault(1, 5.0, ActuatorFaultKind::Stuck),
            ],
            8,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            ScheduleError::Overlap {
                first: 0,
                second: 1,
                input: 1
            }
        ));
    }

    #[cfg(feature = "toml")]
    #[test]
    fn schedules_read_from_toml() {
        #[derive(Deserialize)]
        struct File {
            fault: Vec<ScheduledFault>,
        }
        let f: File = toml::from_str(
            r#"
[[fault]]
input = 2
start_time = 35.0
kind = "loss_of_effectiveness"
eps = 0.2
[[fault]]
input = 1
start_time = 150.0
kind = "stuck"
"#,
        )
        .unwrap();
        assert_eq!(
            f.fault[0].kind,
            ActuatorFaultKind::LossOfEffectiveness { eps: 0.2 }
        );
        assert_eq!(f.fault[1].kind, ActuatorFaultKind::Stuck);
    }
}
