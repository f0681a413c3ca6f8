//! The calibration ledger (docs/bringup.md, "Calibration ledger"): the offsets a run found at
//! rest — each sole's zero, the gyro bias, each actuator's reading with the limbs hanging —
//! kept in a TOML file beside the robot directory, and compared with the last passing run's.
//! A mis-zeroed joint, a slipped encoder or a drifting sensor shows as a change.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What the sensors-at-rest step found.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Offsets {
    /// Each unloaded sole's mean reading, left and right (N).
    pub sole_zero_n: [f64; 2],
    /// The gyro's mean reading at rest (rad/s).
    pub gyro_bias_rad_s: [f64; 3],
    /// Each actuator's mean reading with the limbs hanging, by board (rad, board side).
    pub hanging_rad: BTreeMap<String, f64>,
}

/// Why the ledger cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum LedgerError {
    /// The file exists and cannot be read or parsed.
    #[error("calibration ledger {path}: {why}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Cause.
        why: String,
    },
    /// The file cannot be written.
    #[error("calibration ledger {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
}

/// The ledger of one robot.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ledger {
    /// The offsets of the last passing run.
    pub last: Offsets,
}

impl Ledger {
    /// The default place, beside the robot directory: `draco3-calibration.toml` for the robot,
    /// `draco3-calibration-sim.toml` and `-hil.toml` for the rehearsals (a rehearsal's offsets
    /// are not the robot's).
    pub fn default_path(dir: &model::RobotDir, target: super::target::Target) -> PathBuf {
        let root = dir.root();
        let name = match target {
            super::target::Target::Hw => "draco3-calibration.toml".to_string(),
            t => format!("draco3-calibration-{}.toml", t.name()),
        };
        root.parent().unwrap_or(root).join(name)
    }

    /// The ledger at `path`; `None` when there is none yet (the first run).
    pub fn load(path: &Path) -> Result<Option<Ledger>, LedgerError> {
        let text = match std::fs::read_to_string(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => {
                return Err(LedgerError::Read {
                    path: path.into(),
                    why: e.to_string(),
                })
            }
        };
        toml::from_str(&text)
            .map(Some)
            .map_err(|e| LedgerError::Read {
                path: path.into(),
                why: e.to_string(),
            })
    }

    /// Writes the ledger to `path`.
    pub fn save(&self, path: &Path) -> Result<(), LedgerError> {
        let text = format!(
            "# DRACO 3 calibration ledger, written by draco bringup run (docs/bringup.md)\n{}",
            toml::to_string(self).expect("a ledger serialises")
        );
        std::fs::write(path, text).map_err(|source| LedgerError::Write {
            path: path.into(),
            source,
        })
    }
}
