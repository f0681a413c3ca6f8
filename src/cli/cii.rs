//! `draco cii`: the paper's Centroidal Inertia Isotropy study (Bang et al. 2023 §4.1.2) for
//! DRACO 3 as built (knee actuator proximal, on the thigh near the hip) and a collocated
//! variant (knee motor and transmission moved to the knee): over sampled IK swings (the
//! default), or over the configurations of a simulated step (`--from-log`, `--single-step`).

mod step;

use anyhow::Context;
use clap::ValueEnum;
use lcmtypes::draco::sim_truth_t;
use lcmtypes::{channels, Message};
use model::cii::{
    cii_over_configurations, cii_study, collocated_variant, nominal_pose, CiiFrame, CiiProtocol,
    CiiRange,
};
use model::{BaseKind, Model};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct CiiArgs {
    /// Grid points per axis of swing-foot targets (grid^2 trajectories).
    #[arg(long, default_value_t = 10)]
    grid: usize,
    /// Samples along each swing trajectory.
    #[arg(long, default_value_t = 30)]
    samples: usize,
    /// Swing apex height (m).
    #[arg(long, default_value_t = 0.05)]
    swing_height: f64,
    /// Mass moved to the knee in the collocated variant (kg).
    #[arg(long, default_value_t = 2.0)]
    moved_mass: f64,
    /// Where that mass sits in the proximal design, as z (m) along the thigh from the hip
    /// pitch axis (the knee is at -0.324).
    #[arg(long, default_value_t = -0.05, allow_negative_numbers = true)]
    proximal_z: f64,
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// CII over the first swing of this run (recorded with `draco sim --log`; needs
    /// DRACO_SIM_TRUTH) instead of sampled IK swings: both designs replay the same joints.
    #[arg(long, conflicts_with = "single_step")]
    from_log: Option<PathBuf>,
    /// Simulate a single step (`draco sim --scenario walk --steps 2`: one step of
    /// `--step-length`, then the feet squared) and take its swing, as `--from-log` does.
    #[arg(long)]
    single_step: bool,
    /// Step length (m) of `--single-step`.
    #[arg(long, default_value_t = 0.2)]
    step_length: f64,
    /// Where `--single-step` keeps its log (default: a scratch file, removed after).
    #[arg(long, requires = "single_step")]
    keep_log: Option<PathBuf>,
    /// The configuration CII compares with in a recorded step: the last one before lift-off,
    /// or the sampled study's nominal pose (knees at 90°).
    #[arg(long, value_enum, default_value = "lift-off")]
    reference: Reference,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn to_json(r: &CiiRange) -> serde_json::Value {
    json!({"min": r.min, "max": r.max, "range": r.range, "configurations": r.configurations,
           "ik_failures": r.ik_failures, "outside_limits": r.outside_limits})
}

/// The reference configuration of a recorded step.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Reference {
    LiftOff,
    Nominal,
}

/// The paper's ranges (Bang et al. 2023, Fig. 6): as built, collocated, their ratio.
fn paper() -> Value {
    json!({"proximal_range": 0.00021, "collocated_range": 0.00033, "ratio": 0.00021 / 0.00033})
}

pub fn run(a: CiiArgs) -> anyhow::Result<()> {
    let m = super::model::load(a.urdf.as_ref(), BaseKind::Floating)?;
    let variant = collocated_variant(
        &m,
        a.moved_mass,
        nalgebra::Vector3::new(0.0, 0.0, a.proximal_z),
    );
    if let Some(log) = &a.from_log {
        return recorded(&a, &m, &variant, log);
    }
    if a.single_step {
        let scratch;
        let log = match &a.keep_log {
            Some(p) => p.as_path(),
            None => {
                scratch =
                    std::env::temp_dir().join(format!("draco-cii-{}.lcmlog", std::process::id()));
                &scratch
            }
        };
        simulate_step(a.step_length, log)?;
        let r = recorded(&a, &m, &variant, log);
        if a.keep_log.is_none() {
            let _ = std::fs::remove_file(log);
        }
        return r;
    }
    let p = CiiProtocol {
        grid: a.grid,
        samples: a.samples,
        swing_height: a.swing_height,
        ..Default::default()
    };
    let proximal = cii_study(&m, &p);
    let collocated = cii_study(&variant, &p);
    let ratio = proximal.range / collocated.range;
    if a.json {
        println!(
            "{}",
            json!({"proximal": to_json(&proximal), "collocated": to_json(&collocated), "ratio": ratio,
                   "paper": paper()})
        );
        return Ok(());
    }
    println!(
        "CII over {} configurations ({} x {} swing trajectories x {} samples)",
        proximal.configurations, a.grid, a.grid, a.samples
    );
    println!(
        "{:<12} {:>12} {:>12} {:>12}   {:>8}",
        "design", "min", "max", "range", "paper"
    );
    for (name, r, paper) in [
        ("proximal", &proximal, 0.00021),
        ("collocated", &collocated, 0.00033),
    ] {
        println!(
            "{name:<12} {:>12.3e} {:>12.3e} {:>12.3e}   {paper:>8.5}",
            r.min, r.max, r.range
        );
    }
    println!(
        "ratio proximal/collocated: {ratio:.3} (paper {:.3})",
        0.00021 / 0.00033
    );
    for (name, r) in [("proximal", &proximal), ("collocated", &collocated)] {
        if r.ik_failures + r.outside_limits > 0 {
            println!(
                "{name}: {} IK failures, {} outside joint limits",
                r.ik_failures, r.outside_limits
            );
        }
    }
    Ok(())
}

/// Runs `draco sim --scenario walk --steps 2 --step-length L` in this binary, recording `log`.
fn simulate_step(step_length: f64, log: &Path) -> anyhow::Result<()> {
    let run = super::campaign::SimRun {
        scenario: "walk",
        seed: 0,
        options: vec![
            "--steps=2".into(),
            format!("--step-length={step_length}"),
            format!("--log={}", log.display()),
        ],
        duration: None,
    };
    let out = run
        .spawn_with(std::process::Stdio::inherit())?
        .wait_with_output()?;
    anyhow::ensure!(
        out.status.success(),
        "the simulated step failed: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    Ok(())
}

/// The recorded run's truth: times, true sole normal forces and configurations.
struct Recording {
    forces: Vec<(f64, [f64; 2])>,
    q: Vec<Vec<f64>>,
}

fn read_truth(m: &Model, log: &Path) -> anyhow::Result<Recording> {
    use crate::nodes::base_msg::{set_q, QuatInput};
    let reader =
        lcm::log::LogReader::open(log).with_context(|| format!("opening {}", log.display()))?;
    let mut rec = Recording {
        forces: Vec::new(),
        q: Vec::new(),
    };
    let mut q = m.neutral();
    for ev in reader {
        if ev.channel != channels::SIM_TRUTH {
            continue;
        }
        let t = sim_truth_t::decode(&ev.data).with_context(|| {
            format!("{}: a DRACO_SIM_TRUTH that does not decode", log.display())
        })?;
        set_q(&t.base_pos, &t.base_quat, &t.q, QuatInput::AsSent, &mut q);
        // the wrenches are [torque; force]: the normal force is the last entry
        rec.forces.push((
            t.utime as f64 * 1e-6,
            [t.lfoot_wrench[5], t.rfoot_wrench[5]],
        ));
        rec.q.push(q.clone());
    }
    Ok(rec)
}

/// CII of both designs over the first swing of a recorded run, in base and world axes.
fn recorded(a: &CiiArgs, m: &Model, variant: &Model, log: &Path) -> anyhow::Result<()> {
    let rec = read_truth(m, log)?;
    let swing = step::first_swing(rec.forces.iter().copied()).with_context(|| {
        format!(
            "{}: no swing in DRACO_SIM_TRUTH ({} samples): no sole lifted off after both stood",
            log.display(),
            rec.q.len()
        )
    })?;
    let q_ref = match a.reference {
        // a swing starts after the samples in which both soles stood: lift_off >= 1
        Reference::LiftOff => rec.q[swing.lift_off - 1].clone(),
        Reference::Nominal => nominal_pose(m),
    };
    let configs = &rec.q[swing.lift_off..swing.touchdown];
    let study = |frame| {
        let run = |model: &Model| {
            cii_over_configurations(model, &q_ref, configs.iter().map(Vec::as_slice), frame)
        };
        let (p, c) = (run(m), run(variant));
        json!({"proximal": to_json(&p), "collocated": to_json(&c), "ratio": p.range / c.range})
    };
    let frames = json!({"base": study(CiiFrame::Base), "world": study(CiiFrame::World)});
    let time = |i: usize| rec.forces[i].0;
    let summary = json!({
        "log": log.display().to_string(),
        "swing": {"foot": model::description::FEET[swing.foot],
                  "lift_off_s": time(swing.lift_off), "touchdown_s": time(swing.touchdown),
                  "configurations": configs.len()},
        "reference": a.reference.to_possible_value().map(|v| v.get_name().to_string()),
        "frames": frames,
        "paper": paper(),
    });
    if a.json {
        println!("{summary}");
        return Ok(());
    }
    print_recorded(&summary);
    Ok(())
}

fn print_recorded(s: &Value) {
    let w = &s["swing"];
    let f = |v: &Value| v.as_f64().unwrap_or(f64::NAN);
    println!(
        "CII over the swing of {} from {:.3} s to {:.3} s ({} configurations), reference {}",
        w["foot"].as_str().unwrap_or("?"),
        f(&w["lift_off_s"]),
        f(&w["touchdown_s"]),
        w["configurations"],
        s["reference"].as_str().unwrap_or("?")
    );
    println!(
        "{:<6} {:<12} {:>12} {:>12} {:>12}",
        "axes", "design", "min", "max", "range"
    );
    for frame in ["base", "world"] {
        for design in ["proximal", "collocated"] {
            let r = &s["frames"][frame][design];
            println!(
                "{frame:<6} {design:<12} {:>12.3e} {:>12.3e} {:>12.3e}",
                f(&r["min"]),
                f(&r["max"]),
                f(&r["range"])
            );
        }
        println!(
            "{frame:<6} ratio proximal/collocated: {:.3} (paper {:.3})",
            f(&s["frames"][frame]["ratio"]),
            f(&s["paper"]["ratio"])
        );
    }
}
