//! What every behaviour reads and writes besides its own parameters: the clock, the measured
//! joint posture, the posture a move starts from, the command being built, and the
//! configuration's `[behavior]`, `[walking]` and `[stepping]` (kept here, apart from the WBC
//! the behaviours drive).

use super::command::{JointCommand, Mode};
use crate::config::{BehaviorConfig, SteppingConfig};
use crate::curves::{half_cosine, min_jerk, Sample};
use crate::wbc::{Wbc, WbcOutput};
use nalgebra::Vector2;

/// The state the behaviours share.
pub(super) struct Shared {
    /// Time of the current tick (s).
    pub t: f64,
    /// Time the current behaviour (or phase) was entered (s).
    pub t_enter: f64,
    /// Measured joint positions (a non-finite reading as 0).
    pub qj: Vec<f64>,
    /// The joint set-points a move starts from.
    pub q_start: Vec<f64>,
    /// The nominal posture (`behavior.ini_joint_pos`).
    pub q_nominal: Vec<f64>,
    /// Zero joint rates.
    pub zeros: Vec<f64>,
    /// Behaviour timings and targets.
    pub behavior: BehaviorConfig,
    /// Walking timing.
    pub walking: planner::DcmConfig,
    /// How plans are stepped.
    pub stepping: SteppingConfig,
    /// The command of this tick.
    pub cmd: JointCommand,
    /// When the WBC was last started (the output blend's time 0, s).
    pub wbc_start: f64,
}

impl Shared {
    /// Time in the current behaviour (s).
    pub fn elapsed(&self) -> f64 {
        self.t - self.t_enter
    }

    /// The WBC's output, faded in over `behavior.smoothing_dur` from the set-points the WBC
    /// started from (half-cosine), as a joint-impedance command.
    pub fn blend_whole_body_output(&mut self, out: &WbcOutput) {
        let s = half_cosine(
            0.0,
            1.0,
            self.behavior.smoothing_dur,
            self.t - self.wbc_start,
        )
        .pos;
        let c = &mut self.cmd;
        for j in 0..self.qj.len() {
            c.tau_ff[j] = s * out.tau[j];
            c.qd_des[j] = s * out.qd_des[j];
            c.q_des[j] = self.q_start[j] + s * (out.q_des[j] - self.q_start[j]);
        }
        c.knee_int_force = out.f_int;
        c.mode = Mode::JointImpedance;
    }

    /// The torques of a fixed-base solve, at the measured posture with no joint stiffness.
    pub fn torque_output(&mut self, out: &WbcOutput) {
        let c = &mut self.cmd;
        c.mode = Mode::JointImpedance;
        c.q_des.copy_from_slice(&self.qj);
        c.qd_des.fill(0.0);
        c.tau_ff.copy_from_slice(&out.tau);
        c.kp.fill(0.0);
        c.kd.fill(0.0);
        c.knee_int_force = out.f_int;
    }
}

/// The CoM (x, y) reference of a minimum-jerk move from `from` to `to` over `duration`, at
/// `e` into it.
pub(super) fn set_com_move(
    wbc: &mut Wbc,
    from: Vector2<f64>,
    to: Vector2<f64>,
    duration: f64,
    e: f64,
) {
    let (x, y) = (
        min_jerk(from.x, to.x, duration, e),
        min_jerk(from.y, to.y, duration, e),
    );
    wbc.tasks_mut().com.set_com_reference(
        Vector2::new(x.pos, y.pos),
        Vector2::new(x.vel, y.vel),
        Vector2::new(x.acc, y.acc),
    );
}

/// The base-height reference.
pub(super) fn set_height(wbc: &mut Wbc, z: Sample) {
    wbc.tasks_mut().com.set_height_reference(z);
}

/// The point (x, y) midway between the soles.
/// The height of the level the soles stand on: their mean height when that is more than
/// `LEVEL_CHANGE` off the estimator's ground (terrain, docs/draco3.md "Terrain"), else 0.
pub(super) fn stance_level(wbc: &Wbc) -> f64 {
    let d = wbc.data();
    let z = |k: usize| d.o_m_f[wbc.contact_frame(k)].translation.z;
    let level = (z(0) + z(1)) / 2.0;
    if level.abs() > planner::swing::LEVEL_CHANGE {
        level
    } else {
        0.0
    }
}

pub(super) fn feet_mid(wbc: &Wbc) -> Vector2<f64> {
    let d = wbc.data();
    let p = |k: usize| d.o_m_f[wbc.contact_frame(k)].translation;
    let m = (p(0) + p(1)) / 2.0;
    Vector2::new(m.x, m.y)
}
