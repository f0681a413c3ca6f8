//! `draco cii`: the paper's Centroidal Inertia Isotropy study (Bang et al. 2023 §4.1.2) for
//! DRACO 3 as built (knee actuator proximal, on the thigh near the hip) and a collocated
//! variant (knee motor and transmission moved to the knee).

use model::cii::{cii_study, collocated_variant, CiiProtocol, CiiRange};
use model::BaseKind;
use serde_json::json;
use std::path::PathBuf;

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
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn to_json(r: &CiiRange) -> serde_json::Value {
    json!({"min": r.min, "max": r.max, "range": r.range, "configurations": r.configurations,
           "ik_failures": r.ik_failures, "outside_limits": r.outside_limits})
}

pub fn run(a: CiiArgs) -> anyhow::Result<()> {
    let m = super::model::load(a.urdf.as_ref(), BaseKind::Floating)?;
    let p = CiiProtocol {
        grid: a.grid,
        samples: a.samples,
        swing_height: a.swing_height,
        ..Default::default()
    };
    let proximal = cii_study(&m, &p);
    let variant = collocated_variant(
        &m,
        a.moved_mass,
        nalgebra::Vector3::new(0.0, 0.0, a.proximal_z),
    );
    let collocated = cii_study(&variant, &p);
    let ratio = proximal.range / collocated.range;
    if a.json {
        println!(
            "{}",
            json!({"proximal": to_json(&proximal), "collocated": to_json(&collocated), "ratio": ratio,
                   "paper": {"proximal_range": 0.00021, "collocated_range": 0.00033, "ratio": 0.00021 / 0.00033}})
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
