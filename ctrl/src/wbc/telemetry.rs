//! A read-only snapshot of one WBC tick for telemetry (`DRACO_WBC`; docs/architecture.md
//! "Channels"): references against what the model says the robot did, the contact wrenches in
//! world axes, every task's weight and error, and what the limits did.

use super::{LimitActivity, Wbc, N_TASKS};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// One tick of the WBC, as telemetry reports it.
#[derive(Clone, Debug, PartialEq)]
pub struct WbcTelemetry<'a> {
    /// CoM reference (x, y) and the model's CoM height.
    pub com_des: [f64; 3],
    /// The model's CoM.
    pub com_act: [f64; 3],
    /// ICP reference (x, y).
    pub icp_des: [f64; 2],
    /// Measured ICP (x, y).
    pub icp_act: [f64; 2],
    /// Desired CMP of the ICP law (eq. 10).
    pub cmp_des: [f64; 2],
    /// Base-height reference and the model's height of the task's frame (m).
    pub base_height_des: f64,
    /// The model's base height (m).
    pub base_height_act: f64,
    /// Torso orientation reference, `[w, x, y, z]`.
    pub torso_quat_des: [f64; 4],
    /// The model's torso orientation, `[w, x, y, z]`.
    pub torso_quat_act: [f64; 4],
    /// Each sole's contact wrench `[τ; f]` about the sole, in world axes (left, right).
    pub foot_wrench: [[f64; 6]; 2],
    /// Each foot's normal-force bound, 0 when it is out of the contact set.
    pub rf_z_max: [f64; 2],
    /// Joint-space accelerations of the solution.
    pub qdd: &'a [f64],
    /// Each task's largest row weight, in [`super::TaskId`] order.
    pub task_weight: [f64; N_TASKS],
    /// Each task's error norm.
    pub task_error: [f64; N_TASKS],
    /// Active-set iterations of the QP.
    pub qp_iterations: u32,
    /// What the torque and acceleration limits did.
    pub limit: LimitActivity,
}

fn quat_wxyz(q: &UnitQuaternion<f64>) -> [f64; 4] {
    let q = q.quaternion();
    [q.w, q.i, q.j, q.k]
}

impl Wbc {
    /// The snapshot of the last tick (no allocation).
    pub fn telemetry(&self) -> WbcTelemetry<'_> {
        let (d, com, out) = (&self.data, &self.tasks.com, &self.out);
        let torso = self.tasks.torso_ori.frame;
        let ra = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            d.o_m_f[torso].rotation,
        ));
        let foot_wrench = std::array::from_fn(|k| {
            // foot-frame [f; τ] -> world [τ; f] about the sole
            let (r, w) = (d.o_m_f[self.contacts[k].frame].rotation, out.wrench[k]);
            let f = r * Vector3::new(w[0], w[1], w[2]);
            let tq = r * Vector3::new(w[3], w[4], w[5]);
            [tq.x, tq.y, tq.z, f.x, f.y, f.z]
        });
        WbcTelemetry {
            com_des: [com.com_des.x, com.com_des.y, d.com.z],
            com_act: d.com.into(),
            icp_des: [com.icp_des.x, com.icp_des.y],
            icp_act: [com.icp.x, com.icp.y],
            cmp_des: [com.cmp_des.x, com.cmp_des.y],
            base_height_des: com.z_des,
            base_height_act: d.o_m_f[com.height_frame].translation.z,
            torso_quat_des: quat_wxyz(&self.tasks.torso_ori.rot_des),
            torso_quat_act: quat_wxyz(&ra),
            foot_wrench,
            rf_z_max: std::array::from_fn(|k| {
                if self.in_contact[k] {
                    self.contacts[k].rf_z_max
                } else {
                    0.0
                }
            }),
            qdd: out.qdd.as_slice(),
            task_weight: std::array::from_fn(|i| {
                self.rows[i].w.iter().fold(0.0, |a: f64, b| a.max(*b))
            }),
            task_error: std::array::from_fn(|i| self.rows[i].err.norm()),
            qp_iterations: out.qp_iterations,
            limit: out.limit,
        }
    }
}
