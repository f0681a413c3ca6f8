//! `draco campaign soak --minutes M`: one long run of the soak scenario (back and forth, half
//! turns and steps in place, `draco sim --scenario soak --in-process`) and its report: the
//! resident memory over time (flat), the estimator's drift, the controller's longest tick and
//! any fall (README, "Campaigns").

use super::{run_sim, SimRun};
use anyhow::Context;
use serde_json::{json, Value};
use std::path::Path;

/// The soak's report as Markdown: one row a minute of simulated time.
pub fn table(summary: &Value) -> String {
    let mut s = String::from(
        "| t (min) | resident memory (MB) | longest tick in the window (µs) | estimator drift (mm) |\n|---|---|---|---|\n",
    );
    let rows = summary["soak_samples"]["rows"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let per_minute = (60.0 / crate::scenario::soak::SAMPLE_EVERY_S).round() as usize;
    for r in rows.iter().step_by(per_minute.max(1)) {
        let x = |i: usize| r[i].as_f64().unwrap_or(f64::NAN);
        s.push_str(&format!(
            "| {:.1} | {:.1} | {:.0} | {:.1} |\n",
            x(0) / 60.0,
            x(1),
            x(2),
            1e3 * x(3)
        ));
    }
    let num = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
    s.push_str(&format!(
        "\nFell: {}. Resident memory grew {:.2} MB after the first minute; the estimator drifted {:.1} mm (at most {:.1} mm); the longest controller tick took {:.0} µs (wall time, on a shared machine); the base travelled {:.1} m.\n",
        summary["fell"],
        num("rss_growth_mb"),
        1e3 * num("estimator_drift_m"),
        1e3 * num("estimator_drift_max_m"),
        num("tick_time_max_us"),
        num("path_m"),
    ));
    s
}

/// Runs the soak for `minutes` of simulated time, writes `out/soak.json` and `out/soak.md`;
/// `Ok(false)` when it fell or a check failed.
pub fn soak(minutes: f64, seed: u64, out: &Path, print_json: bool) -> anyhow::Result<bool> {
    let run = SimRun {
        scenario: "soak",
        seed,
        options: vec![],
        duration: Some(60.0 * minutes),
    };
    eprintln!("campaign soak: {minutes} min of simulated time");
    // the run's own messages (the planner's, the ctrl's) go straight to the terminal
    let v = run_sim(run.spawn_with(std::process::Stdio::inherit())?)?;
    let summary = v.summary.context("the soak run printed no summary")?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(
        out.join("soak.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    let md = table(&summary);
    std::fs::write(out.join("soak.md"), &md)?;
    if print_json {
        println!("{summary}");
    } else {
        print!("{md}");
    }
    if v.exit != 0 {
        eprintln!("campaign soak: failed: {}", v.failed.join("; "));
    }
    Ok(v.exit == 0 && summary["fell"] == json!(false))
}
