//! The DRACO 3 task set (PnC `DracoTCIContainer`; docs/ihwbc.md "The problem"): one field per
//! task, named by [`TaskId`], whose table ([`TaskId::ALL`], [`TaskId::name`]) is the only list
//! of them; the rows, their sizes and their first weights all follow from it.

use super::{TaskId, UnsupportedModel, N_TASKS};
use crate::config::{EndEffectorConfig, WbcConfig};
use crate::task::{FrameOrientationTask, FramePositionTask, IcpTask, JointTask, Task, TaskRows};
use model::description::{FEET, HANDS, TORSO};
use model::Model;
use nalgebra::{DVector, UnitQuaternion, Vector2, Vector3};

// the table lists every task once, in the order of its ids
const _: () = {
    let mut i = 0;
    while i < N_TASKS {
        assert!(TaskId::ALL[i] as usize == i);
        i += 1;
    }
};

/// Every task of the WBC.
#[derive(Clone, Debug)]
pub struct Tasks {
    /// CoM / ICP task.
    pub com: IcpTask,
    /// Torso orientation task.
    pub torso_ori: FrameOrientationTask,
    /// Upper-body posture task.
    pub upper_body: JointTask,
    /// Foot position tasks (left, right).
    pub foot_pos: [FramePositionTask; 2],
    /// Foot orientation tasks (left, right).
    pub foot_ori: [FrameOrientationTask; 2],
    /// Hand position tasks (left, right), at `*_hand_contact`.
    pub hand_pos: [FramePositionTask; 2],
    /// Hand orientation tasks (left, right).
    pub hand_ori: [FrameOrientationTask; 2],
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::from(a)
}

fn position(frame: model::FrameId, g: &EndEffectorConfig) -> FramePositionTask {
    FramePositionTask {
        frame,
        kp: v3(g.kp),
        kd: v3(g.kd),
        pos_des: Vector3::zeros(),
        vel_des: Vector3::zeros(),
        acc_des: Vector3::zeros(),
    }
}

fn orientation(frame: model::FrameId, kp: [f64; 3], kd: [f64; 3]) -> FrameOrientationTask {
    FrameOrientationTask {
        frame,
        kp: v3(kp),
        kd: v3(kd),
        rot_des: UnitQuaternion::identity(),
        ang_vel_des: Vector3::zeros(),
        ang_acc_des: Vector3::zeros(),
    }
}

/// The ICP law of eq. 10 on the CoM, and the base height on `torso_com_link`.
fn icp(height_frame: model::FrameId, c: &WbcConfig) -> IcpTask {
    IcpTask {
        height_frame,
        kp_icp: Vector2::new(c.icp.kp[0], c.icp.kp[1]),
        ki_icp: Vector2::new(c.icp.ki[0], c.icp.ki[1]),
        leak_rate: c.icp.leak_rate,
        integral_limit: c.icp.integral_limit,
        kp_z: c.icp.kp[2],
        kd_z: c.icp.kd[2],
        com_des: Vector2::zeros(),
        com_vel_des: Vector2::zeros(),
        com_acc_des: Vector2::zeros(),
        z_des: c.behavior.base_height,
        zd_des: 0.0,
        zdd_des: 0.0,
        gravity: c.gravity,
        integral: Vector2::zeros(),
        icp: Vector2::zeros(),
        cmp_des: Vector2::zeros(),
        icp_des: Vector2::zeros(),
    }
}

impl Tasks {
    /// The tasks of `config` on `model`'s frames and joints, references at zero.
    pub(super) fn new(model: &Model, c: &WbcConfig) -> Result<Self, UnsupportedModel> {
        let frame = |n: &str| {
            model
                .frame_id(n)
                .ok_or_else(|| UnsupportedModel::MissingFrame(n.into()))
        };
        let ub_joints = c
            .upper_body
            .joints
            .iter()
            .map(|n| {
                model
                    .joint_id(n)
                    .ok_or_else(|| UnsupportedModel::MissingJoint(n.into()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut upper_body = JointTask::new(ub_joints);
        upper_body.kp = DVector::from_vec(c.upper_body.kp.clone());
        upper_body.kd = DVector::from_vec(c.upper_body.kd.clone());
        let (lf, rf) = (frame(FEET[0])?, frame(FEET[1])?);
        let (lh, rh) = (frame(HANDS[0])?, frame(HANDS[1])?);
        let (fo, ho) = (&c.foot_ori, &c.hand_ori);
        Ok(Tasks {
            com: icp(frame(TORSO)?, c),
            torso_ori: orientation(frame(TORSO)?, c.torso_ori.kp, c.torso_ori.kd),
            upper_body,
            foot_pos: [position(lf, &c.foot_pos), position(rf, &c.foot_pos)],
            foot_ori: [orientation(lf, fo.kp, fo.kd), orientation(rf, fo.kp, fo.kd)],
            hand_pos: [position(lh, &c.hand_pos), position(rh, &c.hand_pos)],
            hand_ori: [orientation(lh, ho.kp, ho.kd), orientation(rh, ho.kp, ho.kd)],
        })
    }

    /// The task `id`.
    pub fn get(&self, id: TaskId) -> &dyn Task {
        match id {
            TaskId::Com => &self.com,
            TaskId::TorsoOri => &self.torso_ori,
            TaskId::UpperBody => &self.upper_body,
            TaskId::LFootPos => &self.foot_pos[0],
            TaskId::LFootOri => &self.foot_ori[0],
            TaskId::RFootPos => &self.foot_pos[1],
            TaskId::RFootOri => &self.foot_ori[1],
            TaskId::LHandPos => &self.hand_pos[0],
            TaskId::LHandOri => &self.hand_ori[0],
            TaskId::RHandPos => &self.hand_pos[1],
            TaskId::RHandOri => &self.hand_ori[1],
        }
    }

    /// The task `id`, to update.
    pub fn get_mut(&mut self, id: TaskId) -> &mut dyn Task {
        match id {
            TaskId::Com => &mut self.com,
            TaskId::TorsoOri => &mut self.torso_ori,
            TaskId::UpperBody => &mut self.upper_body,
            TaskId::LFootPos => &mut self.foot_pos[0],
            TaskId::LFootOri => &mut self.foot_ori[0],
            TaskId::RFootPos => &mut self.foot_pos[1],
            TaskId::RFootOri => &mut self.foot_ori[1],
            TaskId::LHandPos => &mut self.hand_pos[0],
            TaskId::LHandOri => &mut self.hand_ori[0],
            TaskId::RHandPos => &mut self.hand_pos[1],
            TaskId::RHandOri => &mut self.hand_ori[1],
        }
    }

    /// The rows of every task, sized by its dimension, with its first weights: the
    /// configured ones; the feet at their contact level; the hands off (0).
    pub(super) fn rows(&self, c: &WbcConfig, nv: usize) -> Vec<TaskRows> {
        TaskId::ALL
            .iter()
            .map(|&id| {
                let mut rows = TaskRows::new(self.get(id).dim(), nv);
                match id {
                    TaskId::Com => rows.w.copy_from_slice(&c.icp.weight),
                    TaskId::TorsoOri => rows.w.copy_from_slice(&c.torso_ori.weight),
                    TaskId::UpperBody => rows.w.fill(c.upper_body.weight),
                    TaskId::LFootPos | TaskId::RFootPos => {
                        rows.w.copy_from_slice(&c.foot_pos.weight_contact)
                    }
                    TaskId::LFootOri | TaskId::RFootOri => {
                        rows.w.copy_from_slice(&c.foot_ori.weight_contact)
                    }
                    TaskId::LHandPos | TaskId::LHandOri | TaskId::RHandPos | TaskId::RHandOri => {}
                }
                rows
            })
            .collect()
    }
}
