//! `draco bench sim`: the real-time factor of `balance` in process and as processes, against
//! its peer measured in the same run — Bullet alone, stepping the same plant with the same
//! settings while a joint PD law holds a standing posture (no estimator, no WBC, no LCM).
//! The peer is the bound: no loop around this plant can run faster than the plant itself.
//! Bullet alone with an early solver exit (residual 1e-4) shows what the solver could give.
//! The `_pipelined` cases run `draco sim --pipeline`: Bullet steps on a thread of its own
//! while the stack computes, at one step of actuation delay (docs/architecture.md "Pipelined
//! runs"), a separate row and never the default.

use anyhow::Context;
use serde_json::{json, Value};
use sim_bridge::plant::{Plant, PlantConfig};
use std::process::Command;
use std::time::Instant;

#[derive(clap::Args)]
pub struct SimBenchArgs {
    /// Simulated seconds per case (`balance`'s own length by default).
    #[arg(long, default_value_t = 20.0)]
    duration: f64,
    /// Skip the separate-process case (it needs UDP multicast on loopback, see the README).
    #[arg(long)]
    no_processes: bool,
    /// Runs of each case (interleaved); the figures are the medians.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Bullet alone: simulated over wall time, stepping the plant of `cfg` with a PD hold.
fn bullet_alone(duration: f64, cfg: PlantConfig) -> anyhow::Result<Value> {
    let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
    // the Initialize posture with the legs straightened (a squat is not statically stable)
    let (mut q0, _) = crate::nodes::sim::standing_start(&model, 0.0)?;
    let legs = 0.2;
    for (j, name) in model.joint_names.iter().enumerate() {
        if name.contains("hip_fe") || name.contains("knee") || name.contains("ankle_fe") {
            q0[j] *= legs;
        }
    }
    let base = crate::nodes::sim::base_for(&model, &q0, 0.0)?;
    let mut plant = Plant::new(&model, cfg)?;
    plant.reset(base, [1.0, 0.0, 0.0, 0.0], &q0)?;
    // a joint PD hold; the plant clamps to the effort limits and leaves the passive knee
    // joints free, as the firmware would
    let (kp, kd) = (1000.0, 20.0);
    let mut tau = vec![0.0; model.njoints()];
    let steps = (duration / plant.dt()).round() as usize;
    let (mut t_step, mut gap_max, start) = (0.0, 0.0f64, Instant::now());
    for _ in 0..steps {
        let s = &plant.state;
        for (j, t) in tau.iter_mut().enumerate() {
            *t = kp * (q0[j] - s.q[j]) - kd * s.qd[j];
        }
        plant.set_torques(&tau);
        let t0 = Instant::now();
        gap_max = gap_max.max(plant.step()?.knee_gap);
        t_step += t0.elapsed().as_secs_f64();
    }
    let wall = start.elapsed().as_secs_f64();
    let s = &plant.state;
    let sim = steps as f64 * plant.dt();
    Ok(json!({
        "rtf": sim / wall,
        "step_us": 1e6 * t_step / steps as f64,
        "fell": s.base_pos[2] < 0.5 * base[2],
        "knee_gap_max_rad": gap_max,
    }))
}

/// One `draco sim --scenario balance` run as a child, in process or as processes, pipelined
/// or not (the case's name says); its JSON summary.
fn balance(duration: f64, case: &str) -> anyhow::Result<Value> {
    let exe = std::env::current_exe()?;
    let d = duration.to_string();
    let mut args = vec!["sim", "--scenario", "balance", "--duration", &d, "--json"];
    if case.starts_with("in_process") {
        args.push("--in-process");
    }
    if case.ends_with("_pipelined") {
        args.push("--pipeline");
    }
    let out = Command::new(exe)
        .args(&args)
        .output()
        .context("running draco sim")?;
    anyhow::ensure!(
        out.status.success(),
        "draco {} failed: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .rev()
        .find(|l| l.starts_with('{'))
        .context("no JSON summary")?;
    Ok(serde_json::from_str(line)?)
}

pub fn run(a: SimBenchArgs) -> anyhow::Result<()> {
    let mut cases: Vec<&str> = vec![
        "bullet_alone",
        "bullet_alone_residual_1e-4",
        "in_process",
        "in_process_pipelined",
    ];
    if !a.no_processes {
        cases.extend(["processes", "processes_pipelined"]);
    }
    let mut runs: Vec<Vec<Value>> = vec![Vec::new(); cases.len()];
    for _ in 0..a.repeat.max(1) {
        for (k, c) in cases.iter().enumerate() {
            let r = match *c {
                "bullet_alone" => {
                    bullet_alone(a.duration, PlantConfig::draco3(crate::robot::dir()?))?
                }
                "bullet_alone_residual_1e-4" => bullet_alone(
                    a.duration,
                    PlantConfig {
                        solver_residual_threshold: 1e-4,
                        ..PlantConfig::draco3(crate::robot::dir()?)
                    },
                )?,
                c => balance(a.duration, c)?,
            };
            runs[k].push(r);
        }
    }
    let rtf = |k: usize| median(runs[k].iter().filter_map(|r| r["rtf"].as_f64()).collect());
    let peer = rtf(0);
    let mut out = json!({ "duration_s": a.duration, "repeat": a.repeat });
    for (k, c) in cases.iter().enumerate() {
        out[*c] = json!({
            "rtf": rtf(k),
            "rtf_runs": runs[k].iter().map(|r| r["rtf"].clone()).collect::<Vec<_>>(),
            "ratio_to_bullet_alone": rtf(k) / peer,
            "ok": runs[k].iter().all(|r| r["fell"].as_bool() == Some(false)),
        });
        if c.starts_with("in_process") {
            // where a step's wall time goes, from the summary's `wall_s`
            let steps = a.duration / PlantConfig::draco3(crate::robot::dir()?).dt;
            let parts = runs[k][0]["wall_s"]
                .as_object()
                .cloned()
                .unwrap_or_default();
            let per_step: serde_json::Map<String, Value> = parts
                .keys()
                .map(|p| {
                    let v = runs[k].iter().filter_map(|r| r["wall_s"][p].as_f64());
                    (p.clone(), json!(1e6 * median(v.collect()) / steps))
                })
                .collect();
            out[*c]["per_step_us"] = Value::Object(per_step);
        }
        if c.starts_with("bullet") {
            out[*c]["step_us"] = json!(median(
                runs[k]
                    .iter()
                    .filter_map(|r| r["step_us"].as_f64())
                    .collect()
            ));
        }
    }
    if a.json {
        println!("{out}");
    } else {
        print_table(&a, &cases, &out);
    }
    Ok(())
}

/// The benchmark's result as a table, one line per case.
fn print_table(a: &SimBenchArgs, cases: &[&str], out: &Value) {
    println!(
        "real-time factor, {} s of balance, 1 ms steps, lockstep; median of {} runs:",
        a.duration, a.repeat
    );
    for c in cases {
        let o = &out[*c];
        let label = match *c {
            "bullet_alone" => "Bullet alone (the peer)",
            "bullet_alone_residual_1e-4" => "Bullet alone, residual 1e-4",
            "in_process" => "balance, in process",
            "in_process_pipelined" => "balance, in process, pipelined",
            "processes" => "balance, as processes",
            _ => "balance, as processes, pipelined",
        };
        let step = o["step_us"]
            .as_f64()
            .map_or(String::new(), |s| format!(", {s:.0} us per step"));
        println!(
            "  {label:<34} RTF {:>5.2}  ratio {:.2}{step}{}",
            o["rtf"].as_f64().unwrap_or(f64::NAN),
            o["ratio_to_bullet_alone"].as_f64().unwrap_or(f64::NAN),
            if o["ok"].as_bool() == Some(true) {
                ""
            } else {
                "  (FELL)"
            }
        );
        if let Some(parts) = o["per_step_us"].as_object() {
            let list: Vec<String> = parts
                .iter()
                .map(|(p, v)| format!("{p} {:.0}", v.as_f64().unwrap_or(0.0)))
                .collect();
            println!("    per step, us: {}", list.join(", "));
        }
    }
}
