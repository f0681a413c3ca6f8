//! Inverse kinematics of one frame's pose by Newton's method on SE(3) (Sugihara, "Solvability-
//! unconcerned inverse kinematics by the Levenberg–Marquardt method", IEEE T-RO 27(5), 2011, with
//! a small damping), over a chosen set of variables, each driving one or more joints (so a
//! rolling knee can move `*_knee_fe_jp` and `*_knee_fe_jd` together).

use crate::data::Data;
use crate::ids::{FrameId, JointId};
use crate::kinematics::{compute_joint_jacobians, frame_jacobian, frame_placement, ReferenceFrame};
use crate::liegroup::log6;
use crate::model::Model;
use crate::spatial::Se3;
use nalgebra::{DMatrix, DVector, Matrix6xX};

/// One IK variable: `q[joint] += coefficient * delta` for each listed (joint index, coefficient).
#[derive(Clone, Debug)]
pub struct IkVariable(pub Vec<(JointId, f64)>);

/// Stopping rule of [`solve_frame_pose`].
#[derive(Clone, Copy, Debug)]
pub struct IkOptions {
    /// Stop when `|log6(M^-1 M_target)|` falls below this.
    pub tolerance: f64,
    /// Give up after this many Newton steps.
    pub max_iterations: usize,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions {
            tolerance: 1e-12,
            max_iterations: 50,
        }
    }
}

/// Result of [`solve_frame_pose`].
#[derive(Clone, Copy, Debug)]
pub struct IkResult {
    /// Iterations used.
    pub iterations: usize,
    /// Final error norm `|log6(M^-1 M_target)|`.
    pub error: f64,
    /// Whether the error fell below the tolerance.
    pub converged: bool,
}

/// Moves `q` so that frame `frame` reaches `target` (world placement), varying only `vars`.
pub fn solve_frame_pose(
    model: &Model,
    data: &mut Data,
    q: &mut [f64],
    frame: FrameId,
    target: &Se3,
    vars: &[IkVariable],
    options: IkOptions,
) -> IkResult {
    let IkOptions {
        tolerance,
        max_iterations,
    } = options;
    let n = vars.len();
    let mut j6 = Matrix6xX::zeros(model.nv);
    let mut error = f64::INFINITY;
    for it in 0..max_iterations {
        compute_joint_jacobians(model, data, q);
        let m = frame_placement(model, data, frame);
        let e = log6(&m.inverse().mul(target));
        let ev = DVector::from_iterator(6, e.linear.iter().chain(e.angular.iter()).copied());
        error = ev.norm();
        if error < tolerance {
            return IkResult {
                iterations: it,
                error,
                converged: true,
            };
        }
        frame_jacobian(model, data, frame, ReferenceFrame::Local, &mut j6);
        let mut j = DMatrix::zeros(6, n);
        for (c, var) in vars.iter().enumerate() {
            for &(joint, coef) in &var.0 {
                let col = j6.column(model.v_index(joint)) * coef;
                let mut dst = j.column_mut(c);
                dst += col;
            }
        }
        // damped least squares: dx = J^T (J J^T + λ I)^-1 e
        let lambda = 1e-10;
        let jjt = &j * j.transpose() + DMatrix::identity(6, 6) * lambda;
        let Some(y) = jjt.lu().solve(&ev) else {
            break;
        };
        let dx = j.transpose() * y;
        for (c, var) in vars.iter().enumerate() {
            for &(joint, coef) in &var.0 {
                q[model.q_index(joint)] += coef * dx[c];
            }
        }
    }
    IkResult {
        iterations: max_iterations,
        error,
        converged: error < tolerance,
    }
}
