//! The bank of controllers and the switching supervisor of thesis Section 4.2.
//!
//! A [`ControllerBank`] holds state-feedback gains `u = K x`, each with what it was designed
//! for ([`BankedGain::designed_for`]: the actuators and the worst loss `ε_max` of each; empty
//! for the nominal controller). Gains come from anywhere: [`crate::design`] builds them with
//! `riccati` (LQR, Theorems 2/3), an LMI design plugs in through [`BankedGain::new`].
//!
//! The [`Supervisor`] turns isolation verdicts into switches:
//! - a verdict reaches it `detection_delay` seconds after the detector issued it (an extra
//!   detection-and-isolation time delay, Definition 5.2, on top of the detector's own);
//! - it keeps, per actuator, the largest estimate heard so far and selects the gain whose
//!   design covers every faulty actuator at the smallest bank level at or above its
//!   estimate ([`ControllerBank::select`]);
//! - the switch takes effect `switching_delay` seconds after the verdict reached it (`S_d`,
//!   Definition 5.4), at the first sample at or after that time, and never sooner than
//!   `min_dwell` after the previous switch (Assumption 5.1);
//! - [`SupervisorConfig::fixed_target`] replaces the selection by one named controller, the
//!   reading of the Monte Carlo of Section 5.5, where every fault level is flown with every
//!   controller of the bank;
//! - [`ImproperSwitch`] entries replace the target of chosen switches by another controller
//!   (Definition 5.3), for robustness studies;
//! - it never returns to a less capable controller by itself: the controller stays until
//!   [`Supervisor::reset`] (Remark 4.1).

use crate::detection::IsolationVerdict;
use crate::linalg::Dense;
use crate::FdiError;
use faer::{Mat, MatRef};
use serde::Serialize;
use std::collections::VecDeque;

/// One actuator a gain was designed to tolerate, and the worst loss it was designed for.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DesignedFor {
    /// The actuator (input index, 0-based).
    pub input: usize,
    /// The largest loss of effectiveness `ε_imax` in `[0, 1]` the gain was designed for on
    /// it (Theorems 2/3: every `ε_i` in `[0, ε_imax]`).
    pub eps_max: f64,
}

/// A gain `K` (`m x n`, `u = K x`) with its design metadata.
#[derive(Debug, Clone, PartialEq)]
pub struct BankedGain {
    /// Unique name in the bank (the scenario's `controllers.bank` name).
    pub name: String,
    /// The gain `K`, `m x n` (inputs x states), `u = K x`.
    pub k: Mat<f64>,
    /// Empty for a nominal controller.
    pub designed_for: Vec<DesignedFor>,
    /// Who made it and how ("riccati::lqr", "Theorem 2", "lmi-synthesis Theorem 5", ...).
    pub origin: String,
    /// Largest closed-loop real part its designer verified (over its fault box), if known.
    pub verified_max_real_part: Option<f64>,
}

impl BankedGain {
    /// A gain from any source. `designed_for` may be empty (nominal).
    pub fn new(
        name: impl Into<String>,
        k: MatRef<'_, f64>,
        designed_for: Vec<DesignedFor>,
        origin: impl Into<String>,
    ) -> Self {
        Self {
            name: name.into(),
            k: k.to_owned(),
            designed_for,
            origin: origin.into(),
            verified_max_real_part: None,
        }
    }

    /// The level this gain was designed for on `input` (`None`: not designed for it).
    pub fn level_for(&self, input: usize) -> Option<f64> {
        self.designed_for
            .iter()
            .find(|d| d.input == input)
            .map(|d| d.eps_max)
    }
}

/// Which gain [`ControllerBank::select`] chose, and whether it covers the estimates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Selection {
    /// The chosen gain's index in the bank.
    pub index: usize,
    /// False when no gain's design covers every estimate (best effort chosen).
    pub covered: bool,
}

/// The bank `𝒦` of Section 4.2: a nominal gain and fault-specific gains.
#[derive(Debug, Clone)]
pub struct ControllerBank {
    gains: Vec<BankedGain>,
    dense: Vec<Dense>,
    nominal: usize,
    n: usize,
    m: usize,
}

impl ControllerBank {
    /// Checks shapes (`m x n` each), finiteness, unique names, levels in `[0, 1]`, and that
    /// exactly one gain is nominal (empty `designed_for`).
    pub fn new(gains: Vec<BankedGain>, n: usize, m: usize) -> Result<Self, FdiError> {
        if gains.is_empty() {
            return Err(FdiError::Bank("the controller bank is empty".into()));
        }
        let mut nominal: Option<usize> = None;
        for (idx, g) in gains.iter().enumerate() {
            if g.k.nrows() != m || g.k.ncols() != n {
                return Err(FdiError::Bank(format!(
                    "gain `{}` is {}x{} but must be {m}x{n} (inputs x states)",
                    g.name,
                    g.k.nrows(),
                    g.k.ncols()
                )));
            }
            for j in 0..n {
                for i in 0..m {
                    if !g.k[(i, j)].is_finite() {
                        return Err(FdiError::Bank(format!(
                            "gain `{}` has a non-finite entry at row {}, column {}",
                            g.name,
                            i + 1,
                            j + 1
                        )));
                    }
                }
            }
            if gains[..idx].iter().any(|o| o.name == g.name) {
                return Err(FdiError::Bank(format!(
                    "gain name `{}` is used twice",
                    g.name
                )));
            }
            for (k, d) in g.designed_for.iter().enumerate() {
                if d.input >= m {
                    return Err(FdiError::Bank(format!(
                        "gain `{}` is designed for input {} but the plant has {m} inputs",
                        g.name, d.input
                    )));
                }
                if !(0.0..=1.0).contains(&d.eps_max) {
                    return Err(FdiError::Bank(format!(
                        "gain `{}`: designed-for loss {} on input {} is outside [0, 1]",
                        g.name, d.eps_max, d.input
                    )));
                }
                if g.designed_for[..k].iter().any(|o| o.input == d.input) {
                    return Err(FdiError::Bank(format!(
                        "gain `{}` lists input {} twice",
                        g.name, d.input
                    )));
                }
            }
            if g.designed_for.is_empty() {
                if let Some(first) = nominal {
                    return Err(FdiError::Bank(format!(
                        "gains `{}` and `{}` are both nominal (no designed-for fault); keep one",
                        gains[first].name, g.name
                    )));
                }
                nominal = Some(idx);
            }
        }
        let nominal = nominal.ok_or_else(|| {
            FdiError::Bank(
                "the bank has no nominal gain (one with no designed-for fault); the loop starts with it"
                    .into(),
            )
        })?;
        let dense = gains
            .iter()
            .map(|g| Dense::from_faer(g.k.as_ref()))
            .collect();
        Ok(Self {
            gains,
            dense,
            nominal,
            n,
            m,
        })
    }

    /// The gains, in bank order (the order indices refer to).
    pub fn gains(&self) -> &[BankedGain] {
        &self.gains
    }

    /// Index of the nominal gain (the one with no designed-for fault), which the loop
    /// starts with.
    pub fn nominal(&self) -> usize {
        self.nominal
    }

    /// Number of gains.
    pub fn len(&self) -> usize {
        self.gains.len()
    }

    /// Always false for a bank [`Self::new`] accepted (it has a nominal gain).
    pub fn is_empty(&self) -> bool {
        self.gains.is_empty()
    }

    /// `(n, m)`: the states and inputs every gain is sized for.
    pub fn dims(&self) -> (usize, usize) {
        (self.n, self.m)
    }

    /// The index of the gain called `name` (exact match), if any.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.gains.iter().position(|g| g.name == name)
    }

    pub(crate) fn dense(&self, index: usize) -> &Dense {
        &self.dense[index]
    }

    /// The gain designed for the smallest bank level at or above each estimated fault.
    ///
    /// `estimates` are `(input, ε̂)` of the actuators found faulty. Candidates are gains whose
    /// design includes every faulty actuator with `ε_max >= ε̂` (a design for more actuators
    /// also covers, since its fault box contains `ε = 0` for the others). Among them: fewest
    /// designed-for actuators, then smallest total level, then bank order. If none covers,
    /// the best effort is the gain covering the most faulty actuators with the largest
    /// levels on them, and `covered` is false. No estimates: the nominal gain.
    ///
    /// `tolerance` lets a level count as "at or above" an estimate that exceeds it by at most
    /// that much (estimation error: a true 80 % fault estimated as 0.8004 should get the
    /// 80 % gain, not the 100 % one).
    pub fn select(&self, estimates: &[(usize, f64)], tolerance: f64) -> Selection {
        if estimates.is_empty() {
            return Selection {
                index: self.nominal,
                covered: true,
            };
        }
        let tol = tolerance.max(0.0) + 1e-9;
        let covering = self
            .gains
            .iter()
            .enumerate()
            .filter(|(_, g)| {
                estimates
                    .iter()
                    .all(|&(i, e)| g.level_for(i).is_some_and(|l| l + tol >= e))
            })
            .min_by(|(ia, a), (ib, b)| {
                let key = |g: &BankedGain| {
                    (
                        g.designed_for.len(),
                        estimates
                            .iter()
                            .map(|&(i, _)| g.level_for(i).unwrap_or(0.0))
                            .sum::<f64>(),
                        g.designed_for.iter().map(|d| d.eps_max).sum::<f64>(),
                    )
                };
                let (ka, kb) = (key(a), key(b));
                ka.0.cmp(&kb.0)
                    .then(ka.1.total_cmp(&kb.1))
                    .then(ka.2.total_cmp(&kb.2))
                    .then(ia.cmp(ib))
            });
        if let Some((index, _)) = covering {
            return Selection {
                index,
                covered: true,
            };
        }
        let best = self
            .gains
            .iter()
            .enumerate()
            .filter(|(_, g)| !g.designed_for.is_empty())
            .max_by(|(ia, a), (ib, b)| {
                let key = |g: &BankedGain| {
                    let hits = estimates
                        .iter()
                        .filter(|&&(i, _)| g.level_for(i).is_some())
                        .count();
                    let level: f64 = estimates
                        .iter()
                        .map(|&(i, _)| g.level_for(i).unwrap_or(0.0))
                        .sum();
                    (hits, level)
                };
                let (ka, kb) = (key(a), key(b));
                ka.0.cmp(&kb.0).then(ka.1.total_cmp(&kb.1)).then(ib.cmp(ia))
            })
            .filter(|(_, g)| estimates.iter().any(|&(i, _)| g.level_for(i).is_some()))
            .map(|(i, _)| i)
            .unwrap_or(self.nominal);
        Selection {
            index: best,
            covered: false,
        }
    }
}

/// An injected improper switch (Definition 5.3): the `switch_index`-th switch (0-based) goes
/// to `controller` (a bank index) instead of the one the logic chose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImproperSwitch {
    /// Which switch the logic schedules (0 = the first), counting every change of its
    /// target.
    pub switch_index: usize,
    /// The bank index that switch goes to.
    pub controller: usize,
}

/// Delays, dwell time and injected switching errors.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct SupervisorConfig {
    /// Extra detection-and-isolation delay `T_d` (s), Definition 5.2.
    pub detection_delay: f64,
    /// Switching delay `S_d` (s), Definition 5.4.
    pub switching_delay: f64,
    /// Minimum time between two switches (s), Assumption 5.1.
    pub min_dwell: f64,
    /// Estimation-error allowance of [`ControllerBank::select`].
    pub level_tolerance: f64,
    /// Switches to misroute (Definition 5.3).
    pub improper: Vec<ImproperSwitch>,
    /// The controller (bank index) every decision goes to instead of
    /// [`ControllerBank::select`]'s choice. The first verdict always makes a decision, even
    /// when the target is the gain in the loop, so that an [`ImproperSwitch`] can misroute
    /// it (the Monte Carlo of Section 5.5 flies a cell's controller, the nominal one
    /// included, and switches improperly with a given probability).
    pub fixed_target: Option<usize>,
    /// Gains for actuators the residuals cannot tell apart: once a verdict names one of a
    /// group's `inputs`, decisions go to its `controller` instead of the selection or
    /// [`Self::fixed_target`] (the first group that matches, in order).
    pub group_targets: Vec<GroupTarget>,
}

/// A gain designed for a group of actuators whose B columns are nearly parallel (the
/// elevator and the stabilizer of Appendix B): a verdict on any of them may be a fault on
/// either, so the supervisor switches to a gain that tolerates both.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupTarget {
    /// The group's actuators (input indices, 0-based).
    pub inputs: Vec<usize>,
    /// The bank index of the gain designed for all of them.
    pub controller: usize,
}

/// Sample times are `k dt`, rounded: a time within this of a sample counts as at it.
pub const TIME_TOLERANCE: f64 = 1e-9;

/// A switch that took effect.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SwitchEvent {
    /// When the new gain entered the loop.
    pub time: f64,
    /// When the supervisor decided (verdict time + detection delay).
    pub decided_at: f64,
    /// Bank index of the gain that left the loop.
    pub from: usize,
    /// Bank index of the gain that entered it.
    pub to: usize,
    /// What the logic chose (differs from `to` for an injected improper switch).
    pub intended: usize,
    /// Whether the logic's choice covers every estimated fault ([`Selection::covered`];
    /// always true with [`SupervisorConfig::fixed_target`]).
    pub covered: bool,
}

/// Section 4.2's switching logic with the delays of Section 5.4.
#[derive(Debug, Clone)]
pub struct Supervisor {
    config: SupervisorConfig,
    active: usize,
    /// What the logic last commanded (differs from `active` after an improper switch).
    commanded: usize,
    nominal: usize,
    bank_len: usize,
    /// Largest estimate per faulty input, in the order they were found.
    known: Vec<(usize, f64)>,
    inbox: VecDeque<(f64, IsolationVerdict)>,
    /// (effective time, target, intended, decided_at, covered)
    pending: Option<(f64, usize, usize, f64, bool)>,
    last_switch: Option<f64>,
    switches_scheduled: usize,
}

impl Supervisor {
    /// Checks the delays, dwell and tolerance (finite, `>= 0`) and that every bank index of
    /// `config` exists in `bank`; starts on the nominal gain with no fault known.
    pub fn new(bank: &ControllerBank, config: SupervisorConfig) -> Result<Self, FdiError> {
        for (name, v) in [
            ("detection_delay", config.detection_delay),
            ("switching_delay", config.switching_delay),
            ("min_dwell", config.min_dwell),
            ("level_tolerance", config.level_tolerance),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(FdiError::InvalidParameter {
                    name: name.into(),
                    value: v,
                    reason: "must be a finite time >= 0 s".into(),
                });
            }
        }
        if let Some(target) = config.fixed_target {
            if target >= bank.len() {
                return Err(FdiError::Bank(format!(
                    "the fixed target is controller {target} but the bank has {}",
                    bank.len()
                )));
            }
        }
        if let Some(g) = config
            .group_targets
            .iter()
            .find(|g| g.controller >= bank.len())
        {
            return Err(FdiError::Bank(format!(
                "the group target of inputs {:?} is controller {} but the bank has {}",
                g.inputs,
                g.controller,
                bank.len()
            )));
        }
        for s in &config.improper {
            if s.controller >= bank.len() {
                return Err(FdiError::Bank(format!(
                    "improper switch {} targets controller {} but the bank has {}",
                    s.switch_index,
                    s.controller,
                    bank.len()
                )));
            }
        }
        Ok(Self {
            config,
            active: bank.nominal(),
            commanded: bank.nominal(),
            nominal: bank.nominal(),
            bank_len: bank.len(),
            known: Vec::new(),
            inbox: VecDeque::new(),
            pending: None,
            last_switch: None,
            switches_scheduled: 0,
        })
    }

    /// The gain in the loop now.
    pub fn active(&self) -> usize {
        self.active
    }

    /// Faulty actuators and their largest estimates, as known to the supervisor.
    pub fn known_faults(&self) -> &[(usize, f64)] {
        &self.known
    }

    /// Hands a verdict to the supervisor; it acts on it `detection_delay` later.
    pub fn notify(&mut self, verdict: IsolationVerdict) {
        self.inbox
            .push_back((verdict.time + self.config.detection_delay, verdict));
    }

    /// Advances to time `t`; returns the switch that took effect at `t`, if any.
    pub fn update(&mut self, t: f64, bank: &ControllerBank) -> Option<SwitchEvent> {
        let mut changed = false;
        // When the latest verdict taken reached the supervisor: the decision's time.
        let mut decided_at = t;
        while let Some(&(avail, v)) = self.inbox.front() {
            if avail > t + TIME_TOLERANCE {
                break;
            }
            self.inbox.pop_front();
            decided_at = avail;
            // A verdict without an estimate still says the actuator is faulty: assume the
            // worst the bank knows for it (ε = 1 is the safe reading).
            let eps = v.eps.unwrap_or(1.0).clamp(0.0, 1.0);
            match self.known.iter_mut().find(|(i, _)| *i == v.input) {
                Some((_, e)) => {
                    if eps > *e {
                        *e = eps;
                        changed = true;
                    }
                }
                None => {
                    self.known.push((v.input, eps));
                    changed = true;
                }
            }
        }
        if changed {
            let group = self
                .config
                .group_targets
                .iter()
                .find(|g| self.known.iter().any(|(input, _)| g.inputs.contains(input)));
            let sel = match (group, self.config.fixed_target) {
                (Some(g), _) => Selection {
                    index: g.controller,
                    covered: true,
                },
                (None, Some(index)) => Selection {
                    index,
                    covered: true,
                },
                (None, None) => bank.select(&self.known, self.config.level_tolerance),
            };
            // Compare with what the logic last commanded, not with what an injected improper
            // switch put in the loop: the logic does not know it was misrouted.
            let current_target = self.pending.map_or(self.commanded, |p| p.2);
            let first_fixed = self.config.fixed_target.is_some() && self.switches_scheduled == 0;
            if sel.index != current_target || first_fixed {
                let mut target = sel.index;
                if let Some(s) = self
                    .config
                    .improper
                    .iter()
                    .find(|s| s.switch_index == self.switches_scheduled)
                {
                    target = s.controller;
                }
                self.switches_scheduled += 1;
                let earliest = decided_at + self.config.switching_delay;
                let dwell_ok = self
                    .last_switch
                    .map_or(earliest, |l| l + self.config.min_dwell);
                // Re-planning a pending switch keeps its effective time (the command is
                // already on its way); a new one waits S_d and the dwell time.
                let effective = match self.pending {
                    Some(p) => p.0.max(dwell_ok),
                    None => earliest.max(dwell_ok),
                };
                self.pending = Some((effective, target, sel.index, decided_at, sel.covered));
            }
        }
        if let Some((effective, target, intended, decided_at, covered)) = self.pending {
            if t + TIME_TOLERANCE >= effective {
                self.pending = None;
                let from = self.active;
                self.active = target;
                self.commanded = intended;
                self.last_switch = Some(t);
                if from != target {
                    return Some(SwitchEvent {
                        time: t,
                        decided_at,
                        from,
                        to: target,
                        intended,
                        covered,
                    });
                }
            }
        }
        None
    }

    /// Remark 4.1's reset after the fault is repaired: nominal gain, nothing known.
    pub fn reset(&mut self) {
        self.active = self.nominal;
        self.commanded = self.nominal;
        self.known.clear();
        self.inbox.clear();
        self.pending = None;
        self.last_switch = None;
        self.switches_scheduled = 0;
    }

    /// Size of the bank the supervisor was built for.
    pub fn bank_len(&self) -> usize {
        self.bank_len
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gain(name: &str, designed_for: &[(usize, f64)]) -> BankedGain {
        BankedGain::new(
            name,
            Mat::<f64>::zeros(3, 2).as_ref(),
            designed_for
                .iter()
                .map(|&(input, eps_max)| DesignedFor { input, eps_max })
                .collect(),
            "test",
        )
    }

    fn bank() -> ControllerBank {
        ControllerBank::new(
            vec![
                gain("nominal", &[]),
                gain("r40", &[(2, 0.4)]),
                gain("r20", &[(2, 0.2)]),
                gain("r80", &[(2, 0.8)]),
                gain("a40", &[(1, 0.4)]),
                gain("a50r80", &[(1, 0.5), (2, 0.8)]),
            ],
            2,
            3,
        )
        .unwrap()
    }

    #[test]
    fn select_takes_the_smallest_level_at_or_above_the_estimate() {
        let b = bank();
        assert_eq!(b.select(&[], 0.0).index, 0);
        assert_eq!(b.select(&[(2, 0.15)], 0.0).index, 2);
        assert_eq!(b.select(&[(2, 0.2)], 0.0).index, 2);
        assert_eq!(b.select(&[(2, 0.21)], 0.0).index, 1);
        assert_eq!(b.select(&[(2, 0.21)], 0.02).index, 2);
        assert_eq!(b.select(&[(2, 0.79)], 0.0).index, 3);
        assert_eq!(b.select(&[(1, 0.3)], 0.0).index, 4);
        assert_eq!(b.select(&[(1, 0.45)], 0.0).index, 5); // only the pair design covers 0.45
        assert_eq!(b.select(&[(2, 0.6), (1, 0.4)], 0.0).index, 5);
        let s = b.select(&[(2, 0.95)], 0.0);
        assert_eq!((s.index, s.covered), (3, false)); // best effort: largest rudder level, first in bank order
    }

    #[test]
    fn bank_refuses_two_nominals_and_wrong_shapes() {
        let e = ControllerBank::new(vec![gain("a", &[]), gain("b", &[])], 2, 3).unwrap_err();
        assert!(e.to_string().contains("both nominal"));
        let e = ControllerBank::new(vec![gain("a", &[])], 3, 3).unwrap_err();
        assert!(e.to_string().contains("is 3x2 but must be 3x3"));
    }

    fn verdict(input: usize, time: f64, eps: f64) -> IsolationVerdict {
        IsolationVerdict {
            input,
            detect_time: time - 1.0,
            time,
            level: 1,
            eps: Some(eps),
        }
    }

    #[test]
    fn delays_dwell_improper_switching_and_no_return() {
        let b = bank();
        let cfg = SupervisorConfig {
            detection_delay: 0.5,
            switching_delay: 1.0,
            min_dwell: 10.0,
            level_tolerance: 0.0,
            improper: vec![ImproperSwitch {
                switch_index: 1,
                controller: 4,
            }],
            fixed_target: None,
            group_targets: Vec::new(),
        };
        let mut s = Supervisor::new(&b, cfg).unwrap();
        s.notify(verdict(2, 10.0, 0.18));
        let mut events = vec![];
        let mut t = 0.0;
        while t < 40.0 {
            if (t - 15.0f64).abs() < 1e-9 {
                s.notify(verdict(2, 15.0, 0.7)); // worsening, inside the dwell time
            }
            if let Some(e) = s.update(t, &b) {
                events.push(e);
            }
            t = ((t + 0.1) * 10.0f64).round() / 10.0;
        }
        // First switch: decided at 10.5, effective at 11.5, to r20.
        assert_eq!(events.len(), 2);
        assert!((events[0].time - 11.5).abs() < 1e-9 && (events[0].decided_at - 10.5).abs() < 1e-9);
        assert_eq!((events[0].from, events[0].to), (0, 2));
        // Second: logic wants r80 at 15.5, dwell holds it until 21.5; improper -> a40.
        assert!((events[1].time - 21.5).abs() < 1e-9);
        assert_eq!((events[1].to, events[1].intended), (4, 3));
        // A lower estimate later does not switch back (Remark 4.1).
        s.notify(verdict(2, 41.0, 0.1));
        for k in 0..100 {
            assert!(s.update(41.0 + k as f64, &b).is_none());
        }
        assert_eq!(s.active(), 4);
        s.reset();
        assert_eq!(s.active(), 0);
    }
}
