//! The campaign study of a scenario: `[campaign]` (the experiment, [`SwitchingCampaignSpec`])
//! with `[report]` and `[[flights]]`. [`CampaignStudy::check`] checks the three sections and
//! builds the [`SwitchingFlight`] (trim and bank) that every trial flies; the caller runs it
//! with [`crate::campaign::run_campaign`] and records the flights.

use crate::flight::{FlightError, SwitchingCampaignSpec, SwitchingFlight};
use ftc_core::values::in_range;
use ftc_core::ValueError;
use serde::Deserialize;
use thiserror::Error;

/// `[report]` of a campaign.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReportSpec {
    /// Run the whole campaign (false: only the `[[flights]]`).
    pub run_campaign: bool,
    /// Confidence of the Clopper-Pearson intervals.
    pub confidence: f64,
}

impl Default for ReportSpec {
    fn default() -> Self {
        Self {
            run_campaign: true,
            confidence: 0.95,
        }
    }
}

/// `[[flights]]`: one recorded campaign flight: a cell and the trial index whose random
/// stream it uses.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordedFlight {
    pub label: String,
    pub fault: f64,
    pub controller: String,
    #[serde(default)]
    pub trial: u64,
}

/// A campaign's sections.
#[derive(Debug, Clone)]
pub struct CampaignStudy {
    pub campaign: SwitchingCampaignSpec,
    pub report: ReportSpec,
    /// Single flights to record and plot (Figures 5.5 and 5.6).
    pub flights: Vec<RecordedFlight>,
}

/// Why a campaign study was refused; the message starts with the key path.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A key that does not fit.
    #[error("{message}")]
    Invalid { key: String, message: String },
    /// A number out of its range.
    #[error(transparent)]
    Value(#[from] ValueError),
    /// `[campaign]` could not be turned into a flight (a value, the trim, the bank).
    #[error("{key}{source}")]
    Campaign {
        key: String,
        #[source]
        source: Box<FlightError>,
    },
}

fn invalid(key: String, message: String) -> StudyError {
    StudyError::Invalid { key, message }
}

impl CampaignStudy {
    /// Checks `[report]` and `[campaign]`, trims the aircraft and designs the bank, then
    /// checks every `[[flights]]` entry against that bank. Flies nothing.
    pub fn check(&self) -> Result<SwitchingFlight, StudyError> {
        let c = self.report.confidence;
        if !(c > 0.0 && c < 1.0) {
            return Err(invalid(
                "report.confidence".into(),
                format!("report.confidence = {c}: must be in (0, 1)"),
            ));
        }
        if !self.report.run_campaign && self.flights.is_empty() {
            return Err(invalid(
                "report.run_campaign".into(),
                "report.run_campaign = false and no [[flights]]: there is nothing to run".into(),
            ));
        }
        let flight = SwitchingFlight::new(self.campaign.clone()).map_err(|e| {
            let key = match &e {
                FlightError::Invalid { .. } => "campaign.",
                FlightError::UnknownActuator(_) => "campaign.actuator: ",
                _ => "campaign: ",
            };
            StudyError::Campaign {
                key: key.into(),
                source: Box::new(e),
            }
        })?;
        for (i, f) in self.flights.iter().enumerate() {
            let key = format!("flights[{i}]");
            in_range(&format!("{key}.fault"), f.fault, 0.0, 1.0)?;
            if self.flights[..i].iter().any(|o| o.label == f.label) {
                return Err(invalid(
                    format!("{key}.label"),
                    format!("{key}.label: `{}` is used twice", f.label),
                ));
            }
            if !flight.bank.iter().any(|g| g.name == f.controller) {
                let names: Vec<&str> = flight.bank.iter().map(|g| g.name.as_str()).collect();
                return Err(invalid(
                    format!("{key}.controller"),
                    format!(
                        "{key}.controller: `{}` is not in the bank ({})",
                        f.controller,
                        names.join(", ")
                    ),
                ));
            }
        }
        Ok(flight)
    }
}
