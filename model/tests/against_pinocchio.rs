//! Oracle test: every quantity of the `model` crate against Pinocchio 4.1.0 on our DRACO 3
//! URDF, at random joint-limit-bounded states, floating and fixed base.

mod common;

use ::model::*;
use common::{python, random_q, random_vec, Rng};
use std::io::Write;
use std::process::{Command, Stdio};

const STATES: usize = 250;

fn push_row_major(out: &mut Vec<f64>, m: &nalgebra::DMatrix<f64>) {
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            out.push(m[(r, c)]);
        }
    }
}

fn push_matrix<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    out: &mut Vec<f64>,
    m: &nalgebra::Matrix<f64, R, C, S>,
) {
    for r in 0..m.nrows() {
        for c in 0..m.ncols() {
            out.push(m[(r, c)]);
        }
    }
}

fn push_motion(out: &mut Vec<f64>, m: &Motion) {
    out.extend_from_slice(m.linear.as_slice());
    out.extend_from_slice(m.angular.as_slice());
}

/// Our results for one state, in the layout `pin_oracle.py` reads.
fn block(model: &Model, data: &mut Data, rng: &mut Rng) -> Vec<f64> {
    let q = random_q(model, rng);
    let v = random_vec(model.nv, 2.0, rng);
    let a = random_vec(model.nv, 5.0, rng);
    let q1 = random_q(model, rng);
    let dt = rng.range(0.01, 0.5);
    let mut out = Vec::new();
    out.extend(&q);
    out.extend(&v);
    out.extend(&a);
    out.extend(&q1);
    out.push(dt);
    // standalone algorithms
    push_row_major(&mut out, &crba(model, data, &q).clone());
    out.extend(nonlinear_effects(model, data, &q, &v).iter());
    out.extend(generalized_gravity(model, data, &q).iter());
    out.extend(rnea(model, data, &q, &v, &a).iter());
    let com = center_of_mass(model, data, &q, &v);
    out.extend(com.iter());
    out.extend(data.vcom.iter());
    push_matrix(&mut out, &jacobian_center_of_mass(model, data, &q).clone());
    push_matrix(&mut out, &ccrba(model, data, &q, &v).clone());
    out.extend(data.hg.linear.iter().chain(data.hg.angular.iter()));
    let dhg = centroidal_momentum_bias(model, data, &q, &v);
    out.extend(dhg.linear.iter().chain(dhg.angular.iter()));
    out.push(data.ig.mass);
    push_matrix(&mut out, &data.ig.rotational);
    let mut qi = vec![0.0; model.nq];
    integrate(model, &q, &v, dt, &mut qi);
    out.extend(&qi);
    let mut dq = vec![0.0; model.nv];
    difference(model, &q, &q1, &mut dq);
    out.extend(&dq);
    // per-frame quantities, from compute_all_terms (the controller's path)
    let mut all = Data::new(model);
    compute_all_terms(model, &mut all, &q, &v);
    let mut j = nalgebra::Matrix6xX::zeros(model.nv);
    for f in model.frame_ids() {
        let p = all.o_m_f[f];
        out.extend(p.translation.iter());
        push_matrix(&mut out, &p.rotation);
        for rf in [
            ReferenceFrame::World,
            ReferenceFrame::Local,
            ReferenceFrame::LocalWorldAligned,
        ] {
            frame_jacobian(model, &all, f, rf, &mut j);
            push_matrix(&mut out, &j);
        }
        push_motion(
            &mut out,
            &frame_velocity(model, &all, f, ReferenceFrame::Local),
        );
        for rf in [
            ReferenceFrame::Local,
            ReferenceFrame::LocalWorldAligned,
            ReferenceFrame::World,
        ] {
            push_motion(&mut out, &frame_classical_acceleration(model, &all, f, rf));
        }
    }
    // compute_all_terms must agree with the standalone algorithms bit for bit in what it shares
    assert_eq!(
        all.m,
        *crba(model, data, &q),
        "compute_all_terms M differs from crba"
    );
    assert_eq!(
        all.nle,
        *nonlinear_effects(model, data, &q, &v),
        "compute_all_terms nle differs"
    );
    assert_eq!(
        all.ag,
        *ccrba(model, data, &q, &v),
        "compute_all_terms A_G differs"
    );
    out
}

fn run(base: BaseKind, seed: u64) {
    let model = draco3(&robot_dir(), base).unwrap();
    let mut data = Data::new(&model);
    let header = serde_json::json!({
        "urdf": robot_dir().urdf().canonicalize().unwrap(),
        "floating": base == BaseKind::Floating,
        "nq": model.nq, "nv": model.nv,
        "joint_names": model.joint_names,
        "frames": model.frames.iter().map(|f| f.name.clone()).collect::<Vec<_>>(),
    });
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/pin_oracle.py");
    let mut child = Command::new(python())
        .arg(script)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("python of the test venv");
    {
        let mut stdin = std::io::BufWriter::new(child.stdin.take().unwrap());
        writeln!(stdin, "{header}").unwrap();
        let mut rng = Rng(seed);
        for _ in 0..STATES {
            for x in block(&model, &mut data, &mut rng) {
                stdin.write_all(&x.to_le_bytes()).unwrap();
            }
        }
    }
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "pin_oracle.py failed");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["states"], STATES);
    println!(
        "{base:?} base, {STATES} states, {} frames; largest relative error per quantity:",
        report["frames"]
    );
    let mut failed = Vec::new();
    for (name, w) in report["worst"].as_object().unwrap() {
        let err = w["rel_err"].as_f64().unwrap();
        let tol = if name.contains("dJv") || name.starts_with("dA_G") {
            1e-8
        } else {
            1e-9
        };
        println!("  {name:<20} {err:.2e} (tol {tol:.0e})");
        if err > tol || err.is_nan() {
            failed.push(name.clone());
        }
    }
    assert!(failed.is_empty(), "differs from Pinocchio: {failed:?}");
}

#[test]
fn floating_base_matches_pinocchio() {
    run(BaseKind::Floating, 1);
}

#[test]
fn fixed_base_matches_pinocchio() {
    run(BaseKind::Fixed, 2);
}

/// The source tree's robot directory.
fn robot_dir() -> ::model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    ::model::RobotDir::new(root, ::model::RobotDirSource::SourceTree).unwrap()
}
