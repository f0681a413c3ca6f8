//! A contact foot's task references follow its measured sole while it is pressed flat
//! (`Wbc::follow_contact_soles`, docs/ihwbc.md "Contact references").

mod common;

use common::{random_state, wbc_with, Rng};
use ctrl::wbc::{Wbc, FEET};
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

const FOLLOW: f64 = 0.2;

/// Foot `k`'s measured sole pose of the last update.
fn sole(w: &Wbc, k: usize) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let f = w.model().frame_id(FEET[k]).unwrap();
    let m = &w.data().o_m_f[f];
    let r = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(m.rotation));
    (m.translation, r)
}

/// A solved standing state, and a foot `k` whose CoP is (`flat`) or is not inside the gate.
fn state_with(follow: Option<f64>, flat: bool) -> (Wbc, usize) {
    for seed in 0..200 {
        let mut w = wbc_with(|c| c.qp.contact_follow_time = follow);
        let (q, v) = random_state(&mut w, &mut Rng(seed));
        w.update(&q, &v).unwrap();
        if let Some(k) = (0..2).find(|&k| w.pressed_flat(k) == flat) {
            return (w, k);
        }
    }
    panic!("no random standing state with a foot pressed flat = {flat}");
}

/// Offsets foot `k`'s references from its sole by 1 cm and 20 mrad; returns the offsets.
fn offset_references(w: &mut Wbc, k: usize) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let (p, r) = sole(w, k);
    let dp = Vector3::new(0.01, -0.004, 0.002);
    let dr = UnitQuaternion::from_euler_angles(0.02, 0.0, 0.0);
    w.tasks_mut().foot_pos[k].pos_des = p + dp;
    w.tasks_mut().foot_ori[k].rot_des = dr * r;
    (dp, dr)
}

/// The references' distances from the sole (m, rad).
fn distance(w: &Wbc, k: usize) -> (f64, f64) {
    let (p, r) = sole(w, k);
    let t = w.tasks();
    (
        (t.foot_pos[k].pos_des - p).norm(),
        t.foot_ori[k].rot_des.angle_to(&r),
    )
}

#[test]
fn a_pressed_sole_s_references_close_on_it_with_the_time_constant() {
    let (mut w, k) = state_with(Some(FOLLOW), true);
    let (dp, dr) = offset_references(&mut w, k);
    let dt = w.config().dt;
    let ticks = (FOLLOW / dt).round() as i32;
    for _ in 0..ticks {
        w.follow_contact_soles();
    }
    // r ← r + α (m − r) with α = dt / (T + dt), T ticks of it: (1 − α)^(T/dt), about 1/e
    let left = (1.0 - dt / (FOLLOW + dt)).powi(ticks);
    let (ep, er) = distance(&w, k);
    assert!(
        (ep - dp.norm() * left).abs() < 1e-9,
        "{ep} against {}",
        dp.norm() * left
    );
    assert!(
        (er - dr.angle() * left).abs() < 1e-9,
        "{er} against {}",
        dr.angle() * left
    );
    assert!((left - (-1.0f64).exp()).abs() < 1e-3);
}

#[test]
fn references_stay_off_the_gate_while_released_or_with_following_off() {
    // (following, CoP inside the gate, foot being released)
    for (follow, flat, released) in [
        (Some(FOLLOW), false, false),
        (Some(FOLLOW), true, true),
        (None, true, false),
    ] {
        let (mut w, k) = state_with(follow, flat);
        if released {
            w.release_contact(k, 0.0, 0.3);
        }
        let (dp, dr) = offset_references(&mut w, k);
        for _ in 0..200 {
            w.follow_contact_soles();
        }
        let (ep, er) = distance(&w, k);
        let case = format!("{follow:?}, flat {flat}, released {released}");
        assert!((ep - dp.norm()).abs() < 1e-12, "{case}: {ep}");
        assert!((er - dr.angle()).abs() < 1e-12, "{case}: {er}");
    }
}
