//! `draco bench`: performance figures users can reproduce — the WBC tick latency against TSID,
//! and the simulation's real-time factor against Bullet alone (`bench_sim`).

use anyhow::Context;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(clap::Subcommand)]
pub enum BenchCmd {
    /// WBC tick latency (p50/p99, double and single support) and the TSID peer, same run.
    Wbc(WbcArgs),
    /// Real-time factor of `balance` in process and as processes, against Bullet alone.
    Sim(crate::cli::bench_sim::SimBenchArgs),
}

#[derive(clap::Args)]
pub struct WbcArgs {
    /// Ticks measured per case.
    #[arg(long, default_value_t = 10_000)]
    ticks: usize,
    /// Skip the TSID peer.
    #[arg(long)]
    no_tsid: bool,
    /// Runs of every case, ours and TSID's interleaved; the figures are each case's median
    /// p50 and p99 over the runs (this machine's p99 moves by tens of percent between runs).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
    repeat: u32,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(c: BenchCmd) -> anyhow::Result<()> {
    match c {
        BenchCmd::Wbc(a) => wbc(a),
        BenchCmd::Sim(a) => crate::cli::bench_sim::run(a),
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

/// Builds (once, cached next to the binary's cache dir) and runs the TSID C++ peer.
fn tsid_peer(ticks: usize) -> anyhow::Result<Value> {
    let cache = dirs_cache().join("tsid");
    std::fs::create_dir_all(&cache)?;
    let exe = cache.join("tsid_tick");
    let src = root().join("ctrl/bench/tsid_tick.cpp");
    let stale = match (
        std::fs::metadata(&src).and_then(|m| m.modified()),
        std::fs::metadata(&exe).and_then(|m| m.modified()),
    ) {
        (Ok(s), Ok(e)) => s > e,
        _ => true,
    };
    if stale || !cache.join("tsid_tick.model.bin").exists() {
        eprintln!("draco bench: building the TSID peer (creates .venv-tsid on first use)...");
        let st = Command::new(root().join("ctrl/bench/build_tsid_tick.sh"))
            .arg(&exe)
            .arg(root().join("robots/draco3/draco3.urdf"))
            .status()
            .context("running ctrl/bench/build_tsid_tick.sh")?;
        anyhow::ensure!(st.success(), "building the TSID peer failed");
    }
    let out = Command::new(&exe)
        .arg(cache.join("tsid_tick.model.bin"))
        .arg(ticks.to_string())
        .output()?;
    anyhow::ensure!(
        out.status.success(),
        "TSID peer failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    Ok(serde_json::from_slice(&out.stdout)?)
}

/// The median of `x` (the mean of the middle two for an even count).
fn median(x: &[f64]) -> f64 {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The TSID peer's runs as one result: each case's median p50 and p99 (the first error, if a
/// run failed).
fn merge_peer_runs(runs: &[Value]) -> Value {
    if let Some(e) = runs.iter().find(|r| r.get("error").is_some()) {
        return e.clone();
    }
    let mut merged = runs[0].clone();
    for (case, _) in ctrl::bench::CASES {
        for key in ["p50_us", "p99_us"] {
            let xs: Vec<f64> = runs.iter().filter_map(|r| r[case][key].as_f64()).collect();
            if xs.len() == runs.len() {
                merged[case][key] = json!(median(&xs));
            }
        }
        let p99: Vec<Value> = runs.iter().map(|r| r[case]["p99_us"].clone()).collect();
        merged[case]["p99_runs_us"] = Value::Array(p99);
    }
    merged
}

fn dirs_cache() -> PathBuf {
    std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir)
        .join("draco")
}

fn wbc(a: WbcArgs) -> anyhow::Result<()> {
    let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
    let config = ctrl::config::WbcConfig::draco3(crate::robot::dir()?)?;
    let mut ours: Vec<Vec<ctrl::bench::Latency>> = vec![Vec::new(); ctrl::bench::CASES.len()];
    let mut peer_runs: Vec<Value> = Vec::new();
    for _ in 0..a.repeat {
        for (runs, (_, case)) in ours.iter_mut().zip(ctrl::bench::CASES) {
            runs.push(ctrl::bench::tick_latency(&model, &config, case, a.ticks)?);
        }
        if !a.no_tsid {
            peer_runs
                .push(tsid_peer(a.ticks).unwrap_or_else(|e| json!({"error": format!("{e:#}")})));
        }
    }
    let mut out = serde_json::Map::new();
    for (runs, (name, _)) in ours.iter().zip(ctrl::bench::CASES) {
        let last = runs[runs.len() - 1];
        let p50: Vec<f64> = runs.iter().map(|l| l.p50_us).collect();
        let p99: Vec<f64> = runs.iter().map(|l| l.p99_us).collect();
        out.insert(
            name.into(),
            json!({"p50_us": median(&p50), "p99_us": median(&p99), "p99_runs_us": p99,
                "max_us": runs.iter().map(|l| l.max_us).fold(0.0, f64::max), "ticks": last.ticks,
                "bounded_ticks": last.bounded_ticks, "torque_fraction": last.torque_fraction}),
        );
    }
    if !a.no_tsid {
        out.insert("tsid".into(), merge_peer_runs(&peer_runs));
    }
    let out = Value::Object(out);
    if a.json {
        println!("{out}");
        return Ok(());
    }
    println!(
        "WBC tick (model terms, tasks, condensed QP, limits, eq. 9 torques, integrator), {} ticks, median of {} run(s):",
        a.ticks, a.repeat
    );
    for (case, _) in ctrl::bench::CASES {
        let o = &out[case];
        let t = &out["tsid"][case];
        let ratio = |k: &str| {
            o[k].as_f64()
                .zip(t[k].as_f64())
                .map(|(x, y)| format!("{:.2}", x / y))
                .unwrap_or("-".into())
        };
        println!(
            "{case:<23} ours p50 {:>7.1} p99 {:>7.1} us, bounded {:>5} | TSID p50 {:>7} p99 {:>7} us | ratio p50 {} p99 {}",
            o["p50_us"].as_f64().unwrap_or(0.0),
            o["p99_us"].as_f64().unwrap_or(0.0),
            o["bounded_ticks"].as_u64().unwrap_or(0),
            t["p50_us"].as_f64().map_or("-".into(), |x| format!("{x:.1}")),
            t["p99_us"].as_f64().map_or("-".into(), |x| format!("{x:.1}")),
            ratio("p50_us"),
            ratio("p99_us"),
        );
    }
    if let Some(e) = out["tsid"]["error"].as_str() {
        println!("TSID peer unavailable: {e}");
    }
    Ok(())
}
