//! Calibration flights kept on disk between runs.
//!
//! A calibrated observer (`[campaign.observer] calibrate`) sets its thresholds from a
//! thousand fault-free flights or so, and `ftc check`, `ftc run --dry-run` and `ftc run` each
//! fly them: a check then a run flies them twice, and so do two studies that differ only in
//! their faults. With a [`CalibrationStore`] in use, the peaks of those flights are written to its
//! directory and read back by the next run that would fly the same flights.
//!
//! What may be read back is decided by two exact strings, not by a hash: the calibration key
//! (the whole campaign spec without what the calibration does not fly, the key a grid
//! already shares its calibrations by) and the program's identity (the caller's fingerprint
//! of the executable, so an entry written by another build is never used). An entry whose
//! key, program or checksum does not match, or that cannot be read, is flown again and
//! rewritten; a read-back entry gives the same bits the flights would, so a run's records do
//! not depend on whether the store had it.
//!
//! The store is process-wide (set once by the program's entry point, as a logger would be)
//! because the calibration is flown deep inside building a flight, where no caller's context
//! reaches.

use crate::flight::CalibrationPeaks;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock, RwLock};

/// Where calibration peaks are kept, and whose they are.
#[derive(Clone)]
pub struct CalibrationStore {
    dir: PathBuf,
    /// The program's identity, found on first use (hashing an executable takes a moment, and
    /// most runs calibrate nothing).
    program: Arc<OnceLock<String>>,
    identify: Arc<dyn Fn() -> String + Send + Sync>,
}

impl std::fmt::Debug for CalibrationStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CalibrationStore")
            .field("dir", &self.dir)
            .field("program", &self.program.get())
            .finish()
    }
}

/// The store in use, if any.
static STORE: RwLock<Option<CalibrationStore>> = RwLock::new(None);

/// An entry as written: the key and program it answers for, the peaks, and a checksum of
/// all of them.
#[derive(Serialize, Deserialize)]
struct Entry {
    format: u32,
    program: String,
    key: String,
    bank: Vec<Vec<f64>>,
    servo: Option<Vec<Vec<f64>>>,
    checksum: String,
}

const FORMAT: u32 = 1;

impl CalibrationStore {
    /// A store in `dir` (created when the first entry is written) for the program
    /// `program` identifies (e.g. a hash of its executable): entries of another program are
    /// not used.
    pub fn new(dir: impl Into<PathBuf>, program: impl Into<String>) -> Self {
        let program: String = program.into();
        let known = OnceLock::new();
        let _ = known.set(program.clone());
        Self {
            dir: dir.into(),
            program: Arc::new(known),
            identify: Arc::new(move || program.clone()),
        }
    }

    /// [`CalibrationStore::new`] with the program's identity found by `identify` when the
    /// store is first used.
    pub fn identified_by(
        dir: impl Into<PathBuf>,
        identify: impl Fn() -> String + Send + Sync + 'static,
    ) -> Self {
        Self {
            dir: dir.into(),
            program: Arc::new(OnceLock::new()),
            identify: Arc::new(identify),
        }
    }

    /// The identity of the program whose entries this store reads.
    pub fn program(&self) -> &str {
        self.program.get_or_init(|| (self.identify)())
    }

    /// The directory entries go to.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path_of(&self, key: &str) -> PathBuf {
        let name = fnv1a(&[self.program().as_bytes(), b"\n", key.as_bytes()]);
        self.dir.join(format!("calibration-{name:016x}.json"))
    }

    /// The peaks stored for `key`, if an entry of this program for exactly this key is there
    /// and intact.
    pub(crate) fn load(&self, key: &str) -> Option<CalibrationPeaks> {
        let text = std::fs::read_to_string(self.path_of(key)).ok()?;
        let entry: Entry = serde_json::from_str(&text).ok()?;
        let intact = entry.format == FORMAT
            && entry.program == self.program()
            && entry.key == key
            && entry.checksum == checksum(&entry.program, &entry.key, &entry.bank, &entry.servo);
        intact.then_some(CalibrationPeaks {
            bank: entry.bank,
            servo: entry.servo,
        })
    }

    /// Writes `peaks` for `key` (through a temporary file and a rename, so that a reader
    /// sees a whole entry or none). Peaks that JSON cannot carry exactly (not finite) are
    /// not stored; a failed write only means the next run flies them again.
    pub(crate) fn save(&self, key: &str, peaks: &CalibrationPeaks) {
        let finite = |rows: &[Vec<f64>]| rows.iter().flatten().all(|v| v.is_finite());
        if !finite(&peaks.bank) || peaks.servo.as_deref().is_some_and(|s| !finite(s)) {
            return;
        }
        let entry = Entry {
            format: FORMAT,
            program: self.program().to_string(),
            key: key.to_string(),
            bank: peaks.bank.clone(),
            servo: peaks.servo.clone(),
            checksum: checksum(self.program(), key, &peaks.bank, &peaks.servo),
        };
        let Ok(text) = serde_json::to_string(&entry) else {
            return;
        };
        let path = self.path_of(key);
        let tmp = path.with_extension(format!("tmp-{}", std::process::id()));
        let written = std::fs::create_dir_all(&self.dir)
            .and_then(|()| std::fs::write(&tmp, text))
            .and_then(|()| std::fs::rename(&tmp, &path));
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
    }
}

/// Uses `store` for every calibration this process flies from now on (`None`: none).
pub fn use_store(store: Option<CalibrationStore>) {
    match STORE.write() {
        Ok(mut s) => *s = store,
        Err(poisoned) => *poisoned.into_inner() = store,
    }
}

/// The store in use.
pub fn store() -> Option<CalibrationStore> {
    match STORE.read() {
        Ok(s) => s.clone(),
        Err(poisoned) => poisoned.into_inner().clone(),
    }
}

/// FNV-1a over the parts, as 64 bits.
fn fnv1a(parts: &[&[u8]]) -> u64 {
    parts
        .iter()
        .flat_map(|p| p.iter())
        .fold(0xcbf2_9ce4_8422_2325, |h, &b| {
            (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
        })
}

/// The checksum of an entry's contents, every peak by its bits.
fn checksum(program: &str, key: &str, bank: &[Vec<f64>], servo: &Option<Vec<Vec<f64>>>) -> String {
    let bits = |rows: &[Vec<f64>]| -> Vec<u8> {
        rows.iter()
            .flat_map(|r| {
                std::iter::once((r.len() as u64).to_le_bytes())
                    .chain(r.iter().map(|v| v.to_bits().to_le_bytes()))
            })
            .flatten()
            .collect()
    };
    let servo_bits = servo.as_deref().map(bits);
    let h = fnv1a(&[
        program.as_bytes(),
        b"\n",
        key.as_bytes(),
        b"\n",
        &bits(bank),
        if servo_bits.is_some() { b"s" } else { b"-" },
        servo_bits.as_deref().unwrap_or(&[]),
    ]);
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn peaks() -> CalibrationPeaks {
        CalibrationPeaks {
            bank: vec![vec![0.1, 0.7], vec![1.0 / 3.0, 2.5e-9]],
            servo: Some(vec![vec![0.2, std::f64::consts::PI]]),
        }
    }

    fn store(name: &str, program: &str) -> CalibrationStore {
        let dir = std::env::temp_dir().join(format!(
            "montecarlo-calibration-store-{}-{name}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        CalibrationStore::new(dir, program)
    }

    #[test]
    fn an_entry_reads_back_bit_for_bit_for_its_key_and_program_only() {
        let s = store("roundtrip", "build-a");
        assert!(s.load("key-1").is_none());
        s.save("key-1", &peaks());
        let back = s.load("key-1").expect("stored");
        let p = peaks();
        let bits = |rows: &[Vec<f64>]| -> Vec<u64> {
            rows.iter().flatten().map(|v| v.to_bits()).collect()
        };
        assert_eq!(bits(&back.bank), bits(&p.bank));
        assert_eq!(
            bits(back.servo.as_deref().unwrap()),
            bits(p.servo.as_deref().unwrap())
        );
        assert!(s.load("key-2").is_none());
        let other = CalibrationStore::new(s.dir(), "build-b");
        assert!(other.load("key-1").is_none());
        let _ = std::fs::remove_dir_all(s.dir());
    }

    #[test]
    fn an_edited_or_foreign_entry_is_not_used() {
        let s = store("edited", "build-a");
        s.save("key-1", &peaks());
        let path = s.path_of("key-1");
        let text = std::fs::read_to_string(&path).unwrap();
        // One peak changed by hand: the checksum no longer matches.
        std::fs::write(&path, text.replacen("0.7", "0.8", 1)).unwrap();
        assert!(s.load("key-1").is_none());
        // Another key's entry under this key's name (a collision of the file name).
        s.save("key-2", &peaks());
        std::fs::copy(s.path_of("key-2"), &path).unwrap();
        assert!(s.load("key-1").is_none());
        assert!(s.load("key-2").is_some());
        // Not JSON at all.
        std::fs::write(&path, "not json").unwrap();
        assert!(s.load("key-1").is_none());
        let _ = std::fs::remove_dir_all(s.dir());
    }

    /// A small calibrated campaign: the Figure 5.7 box, 3 calibration flights of 6 s.
    fn calibrated_flight() -> crate::flight::SwitchingFlight {
        let spec = serde_json::from_value(serde_json::json!({
            "actuator": "elevator",
            "fault_levels": [0.0, 1.0],
            "controller_levels": [0.9],
            "trials_per_cell": 1,
            "seed": 11,
            "flight": { "speed": 237.5, "altitude": 8000.0, "gamma_deg": 0.0,
                        "duration": 6.0, "dt": 0.02, "fault_time": 0.0 },
            "initial_deviation": [0.01, 0.01, 0.01, 2.0, 0.01, 0.01, 0.05, 0.01, 0.0, 10.0],
            "detection_delay": [0.2, 1.0],
            "switching_delay": 0.0,
            "q_diag": [1.0, 1.0, 1.0, 0.01, 1.0, 1.0, 1.0, 1.0, 1.0, 1e-4],
            "r_diag": [1.0, 1.0, 1.0, 1.0, 1e-14, 1e-14, 1e-14, 1e-14],
            "fdi": "observer",
            "observer": {
                "alpha": 10.0, "channels": ["elevator", "rudder"], "thresholds": [1e-3],
                "persistence": 0.1, "filter_time_constant": 0.5, "window": 2.0,
                "calibrate": { "flights": 3, "quantile": 1.0, "margin": 0.05 },
            },
        }))
        .expect("the spec parses");
        crate::flight::SwitchingFlight::new_uncalibrated(spec).expect("the flight builds")
    }

    #[test]
    fn a_calibration_is_flown_and_stored_once_then_read_back_without_flying() {
        let flight = calibrated_flight();
        let key = crate::flight::SwitchingFlight::calibration_key(&flight.spec).unwrap();
        let flown = flight.calibration_peaks_in(None).unwrap().unwrap();
        assert_eq!(flown.bank.len(), 3);
        assert!(
            flown.bank.iter().flatten().all(|&p| p > 0.0),
            "{:?}",
            flown.bank
        );
        let s = store("flight", "build-a");
        // Cold: flown (the same bits as without a store) and written.
        let cold = flight.calibration_peaks_in(Some(&s)).unwrap().unwrap();
        assert_eq!(cold.bank, flown.bank);
        assert!(s.path_of(&key).exists());
        // Warm: what the store holds, not what flying would give. Peaks twice those flown,
        // stored under the key, come back as they are, and scale the thresholds twice as much.
        let doubled = CalibrationPeaks {
            bank: flown
                .bank
                .iter()
                .map(|r| r.iter().map(|p| 2.0 * p).collect())
                .collect(),
            servo: None,
        };
        s.save(&key, &doubled);
        let warm = flight.calibration_peaks_in(Some(&s)).unwrap().unwrap();
        assert_eq!(warm.bank, doubled.bank);
        let factors = |peaks: &CalibrationPeaks| -> Vec<f64> {
            let c = calibrated_flight().with_calibration(peaks).unwrap();
            c.calibration
                .unwrap()
                .channels
                .iter()
                .map(|c| c.factor)
                .collect()
        };
        let (f1, f2) = (factors(&flown), factors(&warm));
        assert_eq!(f1.len(), 2);
        for (a, b) in f1.iter().zip(&f2) {
            assert_eq!(2.0 * a, *b);
        }
        // Another program's store flies them again.
        let other = CalibrationStore::new(s.dir(), "build-b");
        let again = flight.calibration_peaks_in(Some(&other)).unwrap().unwrap();
        assert_eq!(again.bank, flown.bank);
        let _ = std::fs::remove_dir_all(s.dir());
    }

    #[test]
    fn peaks_json_cannot_carry_are_not_stored() {
        let s = store("nan", "build-a");
        let mut p = peaks();
        p.bank[0][0] = f64::NAN;
        s.save("key-1", &p);
        assert!(s.load("key-1").is_none());
        assert!(!s.path_of("key-1").exists());
    }
}
