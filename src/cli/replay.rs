//! `draco replay LOG --node ctrl|estimator|planner [--json]`: what would this node have
//! published, given the inputs the log recorded? Exits 0 when every output is reproduced
//! byte for byte, 1 when some differ (like `diff`), 2 on an error.

use crate::replay::{replay, ReplayOptions, ReplayReport, ReplayTarget};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ReplayArgs {
    /// The recorded run (.lcmlog).
    pub log: PathBuf,
    /// The node to replay the log's inputs through.
    #[arg(long, value_enum)]
    pub node: ReplayTarget,
    /// The run's wbc.toml (ctrl, planner); default: the robot directory's.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// The run's estimator.toml; default: the robot directory's.
    #[arg(long)]
    pub estimator_config: Option<PathBuf>,
    /// The estimator kind the run used, if it overrode the file's (kinematic | kf).
    #[arg(long)]
    pub estimator: Option<String>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs the replay and prints its report; `Ok(false)` when some output differs.
pub fn run(a: ReplayArgs) -> anyhow::Result<bool> {
    let options = ReplayOptions {
        wbc_config: a.config,
        estimator_config: a.estimator_config,
        estimator_kind: a
            .estimator
            .as_deref()
            .map(crate::cli::node::parse_kind)
            .transpose()?,
    };
    let report = replay(&a.log, a.node, &options)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report.to_json())?);
    } else {
        print_text(&report);
    }
    Ok(report.exact())
}

fn print_text(r: &ReplayReport) {
    println!(
        "replay {} through {}: {} events, {} inputs fed, {} polls",
        r.log.display(),
        r.node.name(),
        r.events,
        r.inputs,
        r.polls
    );
    for c in &r.channels {
        println!(
            "  {}: {} recorded, {} replayed, {} identical{}",
            c.channel,
            c.recorded,
            c.replayed,
            c.identical,
            if c.exact() { " (exact)" } else { "" }
        );
        if let Some(f) = &c.first_difference {
            let at = f
                .recorded_utime
                .map_or(String::new(), |u| format!(", utime {u}"));
            println!(
                "    first difference: message {}{at}, fields {}",
                f.index,
                f.fields.join(", ")
            );
        }
        for (name, d) in &c.fields {
            println!(
                "    {name}: differs in {} messages, max |Δ| {}",
                d.messages,
                if d.max_abs.is_nan() {
                    "(not numeric)".to_string()
                } else {
                    format!("{:.3e}", d.max_abs)
                }
            );
        }
    }
    println!(
        "{}",
        if r.exact() {
            "every output reproduced exactly"
        } else {
            "outputs differ"
        }
    );
}
