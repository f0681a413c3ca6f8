//! Closed-loop scenarios in Bullet, judged on simulator truth (DRACO_SIM_TRUTH): the whole stack
//! (sim bridge, estimator, WBC) in one process on memq:// and as separate processes on UDP
//! multicast inside a private network namespace.

mod common;

use common::{draco, in_private_netns, scratch};
use serde_json::Value;

fn run(args: &[&str]) -> Value {
    let out = draco().args(["sim", "--json"]).args(args).output().expect("draco sim");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "draco sim {args:?} failed:\n{stderr}");
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or_default();
    let v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("summary {line:?}: {e}\n{stderr}"));
    println!("{v}");
    v
}

fn f(v: &Value, k: &str) -> f64 {
    v[k].as_f64().unwrap_or_else(|| panic!("summary lacks {k}: {v}"))
}

fn assert_standing(v: &Value) {
    assert_eq!(v["fell"], false, "the robot fell: {v}");
    assert!(f(v, "knee_gap_max_rad") <= 0.01, "knee gap {}", v["knee_gap_max_rad"]);
}

#[test]
fn balance_in_process() {
    let dir = scratch("balance-inproc");
    let log = dir.join("run.lcmlog");
    let v = run(&["--scenario", "balance", "--in-process", "--log", log.to_str().unwrap()]);
    assert_standing(&v);
    assert!(f(&v, "com_drift_m") <= 0.005, "CoM drift {}", v["com_drift_m"]);
    assert!(std::fs::metadata(&log).unwrap().len() > 1_000_000, "log too small");
}

#[test]
fn balance_as_processes() {
    if in_private_netns("balance_as_processes") {
        return;
    }
    let v = run(&["--scenario", "balance"]);
    assert_standing(&v);
    assert!(f(&v, "com_drift_m") <= 0.005, "CoM drift {}", v["com_drift_m"]);
}
