//! Bus description: the SubDevices in ring order (`robots/draco3/ethercat.toml`).

use crate::params::ParamSpec;
use crate::pdo::PdoSpecs;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// One SubDevice of the ring, as written in the TOML.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubDeviceSpec {
    /// Board name (Apptronik's: `L_Hip_IE` …, `Medulla`, `Sensillum`).
    pub name: String,
    /// The model joint an actuator board drives.
    pub joint: Option<String>,
    /// A rolling knee: its (proximal, distal) model joints, driven as one actuator.
    pub rolling_knee: Option<[String; 2]>,
    /// A non-actuator board: `medulla` (power, e-stop) or `sensillum` (foot sensors).
    pub board: Option<String>,
    /// Motor-side transmission ratio (q_motor = r q_joint), for boards that take motor-side
    /// commands; absent: joint-side.
    pub motor_ratio: Option<f64>,
    /// Largest stiffness the gate passes [N m/rad, board side]; absent: from `[gain_bounds]`.
    pub kp_max: Option<f64>,
    /// Largest damping the gate passes [N m s/rad, board side]; absent: from `[gain_bounds]`.
    pub kd_max: Option<f64>,
}

/// How an actuator's gain bounds follow from its effort limit where its entry does not set
/// them (docs/safety.md, "Gains"): kp_max = effort / `kp_full_effort_rad` (the stiffness that
/// spends the whole effort on that position error), kd_max = effort / `kd_full_effort_rad_s`.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainBounds {
    /// Position error at which kp_max demands the full effort [rad].
    pub kp_full_effort_rad: f64,
    /// Velocity error at which kd_max demands the full effort [rad/s].
    pub kd_full_effort_rad_s: f64,
}

impl Default for GainBounds {
    fn default() -> Self {
        GainBounds {
            kp_full_effort_rad: 0.05,
            kd_full_effort_rad_s: 1.0,
        }
    }
}

/// What a SubDevice is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Board {
    /// An actuator of one model joint (index in the model's joint order).
    Joint(usize),
    /// A rolling knee of two model joints (proximal, distal).
    RollingKnee(usize, usize),
    /// The power / e-stop board.
    Medulla,
    /// The foot-sensor board.
    Sensillum,
}

/// The bus description file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusConfig {
    /// Cyclic exchange rate [Hz].
    pub cycle_hz: f64,
    /// A command older than this puts every joint in damping [ms].
    pub watchdog_ms: f64,
    /// Time over which kp and kd ramp in after arming [s].
    pub gain_ramp_s: f64,
    /// Joint damping in damping mode [N m s/rad].
    pub damping_kd: f64,
    /// After an e-stop, damping lasts this long, then the outputs are off [s].
    pub estop_off_after_s: f64,
    /// How the gate's gain bounds follow from the effort limits.
    #[serde(default)]
    pub gain_bounds: GainBounds,
    /// Vendor ID the boards report (SII word 0x08, CoE 0x1018:1).
    pub vendor_id: u32,
    /// Directory of the boards' `NAME.params` files, relative to this file.
    #[serde(default)]
    pub params_dir: Option<String>,
    /// Object-dictionary addresses of the `.params` keys.
    #[serde(default)]
    pub param: Vec<ParamSpec>,
    /// Process-data layouts of the board kinds.
    pub pdo: PdoSpecs,
    /// The SubDevices in ring order.
    pub subdevice: Vec<SubDeviceSpec>,
    /// The file this was read from.
    #[serde(skip)]
    pub source: PathBuf,
}

/// A bus description that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The file could not be read.
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    /// The TOML is malformed.
    #[error("{0}: {1}")]
    Toml(PathBuf, toml::de::Error),
    /// A SubDevice entry is inconsistent.
    #[error("SubDevice {0}: {1}")]
    Entry(String, String),
    /// A board kind's process-data layout lacks a field the bridge reads or writes.
    #[error("[pdo.{kind}] lacks the field {field}")]
    MissingField {
        /// Board kind (`actuator`, `medulla`, `sensillum`).
        kind: &'static str,
        /// The field.
        field: String,
    },
    /// A parameter file has a line that cannot be used.
    #[error("{file}:{line}: {what}")]
    Params {
        /// The file.
        file: String,
        /// Its line (from 1; 0 when the file could not be read).
        line: usize,
        /// What is wrong.
        what: String,
    },
}

impl BusConfig {
    /// Read a description.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, BusError> {
        let p = path.as_ref().to_path_buf();
        let text = std::fs::read_to_string(&p).map_err(|e| BusError::Io(p.clone(), e))?;
        let mut c: BusConfig = toml::from_str(&text).map_err(|e| BusError::Toml(p.clone(), e))?;
        c.source = p;
        Ok(c)
    }

    /// Names in ring order.
    pub fn names(&self) -> Vec<String> {
        self.subdevice.iter().map(|s| s.name.clone()).collect()
    }

    /// Each SubDevice's parameters (`params_dir/NAME.params`; `None` where there is no file).
    pub fn load_params(&self) -> Result<Vec<Option<crate::params::ParamSet>>, BusError> {
        let Some(d) = &self.params_dir else {
            return Ok(vec![None; self.subdevice.len()]);
        };
        let dir = self.source.parent().unwrap_or(Path::new(".")).join(d);
        self.subdevice
            .iter()
            .map(|s| crate::params::ParamSet::load(&dir, &s.name, &self.param))
            .collect()
    }

    /// What each SubDevice is, resolved against the model's joint names; every entry must be
    /// exactly one of joint / rolling_knee / board, every model joint driven at most once.
    pub fn boards(&self, joint_names: &[String]) -> Result<Vec<Board>, BusError> {
        let idx = |dev: &str, j: &str| {
            joint_names.iter().position(|n| n == j).ok_or_else(|| {
                BusError::Entry(dev.into(), format!("joint {j} is not in the model"))
            })
        };
        let mut used = vec![false; joint_names.len()];
        let mut out = Vec::with_capacity(self.subdevice.len());
        for s in &self.subdevice {
            let err = |m: &str| BusError::Entry(s.name.clone(), m.into());
            let b = match (&s.joint, &s.rolling_knee, s.board.as_deref()) {
                (Some(j), None, None) => Board::Joint(idx(&s.name, j)?),
                (None, Some([p, d]), None) => {
                    Board::RollingKnee(idx(&s.name, p)?, idx(&s.name, d)?)
                }
                (None, None, Some("medulla")) => Board::Medulla,
                (None, None, Some("sensillum")) => Board::Sensillum,
                (None, None, Some(o)) => return Err(err(&format!("unknown board {o}"))),
                _ => return Err(err("give exactly one of joint, rolling_knee, board")),
            };
            if let Some(r) = s.motor_ratio {
                if !(r.is_finite() && r != 0.0) || matches!(b, Board::Medulla | Board::Sensillum) {
                    return Err(err("motor_ratio must be finite, non-zero, on an actuator"));
                }
            }
            let joints: Vec<usize> = match &b {
                Board::Joint(j) => vec![*j],
                Board::RollingKnee(p, d) => vec![*p, *d],
                _ => vec![],
            };
            for j in joints {
                if std::mem::replace(&mut used[j], true) {
                    return Err(err(&format!("joint {} driven twice", joint_names[j])));
                }
            }
            out.push(b);
        }
        Ok(out)
    }
}
