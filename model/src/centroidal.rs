//! Centre of mass and centroidal dynamics: CoM position, velocity and Jacobian; the centroidal
//! momentum matrix `A_G` and its bias `Ȧ_G v` (Orin, Goswami & Lee, "Centroidal dynamics of a
//! humanoid robot", Auton. Robots 35, 2013; Pinocchio `ccrba`, `computeCentroidalMomentumTimeVariation`).

use crate::data::Data;
use crate::kinematics::{fill_world_jacobian, forward_kinematics, forward_kinematics_vel, get_col};
use crate::model::{BaseKind, Model};
use crate::spatial::{skew, Force, Inertia};
use nalgebra::Vector3;

/// Centre of mass `data.com` and its velocity `data.vcom` (world frame).
pub fn center_of_mass(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Vector3<f64> {
    forward_kinematics_vel(model, data, q, v);
    com_from_state(model, data);
    data.com
}

/// CoM and CoM velocity from the body placements and twists already in `data`.
pub(crate) fn com_from_state(model: &Model, data: &mut Data) {
    let mut mc = Vector3::zeros();
    let mut mv = Vector3::zeros();
    let mut mass = 0.0;
    for (k, b) in model.bodies.iter().enumerate() {
        let y = &b.inertia;
        let o = &data.o_m_i[k];
        mc += y.mass * o.act_point(&y.lever);
        let vk = &data.v[k];
        mv += y.mass * (o.rotation * (vk.linear + vk.angular.cross(&y.lever)));
        mass += y.mass;
    }
    data.com = mc / mass;
    data.vcom = mv / mass;
}

/// CoM Jacobian `data.j_com` (3 x nv, `ċ = J_com v`) and `data.com` (Pinocchio
/// `jacobianCenterOfMass`): column of joint k is `a_k x (Σ_subtree m c - m_subtree p_k) / m`.
pub fn jacobian_center_of_mass<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> &'a nalgebra::Matrix3xX<f64> {
    forward_kinematics(model, data, q);
    jcom_from_placements(model, data);
    &data.j_com
}

pub(crate) fn jcom_from_placements(model: &Model, data: &mut Data) {
    let nb = model.bodies.len();
    for k in 0..nb {
        let y = &model.bodies[k].inertia;
        data.subtree_mass[k] = y.mass;
        data.subtree_moment[k] = y.mass * data.o_m_i[k].act_point(&y.lever);
    }
    for k in (1..nb).rev() {
        let p = model.bodies[k].parent.expect("non-root body has a parent");
        data.subtree_mass[p] += data.subtree_mass[k];
        let mk = data.subtree_moment[k];
        data.subtree_moment[p] += mk;
    }
    let mass = data.subtree_mass[0];
    data.com = data.subtree_moment[0] / mass;
    for k in 1..nb {
        let o = &data.o_m_i[k];
        let a = o.rotation * model.bodies[k].axis;
        let col = a.cross(&(data.subtree_moment[k] - data.subtree_mass[k] * o.translation)) / mass;
        data.j_com.set_column(model.idx_v(k), &col);
    }
    if model.base == BaseKind::Floating {
        let o = &data.o_m_i[0];
        let ang = -skew(&(data.com - o.translation)) * o.rotation;
        data.j_com
            .fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&o.rotation);
        data.j_com.fixed_view_mut::<3, 3>(0, 3).copy_from(&ang);
    }
}

/// Centroidal composite rigid-body algorithm: `data.ag = A_G(q)`, `data.hg = A_G v`,
/// `data.ig` (composite inertia about the CoM, world-aligned) and `data.com`; also fills
/// `data.j` (Orin et al. 2013 eq. 20; Pinocchio `ccrba`).
pub fn ccrba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> &'a nalgebra::Matrix6xX<f64> {
    forward_kinematics(model, data, q);
    fill_world_jacobian(model, data);
    ccrba_from_jacobian(model, data, v);
    &data.ag
}

pub(crate) fn ccrba_from_jacobian(model: &Model, data: &mut Data, v: &[f64]) {
    let nb = model.bodies.len();
    for k in 0..nb {
        data.oycrb[k] = data.o_m_i[k].act_inertia(&model.bodies[k].inertia);
    }
    for k in (1..nb).rev() {
        let p = model.bodies[k].parent.expect("non-root body has a parent");
        let yk = data.oycrb[k];
        data.oycrb[p] = data.oycrb[p].add(&yk);
    }
    let total = data.oycrb[0];
    let com = total.lever;
    data.com = com;
    data.ig = Inertia {
        mass: total.mass,
        lever: Vector3::zeros(),
        rotational: total.rotational,
    };
    let column =
        |c: usize, y: &Inertia, ag: &mut nalgebra::Matrix6xX<f64>, j: &nalgebra::Matrix6xX<f64>| {
            let f = y.mul_motion(&get_col(j, c));
            let n = f.angular - com.cross(&f.linear);
            let mut col = ag.column_mut(c);
            for r in 0..3 {
                col[r] = f.linear[r];
                col[3 + r] = n[r];
            }
        };
    if model.base == BaseKind::Floating {
        for c in 0..6 {
            column(c, &total, &mut data.ag, &data.j);
        }
    }
    for k in 1..nb {
        let y = data.oycrb[k];
        column(model.idx_v(k), &y, &mut data.ag, &data.j);
    }
    let mut h = nalgebra::Vector6::zeros();
    for (c, vc) in v.iter().enumerate() {
        h += data.ag.column(c) * *vc;
    }
    data.hg = Force {
        linear: Vector3::new(h[0], h[1], h[2]),
        angular: Vector3::new(h[3], h[4], h[5]),
    };
}

/// `data.dhg = Ȧ_G(q, v) v`: the rate of centroidal momentum at `q̈ = 0`, linear then angular
/// about the CoM (Pinocchio `computeCentroidalMomentumTimeVariation(q, v, 0)`).
pub fn centroidal_momentum_bias(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) -> Force {
    forward_kinematics_vel(model, data, q, v);
    dhg_from_state(model, data);
    data.dhg
}

pub(crate) fn dhg_from_state(model: &Model, data: &mut Data) {
    let mut sum = Force::zero();
    let mut mc = Vector3::zeros();
    let mut mass = 0.0;
    for (k, b) in model.bodies.iter().enumerate() {
        let y = &b.inertia;
        let (vk, ak) = (&data.v[k], &data.a[k]);
        let fk = y.mul_motion(ak).add(&vk.cross_force(&y.mul_motion(vk)));
        let o = &data.o_m_i[k];
        sum = sum.add(&o.act_force(&fk));
        mc += y.mass * o.act_point(&y.lever);
        mass += y.mass;
    }
    let com = mc / mass;
    data.dhg = Force {
        linear: sum.linear,
        angular: sum.angular - com.cross(&sum.linear),
    };
}
