//! Files and flag values, checked with errors that name the file, key and reason.

use crate::FtcError;
use faer::Mat;
use ftc_core::matrix::from_rows;
use ftc_core::LinearModel;
use serde::Deserialize;
use std::path::Path;

/// The thesis's Appendix B model, compiled into the binary so that the tool works from
/// any directory.
pub const APPENDIX_B_MODEL: &str = b747_dynamics::calibration::APPENDIX_B_TOML;

/// A CARE problem `A'X + XA - XBR⁻¹B'X + Q = 0` read from TOML.
pub struct CareProblem {
    /// `A`, n x n.
    pub a: Mat<f64>,
    /// `B`, n x m.
    pub b: Mat<f64>,
    /// `Q`, n x n, symmetric positive semidefinite.
    pub q: Mat<f64>,
    /// `R`, m x m, symmetric positive definite.
    pub r: Mat<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct CareFile {
    #[serde(rename = "A")]
    a: Vec<Vec<f64>>,
    #[serde(rename = "B")]
    b: Vec<Vec<f64>>,
    #[serde(rename = "Q")]
    q: Vec<Vec<f64>>,
    #[serde(rename = "R")]
    r: Vec<Vec<f64>>,
}

/// Reads a CARE problem file with top-level keys `A`, `B`, `Q`, `R`.
pub fn load_care_problem(path: &Path) -> Result<CareProblem, FtcError> {
    let text = crate::scenario::read_text(path)?;
    let file: CareFile = toml::from_str(&text)
        .map_err(|e| FtcError::Input(format!("{}: {}", path.display(), e.message())))?;
    let in_file = |e: ftc_core::MatrixError| FtcError::Input(format!("{}: {e}", path.display()));
    Ok(CareProblem {
        a: from_rows("A", &file.a).map_err(in_file)?,
        b: from_rows("B", &file.b).map_err(in_file)?,
        q: from_rows("Q", &file.q).map_err(in_file)?,
        r: from_rows("R", &file.r).map_err(in_file)?,
    })
}

/// The model at `path`, or the embedded Appendix B model.
pub fn load_model(path: Option<&Path>) -> Result<LinearModel, FtcError> {
    match path {
        Some(p) => Ok(LinearModel::from_file(p)?),
        None => Ok(LinearModel::from_toml_str(APPENDIX_B_MODEL)?),
    }
}

pub use ftc_core::weights::Weight;

/// A diagonal weight from `--q-diag`/`--r-diag` or a scenario key ([`ftc_core::diagonal_weight`]).
pub fn diagonal_weight(
    flag: &str,
    values: &[f64],
    n: usize,
    weight: Weight,
) -> Result<Mat<f64>, FtcError> {
    Ok(ftc_core::diagonal_weight(flag, values, n, weight)?)
}

/// What identifies this build of the program: its version and a hash of its executable's
/// bytes (64-bit FNV-1a over 8-byte words), so that a calibration stored by another build is
/// never read back. When the executable cannot be read, the version and the process id: an
/// identity no other process shares, so nothing is read back.
pub fn program_identity() -> String {
    let version = env!("CARGO_PKG_VERSION");
    let bytes = std::env::current_exe().and_then(std::fs::read);
    match bytes {
        Ok(bytes) => {
            let mut h: u64 = 0xcbf2_9ce4_8422_2325;
            let mut words = bytes.chunks_exact(8);
            for w in &mut words {
                let w = u64::from_le_bytes([w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]]);
                h = (h ^ w).wrapping_mul(0x0000_0100_0000_01b3);
            }
            for &b in words.remainder() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3);
            }
            format!("ftc {version} {h:016x} ({} bytes)", bytes.len())
        }
        Err(_) => format!("ftc {version} unidentified process {}", std::process::id()),
    }
}
