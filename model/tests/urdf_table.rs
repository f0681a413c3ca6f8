//! Our DRACO 3 URDF against the numbers of the lab's controller model
//! (docs/draco3.md, "Model"): joint order, limits, masses, frames.
// The limits are the lab's decimal values, not multiples of pi.
#![allow(clippy::approx_constant)]

use ::model::{draco3, forward_kinematics, frame_placement, BaseKind, Data};

/// (joint, lower, upper, effort, velocity) in URDF order (docs/draco3.md, Model).
const JOINTS: [(&str, f64, f64, f64, f64); 27] = [
    ("neck_pitch", -0.523599, 1.309, 8.8, 76.0),
    ("l_shoulder_fe", -2.26893, 0.698132, 18.0, 47.0),
    ("l_shoulder_aa", 0.0, 2.0944, 18.0, 47.0),
    ("l_shoulder_ie", -1.55, 1.55, 18.0, 47.0),
    ("l_elbow_fe", -2.094, 0.0872665, 10.0, 59.2),
    ("l_wrist_ps", -1.571, 1.571, 12.0, 71.0),
    ("l_wrist_pitch", -1.571, 1.571, 8.8, 76.0),
    ("r_shoulder_fe", -2.26893, 0.698132, 18.0, 47.0),
    ("r_shoulder_aa", -2.0944, 0.0, 18.0, 47.0),
    ("r_shoulder_ie", -1.5, 1.5, 18.0, 47.0),
    ("r_elbow_fe", -2.094, 0.0872665, 10.0, 59.2),
    ("r_wrist_ps", -1.571, 1.571, 12.0, 71.0),
    ("r_wrist_pitch", -1.571, 1.571, 8.8, 76.0),
    ("l_hip_ie", -0.872665, 0.872665, 44.0, 8.1),
    ("l_hip_aa", -0.261799, 0.785398, 56.0, 5.1),
    ("l_hip_fe", -1.52716, 0.523599, 59.6, 36.7),
    ("l_knee_fe_jp", -0.0872665, 1.52716, 40.85, 13.35),
    ("l_knee_fe_jd", -0.0872665, 1.52716, 40.85, 13.35),
    ("l_ankle_fe", -1.5708, 1.0472, 44.0, 8.1),
    ("l_ankle_ie", -0.785398, 0.261799, 30.0, 11.1),
    ("r_hip_ie", -0.872665, 0.872665, 44.0, 8.1),
    ("r_hip_aa", -0.785398, 0.261799, 56.0, 5.1),
    ("r_hip_fe", -1.52716, 0.523599, 59.6, 36.7),
    ("r_knee_fe_jp", -0.0872665, 1.52716, 40.85, 13.35),
    ("r_knee_fe_jd", -0.0872665, 1.52716, 40.85, 13.35),
    ("r_ankle_fe", -1.5708, 1.0472, 44.0, 8.1),
    ("r_ankle_ie", -0.261799, 0.785398, 30.0, 11.1),
];

#[test]
fn joints_in_order_with_limits() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    assert_eq!((m.nq, m.nv, m.njoints()), (34, 33, 27));
    for (i, (name, lo, hi, eff, vel)) in JOINTS.iter().enumerate() {
        assert_eq!(m.joint_names[i], *name, "joint {i}");
        let l = m.limits[i];
        assert_eq!(
            (l.lower, l.upper, l.effort, l.velocity),
            (*lo, *hi, *eff, *vel),
            "{name}"
        );
    }
}

#[test]
fn total_mass_is_the_controller_models() {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    // 38.926 kg of links (docs/draco3.md, Model) plus 11 frame links of 1e-9 kg
    assert!(
        (m.total_mass() - 38.925957).abs() < 1e-6,
        "{}",
        m.total_mass()
    );
}

#[test]
fn fixed_frames_at_their_offsets() {
    let m = draco3(&robot_dir(), BaseKind::Fixed).unwrap();
    let mut d = Data::new(&m);
    forward_kinematics(&m, &mut d, &m.neutral());
    let at = |name: &str| {
        frame_placement(
            &m,
            &d,
            m.frame_id(name).unwrap_or_else(|| panic!("frame {name}")),
        )
    };
    let tr = |name: &str| at(name).translation;
    let close =
        |a: nalgebra::Vector3<f64>, b: [f64; 3]| (a - nalgebra::Vector3::from(b)).norm() < 1e-9;
    assert!(close(
        tr("torso_com_link"),
        [-0.031658, -0.00003865, 0.12519]
    ));
    assert!(close(tr("torso_imu"), [0.0, 0.0, -0.09]));
    // IMU axes: x backward, y left, z down (rpy pi 0 pi)
    let r = at("torso_imu").rotation;
    assert!(
        (r - nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(-1.0, 1.0, -1.0)))
            .abs()
            .max()
            < 1e-5
    );
    // sole frames: straight legs put them hip 0.0893782 + 0.07 cos 30° (the canted hip-yaw link)
    // + thigh 0.324231 + knee 0.1117386 + shank 0.248231 + ankle-to-sole 0.076 below the torso
    let leg = 0.0893782 + 0.07 * 0.523599f64.cos() + 0.324231 + 0.1117386 + 0.248231 + 0.076;
    let lf = tr("l_foot_contact");
    let rf = tr("r_foot_contact");
    assert!(
        (lf.z + leg).abs() < 1e-9 && (rf.z + leg).abs() < 1e-9,
        "{lf} {rf}"
    );
    assert!(lf.y > 0.06 && rf.y < -0.06);
    for name in [
        "l_hand_contact",
        "r_hand_contact",
        "camera",
        "l_camera",
        "r_camera",
        "l_knee_adj_link",
    ] {
        assert!(m.frame_id(name).is_some(), "{name}");
    }
    // the hand contact is 0.150052 below the wrist pitch joint
    let h = tr("l_hand_contact") - tr("l_wrist_pitch_link");
    assert!((h.norm() - 0.150052).abs() < 1e-9);
}

#[test]
fn every_massive_link_has_collision_and_visual() {
    let robot = urdf_rs::read_file(robot_dir().urdf()).unwrap();
    for l in &robot.links {
        if l.inertial.mass.value > 1e-6 {
            assert!(
                !l.collision.is_empty() && !l.visual.is_empty(),
                "{} lacks geometry",
                l.name
            );
        }
        for v in &l.visual {
            assert!(
                !matches!(v.geometry, urdf_rs::Geometry::Mesh { .. }),
                "{} uses a mesh",
                l.name
            );
        }
    }
    // the sole box's bottom face is the foot contact frame
    let foot = robot
        .links
        .iter()
        .find(|l| l.name == "l_ankle_ie_link")
        .unwrap();
    let c = &foot.collision[0];
    let urdf_rs::Geometry::Box { size } = &c.geometry else {
        panic!("sole is not a box")
    };
    assert!((c.origin.xyz.0[2] - size.0[2] / 2.0 + 0.076).abs() < 1e-12);
    assert!(
        size.0[0] >= 0.18 && size.0[1] >= 0.08,
        "sole smaller than the WBC contact patch"
    );
}

/// The source tree's robot directory.
fn robot_dir() -> ::model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    ::model::RobotDir::new(root, ::model::RobotDirSource::SourceTree).unwrap()
}

#[test]
fn the_description_names_parts_of_this_urdf() {
    use ::model::description::{DescriptionError, Parts, FEET, JOINT_COUNT, KNEES};
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let p = Parts::resolve(&m).unwrap();
    assert_eq!(JOINT_COUNT, JOINTS.len());
    for k in 0..2 {
        assert_eq!(m.frames[p.feet[k]].name, FEET[k]);
        let knee = p.knees[k];
        assert_eq!(m.joint_names[knee.proximal], KNEES[k].proximal);
        assert_eq!(m.joint_names[knee.distal], KNEES[k].distal);
        // the distal joint follows the proximal one down the leg (URDF order)
        assert_eq!(knee.distal.index(), knee.proximal.index() + 1);
    }
    // a model with a joint more than the messages carry is not DRACO 3
    let urdf = std::fs::read_to_string(robot_dir().urdf()).unwrap();
    let extra = urdf.replacen(
        "</robot>",
        r#"<link name="extra_link"><inertial><mass value="0.1"/><inertia ixx="1e-4" iyy="1e-4" izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="extra" type="revolute"><parent link="torso_link"/><child link="extra_link"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"#,
        1,
    );
    let m = ::model::Model::from_urdf_str(&extra, BaseKind::Floating).unwrap();
    assert_eq!(
        Parts::resolve(&m),
        Err(DescriptionError::JointCount {
            found: 28,
            expected: 27
        })
    );
}
