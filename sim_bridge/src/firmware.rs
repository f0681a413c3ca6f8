//! The actuators' joint-impedance firmware, emulated: `τ = τ_ff + kp (q_des - q) + kd (q̇_des - q̇)`
//! (Apptronik axon firmware; the gains are in docs/draco3.md, Controller), a damping mode
//! `τ = -d q̇` and an off mode. The effort clamp is the plant's ([`crate::Plant::set_torques`]),
//! which records the demand before it so saturation is measured, never hidden.

/// Per-joint mode (the values of `draco.command_t.MODE_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointMode {
    /// No torque.
    Off,
    /// Viscous damping with the firmware's own gain.
    Damping,
    /// Joint impedance around the set-points.
    JointImpedance,
}

/// The emulated firmware for every joint.
#[derive(Clone, Debug)]
pub struct Firmware {
    /// Damping gain used in damping mode (N m s/rad).
    pub damping: Vec<f64>,
    /// Joints that carry no actuator (the proximal knee joints).
    pub passive: Vec<bool>,
}

/// One joint's set-points.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SetPoint {
    /// Position (rad).
    pub q: f64,
    /// Velocity (rad/s).
    pub qd: f64,
    /// Feed-forward torque (N m).
    pub tau: f64,
    /// Stiffness (N m/rad).
    pub kp: f64,
    /// Damping (N m s/rad).
    pub kd: f64,
}

impl Firmware {
    /// DRACO 3's boards (docs/draco3.md, Controller): damping `0.5 effort / velocity` per
    /// joint from the model's limits, the proximal joint of each rolling knee passive.
    pub fn draco3(model: &model::Model, parts: &model::Parts) -> Self {
        let mut passive = vec![false; model.njoints()];
        for k in &parts.knees {
            passive[k.proximal] = true;
        }
        Firmware {
            damping: model
                .limits
                .iter()
                .map(|l| 0.5 * l.effort / l.velocity)
                .collect(),
            passive,
        }
    }

    /// Torque joint `j` asks for at measured `(q, qd)`, before the effort clamp (0 if not
    /// finite).
    pub fn torque(&self, j: usize, mode: JointMode, sp: &SetPoint, q: f64, qd: f64) -> f64 {
        if self.passive[j] {
            return 0.0;
        }
        let t = match mode {
            JointMode::Off => 0.0,
            JointMode::Damping => -self.damping[j] * qd,
            JointMode::JointImpedance => sp.tau + sp.kp * (sp.q - q) + sp.kd * (sp.qd - qd),
        };
        if t.is_finite() {
            t
        } else {
            0.0
        }
    }
}
