//! Base-fixed modes of the paper's §4.1.4 (robot on the gantry): gravity compensation and
//! operational-space tracking of a foot trajectory. Joint accelerations come from a damped
//! least-squares solve of the foot task plus a light posture task over the joints, with the
//! rolling-knee constraint eliminated (`q̈ = T ξ`, `J_int T = 0`); torques from eq. 9 with no
//! contacts (`TorqueSolver`), which uses only the joint rows, so the held base needs no model.

use crate::dense::{mat, matmul, Cholesky};
use crate::wbc::Wbc;
use model::{frame_classical_acceleration, frame_jacobian, frame_velocity, ReferenceFrame};
use nalgebra::{DMatrix, DVector, Matrix6xX, UnitQuaternion, Vector3};

/// Workspace of the base-fixed modes.
pub struct FixedBase {
    t: DMatrix<f64>,
    h: DMatrix<f64>,
    ht: DMatrix<f64>,
    hr: DMatrix<f64>,
    g: DVector<f64>,
    gr: DVector<f64>,
    xi: DVector<f64>,
    qdd: DVector<f64>,
    jac: Matrix6xX<f64>,
    chol: Cholesky,
    /// Posture weight relative to the foot task.
    pub posture_weight: f64,
    /// Posture gains.
    pub posture_kp: f64,
    /// Posture damping.
    pub posture_kd: f64,
}

impl FixedBase {
    /// Buffers for `wbc`'s model.
    pub fn new(wbc: &Wbc) -> Self {
        let (nv, ov, nj) = (
            wbc.model().nv,
            wbc.model().v_offset(),
            wbc.model().njoints(),
        );
        // null space of the knee constraint over the joints: one column per free joint, the
        // distal knee joint following its proximal one
        let ji = wbc.j_int();
        let dependent: Vec<usize> = (0..ji.nrows())
            .map(|r| {
                (ov..nv)
                    .rev()
                    .find(|&c| ji[(r, c)] != 0.0)
                    .expect("knee row")
                    - ov
            })
            .collect();
        let free: Vec<usize> = (0..nj).filter(|j| !dependent.contains(j)).collect();
        let mut t = DMatrix::zeros(nj, free.len());
        for (c, &j) in free.iter().enumerate() {
            t[(j, c)] = 1.0;
            for (r, &d) in dependent.iter().enumerate() {
                // J_int row r: a (jp) + b (jd) = 0 -> q̇_d = -a/b q̇_j
                if ji[(r, ov + j)] != 0.0 {
                    t[(d, c)] = -ji[(r, ov + j)] / ji[(r, ov + d)];
                }
            }
        }
        let nr = free.len();
        FixedBase {
            t,
            h: DMatrix::zeros(nj, nj),
            ht: DMatrix::zeros(nj, nr),
            hr: DMatrix::zeros(nr, nr),
            g: DVector::zeros(nj),
            gr: DVector::zeros(nr),
            xi: DVector::zeros(nr),
            qdd: DVector::zeros(nv),
            jac: Matrix6xX::zeros(nv),
            chol: Cholesky::new(nj),
            posture_weight: 1e-5,
            posture_kp: 100.0,
            posture_kd: 20.0,
        }
    }

    /// Gravity (and Coriolis) compensation torques into `wbc.output().tau`.
    pub fn gravity_compensation(
        &mut self,
        wbc: &mut Wbc,
        q: &[f64],
        v: &[f64],
    ) -> Result<(), crate::dense::FactorError> {
        let (m, d) = wbc.model_and_data();
        model::compute_all_terms(m, d, q, v);
        self.qdd.fill(0.0);
        wbc.joint_torques(&self.qdd)
    }

    /// Foot `frame` to `pos_des` (with velocity and acceleration feed-forward) and `rot_des`,
    /// gains `kp`, `kd`; the other joints hold `q_hold`. Torques into `wbc.output().tau`.
    #[allow(clippy::too_many_arguments)]
    pub fn foot_tracking(
        &mut self,
        wbc: &mut Wbc,
        q: &[f64],
        v: &[f64],
        frame: model::FrameId,
        pos_des: &[Vector3<f64>; 3],
        rot_des: &UnitQuaternion<f64>,
        kp: f64,
        kd: f64,
        q_hold: &[f64],
    ) -> Result<(), crate::dense::FactorError> {
        let (m, d) = wbc.model_and_data();
        let (oq, ov, nj) = (m.q_offset(), m.v_offset(), m.njoints());
        model::compute_all_terms(m, d, q, v);
        let d = &*d;
        let j = &mut self.jac;
        frame_jacobian(m, d, frame, ReferenceFrame::LocalWorldAligned, j);
        let a = frame_classical_acceleration(m, d, frame, ReferenceFrame::LocalWorldAligned);
        let vel = frame_velocity(m, d, frame, ReferenceFrame::LocalWorldAligned);
        let p = d.o_m_f[frame];
        let cur = UnitQuaternion::from_rotation_matrix(
            &nalgebra::Rotation3::from_matrix_unchecked(p.rotation),
        );
        let e_pos = pos_des[0] - p.translation;
        let e_rot = (rot_des * cur.inverse()).scaled_axis();
        let acc_lin = pos_des[2] + e_pos * kp + (pos_des[1] - vel.linear) * kd - a.linear;
        let acc_ang = e_rot * kp - vel.angular * kd - a.angular;
        // H = Jᵀ J + w I, g = -Jᵀ ẍ - w (q̈_posture) over the joint columns
        self.h.fill(0.0);
        self.g.fill(0.0);
        for r in 0..6 {
            let x = if r < 3 { acc_lin[r] } else { acc_ang[r - 3] };
            for c1 in 0..nj {
                let a1 = j[(r, ov + c1)];
                if a1 == 0.0 {
                    continue;
                }
                self.g[c1] -= a1 * x;
                for c2 in 0..nj {
                    self.h[(c1, c2)] += a1 * j[(r, ov + c2)];
                }
            }
        }
        let w = self.posture_weight;
        for c in 0..nj {
            self.h[(c, c)] += w;
            let qdd_p = self.posture_kp * (q_hold[c] - q[oq + c]) - self.posture_kd * v[ov + c];
            self.g[c] -= w * qdd_p;
        }
        // reduce with T, solve, expand
        matmul(&mut self.ht, false, mat(&self.h), mat(&self.t), 1.0);
        matmul(
            &mut self.hr,
            false,
            mat(&self.t).transpose(),
            mat(&self.ht),
            1.0,
        );
        self.gr.gemv_tr(1.0, &self.t, &self.g, 0.0);
        self.chol.factor(&mut self.hr)?;
        self.xi.copy_from(&self.gr);
        self.chol.solve_vec(&self.hr, self.xi.as_mut_slice());
        self.xi *= -1.0;
        self.qdd.fill(0.0);
        let mut qj = self.qdd.rows_mut(6, nj);
        qj.gemv(1.0, &self.t, &self.xi, 0.0);
        wbc.joint_torques(&self.qdd)
    }
}
