//! The Kalman filter on synthetic data: a robot standing still on both soles with a biased,
//! noisy accelerometer keeps its base velocity near zero and its position in place (the leg
//! measurements hold what the IMU integration would drift), and a sole in swing is found
//! again from kinematics when it lands somewhere else.

use estimator::kf::KalmanEstimator;
use estimator::{EstimatorConfig, Kind, SensorSample};
use model::{draco3, BaseKind};
use nalgebra::UnitQuaternion;

fn standing() -> (model::Model, Vec<f64>) {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let mut q = m.neutral();
    let oq = m.q_offset();
    for (qj, l) in q[oq..].iter_mut().zip(&m.limits) {
        *qj = 0.5 * (l.lower + l.upper);
    }
    (m, q)
}

/// Attitude and specific force of the IMU of a level, still base: +g along the world's up,
/// in the IMU frame.
fn still_imu(m: &model::Model) -> ([f64; 4], nalgebra::Vector3<f64>) {
    let imu = &m.frames[m.frame_id("torso_imu").unwrap()];
    let r = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
        imu.placement.rotation,
    ));
    let c = r.quaternion();
    let f = r.inverse() * nalgebra::Vector3::new(0.0, 0.0, 9.81);
    ([c.w, c.i, c.j, c.k], f)
}

#[test]
fn biased_accelerometer_does_not_make_a_standing_robot_drift() {
    let (m, q) = standing();
    let cfg = EstimatorConfig {
        kind: Kind::Kf,
        ..EstimatorConfig::default()
    };
    let (quat, f) = still_imu(&m);
    let mut kf = KalmanEstimator::new(m, cfg).unwrap();
    let qd = vec![0.0; 27];
    let mut seed = 1u64;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2
    };
    let mut p0 = None;
    for _ in 0..5000 {
        let s = SensorSample {
            t: 0.0,
            q: &q[7..],
            qd: &qd,
            imu_quat: quat,
            imu_gyro: [0.0; 3],
            imu_accel: [f.x + 0.05 + noise(), f.y - 0.03 + noise(), f.z + noise()],
            foot_force_z: [190.0, 190.0],
        };
        let e = kf.update(&s);
        p0.get_or_insert([e.q[0], e.q[1], e.q[2]]);
    }
    let e = &kf.est;
    let v = nalgebra::Vector3::from(e.base_lin_vel_world);
    let p0 = p0.unwrap();
    let dp = ((e.q[0] - p0[0]).powi(2) + (e.q[1] - p0[1]).powi(2)).sqrt();
    assert!(v.norm() < 0.005, "velocity {v}");
    assert!(dp < 0.002, "position drifted {dp} m");
}

#[test]
fn a_sole_is_found_again_where_it_lands() {
    let (m, mut q) = standing();
    let cfg = EstimatorConfig {
        kind: Kind::Kf,
        ..EstimatorConfig::default()
    };
    let (quat, f) = still_imu(&m);
    let hip = m.q_index(m.joint_id("r_hip_fe").unwrap());
    let mut kf = KalmanEstimator::new(m, cfg).unwrap();
    let qd = vec![0.0; 27];
    let run = |kf: &mut KalmanEstimator, q: &[f64], forces: [f64; 2], n: usize| {
        for _ in 0..n {
            let s = SensorSample {
                t: 0.0,
                q: &q[7..],
                qd: &qd,
                imu_quat: quat,
                imu_gyro: [0.0; 3],
                imu_accel: f.into(),
                foot_force_z: forces,
            };
            kf.update(&s);
        }
    };
    run(&mut kf, &q, [190.0, 190.0], 500);
    let base0 = kf.x.fixed_rows::<3>(0).into_owned();
    // the right leg swings to a new place (the base held by the left sole) and lands there
    run(&mut kf, &q, [380.0, 0.0], 300);
    q[hip] += 0.1;
    run(&mut kf, &q, [380.0, 0.0], 300);
    run(&mut kf, &q, [190.0, 190.0], 500);
    let base = kf.x.fixed_rows::<3>(0).into_owned();
    let foot = kf.x.fixed_rows::<3>(9).into_owned();
    let want = base + kf.front.legs.sole(1);
    assert!(
        (base - base0).norm() < 1e-3,
        "base moved {}",
        (base - base0).norm()
    );
    assert!(
        (foot - want).norm() < 1e-3,
        "right sole {foot} vs kinematics {want}"
    );
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}
