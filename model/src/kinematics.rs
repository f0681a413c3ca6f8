//! Forward kinematics, frame placements, twists, Jacobians and classical accelerations
//! (Featherstone 2008 ch. 3–4; Pinocchio `forwardKinematics`, `computeJointJacobians`,
//! `getFrameJacobian`, `getFrameClassicalAcceleration`).

use crate::data::Data;
use crate::ids::{BodyId, FrameId};
use crate::model::{AxisKind, BaseKind, Model};
use crate::spatial::{Motion, Se3};
use nalgebra::{Matrix3, Matrix6xX, Quaternion, UnitQuaternion, Vector3};

/// Frame in which a twist, acceleration or Jacobian is expressed (Pinocchio `ReferenceFrame`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceFrame {
    /// World axes, about the world origin (spatial twist).
    World,
    /// The frame's own axes, about its origin (body twist).
    Local,
    /// World axes, about the frame's origin (the "mixed" representation used by task-space
    /// controllers).
    LocalWorldAligned,
}

/// Rotation about the unit `axis` by `theta` (Rodrigues' formula).
#[inline]
pub fn axis_rotation(axis: &Vector3<f64>, theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    let t = 1.0 - c;
    let (x, y, z) = (axis.x, axis.y, axis.z);
    Matrix3::new(
        c + t * x * x,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        c + t * y * y,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        c + t * z * z,
    )
}

/// Placement of the floating base from `q[0..7]` (position, quaternion x y z w).
#[inline]
pub fn base_placement(q: &[f64]) -> Se3 {
    let quat = UnitQuaternion::new_unchecked(Quaternion::new(q[6], q[3], q[4], q[5]));
    Se3::new(
        *quat.to_rotation_matrix().matrix(),
        Vector3::new(q[0], q[1], q[2]),
    )
}

/// `parent_M_k(q)` for body `k`.
#[inline]
pub(crate) fn joint_placement(model: &Model, k: usize, q: &[f64]) -> Se3 {
    if k == 0 {
        return match model.base {
            BaseKind::Floating => base_placement(q),
            BaseKind::Fixed => Se3::identity(),
        };
    }
    let b = &model.bodies[k];
    let p = &b.placement.rotation;
    let theta = q[model.idx_q(k)];
    // P R(axis, θ), with the product written out for axes along a basis vector
    let rotation = match b.axis_kind {
        AxisKind::Basis(i, sign) => {
            let (s, c) = (sign * theta).sin_cos();
            let (a, bb) = ((i + 1) % 3, (i + 2) % 3);
            let (pa, pb) = (p.column(a), p.column(bb));
            let mut r = *p;
            r.set_column(a, &(pa * c + pb * s));
            r.set_column(bb, &(pb * c - pa * s));
            r
        }
        AxisKind::General => p * axis_rotation(&b.axis, theta),
    };
    Se3::new(rotation, b.placement.translation)
}

/// Body placements `li_m_i` and `o_m_i` at configuration `q` (Featherstone 2008 §4.1).
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) {
    assert_eq!(
        q.len(),
        model.nq,
        "q has {} entries, the model nq = {}",
        q.len(),
        model.nq
    );
    for k in 0..model.bodies.len() {
        let li = joint_placement(model, k, q);
        data.li_m_i[k] = li;
        data.o_m_i[k] = match model.bodies[k].parent {
            Some(p) => data.o_m_i[p].mul(&li),
            None => li,
        };
    }
}

/// Forward kinematics with body twists `data.v` and bias accelerations `data.a` (the spatial
/// accelerations at `q̈ = 0`, i.e. the `J̇ q̇` terms; Featherstone 2008 eq. 5.7 without `S q̈`).
pub fn forward_kinematics_vel(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    forward_kinematics(model, data, q);
    velocities_from_placements(model, data, v);
}

/// Body twists and bias accelerations from the placements already in `data.li_m_i`.
pub(crate) fn velocities_from_placements(model: &Model, data: &mut Data, v: &[f64]) {
    assert_eq!(
        v.len(),
        model.nv,
        "v has {} entries, the model nv = {}",
        v.len(),
        model.nv
    );
    for k in 0..model.bodies.len() {
        match model.bodies[k].parent {
            None => {
                data.v[k] = match model.base {
                    BaseKind::Floating => Motion::new(
                        Vector3::new(v[0], v[1], v[2]),
                        Vector3::new(v[3], v[4], v[5]),
                    ),
                    BaseKind::Fixed => Motion::zero(),
                };
                data.a[k] = Motion::zero();
            }
            Some(p) => {
                let li = &data.li_m_i[k];
                let vj = Motion::new(Vector3::zeros(), model.bodies[k].axis * v[model.idx_v(k)]);
                let vk = li.act_inv_motion(&data.v[p]).add(&vj);
                data.a[k] = li.act_inv_motion(&data.a[p]).add(&vk.cross_motion(&vj));
                data.v[k] = vk;
            }
        }
    }
}

/// World placement of every frame, from the body placements (Pinocchio `updateFramePlacements`).
pub fn update_frame_placements(model: &Model, data: &mut Data) {
    for (i, f) in model.frames.iter().enumerate() {
        data.o_m_f[i] = data.o_m_i[f.body].mul(&f.placement);
    }
}

/// World placement of frame `frame` from the current body placements.
#[inline]
pub fn frame_placement(model: &Model, data: &Data, frame: FrameId) -> Se3 {
    let f = &model.frames[frame];
    data.o_m_i[f.body].mul(&f.placement)
}

/// Fills `data.j` with the world-frame motion subspace of every dof (Pinocchio
/// `computeJointJacobians`); runs forward kinematics first.
pub fn compute_joint_jacobians(model: &Model, data: &mut Data, q: &[f64]) {
    forward_kinematics(model, data, q);
    fill_world_jacobian(model, data);
}

/// `data.j` and `data.s_world` from the current body placements.
pub(crate) fn fill_world_jacobian(model: &Model, data: &mut Data) {
    if model.base == BaseKind::Floating {
        let o = data.o_m_i[0];
        for c in 0..3 {
            let e = o.rotation.column(c).into_owned();
            let lin = Motion::new(e, Vector3::zeros());
            let ang = Motion::new(o.translation.cross(&e), e);
            set_col(&mut data.j, c, &lin);
            set_col(&mut data.j, 3 + c, &ang);
        }
    }
    for k in 1..model.bodies.len() {
        let s = data.o_m_i[k].act_motion(&Motion::new(Vector3::zeros(), model.bodies[k].axis));
        data.s_world[k] = s;
        set_col(&mut data.j, model.idx_v(k), &s);
    }
}

#[inline]
pub(crate) fn set_col(j: &mut Matrix6xX<f64>, c: usize, m: &Motion) {
    let col: &mut [f64; 6] = (&mut j.as_mut_slice()[6 * c..6 * c + 6])
        .try_into()
        .expect("6 rows");
    col[..3].copy_from_slice(m.linear.as_slice());
    col[3..].copy_from_slice(m.angular.as_slice());
}

#[inline]
pub(crate) fn get_col(j: &Matrix6xX<f64>, c: usize) -> Motion {
    let col: &[f64; 6] = (&j.as_slice()[6 * c..6 * c + 6])
        .try_into()
        .expect("6 rows");
    Motion::new(
        Vector3::new(col[0], col[1], col[2]),
        Vector3::new(col[3], col[4], col[5]),
    )
}

/// Calls `f(column)` for every velocity index that moves body `body` (its support).
#[inline]
pub fn for_each_support_dof(model: &Model, body: BodyId, mut f: impl FnMut(usize)) {
    if model.base == BaseKind::Floating {
        (0..6).for_each(&mut f);
    }
    for &k in &model.supports[body][1..] {
        f(model.idx_v(k));
    }
}

/// Jacobian of frame `frame` (6 x nv, linear rows first) in `rf`, from `data.j` (call
/// [`compute_joint_jacobians`] first). Columns of dofs that do not move the frame are zero.
pub fn frame_jacobian(
    model: &Model,
    data: &Data,
    frame: FrameId,
    rf: ReferenceFrame,
    out: &mut Matrix6xX<f64>,
) {
    assert_eq!(out.ncols(), model.nv);
    out.as_mut_slice().fill(0.0);
    let o_m_f = frame_placement(model, data, frame);
    let p = o_m_f.translation;
    let rt = o_m_f.rotation.transpose();
    for_each_support_dof(model, model.frames[frame].body, |c| {
        let s = get_col(&data.j, c);
        let m = match rf {
            ReferenceFrame::World => s,
            ReferenceFrame::LocalWorldAligned => {
                Motion::new(s.linear + s.angular.cross(&p), s.angular)
            }
            ReferenceFrame::Local => {
                Motion::new(rt * (s.linear + s.angular.cross(&p)), rt * s.angular)
            }
        };
        set_col(out, c, &m);
    });
}

/// Twist of frame `frame` in `rf`, from `data.v` (call [`forward_kinematics_vel`] first).
pub fn frame_velocity(model: &Model, data: &Data, frame: FrameId, rf: ReferenceFrame) -> Motion {
    let f = &model.frames[frame];
    express(
        model,
        data,
        frame,
        &f.placement.act_inv_motion(&data.v[f.body]),
        rf,
    )
}

/// Classical acceleration of frame `frame` at `q̈ = 0`, i.e. `J̇ q̇` of the frame's point
/// (linear part `a + ω x v`), in `rf` (Pinocchio `getFrameClassicalAcceleration` after
/// `forwardKinematics(q, v, 0)`); call [`forward_kinematics_vel`] first.
pub fn frame_classical_acceleration(
    model: &Model,
    data: &Data,
    frame: FrameId,
    rf: ReferenceFrame,
) -> Motion {
    let f = &model.frames[frame];
    let local = |m: &Motion| express(model, data, frame, &f.placement.act_inv_motion(m), rf);
    let (v, a) = (local(&data.v[f.body]), local(&data.a[f.body]));
    Motion::new(a.linear + v.angular.cross(&v.linear), a.angular)
}

/// Re-expresses a motion given in the local axes of `frame`.
fn express(
    model: &Model,
    data: &Data,
    frame: FrameId,
    local: &Motion,
    rf: ReferenceFrame,
) -> Motion {
    match rf {
        ReferenceFrame::Local => *local,
        ReferenceFrame::LocalWorldAligned => {
            let r = frame_placement(model, data, frame).rotation;
            Motion::new(r * local.linear, r * local.angular)
        }
        ReferenceFrame::World => frame_placement(model, data, frame).act_motion(local),
    }
}
