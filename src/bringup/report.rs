//! The report of a bring-up run (docs/bringup.md, "Report"): JSON for tools, Markdown for
//! people. Each step with its measurements against its gates, the gate's counters, and on an
//! abort the last 2 s of cycles.

use super::{Outcome, Run};
use serde_json::{json, Value};
use std::fmt::Write;

fn outcome(o: Outcome) -> &'static str {
    match o {
        Outcome::Passed => "passed",
        Outcome::Failed => "FAILED",
        Outcome::Skipped => "skipped (--from)",
        Outcome::NotApplicable => "n/a (no bus on this target)",
        Outcome::NotRun => "not run",
    }
}

/// What the run was.
pub struct Header<'a> {
    /// The script's path.
    pub script: &'a str,
    /// The target's name.
    pub target: &'a str,
    /// The faults injected, as given.
    pub faults: Vec<String>,
    /// The run's .lcmlog, if one was recorded.
    pub log: Option<String>,
    /// The run's .rrd, if one was written.
    pub rrd: Option<String>,
}

/// The JSON report.
pub fn json(h: &Header, run: &Run) -> Value {
    let steps: Vec<Value> = run
        .steps
        .iter()
        .map(|s| {
            json!({
                "name": s.name,
                "kind": s.kind,
                "outcome": outcome(s.outcome),
                "t_start_s": s.t[0],
                "t_end_s": s.t[1],
                "measurements": s.measurements.0.iter().map(|m| m.json()).collect::<Vec<_>>(),
            })
        })
        .collect();
    let trace: Vec<Value> = run
        .trace
        .iter()
        .map(|c| json!({"t": c.t, "mode": format!("{:?}", c.mode), "q": c.q, "q_des": c.q_des}))
        .collect();
    json!({
        "script": h.script,
        "target": h.target,
        "faults": h.faults,
        "log": h.log,
        "rrd": h.rrd,
        "passed": run.passed(),
        "failed_step": run.failed_step().map(|s| s.name.clone()),
        "failed": run.failed_step().map(|s| s.measurements.failed().map(|m| m.key.clone()).collect::<Vec<_>>()),
        "steps": steps,
        "gate": {
            "refused": run.gate.refused,
            "clamped": run.gate.clamped,
            "watchdog_trips": run.gate.watchdog_trips,
            "estops": run.gate.estops,
            "faults": run.gate.faults,
        },
        "cycles": run.cycles,
        "last_cycles": trace,
    })
}

/// The Markdown report.
pub fn markdown(h: &Header, run: &Run) -> String {
    let mut s = String::new();
    let verdict = if run.passed() { "PASSED" } else { "FAILED" };
    let _ = writeln!(s, "# Bring-up: {verdict}\n");
    let _ = writeln!(s, "Script `{}`, target `{}`.", h.script, h.target);
    if let Some(log) = &h.log {
        let _ = writeln!(s, "Recorded to `{log}`.");
    }
    if let Some(rrd) = &h.rrd {
        let _ = writeln!(s, "For the rerun viewer: `{rrd}`.");
    }
    if !h.faults.is_empty() {
        let _ = writeln!(s, "Injected: {}.", h.faults.join(", "));
    }
    for st in &run.steps {
        let _ = writeln!(
            s,
            "\n## {} ({}): {}\n",
            st.name,
            st.kind,
            outcome(st.outcome)
        );
        if st.measurements.0.is_empty() {
            continue;
        }
        let _ = writeln!(
            s,
            "| measurement | value | gate | pass |\n|---|---|---|---|"
        );
        for m in &st.measurements.0 {
            let pass = if m.pass() { "yes" } else { "**no**" };
            let _ = writeln!(
                s,
                "| {} | {:.6} | {} | {pass} |",
                m.key,
                m.value,
                m.gate.describe()
            );
        }
    }
    let g = &run.gate;
    let _ = writeln!(
        s,
        "\nGate: {} refused, {} clamped, {} watchdog trips, {} e-stops, {} faults; {} cycles.",
        g.refused, g.clamped, g.watchdog_trips, g.estops, g.faults, run.cycles
    );
    if !run.trace.is_empty() {
        let _ = writeln!(
            s,
            "The report's JSON carries the last {} cycles before the abort.",
            run.trace.len()
        );
    }
    s
}
