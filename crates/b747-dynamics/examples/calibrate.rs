//! Re-runs the Appendix B calibration from the published coefficients and rewrites the `value`
//! fields of the crate's `data/b747.toml` and of its user-facing copy
//! `configs/aircraft/b747.toml` (pass `--check` to only print the result).

use b747_dynamics::calibration::{calibrate, published_start, rewrite_values, APPENDIX_B_TOML};
use b747_dynamics::data::AircraftFile;
use ftc_core::model::LinearModel;
use std::path::Path;
use std::process::ExitCode;

fn main() -> ExitCode {
    let check_only = std::env::args().any(|a| a == "--check");
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = crate_dir.join("data/b747.toml");
    let user_copy = crate_dir.join("../../configs/aircraft/b747.toml");
    let run = || -> Result<(), Box<dyn std::error::Error>> {
        let text = std::fs::read_to_string(&path)?;
        let file = AircraftFile::from_toml_str(&text)?;
        let model = LinearModel::from_toml_str(APPENDIX_B_TOML)?;
        let start = published_start(&file)?;
        let cal = calibrate(&start, model.a.as_ref(), model.b.as_ref())?;
        println!(
            "calibrated {} coefficients in {} Newton iterations, largest relative mismatch {:.2e}",
            cal.values.len(),
            cal.iterations,
            cal.max_relative_mismatch
        );
        for (key, v) in &cal.values {
            let published = file
                .aero_entries()
                .iter()
                .find(|(k, _)| k == key)
                .and_then(|(_, e)| e.published);
            println!("  {key:12} = {v:>12.6}   published {published:?}");
        }
        if !check_only {
            let rewritten = rewrite_values(&text, &cal.values);
            std::fs::write(&path, &rewritten)?;
            println!("rewrote {}", path.display());
            if user_copy.is_file() {
                std::fs::write(&user_copy, &rewritten)?;
                println!("rewrote {}", user_copy.display());
            }
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
