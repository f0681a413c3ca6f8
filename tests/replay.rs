//! `draco replay`: a short in-process run with a walk (so the planner publishes plans) is
//! recorded, then replayed through each node; every output the log recorded must come back
//! byte for byte. A log whose outputs were tampered with must be reported as differing.

mod common;

use common::{draco, scratch, sim_summary};
use serde_json::Value;

fn replay_json(log: &std::path::Path, node: &str) -> (std::process::ExitStatus, Value) {
    let out = draco()
        .args(["replay", log.to_str().unwrap(), "--node", node, "--json"])
        .output()
        .expect("draco replay");
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(&text).unwrap_or_else(|e| {
        panic!(
            "replay report {text:?}: {e}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status, v)
}

#[test]
fn replay_reproduces_every_output_of_every_node() {
    let dir = scratch("replay");
    let log = dir.join("walk.lcmlog");
    let v = sim_summary(&[
        "--scenario",
        "walk",
        "--steps",
        "2",
        "--step-length",
        "0.1",
        "--in-process",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_eq!(v["fell"], false, "{v}");
    assert!(v["plans_published"].as_u64().unwrap() >= 1, "{v}");
    for (node, outputs) in [
        ("ctrl", &["DRACO_COMMAND", "DRACO_WBC"][..]),
        ("estimator", &["DRACO_STATE"][..]),
        ("planner", &["DRACO_PLAN"][..]),
    ] {
        let (status, r) = replay_json(&log, node);
        assert!(status.success(), "{node}: {r}");
        assert_eq!(r["exact"], true, "{node}: {r}");
        let chans = r["channels"].as_array().unwrap();
        assert_eq!(chans.len(), outputs.len(), "{r}");
        for (c, name) in chans.iter().zip(outputs) {
            assert_eq!(c["channel"], *name);
            let n = c["recorded"].as_u64().unwrap();
            assert!(n >= 1, "{node}: nothing recorded on {name}");
            assert_eq!(c["replayed"].as_u64(), Some(n), "{node} {name}: {c}");
            assert_eq!(c["identical"].as_u64(), Some(n), "{node} {name}: {c}");
        }
    }
}

/// The same log with one recorded command changed: the replay must name the message and the
/// field, and exit 1.
#[test]
fn replay_reports_a_changed_command() {
    use lcmtypes::draco::command_t;
    use lcmtypes::Message;
    let dir = scratch("replay-tampered");
    let log = dir.join("balance.lcmlog");
    let v = sim_summary(&[
        "--scenario",
        "balance",
        "--duration",
        "4",
        "--in-process",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_eq!(v["fell"], false, "{v}");
    let tampered = dir.join("tampered.lcmlog");
    let mut w = lcm::log::LogWriter::create(&tampered).unwrap();
    let mut seen = 0;
    let mut changed_utime = 0;
    for ev in lcm::log::LogReader::open(&log).unwrap() {
        let mut data = ev.data.clone();
        if ev.channel == "DRACO_COMMAND" {
            seen += 1;
            if seen == 3000 {
                let mut c = command_t::decode(&data).unwrap();
                c.tau_ff[5] += 0.25;
                changed_utime = c.utime;
                data = c.encode().unwrap();
            }
        }
        w.write(ev.timestamp, &ev.channel, &data).unwrap();
    }
    drop(w);
    assert!(seen > 3000, "only {seen} commands recorded");
    let (status, r) = replay_json(&tampered, "ctrl");
    assert_eq!(status.code(), Some(1), "{r}");
    assert_eq!(r["exact"], false);
    let cmd = &r["channels"][0];
    assert_eq!(cmd["channel"], "DRACO_COMMAND");
    assert_eq!(
        cmd["identical"].as_u64(),
        cmd["recorded"].as_u64().map(|n| n - 1)
    );
    let first = &cmd["first_difference"];
    assert_eq!(first["index"].as_u64(), Some(2999), "{r}");
    assert_eq!(first["recorded_utime"].as_i64(), Some(changed_utime), "{r}");
    assert_eq!(first["fields"], serde_json::json!(["tau_ff"]), "{r}");
    let d = cmd["fields"]["tau_ff"]["max_abs"].as_f64().unwrap();
    assert!((d - 0.25).abs() < 1e-9, "tau_ff max |Δ| {d}");
    assert_eq!(r["channels"][1]["exact"], true, "DRACO_WBC: {r}");
}
