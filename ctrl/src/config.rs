//! Controller configuration: every gain, weight and timing, loaded from a TOML file
//! (`robots/draco3/wbc.toml`). Defaults are the lab's simulation gains (PnC `config/draco/pnc.yaml`
//! `sim_*` values; docs/draco3.md "Controller").

use serde::Deserialize;
use std::path::Path;

/// Errors while loading the configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The file is not valid TOML for this schema.
    #[error("parsing {path}: {source}")]
    Parse {
        /// File.
        path: String,
        /// Cause.
        source: toml::de::Error,
    },
    /// A value is out of range.
    #[error("invalid configuration: {0}")]
    Invalid(String),
}

/// A configuration key names a joint the model does not have.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: the model has no joint {joint}")]
pub struct UnknownJoint {
    /// The key.
    pub key: &'static str,
    /// The joint it names.
    pub joint: String,
}

/// PD gains with a QP weight, per axis.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Gains3 {
    /// QP weight per row.
    pub weight: [f64; 3],
    /// Proportional gains.
    pub kp: [f64; 3],
    /// Derivative gains.
    pub kd: [f64; 3],
}

/// The ICP/CoM task (paper eq. 10).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IcpConfig {
    /// QP weights (x, y, height).
    pub weight: [f64; 3],
    /// ICP proportional gains (x, y) and height kp.
    pub kp: [f64; 3],
    /// ICP derivative (unused in x, y) and height kd.
    pub kd: [f64; 3],
    /// ICP integral gains (x, y).
    pub ki: [f64; 2],
    /// Leak rate of the integral (1/s).
    pub leak_rate: f64,
    /// Integral clamp (m).
    pub integral_limit: f64,
}

/// Foot or hand tasks: weights in contact and in swing, gains.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct EndEffectorConfig {
    /// Weight while in contact (or at its maximum).
    pub weight_contact: [f64; 3],
    /// Weight in swing (or at its minimum).
    pub weight_swing: [f64; 3],
    /// Proportional gains.
    pub kp: [f64; 3],
    /// Derivative gains.
    pub kd: [f64; 3],
}

/// Upper-body joint posture: one weight, gains per joint in `joints` order.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PostureConfig {
    /// Joint names.
    pub joints: Vec<String>,
    /// QP weight per joint.
    pub weight: f64,
    /// QP weight per joint while a foot is leaving or off the ground (default: `weight`),
    /// ramped with the foot's contact transition (docs/ihwbc.md "Contact transitions").
    #[serde(default)]
    pub weight_swing: Option<f64>,
    /// Gains per joint.
    pub kp: Vec<f64>,
    /// Derivative gains per joint.
    pub kd: Vec<f64>,
}

impl PostureConfig {
    /// The weight in single support.
    pub fn weight_in_swing(&self) -> f64 {
        self.weight_swing.unwrap_or(self.weight)
    }
}

/// Contacts and QP regularisation.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct QpConfig {
    /// `λ_q̈`.
    pub lambda_qddot: f64,
    /// Wrench regularisation per foot, `[fx fy fz τx τy τz]` in the foot frame.
    pub lambda_rf: [f64; 6],
    /// Maximum normal force per foot (N).
    pub rf_z_max: f64,
    /// The normal-force bound of a foot about to leave, or just joining, the contact set (N).
    pub rf_z_min: f64,
    /// Friction coefficient.
    pub mu: f64,
    /// Half length of the WBC's support rectangle (m).
    pub foot_half_length: f64,
    /// Half width (m).
    pub foot_half_width: f64,
    /// Time constant (s) with which a contact foot's task references follow its measured
    /// sole pose while its centre of pressure stays off the sole's edges, in Balance, Sway,
    /// Squat and walking (docs/ihwbc.md, "Contact references"); absent: held where they were
    /// set.
    #[serde(default)]
    pub contact_follow_time: Option<f64>,
}

/// Joint integrator.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct IntegratorConfig {
    /// Velocity leak cutoff (Hz).
    pub vel_cutoff_hz: f64,
    /// What the velocity set-point leaks toward: `"measured"` (default) or `"zero"` (PnC).
    #[serde(default = "measured_leak")]
    pub velocity_leak: crate::integrator::VelocityLeak,
    /// Position leak cutoff (Hz).
    pub pos_cutoff_hz: f64,
    /// Max set-point distance from the measured position (rad).
    pub max_pos_err: f64,
    /// (joint name suffix, rad): a tighter distance for these joints, first match wins
    /// (docs/ihwbc.md, "Joint set-points": the stance ankles).
    #[serde(default)]
    pub max_pos_err_joints: Vec<(String, f64)>,
}

impl IntegratorConfig {
    /// The largest set-point distance from the measured position for `joint` (rad).
    pub fn max_pos_err_of(&self, joint: &str) -> f64 {
        self.max_pos_err_joints
            .iter()
            .find(|(suffix, _)| joint.ends_with(suffix.as_str()))
            .map_or(self.max_pos_err, |(_, e)| *e)
    }
}

fn measured_leak() -> crate::integrator::VelocityLeak {
    crate::integrator::VelocityLeak::Measured
}

/// State-machine timings and targets.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BehaviorConfig {
    /// Initialize: duration of the joint-space move to the nominal posture (s).
    pub ini_joint_dur: f64,
    /// Nominal posture: (joint, angle) pairs; other joints 0.
    pub ini_joint_pos: Vec<(String, f64)>,
    /// Standup duration (s).
    pub stand_dur: f64,
    /// Target base (`torso_com_link`) height (m).
    pub base_height: f64,
    /// Contact transition: rf_z_max ramp time (s).
    pub rf_z_max_time: f64,
    /// First-tick smoothing duration (s).
    pub smoothing_dur: f64,
    /// Task-weight / contact ramp time for one-leg transitions (s).
    pub transition_dur: f64,
    /// CoM move duration for MoveCoM states (s).
    pub com_move_dur: f64,
    /// Foot lift / land duration (s).
    pub foot_move_dur: f64,
    /// Balance's lean against a sustained push (`[behavior.lean]`; off when absent).
    #[serde(default)]
    pub lean: LeanConfig,
    /// The hand-reach behaviour (`[behavior.reach]`; the defaults when absent).
    #[serde(default)]
    pub reach: ReachConfig,
}

/// The hand-reach behaviour (docs/ihwbc.md "Reaching"): the hand's minimum-jerk move takes
/// `duration`, and the base height moves by as much as the hand's height, within
/// `[base_height_min, base_height_max]` (the legs' range the robot balances in).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReachConfig {
    /// Duration of the hand's move to its target, and back (s).
    pub duration: f64,
    /// Lowest base height a reach takes the robot to (m).
    pub base_height_min: f64,
    /// Highest base height a reach takes the robot to (m).
    pub base_height_max: f64,
}

impl Default for ReachConfig {
    /// A 3 s move (the lab's hand-reaching duration, docs/draco3.md "Reaching"), the base
    /// between 0.6 m (knees at about 150°) and 3.5 cm short of the straight legs (1.035 m).
    fn default() -> Self {
        ReachConfig {
            duration: 3.0,
            base_height_min: 0.6,
            base_height_max: 1.0,
        }
    }
}

/// Balance's lean against a sustained push (docs/ihwbc.md "Leaning against a push"): the
/// push is estimated in CMP units and the CoM reference moves `gain` times it the other way.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LeanConfig {
    /// Fraction of the push's CMP shift taken up by moving the CoM against it (0 = off, < 1).
    pub gain: f64,
    /// Time constant of the push estimate's low-pass filter (s).
    pub time_constant: f64,
    /// Largest lean of the CoM reference from the stance's centre (m).
    pub limit: f64,
    /// Push estimates shorter than this lean nothing (m): below it, the estimate is the soles'
    /// own error in making the QP's contact forces, not a push.
    pub deadband: f64,
}

impl BehaviorConfig {
    /// The nominal posture (`ini_joint_pos`, the other joints at 0) in `model`'s joint order:
    /// where Initialize moves the robot and where every simulated run starts.
    pub fn nominal_posture(&self, model: &model::Model) -> Result<Vec<f64>, UnknownJoint> {
        let mut q = vec![0.0; model.njoints()];
        for (name, v) in &self.ini_joint_pos {
            let j = model.joint_id(name).ok_or_else(|| UnknownJoint {
                key: "behavior.ini_joint_pos",
                joint: name.clone(),
            })?;
            q[j] = *v;
        }
        Ok(q)
    }
}

/// Low-level joint impedance gains sent with the commands.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ImpedanceConfig {
    /// (joint name pattern, kp, kd): first match wins; the pattern matches a name suffix.
    pub gains: Vec<(String, f64, f64)>,
}

/// The whole controller configuration.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WbcConfig {
    /// Control period (s).
    pub dt: f64,
    /// Gravity magnitude used by the ICP law (m/s^2).
    pub gravity: f64,
    /// QP and contacts.
    pub qp: QpConfig,
    /// CoM/ICP task.
    pub icp: IcpConfig,
    /// Torso orientation task (`torso_com_link`).
    pub torso_ori: Gains3,
    /// Upper-body posture.
    pub upper_body: PostureConfig,
    /// Foot position tasks.
    pub foot_pos: EndEffectorConfig,
    /// Foot orientation tasks.
    pub foot_ori: EndEffectorConfig,
    /// Hand position tasks (`weight_swing` = off level, `weight_contact` = reaching level).
    pub hand_pos: EndEffectorConfig,
    /// Hand orientation tasks.
    pub hand_ori: EndEffectorConfig,
    /// Joint integrator.
    pub integrator: IntegratorConfig,
    /// Behaviours.
    pub behavior: BehaviorConfig,
    /// Joint impedance.
    pub impedance: ImpedanceConfig,
    /// Walking timing (DCM plan, swing) shared with the planner.
    pub walking: planner::DcmConfig,
    /// Footstep kinematic limits.
    pub step_limits: planner::StepLimits,
    /// Push recovery by stepping (the planner's capture step).
    pub capture: planner::CaptureConfig,
    /// Footholds on known terrain (the planner's).
    pub footholds: planner::FootholdConfig,
    /// Stepping details of the controller.
    pub stepping: SteppingConfig,
    /// Torque and joint-acceleration limits of the QP (eq. 1e, 1f).
    pub limits: crate::limits::LimitsConfig,
    /// The state estimates the controller accepts.
    pub safety: SafetyConfig,
}

/// The range of state estimates the controller acts on; outside it, it goes to damping
/// (docs/safety.md "The controller's input check").
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SafetyConfig {
    /// How far past its URDF position limits a joint may read (rad).
    pub joint_margin: f64,
    /// How many times its URDF velocity limit a joint may move.
    pub rate_factor: f64,
    /// How many consecutive samples a joint must move past that bound before the controller
    /// goes to damping (1: the first; docs/safety.md "The controller's input check").
    pub rate_samples: u32,
    /// How far from 1 the base quaternion's norm may be.
    pub quaternion_tolerance: f64,
}

/// How the controller executes a plan (PnC `walking:` block, docs/draco3.md "Controller").
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SteppingConfig {
    /// Sole force that ends a swing once half of it has passed (N); 0 turns force sensing off
    /// and the swing ends at its planned time.
    pub early_touchdown_force: f64,
    /// The swing curve ends this far below the planned sole height (m), so the sole meets the
    /// ground before the curve ends and the touchdown is felt, not assumed.
    pub touchdown_depth: f64,
    /// Longest wait past the planned touchdown for the sole to feel the ground (s).
    pub late_touchdown_max: f64,
    /// Speed at which a late sole keeps descending to find the ground (m/s).
    pub touchdown_search_speed: f64,
    /// Use the modified swing Jacobian (PnC `use_modified_swing_jac`): the swing-foot task
    /// rows lose their floating-base columns, so the swing task moves the leg, not the torso.
    pub modified_swing_jacobian: bool,
}

impl WbcConfig {
    /// Loads and validates a TOML file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ConfigError> {
        let p = path.as_ref();
        let text = std::fs::read_to_string(p).map_err(|source| ConfigError::Io {
            path: p.display().to_string(),
            source,
        })?;
        Self::parse(&text, &p.display().to_string())
    }

    /// Parses and validates TOML text (`origin` names it in errors).
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let c: WbcConfig = toml::from_str(text).map_err(|source| ConfigError::Parse {
            path: origin.into(),
            source,
        })?;
        c.validate()?;
        Ok(c)
    }

    /// DRACO 3's configuration: `draco3/wbc.toml` of the robot directory.
    pub fn draco3(dir: &model::RobotDir) -> Result<Self, ConfigError> {
        Self::load(dir.wbc_toml())
    }

    fn validate(&self) -> Result<(), ConfigError> {
        let bad = |m: &str| Err(ConfigError::Invalid(m.into()));
        if !(self.dt > 0.0 && self.dt < 0.1) {
            return bad("dt must be in (0, 0.1) s");
        }
        if self.qp.mu <= 0.0 || self.qp.rf_z_max <= 0.0 {
            return bad("qp.mu and qp.rf_z_max must be positive");
        }
        if matches!(self.qp.contact_follow_time, Some(t) if !(t.is_finite() && t >= 0.0)) {
            return bad("qp.contact_follow_time must be a non-negative number of seconds");
        }
        if self.safety.rate_samples == 0 {
            return bad("safety.rate_samples must be at least 1 (0 would trip on every sample)");
        }
        if self
            .integrator
            .max_pos_err_joints
            .iter()
            .any(|(_, e)| e.is_nan() || *e < 0.0)
        {
            return bad("integrator.max_pos_err_joints: each distance must be non-negative");
        }
        if self.qp.lambda_qddot <= 0.0 {
            return bad("qp.lambda_qddot must be positive (it makes the cost Hessian definite)");
        }
        let w = &self.walking;
        if !(w.t_ds > 0.0 && w.t_ss > 0.0 && w.t_transfer >= 0.0) {
            return bad("walking.t_ds and t_ss must be positive, t_transfer non-negative");
        }
        if !(0.0..=1.0).contains(&w.alpha_ds) || !(0.0..1.0).contains(&w.percentage_settle) {
            return bad("walking.alpha_ds must be in [0, 1], percentage_settle in [0, 1)");
        }
        let l = &self.step_limits;
        if !(l.min_width > 0.0 && l.min_width <= l.nominal_width && l.nominal_width <= l.max_width)
        {
            return bad("step_limits: need 0 < min_width <= nominal_width <= max_width");
        }
        let c = &self.capture;
        if !(c.icp_margin >= 0.0
            && c.landing_margin >= 0.0
            && c.transfer >= 0.0
            && c.t_ss > 0.0
            && c.t_ds > 0.0)
        {
            return bad(
                "capture: need icp_margin, landing_margin, transfer >= 0, t_ss > 0 and t_ds > 0",
            );
        }
        if !(c.swing_height > 0.0 && c.swing_height <= l.max_swing_height) {
            return bad("capture.swing_height must be in (0, step_limits.max_swing_height]");
        }
        let f = &self.footholds;
        if !(f.sole_half_length > 0.0 && f.edge_margin >= 0.0 && f.face_margin >= 0.0) {
            return bad("footholds: need sole_half_length > 0, edge_margin and face_margin >= 0");
        }
        let lim = &self.limits;
        if !(lim.qdd_brake > 0.0 && lim.qdd_brake <= lim.qdd_max) {
            return bad("limits: need 0 < qdd_brake <= qdd_max");
        }
        if !(lim.torque_fraction > 0.0 && lim.torque_fraction <= 1.0) {
            return bad("limits.torque_fraction must be in (0, 1]");
        }
        if !(0.0..=0.02).contains(&lim.latency_s) {
            return bad("limits.latency_s must be in [0, 0.02] s");
        }
        let lean = &self.behavior.lean;
        let lean_off = lean.gain == 0.0;
        if !((0.0..1.0).contains(&lean.gain)
            && (lean_off
                || (lean.time_constant > 0.0 && lean.limit >= 0.0 && lean.deadband >= 0.0)))
        {
            return bad(
                "behavior.lean: need 0 <= gain < 1, time_constant > 0, limit >= 0, deadband >= 0",
            );
        }
        let reach = &self.behavior.reach;
        if !(reach.duration > 0.0 && reach.base_height_min < reach.base_height_max) {
            return bad("behavior.reach: need duration > 0 and base_height_min < base_height_max");
        }
        let s = &self.safety;
        if !(s.joint_margin >= 0.0 && s.rate_factor > 0.0 && s.quaternion_tolerance > 0.0) {
            return bad(
                "safety: need joint_margin >= 0, rate_factor > 0, quaternion_tolerance > 0",
            );
        }
        if !(self.qp.rf_z_min > 0.0 && self.qp.rf_z_min < self.qp.rf_z_max) {
            return bad("qp.rf_z_min must be in (0, rf_z_max)");
        }
        let n = self.upper_body.joints.len();
        if !(self.upper_body.weight > 0.0 && self.upper_body.weight_in_swing() > 0.0) {
            return bad("upper_body.weight and weight_swing must be positive");
        }
        if self.upper_body.kp.len() != n || self.upper_body.kd.len() != n {
            return bad("upper_body.kp and kd need one value per joint");
        }
        Ok(())
    }

    /// Impedance gains (kp, kd) of a joint.
    pub fn impedance_of(&self, joint: &str) -> (f64, f64) {
        self.impedance
            .gains
            .iter()
            .find(|(p, _, _)| joint.ends_with(p.as_str()))
            .map_or((0.0, 0.0), |g| (g.1, g.2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_joint_takes_the_first_matching_set_point_distance() {
        let c = IntegratorConfig {
            vel_cutoff_hz: 2.0,
            velocity_leak: crate::integrator::VelocityLeak::Measured,
            pos_cutoff_hz: 0.5,
            max_pos_err: 0.2,
            max_pos_err_joints: vec![("ankle_fe".into(), 0.03), ("fe".into(), 0.1)],
        };
        assert_eq!(c.max_pos_err_of("l_ankle_fe"), 0.03);
        assert_eq!(c.max_pos_err_of("r_hip_fe"), 0.1);
        assert_eq!(c.max_pos_err_of("r_ankle_ie"), 0.2);
    }
}
