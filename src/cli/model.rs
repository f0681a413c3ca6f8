//! `draco model`: rigid-body quantities of the DRACO 3 model for one state — how users and
//! outside tools (Pinocchio, the tests) check our numbers.

use anyhow::{bail, Context};
use model::{
    compute_all_terms, frame_classical_acceleration, frame_jacobian, BaseKind, Data, Model,
    ReferenceFrame,
};
use serde_json::{json, Value};
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum ModelCmd {
    /// Evaluate M, b + g, g, CoM, J_com, A_G and every frame's placement and Jacobian at (q, v).
    Eval(EvalArgs),
    /// Print the model: joints with limits, frames, masses.
    Info(InfoArgs),
}

#[derive(clap::Args)]
pub struct EvalArgs {
    /// Configuration, Pinocchio free-flyer convention: base position (3), base quaternion
    /// x y z w (4), then the 27 joints in URDF order (`draco model info`). Space- or
    /// comma-separated (write `--q=-0.1,...` when a comma list starts with a minus). Default: neutral.
    #[arg(long, num_args = 1.., allow_negative_numbers = true, value_delimiter = ',')]
    q: Option<Vec<f64>>,
    /// Velocity: base linear and angular velocity in the base frame (6), then joint rates.
    /// Default: zero.
    #[arg(long, num_args = 1.., allow_negative_numbers = true, value_delimiter = ',')]
    v: Option<Vec<f64>>,
    /// Weld the base to the world at the identity (q and v then hold joints only).
    #[arg(long)]
    fixed_base: bool,
    /// URDF to load instead of robots/draco3/draco3.urdf.
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
pub struct InfoArgs {
    #[arg(long)]
    urdf: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

pub fn run(c: ModelCmd) -> anyhow::Result<()> {
    match c {
        ModelCmd::Eval(a) => eval(a),
        ModelCmd::Info(a) => info(a),
    }
}

/// Loads `urdf` (or the robot directory's DRACO 3 URDF).
pub fn load(urdf: Option<&PathBuf>, base: BaseKind) -> anyhow::Result<Model> {
    let path = match urdf {
        Some(p) => p.clone(),
        None => crate::robot::dir()?.urdf(),
    };
    Model::from_urdf_file(&path, base).with_context(|| format!("loading {}", path.display()))
}

fn rows<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|r| json!((0..m.ncols()).map(|c| m[(r, c)]).collect::<Vec<_>>()))
            .collect(),
    )
}

fn vec3(v: &nalgebra::Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

/// The state of `draco model eval`: `--q`, `--v` (default neutral, at rest), checked against
/// the model.
fn eval_state(a: &EvalArgs, m: &Model, base: BaseKind) -> anyhow::Result<(Vec<f64>, Vec<f64>)> {
    let q = a.q.clone().unwrap_or_else(|| m.neutral());
    let v = a.v.clone().unwrap_or_else(|| vec![0.0; m.nv]);
    if q.len() != m.nq {
        bail!("--q has {} values; this model needs nq = {}", q.len(), m.nq);
    }
    if v.len() != m.nv {
        bail!("--v has {} values; this model needs nv = {}", v.len(), m.nv);
    }
    if let Some(bad) = q.iter().chain(&v).find(|x| !x.is_finite()) {
        bail!("non-finite value {bad} in --q/--v");
    }
    if base == BaseKind::Floating {
        let n = q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-6 {
            bail!(
                "the base quaternion q[3..7] has norm {n}; it must be a unit quaternion (x y z w)"
            );
        }
    }
    Ok((q, v))
}

fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let base = if a.fixed_base {
        BaseKind::Fixed
    } else {
        BaseKind::Floating
    };
    let m = load(a.urdf.as_ref(), base)?;
    let (q, v) = eval_state(&a, &m, base)?;
    let mut d = Data::new(&m);
    compute_all_terms(&m, &mut d, &q, &v);
    if a.json {
        println!("{}", eval_json(&m, &d));
    } else {
        print_eval(&m, &d, base);
    }
    Ok(())
}

/// Every term of `draco model eval --json`.
fn eval_json(m: &Model, d: &Data) -> Value {
    let mut j = nalgebra::Matrix6xX::zeros(m.nv);
    let mut frames = serde_json::Map::new();
    for (i, f) in m.frame_ids().zip(&m.frames) {
        frame_jacobian(m, d, i, ReferenceFrame::LocalWorldAligned, &mut j);
        let acc = frame_classical_acceleration(m, d, i, ReferenceFrame::LocalWorldAligned);
        let p = d.o_m_f[i];
        frames.insert(
            f.name.clone(),
            json!({
                "translation": vec3(&p.translation),
                "rotation": rows(&p.rotation),
                "J": rows(&j),
                "dJv": [acc.linear.x, acc.linear.y, acc.linear.z, acc.angular.x, acc.angular.y, acc.angular.z],
            }),
        );
    }
    json!({
        "nq": m.nq, "nv": m.nv,
        "joint_names": m.joint_names,
        "M": rows(&d.m),
        "nle": d.nle.as_slice(),
        "g": d.g.as_slice(),
        "com": vec3(&d.com),
        "vcom": vec3(&d.vcom),
        "J_com": rows(&d.j_com),
        "A_G": rows(&d.ag),
        "h_G": [d.hg.linear.x, d.hg.linear.y, d.hg.linear.z, d.hg.angular.x, d.hg.angular.y, d.hg.angular.z],
        "dA_G_v": [d.dhg.linear.x, d.dhg.linear.y, d.dhg.linear.z, d.dhg.angular.x, d.dhg.angular.y, d.dhg.angular.z],
        "I_G": rows(&d.ig.rotational),
        "mass": m.total_mass(),
        "frames": frames,
    })
}

/// The summary of `draco model eval`.
fn print_eval(m: &Model, d: &Data, base: BaseKind) {
    println!(
        "{} ({:?} base): nq = {}, nv = {}, mass {:.4} kg",
        m.name,
        base,
        m.nq,
        m.nv,
        m.total_mass()
    );
    println!(
        "CoM        {:>9.5} {:>9.5} {:>9.5} m",
        d.com.x, d.com.y, d.com.z
    );
    println!(
        "CoM vel    {:>9.5} {:>9.5} {:>9.5} m/s",
        d.vcom.x, d.vcom.y, d.vcom.z
    );
    let ig = d.ig.rotational;
    println!(
        "I_G diag   {:>9.5} {:>9.5} {:>9.5} kg m^2",
        ig[(0, 0)],
        ig[(1, 1)],
        ig[(2, 2)]
    );
    use model::description::{FEET, HANDS, IMU, TORSO};
    for name in [TORSO, IMU, FEET[0], FEET[1], HANDS[0], HANDS[1]] {
        if let Some(i) = m.frame_id(name) {
            let p = d.o_m_f[i].translation;
            println!("{name:<16} {:>9.5} {:>9.5} {:>9.5} m", p.x, p.y, p.z);
        }
    }
    println!("(--json prints M, nle, g, J_com, A_G and every frame's Jacobian)");
}

fn info(a: InfoArgs) -> anyhow::Result<()> {
    let m = load(a.urdf.as_ref(), BaseKind::Floating)?;
    if a.json {
        let joints: Vec<Value> = m
            .joint_names
            .iter()
            .zip(&m.limits)
            .enumerate()
            .map(|(i, (n, l))| {
                json!({"index": i, "name": n, "q_index": m.idx_q(i + 1), "v_index": m.idx_v(i + 1),
                "lower": l.lower, "upper": l.upper, "effort": l.effort, "velocity": l.velocity})
            })
            .collect();
        let frames: Vec<Value> = m
            .frames
            .iter()
            .map(|f| json!({"name": f.name, "body": m.bodies[f.body].link}))
            .collect();
        println!(
            "{}",
            json!({"name": m.name, "mass": m.total_mass(), "nq": m.nq, "nv": m.nv, "joints": joints, "frames": frames})
        );
        return Ok(());
    }
    println!(
        "{}: {:.4} kg, nq = {}, nv = {} (floating base)",
        m.name,
        m.total_mass(),
        m.nq,
        m.nv
    );
    println!(
        "{:>3} {:<16} {:>4} {:>4} {:>10} {:>10} {:>8} {:>8}",
        "#", "joint", "q", "v", "lower", "upper", "effort", "vel"
    );
    for (i, (n, l)) in m.joint_names.iter().zip(&m.limits).enumerate() {
        println!(
            "{i:>3} {n:<16} {:>4} {:>4} {:>10.5} {:>10.5} {:>8.2} {:>8.2}",
            m.idx_q(i + 1),
            m.idx_v(i + 1),
            l.lower,
            l.upper,
            l.effort,
            l.velocity
        );
    }
    println!(
        "frames: {}",
        m.frames
            .iter()
            .map(|f| f.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    );
    Ok(())
}
