//! The `ftc` command line. Parses flags, calls `ftc::commands`, prints the report.

use clap::{Parser, Subcommand};
use ftc::commands;
use ftc::render::render;
use lmi_synthesis::designs::{DesignMethod, DesignReport, DesignRequest};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "ftc",
    version,
    about = "Robust fault-tolerant flight control (B747 case study)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Keep the peaks of calibration flights (`[campaign.observer] calibrate`) in DIR and
    /// fly each calibration once: a check then a run, or studies that differ only in their
    /// faults, read the first one's back (the same bits; entries of another build of ftc
    /// are not used). Also set by the FTC_CALIBRATION_CACHE environment variable.
    #[arg(long, global = true, value_name = "DIR")]
    calibration_cache: Option<PathBuf>,
}

#[derive(Subcommand)]
enum Command {
    /// Solve A'X + XA - XBR⁻¹B'X + Q = 0 for the stabilizing X (and K = -R⁻¹B'X).
    Care {
        /// TOML file with top-level A, B, Q, R as arrays of rows.
        file: PathBuf,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Design a state-feedback controller on a linear model and verify it.
    Design(DesignArgs),
    /// Identify a norm-bounded model A0 + E1 Δ1 F1, B0 + E2 Δ2 F2 from linearized models
    /// (thesis Section 2.3.1).
    Identify {
        /// TOML file with [[model]] tables holding A (and optionally B) as arrays of rows.
        file: PathBuf,
        /// Which entries may share one δ: entry, column, row or any.
        #[arg(long, default_value = "entry")]
        grouping: String,
        /// Entries whose half-range is at most this (plus --certain-relative |centre|) get no δ.
        #[arg(long, default_value_t = 0.0)]
        certain_below: f64,
        /// Relative part of the certainty tolerance (times |centre| of the entry).
        #[arg(long, default_value_t = 0.0)]
        certain_relative: f64,
        /// Largest difference of normalized deviations for entries to share a δ.
        #[arg(long, default_value_t = 1e-9)]
        group_tolerance: f64,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Fly a scenario (e.g. configs/thesis/fig3_4.toml) and write summary.json, CSV and plots.
    Run {
        /// Scenario TOML file.
        file: PathBuf,
        /// Output directory (created if needed).
        #[arg(long)]
        out: PathBuf,
        /// Print summary.json on stdout instead of text.
        #[arg(long)]
        json: bool,
        /// Campaign scenarios only: run the slice i/n of the trials (1-based, e.g. a Slurm
        /// array task id), then join the shard directories with `ftc merge`.
        #[arg(long)]
        shard: Option<String>,
        /// Check and plan everything `run` would (the file, the output directory, a resume),
        /// print what `ftc check` prints, and fly nothing.
        #[arg(long, conflicts_with = "fresh")]
        dry_run: bool,
        /// Remove what an earlier run wrote into --out first (records without a plan.json
        /// included), instead of resuming or refusing them.
        #[arg(long)]
        fresh: bool,
    },
    /// Validate a scenario without running it: syntax, keys, sections, names, ranges.
    Check {
        /// Scenario TOML file.
        file: PathBuf,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run every scenario under configs/thesis/ into DIR/<name>/ and write DIR/index.md.
    Reproduce {
        /// Output directory (created if needed).
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Shrink the campaigns (2 flights per cell, end levels only) for a fast check.
        #[arg(long)]
        quick: bool,
        /// Keep the campaign trials a previous (interrupted) run left in OUT and finish them,
        /// instead of starting every scenario afresh.
        #[arg(long)]
        resume: bool,
        /// Directory of the scenarios.
        #[arg(long, default_value = "configs/thesis")]
        configs: PathBuf,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Join the shard directories of a campaign run with --shard into one result.
    Merge {
        /// The campaign scenario the shards ran.
        file: PathBuf,
        /// Output directory for the merged result.
        #[arg(long)]
        out: PathBuf,
        /// The shards' output directories.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        /// Print summary.json on stdout instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Trim the nonlinear B747 for straight flight (Newton on the force and moment balance).
    Trim(ConditionArgs),
    /// Trim the nonlinear B747 and linearize it there (A, B in the Appendix B state/input order).
    Linearize(ConditionArgs),
    /// Certified robust stability margin of A + EΔF (Δ real diagonal, |δ_i| <= k).
    Analyze {
        /// TOML file: `A`, `E`, `F` (closed loop), or `builtin`/`model` with `K` and `[[faults]]`.
        file: PathBuf,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Recoverability: trim the failed B747 of a file's `[recoverability]` (attitude and every
    /// healthy effector within its limits), the authority left, an optional sweep.
    Recover {
        /// TOML file with a `[recoverability]` section (docs/recoverability.md).
        file: PathBuf,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Control allocation: distribute the virtual controls v over the effectors (WLS active
    /// set, beside the redistributed pseudo-inverse and direct allocation).
    Allocate {
        /// TOML file with `B`, `v`, `u_min`, `u_max` (and optional weights, rate limits, states).
        file: PathBuf,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Linearize the B747 on a grid over the Section 2.3 envelope.
    Envelope {
        /// Points in V_TAS x gamma x h, e.g. 4x5x5.
        #[arg(long, default_value = "4x5x5")]
        grid: String,
        /// Print one JSON document instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// The flags of `ftc design`.
#[derive(clap::Args)]
struct DesignArgs {
    /// Model file (default: the thesis's Appendix B B747 model, embedded).
    #[arg(long)]
    model: Option<PathBuf>,
    /// nominal (LQR), reconfigurable (Theorems 2/3), polytopic (Corollary 1), reliable
    /// (Theorem 5) or guaranteed-cost (Theorem 6).
    #[arg(long, default_value = "nominal", value_parser = design_method)]
    method: DesignMethod,
    /// Faulty actuators by input name (reconfigurable), e.g. rudder or aileron,rudder.
    #[arg(long, value_delimiter = ',')]
    actuator: Vec<String>,
    /// Worst loss of effectiveness in [0, 1], one for all actuators or one each.
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    fault: Vec<f64>,
    /// Diagonal of Q, one value per state or one for all (default: Q = I).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    q_diag: Vec<f64>,
    /// Diagonal of R, one value per input or one for all (default: R = I).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    r_diag: Vec<f64>,
    /// Initial state for the cost bound x0'Xx0 (default: worst unit-norm x0).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    x0: Option<Vec<f64>>,
    /// Points per faulty actuator in the verification sweep over [0, eps_max].
    #[arg(long, default_value_t = 11)]
    grid: usize,
    /// Polytopic: TOML file `vertices = [A_1, A_2, ..]` (default: the model's Δ1 box).
    #[arg(long)]
    vertices: Option<PathBuf>,
    /// Reliable / guaranteed-cost: decoupled (default), condensed or as-written.
    #[arg(long)]
    formulation: Option<String>,
    /// LMI methods: write the closed-loop eigenvalues over the fault grid (thesis
    /// Figure 4.4) as DIR/eigenvalues.svg and .png.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Also certify the gain's robust stability margin over the model's Δ box and the fault
    /// box (as `ftc analyze`; seconds on the B747).
    #[arg(long)]
    margin: bool,
    /// Print one JSON document instead of text.
    #[arg(long)]
    json: bool,
}

/// `ftc design`: the request from the flags, the design, and the eigenvalue map if asked.
fn design(args: DesignArgs) -> Result<(String, bool), ftc::FtcError> {
    let request = DesignRequest {
        method: args.method,
        actuators: args.actuator,
        faults: args.fault,
        q_diag: args.q_diag,
        r_diag: args.r_diag,
        x0: args.x0,
        grid_points: args.grid,
        formulation: args.formulation,
        robust_margin: args.margin,
    };
    if args.plot.is_some() && !request.method.is_lmi() {
        return Err(ftc::FtcError::Input(
            "--plot draws the fault-grid spectrum of the LMI methods (polytopic, reliable, guaranteed-cost)".into(),
        ));
    }
    let out = commands::design(args.model.as_deref(), args.vertices.as_deref(), &request)?;
    if let (Some(dir), DesignReport::Lmi(o)) = (&args.plot, &out) {
        let title = format!(
            "Closed-loop eigenvalues over the fault grid ({} design, Δ = 0); cf. thesis Figure 4.4",
            o.method
        );
        ftc::output::prepare(dir)?;
        ftc_report::eigenvalues::render_eigenvalue_map(
            &o.verification.spectrum.first_model_spectra,
            &title,
            dir,
            "eigenvalues",
        )?;
    }
    Ok(render(&out, args.json))
}

/// The flight condition of `ftc trim` and `ftc linearize`.
#[derive(clap::Args)]
struct ConditionArgs {
    /// True airspeed, m/s.
    #[arg(long, default_value_t = 237.5)]
    speed: f64,
    /// Altitude, m.
    #[arg(long, default_value_t = 8000.0)]
    altitude: f64,
    /// Flight-path angle, degrees (positive climbing).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    gamma_deg: f64,
    /// Stabilizer setting held during trim, degrees (default 0; the elevator trims).
    #[arg(long, allow_negative_numbers = true)]
    stabilizer_deg: Option<f64>,
    /// Print one JSON document instead of text.
    #[arg(long)]
    json: bool,
}

impl ConditionArgs {
    fn condition(&self) -> ftc::aircraft::Condition {
        ftc::aircraft::Condition {
            speed: self.speed,
            altitude: self.altitude,
            gamma_deg: self.gamma_deg,
            stabilizer_deg: self.stabilizer_deg,
        }
    }
}

/// `--method NAME` ([`DesignMethod::from_name`]).
fn design_method(name: &str) -> Result<DesignMethod, String> {
    DesignMethod::from_name(name).ok_or_else(|| {
        format!("`{name}` is not a design method; use nominal, reconfigurable, polytopic, reliable or guaranteed-cost")
    })
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let cache = cli
        .calibration_cache
        .clone()
        .or_else(|| std::env::var_os("FTC_CALIBRATION_CACHE").map(PathBuf::from))
        .filter(|d| !d.as_os_str().is_empty());
    if let Some(dir) = cache {
        montecarlo::calibration_store::use_store(Some(
            montecarlo::calibration_store::CalibrationStore::identified_by(
                dir,
                ftc::inputs::program_identity,
            ),
        ));
    }
    let result = match cli.command {
        Command::Care { file, json } => commands::care(&file).map(|o| render(&o, json)),
        Command::Design(args) => design(args),
        Command::Identify {
            file,
            grouping,
            certain_below,
            certain_relative,
            group_tolerance,
            json,
        } => ftc::identify::parse_grouping(&grouping).and_then(|grouping| {
            let options = lft_uncertainty::IdentifyOptions {
                certainty_absolute: certain_below,
                certainty_relative: certain_relative,
                grouping,
                group_tolerance,
            };
            ftc::identify::identify(&file, &options).map(|o| render(&o, json))
        }),
        Command::Run {
            file,
            out,
            json,
            shard,
            dry_run: true,
            ..
        } => ftc::check::dry_run_file(&file, &out, shard.as_deref()).map(|o| render(&o, json)),
        Command::Run {
            file,
            out,
            json,
            shard,
            fresh,
            ..
        } => ftc::check::run_file(&file, &out, shard.as_deref(), fresh).map(|o| render(&o, json)),
        Command::Check { file, json } => ftc::check::check_file(&file).map(|o| render(&o, json)),
        Command::Reproduce {
            out,
            quick,
            resume,
            configs,
            json,
        } => ftc::reproduce::reproduce(&configs, &out, quick, resume).and_then(|r| {
            let failures = r.failures();
            let (text, _) = render(&r, json);
            if failures == 0 {
                Ok((text, true))
            } else {
                print_stdout(&text);
                Err(ftc::FtcError::Input(format!(
                    "{failures} of {} scenarios failed (see {})",
                    r.figures.len(),
                    r.index
                )))
            }
        }),
        Command::Merge {
            file,
            out,
            shards,
            json,
        } => ftc::check::merge_file(&file, &out, &shards).map(|o| render(&o, json)),
        Command::Trim(args) => {
            ftc::aircraft::trim_command(&args.condition()).map(|o| render(&o, args.json))
        }
        Command::Linearize(args) => {
            ftc::aircraft::linearize_command(&args.condition()).map(|o| render(&o, args.json))
        }
        Command::Analyze { file, json } => {
            ftc::analyze::analyze_file(&file).map(|o| render(&o, json))
        }
        Command::Recover { file, json } => {
            ftc::aircraft::recover_file(&file).map(|o| render(&o, json))
        }
        Command::Allocate { file, json } => {
            ftc::allocate::allocate_file(&file).map(|o| render(&o, json))
        }
        Command::Envelope { grid, json } => ftc::aircraft::parse_grid(&grid)
            .and_then(ftc::aircraft::envelope_command)
            .map(|o| render(&o, json)),
    };
    match result {
        Ok((text, passed)) => {
            print_stdout(&text);
            if passed {
                ExitCode::SUCCESS
            } else {
                print_stderr("error: the design did not pass its verification (see the report)");
                ExitCode::from(EXIT_VERIFICATION_FAILED)
            }
        }
        Err(e) => {
            print_stderr(&format!("error: {e}"));
            ExitCode::from(1)
        }
    }
}

/// Exit status of a result that failed its own verification (1 is bad input or a failed
/// computation, 2 a usage error found by the argument parser).
const EXIT_VERIFICATION_FAILED: u8 = 3;

/// Prints the report. A reader that closed the pipe early (`ftc ... | head`) wanted no more:
/// that is not an error, and nothing is said.
fn print_stdout(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let written = writeln!(out, "{text}").and_then(|()| out.flush());
    if let Err(e) = written {
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            print_stderr(&format!("error: cannot write the report to stdout: {e}"));
        }
    }
}

/// One line on stderr; a closed stderr leaves nobody to tell.
fn print_stderr(line: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}
