//! Fixtures for the controller tests: the DRACO 3 WBC at random standing states.
#![allow(dead_code, clippy::needless_range_loop)]

use ctrl::config::WbcConfig;
use ctrl::wbc::{Wbc, FEET};
use model::{draco3, BaseKind};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use std::path::PathBuf;

/// SplitMix64.
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn sym(&mut self, a: f64) -> f64 {
        a * (2.0 * self.uniform() - 1.0)
    }
}

pub fn wbc() -> Wbc {
    wbc_with(|_| {})
}

/// The DRACO 3 WBC without its torque and acceleration limits (the QP of eq. 1a–1d).
pub fn wbc_unlimited() -> Wbc {
    wbc_with(|c| {
        c.limits.torque = false;
        c.limits.joint = false;
    })
}

/// The DRACO 3 WBC with its configuration changed by `edit`.
pub fn wbc_with(edit: impl FnOnce(&mut WbcConfig)) -> Wbc {
    let mut config = WbcConfig::draco3(&robot_dir()).unwrap();
    edit(&mut config);
    Wbc::new(draco3(&robot_dir(), BaseKind::Floating).unwrap(), config).unwrap()
}

/// Solutions of `qps` by quadprog (PyPI; `tests/python/quadprog_check.py`), the oracle for
/// our QP solutions.
pub fn quadprog(qps: &[ctrl::ihwbc::ExportedQp]) -> Vec<Vec<f64>> {
    let rows = |m: &nalgebra::DMatrix<f64>| {
        (0..m.nrows())
            .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    };
    let flat = |m: &nalgebra::DMatrix<f64>| rows(m).concat();
    let exported: Vec<_> = qps
        .iter()
        .map(|e| {
            serde_json::json!({"P": rows(&e.p), "q": e.q.as_slice(), "A": flat(&e.a),
                "b": e.b.as_slice(), "G": flat(&e.g), "h": e.h.as_slice()})
        })
        .collect();
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/quadprog_check.py");
    let mut child = std::process::Command::new(python())
        .arg(script)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(serde_json::to_string(&exported).unwrap().as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "quadprog_check.py failed");
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A random standing state: the nominal posture perturbed (joints ±0.15 rad within limits,
/// knee pair kept equal, base tilted a little), random velocities with the knee constraint
/// held; task references near the current values so the commanded accelerations are generic.
pub fn random_state(w: &mut Wbc, rng: &mut Rng) -> (Vec<f64>, Vec<f64>) {
    let m = w.model();
    let mut q = m.neutral();
    q[2] = 0.75;
    let rot = UnitQuaternion::from_euler_angles(rng.sym(0.1), rng.sym(0.1), rng.sym(0.5));
    let c = rot.quaternion().coords;
    q[3..7].copy_from_slice(c.as_slice());
    let oq = m.q_offset();
    q[oq..].copy_from_slice(&w.config().behavior.nominal_posture(m).unwrap());
    for (qj, l) in q[oq..].iter_mut().zip(&m.limits) {
        *qj = (*qj + rng.sym(0.15)).clamp(l.lower, l.upper);
    }
    let mut v: Vec<f64> = (0..m.nv).map(|_| rng.sym(0.3)).collect();
    for model::RollingKnee {
        proximal: p,
        distal: d,
    } in model::description::KNEES
    {
        let (jp, jd) = (m.joint_id(p).unwrap(), m.joint_id(d).unwrap());
        q[m.q_index(jd)] = q[m.q_index(jp)];
        v[m.v_index(jd)] = v[m.v_index(jp)];
    }
    let (oq, ov, n) = (m.q_offset(), m.v_offset(), m.njoints());
    // the joint set-points where the joints are (no impedance feedback pending)
    w.reset_integrator(&q[oq..oq + n], &v[ov..ov + n]);
    w.update_tasks(&q, &v);
    let d = w.data().clone();
    w.tasks_mut().com.com_des = Vector2::new(d.com.x + rng.sym(0.02), d.com.y + rng.sym(0.02));
    let hf = w.tasks().com.height_frame;
    w.tasks_mut().com.z_des = d.o_m_f[hf].translation.z + rng.sym(0.02);
    w.tasks_mut().torso_ori.rot_des =
        UnitQuaternion::from_euler_angles(rng.sym(0.05), rng.sym(0.05), rng.sym(0.05));
    for k in 0..2 {
        let f = w.model().frame_id(FEET[k]).unwrap();
        w.tasks_mut().foot_pos[k].pos_des =
            d.o_m_f[f].translation + Vector3::new(rng.sym(0.005), rng.sym(0.005), rng.sym(0.005));
        let r = nalgebra::Rotation3::from_matrix_unchecked(d.o_m_f[f].rotation);
        w.tasks_mut().foot_ori[k].rot_des = UnitQuaternion::from_rotation_matrix(&r);
    }
    for (k, &j) in w.tasks().upper_body.joints.clone().iter().enumerate() {
        w.tasks_mut().upper_body.q_des[k] = q[w.model().q_index(j)] + rng.sym(0.1);
    }
    w.update_tasks(&q, &v);
    (q, v)
}

/// The Python of the test venv (`DRACO_PYTHON`, else `<workspace>/.venv/bin/python`).
pub fn python() -> PathBuf {
    if let Ok(p) = std::env::var("DRACO_PYTHON") {
        return PathBuf::from(p);
    }
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    assert!(
        p.exists(),
        "test venv missing at {}: run scripts/setup.sh",
        p.display()
    );
    p
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}

/// `[q̈; F]` of the active feet: the QP's decision variables as the exported QPs order them.
pub fn decision(w: &Wbc) -> Vec<f64> {
    let mut x: Vec<f64> = w.output().qdd.iter().copied().collect();
    for k in 0..2 {
        if w.in_contact()[k] {
            x.extend_from_slice(&w.output().wrench[k]);
        }
    }
    x
}

/// `max |a - b| / (1 + max |b|)`: our solution against a reference one.
pub fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
    let scale = 1.0 + b.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
        / scale
}
