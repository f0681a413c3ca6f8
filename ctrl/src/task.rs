//! Operational-space tasks of the IHWBC (Bang et al. 2023 §3.3; PnC `draco_task/*`): each
//! fills its rows of the weighted cost `Σ_t |J_t q̈ + J̇_t q̇ - ẍ_t,des|^2_{W_t}`.

use model::{
    frame_classical_acceleration, frame_jacobian, frame_velocity, Data, Model, ReferenceFrame,
};
use nalgebra::{DMatrix, DVector, Matrix6xX, UnitQuaternion, Vector2, Vector3};

/// The rows a task contributes: Jacobian, `J̇ q̇`, commanded acceleration and weights.
#[derive(Clone, Debug)]
pub struct TaskRows {
    /// `J_t` (dim x nv).
    pub j: DMatrix<f64>,
    /// `J̇_t q̇` (dim).
    pub jdqd: DVector<f64>,
    /// `ẍ_t,des` (dim): feed-forward plus feedback.
    pub acc: DVector<f64>,
    /// Diagonal weight `W_t` (dim); set by the task-weight manager.
    pub w: DVector<f64>,
    /// Position error of the last update (dim), for telemetry.
    pub err: DVector<f64>,
}

impl TaskRows {
    /// Zeroed rows for a task of `dim` rows.
    pub fn new(dim: usize, nv: usize) -> Self {
        TaskRows {
            j: DMatrix::zeros(dim, nv),
            jdqd: DVector::zeros(dim),
            acc: DVector::zeros(dim),
            w: DVector::zeros(dim),
            err: DVector::zeros(dim),
        }
    }
}

/// What every task sees at a tick: the model evaluated by `model::compute_all_terms`.
pub struct TaskContext<'a> {
    /// The model.
    pub model: &'a Model,
    /// Its data after `compute_all_terms(q, v)`.
    pub data: &'a Data,
    /// Configuration.
    pub q: &'a [f64],
    /// Velocity.
    pub v: &'a [f64],
    /// Control period (s).
    pub dt: f64,
    /// Scratch 6 x nv Jacobian.
    pub scratch: &'a mut Matrix6xX<f64>,
}

/// A task of the weighted QP.
pub trait Task {
    /// Rows of the task.
    fn dim(&self) -> usize;
    /// Fills `rows.j`, `rows.jdqd`, `rows.acc` and `rows.err` for the current state.
    fn update(&mut self, ctx: &mut TaskContext, rows: &mut TaskRows);
}

fn copy_rows(src: &Matrix6xX<f64>, from: usize, n: usize, dst: &mut DMatrix<f64>, to: usize) {
    for c in 0..src.ncols() {
        for k in 0..n {
            dst[(to + k, c)] = src[(from + k, c)];
        }
    }
}

/// Rows `from..from + n` of the frame's LOCAL_WORLD_ALIGNED Jacobian into `rows.j`, and the
/// frame's classical acceleration bias and twist (both LOCAL_WORLD_ALIGNED).
fn frame_rows(
    ctx: &mut TaskContext,
    frame: model::FrameId,
    from: usize,
    n: usize,
    rows: &mut TaskRows,
) -> (model::Motion, model::Motion) {
    let (m, d) = (ctx.model, ctx.data);
    frame_jacobian(m, d, frame, ReferenceFrame::LocalWorldAligned, ctx.scratch);
    copy_rows(ctx.scratch, from, n, &mut rows.j, 0);
    (
        frame_classical_acceleration(m, d, frame, ReferenceFrame::LocalWorldAligned),
        frame_velocity(m, d, frame, ReferenceFrame::LocalWorldAligned),
    )
}

/// Position of a frame's origin (world), PD with feed-forward (PnC `BasicTask` LINK_XYZ).
#[derive(Clone, Debug)]
pub struct FramePositionTask {
    /// Frame.
    pub frame: model::FrameId,
    /// Proportional gains per world axis.
    pub kp: Vector3<f64>,
    /// Derivative gains.
    pub kd: Vector3<f64>,
    /// Desired position, velocity, acceleration.
    pub pos_des: Vector3<f64>,
    /// Desired velocity.
    pub vel_des: Vector3<f64>,
    /// Desired acceleration.
    pub acc_des: Vector3<f64>,
}

impl FramePositionTask {
    /// The reference: position, velocity and acceleration (world).
    pub fn set_reference(&mut self, pos: Vector3<f64>, vel: Vector3<f64>, acc: Vector3<f64>) {
        self.pos_des = pos;
        self.vel_des = vel;
        self.acc_des = acc;
    }
}

impl Task for FramePositionTask {
    fn dim(&self) -> usize {
        3
    }
    fn update(&mut self, ctx: &mut TaskContext, rows: &mut TaskRows) {
        let d = ctx.data;
        let (a, v) = frame_rows(ctx, self.frame, 0, 3, rows);
        let e = self.pos_des - d.o_m_f[self.frame].translation;
        let cmd = self.acc_des
            + self.kp.component_mul(&e)
            + self.kd.component_mul(&(self.vel_des - v.linear));
        for k in 0..3 {
            rows.jdqd[k] = a.linear[k];
            rows.acc[k] = cmd[k];
            rows.err[k] = e[k];
        }
    }
}

/// Orientation of a frame (world), error `log(R_des R^T)` (PnC `BasicTask` LINK_ORI).
#[derive(Clone, Debug)]
pub struct FrameOrientationTask {
    /// Frame.
    pub frame: model::FrameId,
    /// Proportional gains per world axis.
    pub kp: Vector3<f64>,
    /// Derivative gains.
    pub kd: Vector3<f64>,
    /// Desired orientation.
    pub rot_des: UnitQuaternion<f64>,
    /// Desired angular velocity (world).
    pub ang_vel_des: Vector3<f64>,
    /// Desired angular acceleration (world).
    pub ang_acc_des: Vector3<f64>,
}

impl FrameOrientationTask {
    /// The reference: orientation, angular velocity and acceleration (world).
    pub fn set_reference(
        &mut self,
        rot: UnitQuaternion<f64>,
        ang_vel: Vector3<f64>,
        ang_acc: Vector3<f64>,
    ) {
        self.rot_des = rot;
        self.ang_vel_des = ang_vel;
        self.ang_acc_des = ang_acc;
    }
}

impl Task for FrameOrientationTask {
    fn dim(&self) -> usize {
        3
    }
    fn update(&mut self, ctx: &mut TaskContext, rows: &mut TaskRows) {
        let d = ctx.data;
        let (a, v) = frame_rows(ctx, self.frame, 3, 3, rows);
        let r = nalgebra::Rotation3::from_matrix_unchecked(d.o_m_f[self.frame].rotation);
        let cur = UnitQuaternion::from_rotation_matrix(&r);
        let e = (self.rot_des * cur.inverse()).scaled_axis();
        let cmd = self.ang_acc_des
            + self.kp.component_mul(&e)
            + self.kd.component_mul(&(self.ang_vel_des - v.angular));
        for k in 0..3 {
            rows.jdqd[k] = a.angular[k];
            rows.acc[k] = cmd[k];
            rows.err[k] = e[k];
        }
    }
}

/// Joint posture of a set of joints (PnC `upper_body_task`, `JointTask`).
#[derive(Clone, Debug)]
pub struct JointTask {
    /// Model joint indices.
    pub joints: Vec<model::JointId>,
    /// Gains per joint.
    pub kp: DVector<f64>,
    /// Derivative gains per joint.
    pub kd: DVector<f64>,
    /// Desired positions.
    pub q_des: DVector<f64>,
    /// Desired rates.
    pub qd_des: DVector<f64>,
    /// Desired accelerations.
    pub qdd_des: DVector<f64>,
}

impl JointTask {
    /// A posture task over `joints`, zero gains and references.
    pub fn new(joints: Vec<model::JointId>) -> Self {
        let n = joints.len();
        JointTask {
            joints,
            kp: DVector::zeros(n),
            kd: DVector::zeros(n),
            q_des: DVector::zeros(n),
            qd_des: DVector::zeros(n),
            qdd_des: DVector::zeros(n),
        }
    }
}

impl Task for JointTask {
    fn dim(&self) -> usize {
        self.joints.len()
    }
    fn update(&mut self, ctx: &mut TaskContext, rows: &mut TaskRows) {
        let m = ctx.model;
        for (k, &j) in self.joints.iter().enumerate() {
            let (iq, iv) = (m.q_index(j), m.v_index(j));
            rows.j.row_mut(k).fill(0.0);
            rows.j[(k, iv)] = 1.0;
            rows.jdqd[k] = 0.0;
            let e = self.q_des[k] - ctx.q[iq];
            rows.acc[k] =
                self.qdd_des[k] + self.kp[k] * e + self.kd[k] * (self.qd_des[k] - ctx.v[iv]);
            rows.err[k] = e;
        }
    }
}

/// CoM task of the lab's DRACO 3 controller: in x, y the ICP law (Bang et al. 2023 eq. 10;
/// Englsberger et al. 2015) commands the CoM acceleration `ω² (c - cmp_des)` with
/// `cmp_des = ξ - ξ̇_des/ω - Kp (ξ_des - ξ) - Ki ∫(ξ_des - ξ)` (leaky integral); in z, PD on the
/// height of `torso_com_link` (the base-height proxy, `com_control_feedback_height_target`).
#[derive(Clone, Debug)]
pub struct IcpTask {
    /// Frame whose height is the vertical task (`torso_com_link`).
    pub height_frame: model::FrameId,
    /// ICP proportional gain (x, y), dimensionless.
    pub kp_icp: Vector2<f64>,
    /// ICP integral gain (x, y), 1/s.
    pub ki_icp: Vector2<f64>,
    /// Leak rate of the ICP error integral (1/s).
    pub leak_rate: f64,
    /// Clamp of the integral (m).
    pub integral_limit: f64,
    /// Height PD gains.
    pub kp_z: f64,
    /// Height derivative gain.
    pub kd_z: f64,
    /// Desired CoM position (x, y) and velocity, acceleration (feed-forward).
    pub com_des: Vector2<f64>,
    /// Desired CoM velocity (x, y).
    pub com_vel_des: Vector2<f64>,
    /// Desired CoM acceleration (x, y).
    pub com_acc_des: Vector2<f64>,
    /// Desired height, vertical velocity and acceleration of `height_frame`.
    pub z_des: f64,
    /// Desired vertical velocity.
    pub zd_des: f64,
    /// Desired vertical acceleration.
    pub zdd_des: f64,
    /// Gravity magnitude (m/s^2).
    pub gravity: f64,
    /// Leaky integral of the ICP error.
    pub integral: Vector2<f64>,
    /// Last ICP (world x, y) and desired CMP, for telemetry.
    pub icp: Vector2<f64>,
    /// Last desired CMP.
    pub cmp_des: Vector2<f64>,
    /// Last desired ICP.
    pub icp_des: Vector2<f64>,
}

impl IcpTask {
    /// The CoM reference (x, y): position, velocity, acceleration.
    pub fn set_com_reference(&mut self, pos: Vector2<f64>, vel: Vector2<f64>, acc: Vector2<f64>) {
        self.com_des = pos;
        self.com_vel_des = vel;
        self.com_acc_des = acc;
    }

    /// The base-height reference, a curve sample.
    pub fn set_height_reference(&mut self, z: crate::curves::Sample) {
        self.z_des = z.pos;
        self.zd_des = z.vel;
        self.zdd_des = z.acc;
    }
}

impl Task for IcpTask {
    fn dim(&self) -> usize {
        3
    }
    fn update(&mut self, ctx: &mut TaskContext, rows: &mut TaskRows) {
        let (m, d) = (ctx.model, ctx.data);
        let mass = d.ig.mass;
        for c in 0..m.nv {
            rows.j[(0, c)] = d.j_com[(0, c)];
            rows.j[(1, c)] = d.j_com[(1, c)];
        }
        frame_jacobian(
            m,
            d,
            self.height_frame,
            ReferenceFrame::LocalWorldAligned,
            ctx.scratch,
        );
        copy_rows(ctx.scratch, 2, 1, &mut rows.j, 2);
        let a = frame_classical_acceleration(
            m,
            d,
            self.height_frame,
            ReferenceFrame::LocalWorldAligned,
        );
        let vz = frame_velocity(m, d, self.height_frame, ReferenceFrame::LocalWorldAligned)
            .linear
            .z;
        rows.jdqd[0] = d.dhg.linear.x / mass;
        rows.jdqd[1] = d.dhg.linear.y / mass;
        rows.jdqd[2] = a.linear.z;
        let c = Vector2::new(d.com.x, d.com.y);
        let cd = Vector2::new(d.vcom.x, d.vcom.y);
        let omega = (self.gravity / d.com.z.max(0.05)).sqrt();
        self.icp = c + cd / omega;
        self.icp_des = self.com_des + self.com_vel_des / omega;
        let icp_dot_des = self.com_vel_des + self.com_acc_des / omega;
        let err = self.icp_des - self.icp;
        self.integral = (self.integral * (1.0 - self.leak_rate * ctx.dt) + err * ctx.dt)
            .map(|x| x.clamp(-self.integral_limit, self.integral_limit));
        self.cmp_des = self.icp
            - icp_dot_des / omega
            - self.kp_icp.component_mul(&err)
            - self.ki_icp.component_mul(&self.integral);
        let acc_xy = omega * omega * (c - self.cmp_des);
        let z = d.o_m_f[self.height_frame].translation.z;
        rows.acc[0] = acc_xy.x;
        rows.acc[1] = acc_xy.y;
        rows.acc[2] = self.zdd_des + self.kp_z * (self.z_des - z) + self.kd_z * (self.zd_des - vz);
        rows.err[0] = err.x;
        rows.err[1] = err.y;
        rows.err[2] = self.z_des - z;
    }
}
