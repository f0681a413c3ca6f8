//! The perturbed URDF: masses and the torso's centre of mass change as asked, kinematics and
//! joints do not, and names the URDF lacks are refused.

use model::{center_of_mass, BaseKind, Model};
use sim_bridge::perturb::{PerturbError, Perturbation, TORSO_LINK};
use std::path::PathBuf;

fn urdf() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../robots/draco3/draco3.urdf"
    ))
}

fn written(p: &Perturbation, name: &str) -> Model {
    let out = std::env::temp_dir().join(format!(
        "draco-perturb-test-{}-{name}.urdf",
        std::process::id()
    ));
    p.write_urdf(&urdf(), &out).unwrap();
    let m = Model::from_urdf_file(&out, BaseKind::Floating).unwrap();
    std::fs::remove_file(&out).ok();
    m
}

fn total_mass(m: &Model) -> f64 {
    m.bodies.iter().map(|b| b.inertia.mass).sum()
}

fn com(m: &Model) -> nalgebra::Vector3<f64> {
    let mut d = model::Data::new(m);
    center_of_mass(m, &mut d, &m.neutral(), &vec![0.0; m.nv])
}

#[test]
fn masses_and_the_torso_com_change_as_asked_and_nothing_else() {
    let nominal = Model::from_urdf_file(urdf(), BaseKind::Floating).unwrap();
    let m0 = total_mass(&nominal);
    let links = urdf_rs::read_file(urdf()).unwrap().links;
    let torso = links
        .iter()
        .find(|l| l.name == TORSO_LINK)
        .unwrap()
        .inertial
        .mass
        .value;
    let scaled = written(
        &Perturbation {
            mass_scale: Some(1.1),
            link_mass: vec![(TORSO_LINK.into(), 1.2)],
            ..Default::default()
        },
        "scaled",
    );
    let expect = 1.1 * m0 + 1.1 * 0.2 * torso;
    assert!(
        (total_mass(&scaled) - expect).abs() < 1e-9 * expect,
        "{} vs {expect}",
        total_mass(&scaled)
    );
    assert_eq!(scaled.joint_names, nominal.joint_names);
    let d = [0.02, -0.03, 0.01];
    let shifted = written(
        &Perturbation {
            torso_com_offset: Some(d),
            ..Default::default()
        },
        "shifted",
    );
    // the whole-body CoM moves by m_torso / M times the torso's offset (torso upright at q = 0)
    let moved = com(&shifted) - com(&nominal);
    for k in 0..3 {
        assert!(
            (moved[k] - torso / m0 * d[k]).abs() < 1e-9,
            "axis {k}: {moved:?}"
        );
    }
}

#[test]
fn a_link_the_urdf_lacks_is_refused_by_name() {
    let p = Perturbation {
        link_mass: vec![("no_such_link".into(), 1.1)],
        ..Default::default()
    };
    let out = std::env::temp_dir().join("draco-perturb-never-written.urdf");
    match p.write_urdf(&urdf(), &out) {
        Err(PerturbError::Unknown { kind: "link", name }) => assert_eq!(name, "no_such_link"),
        other => panic!("{other:?}"),
    }
}
