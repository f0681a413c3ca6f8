//! The CII study's parts: the metric, the IK, the collocated variant, and the paper's
//! qualitative result (the proximal knee disturbs the centroidal inertia less).

use ::model::cii::*;
use ::model::ik::{solve_frame_pose, IkOptions, IkVariable};
use ::model::*;
use nalgebra::{Matrix3, Vector3};

#[test]
fn cii_is_zero_at_the_nominal_pose_and_not_elsewhere() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let mut d = Data::new(&m);
    let q0 = nominal_pose(&m);
    let v = vec![0.0; m.nv];
    ccrba(&m, &mut d, &q0, &v);
    let ig0 = d.ig.rotational;
    assert!(centroidal_inertia_isotropy(&ig0, &ig0).abs() < 1e-15);
    let mut q = q0.clone();
    q[m.q_index(m.joint_id("r_hip_fe").unwrap())] -= 0.4;
    ccrba(&m, &mut d, &q, &v);
    assert!(centroidal_inertia_isotropy(&d.ig.rotational, &ig0).abs() > 1e-9);
}

#[test]
fn subtracting_an_added_inertia_gives_it_back() {
    let a = Inertia {
        mass: 5.0,
        lever: Vector3::new(0.01, -0.02, -0.16),
        rotational: Matrix3::new(
            0.06, 0.0, 0.0005, 0.0, 0.068, 0.0036, 0.0005, 0.0036, 0.0145,
        ),
    };
    let b = point_mass(2.0, Vector3::new(0.0, 0.0, -0.05));
    let back = subtract_inertia(&a.add(&b), &b);
    assert!((back.mass - a.mass).abs() < 1e-12);
    assert!((back.lever - a.lever).norm() < 1e-12);
    assert!((back.rotational - a.rotational).abs().max() < 1e-12);
}

#[test]
fn collocated_variant_moves_mass_to_the_knee() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let c = collocated_variant(&m, 2.0, Vector3::new(0.0, 0.0, -0.05));
    assert!((c.total_mass() - m.total_mass()).abs() < 1e-12);
    let thigh = m
        .bodies
        .iter()
        .position(|b| b.link == "l_hip_fe_link")
        .unwrap();
    // 2 kg moved 0.274 m down the thigh: the thigh CoM drops by 2 * 0.274 / 5
    let dz = c.bodies[thigh].inertia.lever.z - m.bodies[thigh].inertia.lever.z;
    assert!((dz + 2.0 * (0.324231 - 0.05) / 5.0).abs() < 1e-12, "{dz}");
}

#[test]
fn leg_ik_reaches_the_target_with_the_knee_pair_locked() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let mut d = Data::new(&m);
    let mut q = nominal_pose(&m);
    forward_kinematics(&m, &mut d, &q);
    let rf = m.frame_id("r_foot_contact").unwrap();
    let mut target = frame_placement(&m, &d, rf);
    target.translation += Vector3::new(0.15, 0.05, 0.04);
    let id = |n: &str| m.joint_id(n).unwrap();
    let vars: Vec<IkVariable> = [
        "r_hip_ie",
        "r_hip_aa",
        "r_hip_fe",
        "r_ankle_fe",
        "r_ankle_ie",
    ]
    .iter()
    .map(|n| IkVariable(vec![(id(n), 1.0)]))
    .chain([IkVariable(vec![
        (id("r_knee_fe_jp"), 1.0),
        (id("r_knee_fe_jd"), 1.0),
    ])])
    .collect();
    let r = solve_frame_pose(&m, &mut d, &mut q, rf, &target, &vars, IkOptions::default());
    assert!(r.converged, "{r:?}");
    forward_kinematics(&m, &mut d, &q);
    let got = frame_placement(&m, &d, rf);
    assert!((got.translation - target.translation).norm() < 1e-10);
    assert!((got.rotation - target.rotation).abs().max() < 1e-10);
    assert_eq!(
        q[m.q_index(id("r_knee_fe_jp"))],
        q[m.q_index(id("r_knee_fe_jd"))]
    );
}

#[test]
fn proximal_knee_has_the_smaller_cii_range() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let p = CiiProtocol {
        grid: 4,
        samples: 10,
        ..Default::default()
    };
    let prox = cii_study(&m, &p);
    let col = cii_study(
        &collocated_variant(&m, 2.0, Vector3::new(0.0, 0.0, -0.05)),
        &p,
    );
    assert_eq!(
        (prox.configurations, prox.ik_failures, prox.outside_limits),
        (160, 0, 0)
    );
    assert!(
        prox.range > 0.0 && prox.range < col.range,
        "{prox:?} {col:?}"
    );
}

/// The source tree's robot directory.
fn robot_dir() -> ::model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    ::model::RobotDir::new(root, ::model::RobotDirSource::SourceTree).unwrap()
}

#[test]
fn a_recorded_configuration_is_compared_in_the_axes_asked_for() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let q0 = nominal_pose(&m);
    // the same joints with the whole body pitched 0.2 rad: a change of I_G in world axes only
    // (a small one: CII is a determinant, cubic in the change)
    let mut pitched = q0.clone();
    let (s, c) = (0.1f64.sin(), 0.1f64.cos());
    pitched[3..7].copy_from_slice(&[0.0, s, 0.0, c]);
    // a swinging leg changes I_G in both
    let mut swung = q0.clone();
    swung[m.q_index(m.joint_id("r_hip_fe").unwrap())] -= 0.4;
    let configs = [q0.as_slice(), pitched.as_slice()];
    let base = cii_over_configurations(&m, &q0, configs, CiiFrame::Base);
    let world = cii_over_configurations(&m, &q0, configs, CiiFrame::World);
    assert_eq!(base.configurations, 2);
    assert!(base.range < 1e-14, "{base:?}");
    assert!(world.range > 1e-9, "{world:?}");
    let swing = cii_over_configurations(&m, &q0, [swung.as_slice()], CiiFrame::Base);
    assert!(swing.max.abs() > 1e-9, "{swing:?}");
    // the sampled study counts its configurations the same way
    let grid = cii_study(
        &m,
        &CiiProtocol {
            grid: 2,
            samples: 3,
            ..Default::default()
        },
    );
    assert_eq!(grid.configurations + grid.ik_failures, 12);
    assert!((grid.range - (grid.max - grid.min)).abs() < 1e-18);
}
