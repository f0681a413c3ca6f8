//! Standup (PnC `DoubleSupportStandUp`): the WBC takes over from the joint-space posture on
//! both feet; the CoM moves over the middle of the feet and the base rises to
//! `behavior.base_height` over `behavior.stand_dur` (minimum jerk), then Balance.

use super::balance::Balance;
use super::command::Mode;
use super::shared::{feet_mid, set_com_move, set_height, Shared};
use super::{Behaviour, Transition};
use crate::curves::min_jerk;
use crate::wbc::Wbc;
use nalgebra::{Rotation3, UnitQuaternion, Vector2, Vector3};

/// The stand-up move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Standup {
    com_from: Vector2<f64>,
    com_to: Vector2<f64>,
    z_from: f64,
}

impl Standup {
    /// Before its first tick.
    pub fn new() -> Self {
        Standup {
            com_from: Vector2::zeros(),
            com_to: Vector2::zeros(),
            z_from: 0.0,
        }
    }

    /// First tick: starts the WBC from the measured state `(q, v)`. The feet hold where they
    /// stand, the torso faces their mean heading, the upper body holds the nominal posture,
    /// both feet join the contact set with their force bounds rising over
    /// `behavior.rf_z_max_time`, and the output blends from the current set-points (joint
    /// impedance on) or the measured posture.
    pub fn enter(&mut self, s: &mut Shared, wbc: &mut Wbc, q: &[f64], v: &[f64]) {
        let now = s.t;
        wbc.update_tasks(q, v);
        wbc.reset_integrator(&s.qj, &s.zeros);
        let d = wbc.data();
        self.com_from = Vector2::new(d.com.x, d.com.y);
        self.z_from = d.o_m_f[wbc.tasks().com.height_frame].translation.z;
        let soles = [0, 1].map(|k| d.o_m_f[wbc.contact_frame(k)]);
        let mut yaw = 0.0;
        for (k, sole) in soles.iter().enumerate() {
            let t = wbc.tasks_mut();
            t.foot_pos[k].pos_des = sole.translation;
            t.foot_pos[k].vel_des = Vector3::zeros();
            let r = Rotation3::from_matrix_unchecked(sole.rotation);
            t.foot_ori[k].rot_des = UnitQuaternion::from_rotation_matrix(&r);
            yaw += r.euler_angles().2 / 2.0;
        }
        self.com_to = feet_mid(wbc);
        wbc.tasks_mut().torso_ori.rot_des = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        let ub = &mut wbc.tasks_mut().upper_body;
        for (q_des, &j) in ub.q_des.iter_mut().zip(&ub.joints) {
            *q_des = s.q_nominal[j];
        }
        wbc.reset_contacts(now, s.behavior.rf_z_max_time);
        wbc.tasks_mut().com.integral = Vector2::zeros();
        if s.cmd.mode == Mode::JointImpedance {
            s.q_start.copy_from_slice(&s.cmd.q_des);
        } else {
            s.q_start.copy_from_slice(&s.qj);
        }
        s.wbc_start = now;
    }

    /// CoM and base height along their moves; Balance once they end.
    pub fn step(&mut self, s: &Shared, wbc: &mut Wbc) -> Transition {
        let (b, e) = (&s.behavior, s.elapsed());
        set_com_move(wbc, self.com_from, self.com_to, b.stand_dur, e);
        set_height(wbc, min_jerk(self.z_from, b.base_height, b.stand_dur, e));
        if e >= b.stand_dur {
            return Transition::To(Behaviour::Balance(Balance::new(self.com_to, b.base_height)));
        }
        Transition::Stay
    }
}
