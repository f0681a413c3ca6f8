//! The floating base on the wire and in the model. Messages (`state_t`, `sim_truth_t`) carry
//! the base as a position, a quaternion (w, x, y, z) and world-frame linear and angular
//! velocities; the model's free-flyer configuration is Pinocchio's: `q = [position,
//! quaternion (x, y, z, w), joints]`, `v = [linear, angular velocity in the base frame,
//! joint rates]` (README "Robot model"). This module is the one place that converts.

use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::ops::{Range, RangeFrom};

/// Base position in `q`.
pub const Q_POSITION: Range<usize> = 0..3;
/// Base quaternion (x, y, z, w) in `q`.
pub const Q_QUATERNION: Range<usize> = 3..7;
/// Joint positions in `q`.
pub const Q_JOINTS: RangeFrom<usize> = 7..;
/// Base linear velocity (base frame) in `v`.
pub const V_LINEAR: Range<usize> = 0..3;
/// Base angular velocity (base frame) in `v`.
pub const V_ANGULAR: Range<usize> = 3..6;
/// Joint rates in `v`.
pub const V_JOINTS: RangeFrom<usize> = 6..;

/// How a wire quaternion enters `q`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuatInput {
    /// Normalised first (what the controller and the truth's CoM use).
    Normalized,
    /// As sent (kinematics only: the model normalises nothing, so an estimate's tiny norm
    /// error is kept as it was measured).
    AsSent,
}

/// A base pose and twist as a message carries it.
#[derive(Clone, Copy, Debug)]
pub struct WireBase<'a> {
    pub position: &'a [f64; 3],
    /// (w, x, y, z).
    pub quat_wxyz: &'a [f64; 4],
    pub lin_vel_world: &'a [f64; 3],
    pub ang_vel_world: &'a [f64; 3],
}

impl<'a> From<&'a lcmtypes::draco::state_t> for WireBase<'a> {
    /// The estimated base of a `DRACO_STATE`.
    fn from(st: &'a lcmtypes::draco::state_t) -> Self {
        WireBase {
            position: &st.base_pos,
            quat_wxyz: &st.base_quat,
            lin_vel_world: &st.base_lin_vel,
            ang_vel_world: &st.base_ang_vel,
        }
    }
}

/// The base rotation of a wire quaternion (w, x, y, z), normalised.
pub fn rotation(quat_wxyz: &[f64; 4]) -> UnitQuaternion<f64> {
    let [w, x, y, z] = *quat_wxyz;
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// Writes the base part of `q` from a wire position and quaternion.
pub fn set_base_q(position: &[f64; 3], quat_wxyz: &[f64; 4], input: QuatInput, q: &mut [f64]) {
    match input {
        QuatInput::Normalized => {
            q[Q_POSITION].copy_from_slice(position);
            q[Q_QUATERNION].copy_from_slice(rotation(quat_wxyz).quaternion().coords.as_slice())
        }
        QuatInput::AsSent => model::set_free_flyer_pose(q, position, quat_wxyz),
    }
}

/// `q` of a wire pose and the joint positions.
pub fn set_q(
    position: &[f64; 3],
    quat_wxyz: &[f64; 4],
    joints: &[f64],
    input: QuatInput,
    q: &mut [f64],
) {
    set_base_q(position, quat_wxyz, input, q);
    q[Q_JOINTS].copy_from_slice(joints);
}

/// `q` and `v` of a wire base and the joint positions and rates; the world-frame velocities
/// are rotated into the base frame by the normalised base rotation.
pub fn set_q_v(
    base: &WireBase<'_>,
    (joints_q, joints_qd): (&[f64], &[f64]),
    input: QuatInput,
    q: &mut [f64],
    v: &mut [f64],
) {
    set_q(base.position, base.quat_wxyz, joints_q, input, q);
    let r = rotation(base.quat_wxyz);
    let vl = r.inverse() * Vector3::from(*base.lin_vel_world);
    let wl = r.inverse() * Vector3::from(*base.ang_vel_world);
    v[V_LINEAR].copy_from_slice(vl.as_slice());
    v[V_ANGULAR].copy_from_slice(wl.as_slice());
    v[V_JOINTS].copy_from_slice(joints_qd);
}

/// The wire quaternion (w, x, y, z) of the base in `q`.
pub fn wire_quat(q: &[f64]) -> [f64; 4] {
    let [x, y, z, w] = [q[3], q[4], q[5], q[6]];
    [w, x, y, z]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_layout_is_the_models_free_flyer() {
        let dir = crate::robot::dir().unwrap();
        let m = model::draco3(dir, model::BaseKind::Floating).unwrap();
        assert_eq!(m.nq, Q_JOINTS.start + m.njoints());
        assert_eq!(m.nv, V_JOINTS.start + m.njoints());
        // the model's neutral base quaternion is the identity (x, y, z, w) = (0, 0, 0, 1)
        assert_eq!(wire_quat(&m.neutral()), [1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn velocities_come_into_the_base_frame_and_quaternions_round_trip() {
        let half = std::f64::consts::FRAC_PI_4;
        // 90° about z, sent with a norm of 2: normalised, or kept as sent
        let wire = [2.0 * half.cos(), 0.0, 0.0, 2.0 * half.sin()];
        let base = WireBase {
            position: &[1.0, 2.0, 3.0],
            quat_wxyz: &wire,
            lin_vel_world: &[1.0, 0.0, 0.0],
            ang_vel_world: &[0.0, 0.0, 0.5],
        };
        let (mut q, mut v) = (vec![0.0; 9], vec![0.0; 8]);
        set_q_v(
            &base,
            (&[7.0, 8.0], &[9.0, 10.0]),
            QuatInput::Normalized,
            &mut q,
            &mut v,
        );
        assert_eq!(&q[..3], &[1.0, 2.0, 3.0]);
        assert!((q[5] - half.sin()).abs() < 1e-15 && (q[6] - half.cos()).abs() < 1e-15);
        assert_eq!(&q[7..], &[7.0, 8.0]);
        // world x is the base's -y after a 90° yaw
        assert!((v[0]).abs() < 1e-15 && (v[1] + 1.0).abs() < 1e-15, "{v:?}");
        assert!((v[5] - 0.5).abs() < 1e-15);
        assert_eq!(&v[6..], &[9.0, 10.0]);
        set_base_q(base.position, &wire, QuatInput::AsSent, &mut q);
        assert_eq!(wire_quat(&q), wire);
    }
}
