//! The aircraft data file (`configs/aircraft/b747.toml`): mass, inertia, geometry, aerodynamic
//! coefficients with their published values and sources, engines and actuators.

use serde::Deserialize;
use std::path::Path;
use thiserror::Error;

/// The data file shipped with the crate (`data/b747.toml`; `configs/aircraft/b747.toml` is the
/// repository's user-facing copy, kept identical by `tests/configs_copies.rs`), compiled in so
/// that the crate needs no file at run time.
pub const B747_TOML: &str = include_str!("../data/b747.toml");

/// Why an aircraft data file cannot be used.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum DataError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("aircraft data file: {0}")]
    Read(#[from] ftc_core::files::InputFileError),
    #[error("aircraft data file: {0}")]
    Parse(#[from] toml::de::Error),
    #[error("aircraft data: {what} = {value} must be {requirement}")]
    Invalid {
        what: String,
        value: f64,
        requirement: &'static str,
    },
}

/// One number with where it came from.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    /// The value the model uses.
    pub value: f64,
    /// The published value, when the model's value was calibrated away from it.
    #[serde(default)]
    pub published: Option<f64>,
    /// Source key, explained in the file header (`R`, `N`, `J`, `T`, `A`).
    pub source: String,
    /// The Appendix B entry this coefficient was calibrated to, if any.
    #[serde(default)]
    pub calibrated_to: Option<String>,
    #[serde(default)]
    pub note: Option<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSection {
    pub speed: f64,
    pub altitude: f64,
    pub gamma_deg: f64,
    pub stabilizer_deg: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassSection {
    pub mass: Entry,
    pub ixx: Entry,
    pub iyy: Entry,
    pub izz: Entry,
    pub ixz: Entry,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySection {
    pub wing_area: Entry,
    pub span: Entry,
    pub chord: Entry,
}

/// The `[aerodynamics]` table, keyed as in the literature.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct AeroSection {
    pub CL0: Entry,
    pub CL_alpha: Entry,
    pub CL_M: Entry,
    pub CL_q: Entry,
    pub CL_de: Entry,
    pub CL_ih: Entry,
    pub CD0: Entry,
    pub CD_K: Entry,
    pub CD_q: Entry,
    pub CD_M: Entry,
    pub Cm0: Entry,
    pub Cm_alpha: Entry,
    pub Cm_M: Entry,
    pub Cm_q: Entry,
    pub Cm_alphadot: Entry,
    pub Cm_de: Entry,
    pub Cm_ih: Entry,
    pub CY_beta: Entry,
    pub CY_p: Entry,
    pub CY_r: Entry,
    pub CY_da: Entry,
    pub CY_dr: Entry,
    pub Cl_beta: Entry,
    pub Cl_p: Entry,
    pub Cl_r: Entry,
    pub Cl_da: Entry,
    pub Cl_dr: Entry,
    pub Cn_beta: Entry,
    pub Cn_p: Entry,
    pub Cn_r: Entry,
    pub Cn_betadot: Entry,
    pub Cn_da: Entry,
    pub Cn_dr: Entry,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineSection {
    pub thrust_unit: Entry,
    pub max_thrust_sea_level: Entry,
    pub lapse_exponent: Entry,
    pub time_constant: Entry,
    pub positions: Vec<[f64; 3]>,
    pub positions_source: String,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorEntry {
    pub min_deg: f64,
    pub max_deg: f64,
    pub rate_deg_s: f64,
    pub time_constant: f64,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSection {
    pub elevator: ActuatorEntry,
    pub aileron: ActuatorEntry,
    pub rudder: ActuatorEntry,
    pub stabilizer: ActuatorEntry,
    pub limits_source: String,
    pub dynamics_source: String,
}

/// The whole data file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AircraftFile {
    pub name: String,
    pub description: String,
    pub reference: ReferenceSection,
    pub mass: MassSection,
    pub geometry: GeometrySection,
    pub aerodynamics: AeroSection,
    pub engines: EngineSection,
    pub actuators: ActuatorSection,
}

impl AircraftFile {
    /// Parses a data file's text.
    pub fn from_toml_str(text: &str) -> Result<Self, DataError> {
        Ok(toml::from_str(text)?)
    }

    /// Reads and parses a data file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, DataError> {
        let path = path.as_ref();
        let text = ftc_core::files::read_input(path)?;
        Self::from_toml_str(&text)
    }

    /// The project's 747 (the compiled-in copy of `configs/aircraft/b747.toml`).
    pub fn b747() -> Self {
        // The compiled-in file is tested (`data::tests`), so this cannot fail at run time.
        Self::from_toml_str(B747_TOML).unwrap_or_else(|e| unreachable!("b747.toml: {e}"))
    }

    /// Every aerodynamic entry by its key, in file order.
    pub fn aero_entries(&self) -> Vec<(&'static str, &Entry)> {
        let a = &self.aerodynamics;
        vec![
            ("CL0", &a.CL0),
            ("CL_alpha", &a.CL_alpha),
            ("CL_M", &a.CL_M),
            ("CL_q", &a.CL_q),
            ("CL_de", &a.CL_de),
            ("CL_ih", &a.CL_ih),
            ("CD0", &a.CD0),
            ("CD_K", &a.CD_K),
            ("CD_q", &a.CD_q),
            ("CD_M", &a.CD_M),
            ("Cm0", &a.Cm0),
            ("Cm_alpha", &a.Cm_alpha),
            ("Cm_M", &a.Cm_M),
            ("Cm_q", &a.Cm_q),
            ("Cm_alphadot", &a.Cm_alphadot),
            ("Cm_de", &a.Cm_de),
            ("Cm_ih", &a.Cm_ih),
            ("CY_beta", &a.CY_beta),
            ("CY_p", &a.CY_p),
            ("CY_r", &a.CY_r),
            ("CY_da", &a.CY_da),
            ("CY_dr", &a.CY_dr),
            ("Cl_beta", &a.Cl_beta),
            ("Cl_p", &a.Cl_p),
            ("Cl_r", &a.Cl_r),
            ("Cl_da", &a.Cl_da),
            ("Cl_dr", &a.Cl_dr),
            ("Cn_beta", &a.Cn_beta),
            ("Cn_p", &a.Cn_p),
            ("Cn_r", &a.Cn_r),
            ("Cn_betadot", &a.Cn_betadot),
            ("Cn_da", &a.Cn_da),
            ("Cn_dr", &a.Cn_dr),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_file_parses_and_every_calibrated_entry_keeps_a_source() {
        let f = AircraftFile::b747();
        assert_eq!(f.engines.positions.len(), 4);
        for (key, e) in f.aero_entries() {
            assert!(!e.source.is_empty(), "{key} has no source");
            assert!(e.value.is_finite(), "{key}");
        }
        assert_eq!(f.actuators.elevator.min_deg, -23.0);
        assert_eq!(f.actuators.stabilizer.max_deg, 3.0);
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let text = B747_TOML.replace("[geometry]", "[geometry]\nwingspan_typo = 1.0");
        let e = AircraftFile::from_toml_str(&text).unwrap_err();
        assert!(e.to_string().contains("wingspan_typo"), "{e}");
    }
}
