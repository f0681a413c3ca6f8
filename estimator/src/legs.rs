//! What both estimators read from one sensor sample (Bang et al. 2023 §3.2): the base
//! orientation and angular velocity from the IMU, `R_wb = R_w,imu R_b,imuᵀ`,
//! `ω = R_w,imu ω_imu`; and each sole relative to the base, in world-aligned axes, from the
//! joint encoders: `r_f = R_wb p_f(q)` and `ṙ_f = ω × r_f + R_wb J_f(q) q̇` (the base at the
//! origin of a model configured with the base orientation).

use crate::EstimatorError;
use crate::SensorSample;
use model::description::{FEET, IMU};
use model::{frame_jacobian, frame_placement, Data, Model, ReferenceFrame, Se3};
use nalgebra::{Matrix6xX, Quaternion, Rotation3, UnitQuaternion, Vector3};

/// Leg kinematics relative to the base, and its workspace.
pub struct LegKinematics {
    /// The floating-base model.
    pub model: Model,
    /// Its data (placements of the last update).
    pub data: Data,
    /// Orientation of the IMU frame in the base frame (as built, corrected by an alignment).
    r_b_imu: UnitQuaternion<f64>,
    /// The same, as the URDF builds it.
    r_b_imu_built: UnitQuaternion<f64>,
    /// Sole frames (left, right).
    pub feet: [model::FrameId; 2],
    jac: Matrix6xX<f64>,
    /// Configuration with the base at the origin and the IMU's orientation (34).
    pub q: Vec<f64>,
    /// Velocity with zero base translation rate (33).
    pub v: Vec<f64>,
    /// Base orientation (world).
    pub r_wb: UnitQuaternion<f64>,
    /// Base angular velocity, world.
    pub omega_w: Vector3<f64>,
}

impl LegKinematics {
    /// For the floating-base `model` (needs `torso_imu` on the base and the two sole frames).
    pub fn new(model: Model) -> Result<Self, EstimatorError> {
        if model.base != model::BaseKind::Floating {
            return Err(EstimatorError::FixedBase);
        }
        let f = |n: &'static str| model.frame_id(n).ok_or(EstimatorError::MissingFrame(n));
        let imu = f(IMU)?;
        let feet = [f(FEET[0])?, f(FEET[1])?];
        let fr = &model.frames[imu];
        if fr.body != model::BodyId::new(0) {
            return Err(EstimatorError::NotOnBase(IMU));
        }
        let nv = model.nv;
        let r_b_imu = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            fr.placement.rotation,
        ));
        Ok(LegKinematics {
            data: Data::new(&model),
            r_b_imu,
            r_b_imu_built: r_b_imu,
            feet,
            jac: Matrix6xX::zeros(nv),
            q: model.neutral(),
            v: vec![0.0; nv],
            r_wb: UnitQuaternion::identity(),
            omega_w: Vector3::zeros(),
            model,
        })
    }

    /// The base orientation implied by an IMU attitude `r_w_imu`.
    pub fn base_from_imu(&self, r_w_imu: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        r_w_imu * self.r_b_imu.inverse()
    }

    /// The IMU's attitude in the sample.
    pub fn imu_attitude(s: &SensorSample) -> UnitQuaternion<f64> {
        let [w, x, y, z] = s.imu_quat;
        UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
    }

    /// The IMU frame's orientation relative to the base.
    pub fn imu_in_base(&self) -> UnitQuaternion<f64> {
        self.r_b_imu
    }

    /// The IMU's mounting as built turned by `c` in the base frame (an alignment's
    /// correction, [`crate::alignment`]).
    pub fn correct_imu_mounting(&mut self, c: &UnitQuaternion<f64>) {
        self.r_b_imu = c * self.r_b_imu_built;
    }

    /// "Up" in the base frame ([`crate::alignment`]): the normals of `soles` (their
    /// [`LegKinematics::sole_placement`]s, left and right) from the joints alone, and the
    /// world's z from the base orientation of the last update.
    pub fn up_in_base(&self, soles: &[Se3; 2]) -> ([Vector3<f64>; 2], Vector3<f64>) {
        let r_bw = self.r_wb.inverse();
        let normal = |k: usize| r_bw * (soles[k].rotation * Vector3::z());
        ([normal(0), normal(1)], r_bw * Vector3::z())
    }

    /// Updates the kinematics with base orientation `r_wb` and the sample's joints and gyro.
    pub fn update(&mut self, s: &SensorSample, r_wb: UnitQuaternion<f64>) {
        let nj = self.model.njoints();
        self.r_wb = r_wb;
        let r_w_imu = r_wb * self.imu_in_base();
        self.omega_w = r_w_imu * Vector3::from(s.imu_gyro);
        self.q[..3].fill(0.0);
        self.q[3..7].copy_from_slice(r_wb.quaternion().coords.as_slice());
        self.q[7..7 + nj].copy_from_slice(s.q);
        let omega_b = r_wb.inverse() * self.omega_w;
        self.v[..3].fill(0.0);
        self.v[3..6].copy_from_slice(omega_b.as_slice());
        self.v[6..6 + nj].copy_from_slice(s.qd);
        model::compute_joint_jacobians(&self.model, &mut self.data, &self.q);
    }

    /// Sole `k` relative to the base, world-aligned (m).
    pub fn sole(&self, k: usize) -> Vector3<f64> {
        frame_placement(&self.model, &self.data, self.feet[k]).translation
    }

    /// Sole `k`'s placement relative to the base (world-aligned rotation).
    pub fn sole_placement(&self, k: usize) -> Se3 {
        frame_placement(&self.model, &self.data, self.feet[k])
    }

    /// Velocity of sole `k` relative to the base origin, world-aligned: `ω × r_f + R J_f q̇`.
    pub fn sole_velocity(&mut self, k: usize) -> Vector3<f64> {
        frame_jacobian(
            &self.model,
            &self.data,
            self.feet[k],
            ReferenceFrame::LocalWorldAligned,
            &mut self.jac,
        );
        let mut vf = Vector3::zeros();
        for c in 3..self.model.nv {
            let x = self.v[c];
            if x != 0.0 {
                vf += Vector3::new(self.jac[(0, c)], self.jac[(1, c)], self.jac[(2, c)]) * x;
            }
        }
        vf
    }
}
