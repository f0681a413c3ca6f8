//! Centroidal Inertia Isotropy (Sim & Ramos, "Tello Leg: The Study of Design Principles and
//! Metrics for Dynamic Humanoid Robots", RA-L 2022): `CII(q) = det(I_G(q)^-1 I_G(q0) - I_3)`,
//! with `I_G` the rotational block of the composite rigid-body inertia about the CoM and `q0` a
//! nominal pose; its range over a set of motions measures how much leg motion disturbs the
//! robot's centroidal inertia. The test set follows Bang et al. 2023 §4.1.2
//! (docs/draco3.md, "Studies"): one-step Cartesian swing motions solved by IK.

use crate::centroidal::ccrba;
use crate::data::Data;
use crate::ik::{solve_frame_pose, IkOptions, IkVariable};
use crate::kinematics::{forward_kinematics, frame_placement};
use crate::model::Model;
use crate::spatial::{skew, Inertia, Se3};
use nalgebra::{Matrix3, Vector3};

/// `det(I_G^-1 I_G0 - I)`.
pub fn centroidal_inertia_isotropy(ig: &Matrix3<f64>, ig0: &Matrix3<f64>) -> f64 {
    let inv = ig
        .try_inverse()
        .expect("composite inertia is positive definite");
    (inv * ig0 - Matrix3::identity()).determinant()
}

/// The study's protocol.
#[derive(Clone, Debug)]
pub struct CiiProtocol {
    /// Forward swing-foot displacement range (m).
    pub forward: (f64, f64),
    /// Lateral swing-foot displacement range (m).
    pub lateral: (f64, f64),
    /// Grid points per axis over (forward, lateral): `grid^2` swing trajectories.
    pub grid: usize,
    /// Apex height of the swing (m).
    pub swing_height: f64,
    /// Samples along each swing trajectory.
    pub samples: usize,
}

impl Default for CiiProtocol {
    /// Bang et al. 2023: targets 0.1–0.2 m forward, −0.1–0.1 m lateral, swing height 0.05 m,
    /// 30 samples per trajectory; a 10 x 10 grid gives their 3,000 configurations.
    fn default() -> Self {
        CiiProtocol {
            forward: (0.1, 0.2),
            lateral: (-0.1, 0.1),
            grid: 10,
            swing_height: 0.05,
            samples: 30,
        }
    }
}

/// Outcome of a study.
#[derive(Clone, Copy, Debug)]
pub struct CiiRange {
    /// Smallest CII over the configurations.
    pub min: f64,
    /// Largest CII.
    pub max: f64,
    /// `max - min` (the paper's figure).
    pub range: f64,
    /// Configurations evaluated.
    pub configurations: usize,
    /// Configurations whose IK did not converge to 1e-10 (excluded).
    pub ik_failures: usize,
    /// Configurations with some joint outside its limits (kept, counted).
    pub outside_limits: usize,
}

impl CiiRange {
    /// No configuration yet.
    pub fn empty() -> Self {
        CiiRange {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            range: 0.0,
            configurations: 0,
            ik_failures: 0,
            outside_limits: 0,
        }
    }

    /// Counts one configuration's CII.
    pub fn include(&mut self, cii: f64) {
        self.min = self.min.min(cii);
        self.max = self.max.max(cii);
        self.range = self.max - self.min;
        self.configurations += 1;
    }
}

/// The axes `I_G` is expressed in when two configurations are compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CiiFrame {
    /// World axes: a rotation of the whole body changes `I_G` and counts.
    World,
    /// The base's axes (each configuration with its base upright): only the joints count, as
    /// in the sampled study whose base never rotates.
    Base,
}

/// The range of `CII(q_k)` over recorded configurations `q_k` (e.g. a simulated step), against
/// `I_G(q_ref)` (Sim & Ramos 2022, eq. of the module doc); `frame` says whether the base's
/// rotation counts. Every configuration is kept (`ik_failures` is 0) and those with a joint
/// outside its limits are counted.
pub fn cii_over_configurations<'a>(
    model: &Model,
    q_ref: &[f64],
    configurations: impl IntoIterator<Item = &'a [f64]>,
    frame: CiiFrame,
) -> CiiRange {
    let mut data = Data::new(model);
    let v0 = vec![0.0; model.nv];
    let mut q = q_ref.to_vec();
    let mut inertia_at = |data: &mut Data, qk: &[f64]| {
        q.copy_from_slice(qk);
        if frame == CiiFrame::Base && model.base == crate::BaseKind::Floating {
            q[3..7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0]); // x y z w: upright
        }
        ccrba(model, data, &q, &v0);
        data.ig.rotational
    };
    let ig0 = inertia_at(&mut data, q_ref);
    let mut out = CiiRange::empty();
    for qk in configurations {
        if outside_limits(model, qk) {
            out.outside_limits += 1;
        }
        let ig = inertia_at(&mut data, qk);
        out.include(centroidal_inertia_isotropy(&ig, &ig0));
    }
    out
}

fn outside_limits(model: &Model, q: &[f64]) -> bool {
    let o = model.q_offset();
    model
        .limits
        .iter()
        .enumerate()
        .any(|(i, l)| q[o + i] < l.lower || q[o + i] > l.upper)
}

fn set(model: &Model, q: &mut [f64], joint: &str, value: f64) {
    let j = model
        .joint_id(joint)
        .unwrap_or_else(|| panic!("joint {joint}"));
    q[model.q_index(j)] = value;
}

/// The nominal pose of the study: upright, arms extended to the sides, knees bent 90°
/// (`*_knee_fe_jp = *_knee_fe_jd = π/4`), hips and ankles at −π/4 so the soles stay flat.
pub fn nominal_pose(model: &Model) -> Vec<f64> {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
    let mut q = model.neutral();
    for s in ["l", "r"] {
        set(model, &mut q, &format!("{s}_hip_fe"), -FRAC_PI_4);
        set(model, &mut q, &format!("{s}_knee_fe_jp"), FRAC_PI_4);
        set(model, &mut q, &format!("{s}_knee_fe_jd"), FRAC_PI_4);
        set(model, &mut q, &format!("{s}_ankle_fe"), -FRAC_PI_4);
    }
    set(model, &mut q, "l_shoulder_aa", FRAC_PI_2);
    set(model, &mut q, "r_shoulder_aa", -FRAC_PI_2);
    q
}

/// IK variables of one leg: hip ie/aa/fe, the rolling knee (jp and jd together), ankle fe/ie.
fn leg_variables(model: &Model, side: &str) -> Vec<IkVariable> {
    let id = |n: &str| {
        model
            .joint_id(&format!("{side}_{n}"))
            .unwrap_or_else(|| panic!("{side}_{n}"))
    };
    vec![
        IkVariable(vec![(id("hip_ie"), 1.0)]),
        IkVariable(vec![(id("hip_aa"), 1.0)]),
        IkVariable(vec![(id("hip_fe"), 1.0)]),
        IkVariable(vec![(id("knee_fe_jp"), 1.0), (id("knee_fe_jd"), 1.0)]),
        IkVariable(vec![(id("ankle_fe"), 1.0)]),
        IkVariable(vec![(id("ankle_ie"), 1.0)]),
    ]
}

/// Runs the study on a floating-base `model`: the right foot swings along each trajectory
/// while the left foot stands; the base stays upright at the nominal height, midway (in x, y)
/// between the stance foot and the swing foot.
pub fn cii_study(model: &Model, protocol: &CiiProtocol) -> CiiRange {
    let mut data = Data::new(model);
    let q0 = nominal_pose(model);
    forward_kinematics(model, &mut data, &q0);
    let [lf, rf] = crate::description::FEET.map(|f| model.frame_id(f).expect(f));
    let (l0, r0) = (
        frame_placement(model, &data, lf),
        frame_placement(model, &data, rf),
    );
    let v0 = vec![0.0; model.nv];
    ccrba(model, &mut data, &q0, &v0);
    let ig0 = data.ig.rotational;
    let (lvars, rvars) = (leg_variables(model, "l"), leg_variables(model, "r"));
    let mut out = CiiRange::empty();
    let lerp = |(a, b): (f64, f64), i: usize, n: usize| {
        if n <= 1 {
            a
        } else {
            a + (b - a) * i as f64 / (n - 1) as f64
        }
    };
    for ix in 0..protocol.grid {
        for iy in 0..protocol.grid {
            let (dx, dy) = (
                lerp(protocol.forward, ix, protocol.grid),
                lerp(protocol.lateral, iy, protocol.grid),
            );
            let mut q = q0.clone();
            for k in 0..protocol.samples {
                let s = if protocol.samples <= 1 {
                    1.0
                } else {
                    k as f64 / (protocol.samples - 1) as f64
                };
                let d = Vector3::new(
                    dx * s,
                    dy * s,
                    protocol.swing_height * (std::f64::consts::PI * s).sin(),
                );
                q[0] = q0[0] + d.x / 2.0;
                q[1] = q0[1] + d.y / 2.0;
                let rt = Se3::new(r0.rotation, r0.translation + d);
                let a = solve_frame_pose(
                    model,
                    &mut data,
                    &mut q,
                    lf,
                    &l0,
                    &lvars,
                    IkOptions::default(),
                );
                let b = solve_frame_pose(
                    model,
                    &mut data,
                    &mut q,
                    rf,
                    &rt,
                    &rvars,
                    IkOptions::default(),
                );
                if a.error > 1e-10 || b.error > 1e-10 {
                    out.ik_failures += 1;
                    q = q0.clone();
                    continue;
                }
                if outside_limits(model, &q) {
                    out.outside_limits += 1;
                }
                ccrba(model, &mut data, &q, &v0);
                out.include(centroidal_inertia_isotropy(&data.ig.rotational, &ig0));
            }
        }
    }
    out
}

/// Inertia of a point mass `m` at `p`.
pub fn point_mass(m: f64, p: Vector3<f64>) -> Inertia {
    Inertia {
        mass: m,
        lever: p,
        rotational: Matrix3::zeros(),
    }
}

/// `a - b` for inertias in the same frame (first and second moments about the origin).
pub fn subtract_inertia(a: &Inertia, b: &Inertia) -> Inertia {
    let m = a.mass - b.mass;
    assert!(m > 0.0, "removing {} kg from a {} kg body", b.mass, a.mass);
    let h = a.mass * a.lever - b.mass * b.lever;
    let io = a.rotational_at_origin() - b.rotational_at_origin();
    let c = h / m;
    let sc = skew(&c);
    Inertia {
        mass: m,
        lever: c,
        rotational: io + m * sc * sc,
    }
}

/// The collocated variant of Bang et al. 2023 §4.1.2: on each thigh, `mass` kg (the knee motor
/// and transmission) moved from `proximal` (in the thigh frame, near the hip) to the knee joint.
pub fn collocated_variant(model: &Model, mass: f64, proximal: Vector3<f64>) -> Model {
    let mut m = model.clone();
    for side in ["l", "r"] {
        let thigh = m
            .bodies
            .iter()
            .position(|b| b.link == format!("{side}_hip_fe_link"))
            .expect("thigh");
        let knee_body = m.joint_body(m.joint_id(&format!("{side}_knee_fe_jp")).expect("knee"));
        let knee_at = m.bodies[knee_body].placement.translation;
        let y = subtract_inertia(&m.bodies[thigh].inertia, &point_mass(mass, proximal));
        m.bodies[thigh].inertia = y.add(&point_mass(mass, knee_at));
    }
    m
}
