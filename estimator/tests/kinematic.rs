//! The kinematic estimator on model-generated sensor data: the base pose is recovered up to
//! the world origin (the first stance sole), the base velocity makes the stance sole still
//! (checked through the model's own twist recursion), and stance switches keep the base
//! position continuous.

#![allow(clippy::needless_range_loop)]

use estimator::kinematic::KinematicEstimator;
use estimator::EstimatorConfig;
use estimator::{SensorSample, Side};
use model::{
    draco3, forward_kinematics_vel, frame_placement, frame_velocity, BaseKind, Data, ReferenceFrame,
};
use nalgebra::{UnitQuaternion, Vector3};

fn sample_for<'a>(
    m: &model::Model,
    q: &'a [f64],
    v: &'a [f64],
    forces: [f64; 2],
) -> SensorSample<'a> {
    let r_wb = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]));
    let imu = &m.frames[m.frame_id("torso_imu").unwrap()];
    let r_bi = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
        imu.placement.rotation,
    ));
    let r_wi = r_wb * r_bi;
    let omega_b = Vector3::new(v[3], v[4], v[5]);
    let gyro = r_bi.inverse() * omega_b;
    let c = r_wi.quaternion();
    SensorSample {
        t: 0.0,
        q: &q[7..],
        qd: &v[6..],
        imu_quat: [c.w, c.i, c.j, c.k],
        imu_gyro: gyro.into(),
        imu_accel: [0.0, 0.0, 9.81],
        foot_force_z: forces,
    }
}

#[test]
fn recovers_base_pose_and_a_still_stance_foot() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let mut d = Data::new(&m);
    let mut est = KinematicEstimator::new(m.clone(), EstimatorConfig::default()).unwrap();
    let mut q = m.neutral();
    q[..3].copy_from_slice(&[0.3, -0.2, 0.8]);
    let rot = UnitQuaternion::from_euler_angles(0.05, -0.03, 0.4);
    q[3..7].copy_from_slice(rot.quaternion().coords.as_slice());
    let oq = m.q_offset();
    for (qj, l) in q[oq..].iter_mut().zip(&m.limits) {
        *qj = 0.3 * l.lower + 0.7 * l.upper;
    }
    let mut v: Vec<f64> = (0..m.nv)
        .map(|i| 0.1 * ((i * 7 % 11) as f64 - 5.0) / 5.0)
        .collect();
    let e = est.update(&sample_for(&m, &q, &v, [200.0, 200.0])).clone();
    // pose: base - left sole, rotation exact
    forward_kinematics_vel(&m, &mut d, &q, &v);
    let lf = frame_placement(&m, &d, m.frame_id("l_foot_contact").unwrap()).translation;
    for k in 0..3 {
        assert!(
            (e.q[k] - (q[k] - lf[k])).abs() < 1e-12,
            "base position axis {k}"
        );
    }
    let dq: f64 = (0..4)
        .map(|k| (e.q[3 + k] - q[3 + k]).abs())
        .fold(0.0, f64::max);
    assert!(dq < 1e-12, "orientation differs by {dq}");
    // velocity: with the estimated base twist the stance sole does not move
    v[..6].copy_from_slice(&e.v[..6]);
    forward_kinematics_vel(&m, &mut d, &e.q, &v);
    let vf = frame_velocity(
        &m,
        &d,
        m.frame_id("l_foot_contact").unwrap(),
        ReferenceFrame::LocalWorldAligned,
    );
    assert!(
        vf.linear.norm() < 1e-12,
        "stance sole moves at {}",
        vf.linear.norm()
    );
    assert_eq!(e.stance, Side::Left);
}

/// The base 0.8 m up, every joint at the middle of its range.
fn mid_range(m: &model::Model) -> Vec<f64> {
    let mut q = m.neutral();
    q[2] = 0.8;
    let oq = m.q_offset();
    for (qj, l) in q[oq..].iter_mut().zip(&m.limits) {
        *qj = 0.5 * (l.lower + l.upper);
    }
    q
}

#[test]
fn stance_switch_keeps_the_base_position_continuous() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let mut est = KinematicEstimator::new(m.clone(), EstimatorConfig::default()).unwrap();
    let q = mid_range(&m);
    let v = vec![0.0; m.nv];
    // both soles loaded long enough to be anchors
    let mut before = Vec::new();
    for _ in 0..50 {
        before = est
            .update(&sample_for(&m, &q, &v, [300.0, 100.0]))
            .q
            .clone();
    }
    // the left sole unloads: the estimator anchors on the right one at once
    let after = est.update(&sample_for(&m, &q, &v, [5.0, 380.0])).clone();
    assert_eq!(after.stance, Side::Right);
    for k in 0..3 {
        assert!((after.q[k] - before[k]).abs() < 1e-12, "jump on axis {k}");
    }
    assert_eq!(after.contact, [false, true]);
}

#[test]
fn a_sole_just_landed_is_not_an_anchor_yet() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let mut est = KinematicEstimator::new(m.clone(), EstimatorConfig::default()).unwrap();
    let q = mid_range(&m);
    let v = vec![0.0; m.nv];
    for _ in 0..50 {
        est.update(&sample_for(&m, &q, &v, [380.0, 0.0]));
    }
    // the right sole lands and the left one unloads within 10 ms: still anchored left
    for _ in 0..10 {
        est.update(&sample_for(&m, &q, &v, [5.0, 380.0]));
    }
    assert_eq!(est.est.stance, Side::Left);
    // once the right sole has carried the load for the settle time, it takes over
    for _ in 0..30 {
        est.update(&sample_for(&m, &q, &v, [5.0, 380.0]));
    }
    assert_eq!(est.est.stance, Side::Right);
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}
