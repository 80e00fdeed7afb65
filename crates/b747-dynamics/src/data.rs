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
    /// The file could not be read.
    #[error("cannot read {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// The file could not be read (missing, too large, not UTF-8).
    #[error("aircraft data file: {0}")]
    Read(#[from] ftc_core::files::InputFileError),
    /// The text is not TOML of this layout (unknown or missing keys, wrong types).
    #[error("aircraft data file: {0}")]
    Parse(#[from] toml::de::Error),
    /// A number that cannot describe an aircraft (e.g. a negative mass).
    #[error("aircraft data: {what} = {value} must be {requirement}")]
    Invalid {
        /// The key, e.g. `mass.ixz`.
        what: String,
        /// The value in the file.
        value: f64,
        /// What it must be.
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
    /// Free text: unit conversions, sign conventions, why the value was chosen.
    #[serde(default)]
    pub note: Option<String>,
}

/// `[reference]`: the flight condition the calibration targets (the centre of the
/// thesis's envelope, Appendix B).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSection {
    /// True airspeed `V`, m/s.
    pub speed: f64,
    /// Altitude `h`, m.
    pub altitude: f64,
    /// Flight-path angle `γ`, degrees.
    pub gamma_deg: f64,
    /// Stabilizer setting held while trimming (the elevator trims), degrees.
    pub stabilizer_deg: f64,
}

/// `[mass]`: mass and body-axis inertia.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassSection {
    /// Mass `m`, kg.
    pub mass: Entry,
    /// Roll inertia `I_xx` (body axes), kg m².
    pub ixx: Entry,
    /// Pitch inertia `I_yy`, kg m².
    pub iyy: Entry,
    /// Yaw inertia `I_zz`, kg m².
    pub izz: Entry,
    /// Product of inertia `I_xz = ∫ x z dm`, kg m² (`I_xz² < I_xx I_zz`).
    pub ixz: Entry,
}

/// `[geometry]`: the reference lengths and area of the coefficients.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySection {
    /// Wing reference area `S`, m².
    pub wing_area: Entry,
    /// Wing span `b`, m.
    pub span: Entry,
    /// Mean aerodynamic chord `c̄`, m.
    pub chord: Entry,
}

/// The `[aerodynamics]` table, keyed as in the literature.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(non_snake_case)]
pub struct AeroSection {
    /// Lift coefficient at `α = 0`, zero deflections and the reference Mach.
    pub CL0: Entry,
    /// Lift slope `∂CL/∂α`, per rad.
    pub CL_alpha: Entry,
    /// `∂CL/∂M`, per unit Mach deviation from the reference.
    pub CL_M: Entry,
    /// Pitch-rate lift derivative, per unit `q c̄/(2V)`.
    pub CL_q: Entry,
    /// Elevator lift derivative, per rad (positive: trailing edge up).
    pub CL_de: Entry,
    /// Stabilizer lift derivative, per rad.
    pub CL_ih: Entry,
    /// Zero-lift drag coefficient (sets the trim thrust).
    pub CD0: Entry,
    /// Induced-drag factor of the polar `CD0 + CD_K CL²`.
    pub CD_K: Entry,
    /// Pitch-rate drag derivative, per unit `q c̄/(2V)`.
    pub CD_q: Entry,
    /// `∂CD/∂M`, per unit Mach deviation.
    pub CD_M: Entry,
    /// Pitching-moment coefficient at `α = 0`, zero deflections.
    pub Cm0: Entry,
    /// Pitch stiffness `∂Cm/∂α`, per rad.
    pub Cm_alpha: Entry,
    /// `∂Cm/∂M`, per unit Mach deviation.
    pub Cm_M: Entry,
    /// Pitch damping, per unit `q c̄/(2V)`.
    pub Cm_q: Entry,
    /// `∂Cm/∂α̇`, per unit `α̇ c̄/(2V)`.
    pub Cm_alphadot: Entry,
    /// Elevator pitch control power, per rad (positive: nose up).
    pub Cm_de: Entry,
    /// Stabilizer pitch control power, per rad.
    pub Cm_ih: Entry,
    /// Side-force derivative `∂CY/∂β`, per rad.
    pub CY_beta: Entry,
    /// Roll-rate side-force derivative, per unit `p b/(2V)`.
    pub CY_p: Entry,
    /// Yaw-rate side-force derivative, per unit `r b/(2V)`.
    pub CY_r: Entry,
    /// Aileron side-force derivative, per rad.
    pub CY_da: Entry,
    /// Rudder side-force derivative, per rad.
    pub CY_dr: Entry,
    /// Dihedral effect `∂Cl/∂β`, per rad.
    pub Cl_beta: Entry,
    /// Roll damping, per unit `p b/(2V)`.
    pub Cl_p: Entry,
    /// Yaw-rate rolling-moment derivative, per unit `r b/(2V)`.
    pub Cl_r: Entry,
    /// Aileron roll control power, per rad (positive: right wing down).
    pub Cl_da: Entry,
    /// Rudder rolling-moment derivative, per rad.
    pub Cl_dr: Entry,
    /// Weathercock stability `∂Cn/∂β`, per rad.
    pub Cn_beta: Entry,
    /// Roll-rate yawing-moment derivative, per unit `p b/(2V)`.
    pub Cn_p: Entry,
    /// Yaw damping, per unit `r b/(2V)`.
    pub Cn_r: Entry,
    /// `∂Cn/∂β̇`, per unit `β̇ b/(2V)`.
    pub Cn_betadot: Entry,
    /// Aileron yawing-moment derivative (adverse yaw), per rad.
    pub Cn_da: Entry,
    /// Rudder yaw control power, per rad (positive rudder: nose left).
    pub Cn_dr: Entry,
}

/// `[engines]`: four engines, thrust along body `x` at their locations.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineSection {
    /// Newtons per unit of an engine input (the unit of `B0`'s engine columns).
    pub thrust_unit: Entry,
    /// Largest thrust of one engine at sea level, N.
    pub max_thrust_sea_level: Entry,
    /// Thrust lapse: the maximum at altitude is the sea-level one times `(ρ(h)/ρ0)^lapse`.
    pub lapse_exponent: Entry,
    /// First-order thrust lag, s.
    pub time_constant: Entry,
    /// Engine locations relative to the CG, body axes (x forward, y right, z down), m.
    pub positions: Vec<[f64; 3]>,
    /// Source key of `positions`.
    pub positions_source: String,
}

/// One control surface: deflection and rate limits and a first-order lag.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorEntry {
    /// Lower deflection limit, degrees (Table A.1).
    pub min_deg: f64,
    /// Upper deflection limit, degrees (Table A.1).
    pub max_deg: f64,
    /// Rate limit, degrees per second.
    pub rate_deg_s: f64,
    /// First-order lag time constant, s.
    pub time_constant: f64,
}

/// `[actuators]`: the four control surfaces.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSection {
    /// Elevator (positive: trailing edge up, nose-up moment).
    pub elevator: ActuatorEntry,
    /// Inboard ailerons (positive: right wing down).
    pub aileron: ActuatorEntry,
    /// Rudder (positive: nose-left moment).
    pub rudder: ActuatorEntry,
    /// Horizontal stabilizer, modelled as a fast surface (as the thesis treats it).
    pub stabilizer: ActuatorEntry,
    /// Source key of the deflection limits.
    pub limits_source: String,
    /// Source key of the rates and lags.
    pub dynamics_source: String,
}

/// The whole data file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AircraftFile {
    /// Short name, e.g. `b747`.
    pub name: String,
    /// Free text: variant and configuration.
    pub description: String,
    /// The calibration's reference condition.
    pub reference: ReferenceSection,
    /// Mass and inertia.
    pub mass: MassSection,
    /// Reference area and lengths.
    pub geometry: GeometrySection,
    /// The aerodynamic coefficients.
    pub aerodynamics: AeroSection,
    /// The engines.
    pub engines: EngineSection,
    /// The control surfaces.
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
