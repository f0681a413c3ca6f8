//! Every algorithm of the `model` crate runs without touching the heap once `Data` exists
//! (counting global allocator, counted per thread).

mod common;

use ::model::*;
use common::{random_q, random_vec, Rng};

type Algorithm<'a> =
    Box<dyn Fn(&mut Data, &mut nalgebra::Matrix6xX<f64>, &mut [f64], &mut [f64]) + 'a>;

#[path = "../../tests/support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::*;

fn check(base: BaseKind) {
    let m = draco3(&robot_dir(), base).unwrap();
    let mut d = Data::new(&m);
    let mut rng = Rng(7);
    let q = random_q(&m, &mut rng);
    let q1 = random_q(&m, &mut rng);
    let v = random_vec(m.nv, 1.0, &mut rng);
    let a = random_vec(m.nv, 1.0, &mut rng);
    let mut j = nalgebra::Matrix6xX::zeros(m.nv);
    let mut qo = vec![0.0; m.nq];
    let mut vo = vec![0.0; m.nv];
    let foot = m.frame_id("l_foot_contact").unwrap();
    let algorithms: Vec<(&str, Algorithm)> = vec![
        (
            "forward_kinematics",
            Box::new(|d, _, _, _| forward_kinematics(&m, d, &q)),
        ),
        (
            "forward_kinematics_vel",
            Box::new(|d, _, _, _| forward_kinematics_vel(&m, d, &q, &v)),
        ),
        (
            "update_frame_placements",
            Box::new(|d, _, _, _| update_frame_placements(&m, d)),
        ),
        (
            "compute_joint_jacobians",
            Box::new(|d, _, _, _| compute_joint_jacobians(&m, d, &q)),
        ),
        (
            "frame_jacobian",
            Box::new(|d, j, _, _| {
                for rf in [
                    ReferenceFrame::World,
                    ReferenceFrame::Local,
                    ReferenceFrame::LocalWorldAligned,
                ] {
                    frame_jacobian(&m, d, foot, rf, j);
                }
            }),
        ),
        (
            "frame_classical_acceleration",
            Box::new(|d, _, _, _| {
                std::hint::black_box(frame_classical_acceleration(
                    &m,
                    d,
                    foot,
                    ReferenceFrame::LocalWorldAligned,
                ));
            }),
        ),
        (
            "crba",
            Box::new(|d, _, _, _| {
                crba(&m, d, &q);
            }),
        ),
        (
            "rnea",
            Box::new(|d, _, _, _| {
                rnea(&m, d, &q, &v, &a);
            }),
        ),
        (
            "nonlinear_effects",
            Box::new(|d, _, _, _| {
                nonlinear_effects(&m, d, &q, &v);
            }),
        ),
        (
            "generalized_gravity",
            Box::new(|d, _, _, _| {
                generalized_gravity(&m, d, &q);
            }),
        ),
        (
            "center_of_mass",
            Box::new(|d, _, _, _| {
                center_of_mass(&m, d, &q, &v);
            }),
        ),
        (
            "jacobian_center_of_mass",
            Box::new(|d, _, _, _| {
                jacobian_center_of_mass(&m, d, &q);
            }),
        ),
        (
            "ccrba",
            Box::new(|d, _, _, _| {
                ccrba(&m, d, &q, &v);
            }),
        ),
        (
            "centroidal_momentum_bias",
            Box::new(|d, _, _, _| {
                centroidal_momentum_bias(&m, d, &q, &v);
            }),
        ),
        (
            "compute_all_terms",
            Box::new(|d, _, _, _| compute_all_terms(&m, d, &q, &v)),
        ),
        (
            "integrate",
            Box::new(|_, _, qo, _| integrate(&m, &q, &v, 0.01, qo)),
        ),
        (
            "difference",
            Box::new(|_, _, _, vo| difference(&m, &q, &q1, vo)),
        ),
    ];
    compute_all_terms(&m, &mut d, &q, &v);
    for (name, f) in &algorithms {
        let n = allocations(|| f(&mut d, &mut j, &mut qo, &mut vo));
        assert_eq!(n, 0, "{name} ({base:?} base) allocated {n} times");
    }
    // the counter works
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 10]))) > 0);
}

#[test]
fn algorithms_do_not_allocate() {
    check(BaseKind::Floating);
    check(BaseKind::Fixed);
}

/// The source tree's robot directory.
fn robot_dir() -> ::model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    ::model::RobotDir::new(root, ::model::RobotDirSource::SourceTree).unwrap()
}
