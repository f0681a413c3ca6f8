//! The configuration manifold `R^3 x SO(3) x R^n`: integration and difference of
//! configurations (Solà, Deray & Atchuthan, "A micro Lie theory for state estimation in
//! robotics", 2018, eqs. 172–175 for SE(3) exp/log; Pinocchio `integrate`, `difference`).
//!
//! The base velocity is the body twist in the base frame, so the base moves as
//! `M(t + dt) = M(t) exp(v dt)` on SE(3), exactly like Pinocchio's free-flyer.

use crate::model::{BaseKind, Model};
use crate::spatial::skew;
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// `V(ω)`: the left Jacobian of SO(3), mapping the twist's linear part to the SE(3) translation.
fn left_jacobian(w: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = w.norm_squared();
    let s = skew(w);
    let (a, b) = if t2 < 1e-8 {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        let t = t2.sqrt();
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    };
    Matrix3::identity() + a * s + b * s * s
}

/// `V(ω)^-1`.
fn left_jacobian_inv(w: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = w.norm_squared();
    let s = skew(w);
    let c = if t2 < 1e-8 {
        1.0 / 12.0 + t2 / 720.0
    } else {
        let t = t2.sqrt();
        (1.0 - t * t.sin() / (2.0 * (1.0 - t.cos()))) / t2
    };
    Matrix3::identity() - 0.5 * s + c * s * s
}

fn quat(q: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[6], q[3], q[4], q[5]))
}

/// Writes a free-flyer's pose into the first 7 entries of `q`: the position, then the
/// orientation given as `[w, x, y, z]` (the LCM messages' and Bullet's order) stored in
/// Pinocchio's `x y z w` order, as given (not normalised).
pub fn set_free_flyer_pose(q: &mut [f64], position: &[f64; 3], quat_wxyz: &[f64; 4]) {
    q[..3].copy_from_slice(position);
    let [w, x, y, z] = *quat_wxyz;
    q[3..7].copy_from_slice(&[x, y, z, w]);
}

/// `out = q ⊕ v dt`: base by the SE(3) exponential of the body twist, joints by addition.
pub fn integrate(model: &Model, q: &[f64], v: &[f64], dt: f64, out: &mut [f64]) {
    assert_eq!(
        (q.len(), v.len(), out.len()),
        (model.nq, model.nv, model.nq)
    );
    let (oq, ov) = (model.q_offset(), model.v_offset());
    if model.base == BaseKind::Floating {
        let r0 = quat(q);
        let lin = Vector3::new(v[0], v[1], v[2]) * dt;
        let w = Vector3::new(v[3], v[4], v[5]) * dt;
        let p = Vector3::new(q[0], q[1], q[2]) + r0 * (left_jacobian(&w) * lin);
        let r1 = r0 * UnitQuaternion::from_scaled_axis(w);
        let c = r1.quaternion().coords; // x y z w
        out[..3].copy_from_slice(p.as_slice());
        out[3..7].copy_from_slice(c.as_slice());
    }
    for i in 0..model.njoints() {
        out[oq + i] = q[oq + i] + v[ov + i] * dt;
    }
}

/// `out = q1 ⊖ q0`: the velocity that integrates `q0` to `q1` in unit time
/// (base: `log6(M0^-1 M1)`; joints: `q1 - q0`).
pub fn difference(model: &Model, q0: &[f64], q1: &[f64], out: &mut [f64]) {
    assert_eq!(
        (q0.len(), q1.len(), out.len()),
        (model.nq, model.nq, model.nv)
    );
    let (oq, ov) = (model.q_offset(), model.v_offset());
    if model.base == BaseKind::Floating {
        let (r0, r1) = (quat(q0), quat(q1));
        let rel = r0.inverse() * r1;
        let w = rel.scaled_axis();
        let dp = Vector3::new(q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]);
        let lin = left_jacobian_inv(&w) * (r0.inverse() * dp);
        out[..3].copy_from_slice(lin.as_slice());
        out[3..6].copy_from_slice(w.as_slice());
    }
    for i in 0..model.njoints() {
        out[ov + i] = q1[oq + i] - q0[oq + i];
    }
}

/// `log6(M)`: the twist (linear, angular) whose SE(3) exponential is `M`
/// (Solà et al. 2018 eq. 173).
pub fn log6(m: &crate::spatial::Se3) -> crate::spatial::Motion {
    let rot = nalgebra::Rotation3::from_matrix_unchecked(m.rotation);
    let w = UnitQuaternion::from_rotation_matrix(&rot).scaled_axis();
    crate::spatial::Motion::new(left_jacobian_inv(&w) * m.translation, w)
}
