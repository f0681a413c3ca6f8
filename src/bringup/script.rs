//! A bring-up script (docs/bringup.md): an ordered list of steps, each with its numeric gates.
//! The file is TOML, one `[[step]]` table per step, its `kind` naming what it does:
//!
//! ```toml
//! [[step]]
//! name = "arming"
//! kind = "arming"
//! stiffness = 0.1   # fraction of each actuator's kp bound
//! qd_max = 0.05     # rad/s, peak joint rate during the gain ramp
//! ```

use serde::Deserialize;
use std::path::Path;

/// Why a script cannot be read.
pub type ScriptError = super::toml_file::TomlFileError;

/// The e-stop proof: with the robot unarmed and still, the e-stop input must put the outputs in
/// damping in the cycle it arrives, then off, and no command may move the robot until re-armed.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EstopProof {
    /// Cycles allowed between the e-stop input and damping (0: the same cycle).
    pub latency_cycles_max: u32,
}

/// The sensors at rest, on the gantry, with the outputs off.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorsAtRest {
    /// Time for the hanging legs to come to rest before measuring (s).
    pub settle_s: f64,
    /// Measuring window (s).
    pub window_s: f64,
    /// `| |a| - g |` allowed for the mean specific force (m/s²).
    pub gravity_tol: f64,
    /// Largest angle between the measured and the expected specific-force direction (rad).
    pub gravity_direction_tol: f64,
    /// Largest mean gyro rate (the bias, rad/s).
    pub gyro_bias_max: f64,
    /// Smallest share of samples whose IMU reading differs from the one before (a frozen
    /// IMU repeats itself).
    pub imu_fresh_min: f64,
    /// Largest zero offset of an unloaded sole (N).
    pub foot_offset_max: f64,
}

/// Arming: the first command is the measured posture, the gains ramp in, nothing jumps.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Arming {
    /// Holding stiffness, a fraction of each actuator's kp bound (0..1].
    pub stiffness: f64,
    /// Holding damping, a fraction of each actuator's kd bound (0..1].
    pub damping: f64,
    /// Time held after the gain ramp (s).
    pub hold_s: f64,
    /// Largest joint rate during the ramp and the hold (rad/s).
    pub qd_max: f64,
    /// Largest difference between the first command and the measured posture (rad).
    pub first_command_err_max: f64,
}

/// One joint at a time: a small excursion from where it is into its range and back, at low
/// gains.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointTest {
    /// Size of the excursion, actuator side (rad).
    pub amplitude: f64,
    /// Period (s); one period per actuator.
    pub period_s: f64,
    /// Stiffness, a fraction of the actuator's kp bound (0..1].
    pub stiffness: f64,
    /// Damping, a fraction of the actuator's kd bound (0..1].
    pub damping: f64,
    /// Smallest correlation of the measured with the commanded displacement (polarity).
    pub polarity_min: f64,
    /// The measured peak-to-peak motion over the commanded lies in `[range_min, 2 - range_min]`.
    pub range_min: f64,
    /// Largest RMS tracking error, a fraction of the amplitude.
    pub tracking_rms_max: f64,
    /// Largest RMS difference between the torque the board reports and the model's for the
    /// motion, on the gantry (N m, board side).
    pub torque_residual_max_nm: f64,
    /// Hottest winding allowed on any board during the step (°C).
    pub temperature_max_c: f64,
}

/// Gravity compensation on the gantry: the model's gravity torque as feed-forward, the
/// measured holding torque against it joint by joint (this checks the mass model).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GravityHold {
    /// Time held before measuring (s).
    pub settle_s: f64,
    /// Measuring window (s).
    pub window_s: f64,
    /// Largest |τ_measured - τ_gravity(q)| of an actuated joint (N m).
    pub residual_max: f64,
}

/// The calibration ledger: the offsets found at rest against the last passing run's; the
/// ledger is written anew when they agree (or on the first run).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Largest change of an actuator's hanging reading (rad, board side).
    pub hanging_drift_max: f64,
    /// Largest change of a sole's zero (N).
    pub sole_drift_max: f64,
    /// Largest change of the gyro bias (rad/s).
    pub gyro_drift_max: f64,
}

/// The ring against the robot's manifest, in PRE-OP (a bus target only).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Identity {
    /// The manifest, relative to the robot's directory (robots/draco3).
    pub manifest: String,
}

/// Every board's parameters read back in PRE-OP against its `.params` file (a bus target
/// only); writing them needs `--write-params`.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Parameters {}

/// The exchanges' health with the outputs off (a bus target only). No exchange may be lost
/// (late past the PDU timeout, or short of the working counter): the gate latches a bus fault
/// on the first.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BusHealthStep {
    /// How long (s).
    pub duration_s: f64,
    /// Largest median round trip of an exchange (ms); the 99th percentile and the longest are
    /// reported.
    pub round_trip_p50_max_ms: f64,
}

/// Lowering and standing: the robot's estimator and controller run; Initialize on the gantry,
/// the winch paid out to contact, Stand with the gantry holding, its share released, then
/// Balance alone.
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LowerAndStand {
    /// Time for Initialize's joint-space move to the nominal posture (s).
    pub initialize_s: f64,
    /// The winch's speed (m/s).
    pub lower_speed_mps: f64,
    /// Farthest the winch may pay out before both soles carry load (m).
    pub lower_max_m: f64,
    /// A sole carries load above this force (N).
    pub contact_n: f64,
    /// Time standing up with the gantry holding (s).
    pub stand_s: f64,
    /// Time over which the gantry's share goes to zero (s).
    pub release_s: f64,
    /// Time balancing alone (s).
    pub balance_s: f64,
    /// The soles' asymmetry is watched once they carry this share of the weight.
    pub loaded_share: f64,
    /// Largest |F_left - F_right| / (F_left + F_right).
    pub asymmetry_max: f64,
    /// Largest tilt of the torso from upright (rad, from the IMU).
    pub tilt_max_rad: f64,
    /// At the end the soles carry the weight to within this share.
    pub weight_share_tol: f64,
}

/// What a step does, with its gates.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepKind {
    /// [`Identity`].
    Identity(Identity),
    /// [`Parameters`].
    Parameters(Parameters),
    /// [`BusHealthStep`].
    BusHealth(BusHealthStep),
    /// [`EstopProof`].
    EstopProof(EstopProof),
    /// [`SensorsAtRest`].
    SensorsAtRest(SensorsAtRest),
    /// [`Calibration`].
    Calibration(Calibration),
    /// [`Arming`].
    Arming(Arming),
    /// [`JointTest`].
    JointTest(JointTest),
    /// [`GravityHold`].
    GravityHold(GravityHold),
    /// [`LowerAndStand`].
    LowerAndStand(LowerAndStand),
}

impl StepKind {
    /// The kind's name in a script.
    pub fn name(&self) -> &'static str {
        match self {
            StepKind::Identity(_) => "identity",
            StepKind::Parameters(_) => "parameters",
            StepKind::BusHealth(_) => "bus_health",
            StepKind::EstopProof(_) => "estop_proof",
            StepKind::SensorsAtRest(_) => "sensors_at_rest",
            StepKind::Calibration(_) => "calibration",
            StepKind::Arming(_) => "arming",
            StepKind::JointTest(_) => "joint_test",
            StepKind::GravityHold(_) => "gravity_hold",
            StepKind::LowerAndStand(_) => "lower_and_stand",
        }
    }

    /// Whether the step proves the robot safe to go on; `--from` never skips one.
    pub fn is_safety(&self) -> bool {
        self.needs_bus() || matches!(self, StepKind::EstopProof(_) | StepKind::SensorsAtRest(_))
    }

    /// Whether the step checks the bus (on a target without one it does not apply).
    pub fn needs_bus(&self) -> bool {
        matches!(
            self,
            StepKind::Identity(_) | StepKind::Parameters(_) | StepKind::BusHealth(_)
        )
    }

    /// Whether the step keeps every output off (it may come before the e-stop proof).
    pub fn keeps_outputs_off(&self) -> bool {
        self.needs_bus()
    }

    /// Whether the step must run in PRE-OP, before any cycle.
    pub fn before_op(&self) -> bool {
        matches!(self, StepKind::Identity(_) | StepKind::Parameters(_))
    }

    /// Whether the step drives the motors (it needs an armed robot).
    pub fn moves(&self) -> bool {
        matches!(
            self,
            StepKind::JointTest(_) | StepKind::GravityHold(_) | StepKind::LowerAndStand(_)
        )
    }
}

/// One step.
#[derive(Debug, Clone, Deserialize, PartialEq)]
pub struct Step {
    /// Its name in the report and for `--from`.
    pub name: String,
    /// What it does.
    #[serde(flatten)]
    pub kind: StepKind,
}

/// A script.
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Script {
    /// The steps, in order.
    pub step: Vec<Step>,
}

impl Script {
    /// Reads the script at `path`.
    pub fn load(path: &Path) -> Result<Self, ScriptError> {
        super::toml_file::load(path)
    }

    /// Parses a script's text.
    pub fn parse(text: &str) -> Result<Self, toml::de::Error> {
        toml::from_str(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_names_its_kind_and_every_gate() {
        let s = Script::parse(
            "[[step]]\nname = \"e\"\nkind = \"estop_proof\"\nlatency_cycles_max = 0\n",
        )
        .unwrap();
        assert_eq!(
            s.step[0].kind,
            StepKind::EstopProof(EstopProof {
                latency_cycles_max: 0
            })
        );
        let unknown = Script::parse("[[step]]\nname = \"x\"\nkind = \"dance\"\n");
        assert!(unknown.unwrap_err().to_string().contains("dance"));
        let missing = Script::parse("[[step]]\nname = \"e\"\nkind = \"estop_proof\"\n");
        assert!(missing
            .unwrap_err()
            .to_string()
            .contains("latency_cycles_max"));
    }
}
