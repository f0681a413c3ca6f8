//! What the controller sends the joints: a mode and, per joint, an impedance set-point
//! (`draco.command_t`; docs/architecture.md "Channels").

use super::UnknownValue;

/// Joint command mode (the values of `draco.command_t.MODE_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// No torque.
    Off = 0,
    /// Bridge-side damping.
    Damping = 1,
    /// Joint impedance `τ_ff + kp (q_des - q) + kd (q̇_des - q̇)`.
    JointImpedance = 2,
}

/// Per-joint commands for the model's joints.
#[derive(Clone, Debug)]
pub struct JointCommand {
    /// Whole-robot mode.
    pub mode: Mode,
    /// Position set-points (rad).
    pub q_des: Vec<f64>,
    /// Velocity set-points (rad/s).
    pub qd_des: Vec<f64>,
    /// Feed-forward torques (N m).
    pub tau_ff: Vec<f64>,
    /// Stiffness (N m/rad).
    pub kp: Vec<f64>,
    /// Damping (N m s/rad).
    pub kd: Vec<f64>,
    /// Rolling-knee internal forces (left, right).
    pub knee_int_force: [f64; 2],
}

impl JointCommand {
    /// No torque on `n` joints, the impedance gains `kp`, `kd`.
    pub(super) fn off(n: usize, kp: Vec<f64>, kd: Vec<f64>) -> Self {
        JointCommand {
            mode: Mode::Off,
            q_des: vec![0.0; n],
            qd_des: vec![0.0; n],
            tau_ff: vec![0.0; n],
            kp,
            kd,
            knee_int_force: [0.0; 2],
        }
    }

    /// A command that holds no posture: `mode` (off or damping) at the measured joints `qj`.
    pub(super) fn passive(&mut self, mode: Mode, qj: &[f64]) {
        self.mode = mode;
        self.q_des.copy_from_slice(qj);
        self.qd_des.fill(0.0);
        self.tau_ff.fill(0.0);
    }
}

impl From<Mode> for i8 {
    /// The mode's wire value (`draco.command_t.MODE_*`).
    fn from(m: Mode) -> i8 {
        m as i8
    }
}

impl TryFrom<i8> for Mode {
    type Error = UnknownValue;

    /// The mode of a wire value (`draco.command_t.MODE_*`).
    fn try_from(value: i8) -> Result<Self, UnknownValue> {
        [Mode::Off, Mode::Damping, Mode::JointImpedance]
            .into_iter()
            .find(|m| *m as i8 == value)
            .ok_or(UnknownValue {
                what: "joint command mode",
                value: value.into(),
            })
    }
}
