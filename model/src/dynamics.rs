//! Joint-space dynamics `M(q) q̈ + b(q, v) + g(q) = τ`: the recursive Newton–Euler algorithm
//! (Featherstone 2008 Table 5.1) and the composite-rigid-body algorithm (Table 6.2).

use crate::data::Data;
use crate::kinematics::{forward_kinematics, joint_placement};
use crate::model::{BaseKind, Model};
use crate::spatial::{Force, Motion};
use nalgebra::Vector3;

/// RNEA: `data.tau = M(q) a + b(q, v) + g(q)` (Featherstone 2008 Table 5.1).
pub fn rnea<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
    a: &[f64],
) -> &'a nalgebra::DVector<f64> {
    assert_eq!(a.len(), model.nv);
    newton_euler(model, data, q, Some(v), Some(a), false);
    &data.tau
}

/// Nonlinear effects `data.nle = b(q, v) + g(q)` (RNEA with `q̈ = 0`).
pub fn nonlinear_effects<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
    v: &[f64],
) -> &'a nalgebra::DVector<f64> {
    newton_euler(model, data, q, Some(v), None, false);
    data.nle.copy_from(&data.tau);
    &data.nle
}

/// Generalized gravity `data.g = g(q)` (RNEA with `v = 0`, `q̈ = 0`).
pub fn generalized_gravity<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &[f64],
) -> &'a nalgebra::DVector<f64> {
    newton_euler(model, data, q, None, None, false);
    data.g.copy_from(&data.tau);
    &data.g
}

/// One Newton–Euler pass into `data.tau`; `None` means zero. With `reuse_placements` the
/// joint placements already in `data.li_m_i` (for this `q`) are used.
pub(crate) fn newton_euler(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    v: Option<&[f64]>,
    a: Option<&[f64]>,
    reuse_placements: bool,
) {
    assert_eq!(q.len(), model.nq);
    if let Some(v) = v {
        assert_eq!(v.len(), model.nv);
    }
    let floating = model.base == BaseKind::Floating;
    for k in 0..model.bodies.len() {
        let li = if reuse_placements {
            data.li_m_i[k]
        } else {
            joint_placement(model, k, q)
        };
        data.li_m_i[k] = li;
        let body = &model.bodies[k];
        let (vk, ak) = match body.parent {
            None => {
                let six = |x: Option<&[f64]>| match (x, floating) {
                    (Some(x), true) => Motion::new(
                        Vector3::new(x[0], x[1], x[2]),
                        Vector3::new(x[3], x[4], x[5]),
                    ),
                    _ => Motion::zero(),
                };
                // gravity as a fictitious upward acceleration of the world
                let ag = Motion::new(li.rotation.transpose() * -model.gravity, Vector3::zeros());
                (six(v), six(a).add(&ag))
            }
            Some(p) => {
                let i = model.idx_v(k);
                let qd = v.map_or(0.0, |v| v[i]);
                let qdd = a.map_or(0.0, |a| a[i]);
                let vj = Motion::new(Vector3::zeros(), body.axis * qd);
                let vk = li.act_inv_motion(&data.v[p]).add(&vj);
                let mut ak = li.act_inv_motion(&data.a[p]);
                ak.angular += body.axis * qdd;
                if v.is_some() {
                    ak = ak.add(&vk.cross_motion(&vj));
                }
                (vk, ak)
            }
        };
        let y = &body.inertia;
        let mut fk = y.mul_motion(&ak);
        if v.is_some() {
            fk = fk.add(&vk.cross_force(&y.mul_motion(&vk)));
        }
        data.v[k] = vk;
        data.a[k] = ak;
        data.f[k] = fk;
    }
    for k in (1..model.bodies.len()).rev() {
        let body = &model.bodies[k];
        let fk = data.f[k];
        data.tau[model.idx_v(k)] = body.axis.dot(&fk.angular);
        let p = body.parent.expect("non-root body has a parent");
        let up = data.li_m_i[k].act_force(&fk);
        data.f[p] = data.f[p].add(&up);
    }
    if floating {
        let f0: Force = data.f[0];
        for c in 0..3 {
            data.tau[c] = f0.linear[c];
            data.tau[3 + c] = f0.angular[c];
        }
    }
}

/// CRBA: the joint-space inertia matrix `data.m = M(q)`, both triangles filled
/// (Featherstone 2008 Table 6.2).
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> &'a nalgebra::DMatrix<f64> {
    forward_kinematics(model, data, q);
    crba_from_placements(model, data);
    &data.m
}

/// CRBA using the placements already in `data.li_m_i`.
pub(crate) fn crba_from_placements(model: &Model, data: &mut Data) {
    let nb = model.bodies.len();
    for k in 0..nb {
        data.ycrb[k] = model.bodies[k].inertia;
    }
    for k in (1..nb).rev() {
        let p = model.bodies[k].parent.expect("non-root body has a parent");
        let moved = data.li_m_i[k].act_inertia(&data.ycrb[k]);
        data.ycrb[p] = data.ycrb[p].add(&moved);
    }
    let floating = model.base == BaseKind::Floating;
    for k in 1..nb {
        let col = model.idx_v(k);
        let axis = &model.bodies[k].axis;
        let mut f = data.ycrb[k].mul_motion(&Motion::new(Vector3::zeros(), *axis));
        data.m[(col, col)] = axis.dot(&f.angular);
        let mut b = k;
        while let Some(p) = model.bodies[b].parent {
            f = data.li_m_i[b].act_force(&f);
            if p == 0 {
                if floating {
                    for r in 0..3 {
                        data.m[(r, col)] = f.linear[r];
                        data.m[(col, r)] = f.linear[r];
                        data.m[(3 + r, col)] = f.angular[r];
                        data.m[(col, 3 + r)] = f.angular[r];
                    }
                }
                break;
            }
            let row = model.idx_v(p);
            let x = model.bodies[p].axis.dot(&f.angular);
            data.m[(row, col)] = x;
            data.m[(col, row)] = x;
            b = p;
        }
    }
    if floating {
        let m6 = data.ycrb[0].matrix();
        for r in 0..6 {
            for c in 0..6 {
                data.m[(r, c)] = m6[(r, c)];
            }
        }
    }
}
