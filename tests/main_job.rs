//! The README's main job, as written there: the demo scenario in process, recorded to an
//! .lcmlog and an .rrd, then the log summarised. Every check of the demo must pass (exit 0),
//! saturation included, and the log is stamped with the simulation's clock.

mod common;

use common::{assert_unsaturated, draco, scratch};

#[test]
fn the_readmes_main_job_runs_and_passes() {
    let dir = scratch("main-job");
    let out = draco()
        .current_dir(&dir)
        .args([
            "sim",
            "--scenario",
            "demo",
            "--in-process",
            "--log",
            "demo.lcmlog",
        ])
        .args(["--rrd", "demo.rrd", "--json"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "the demo failed:\n{stderr}");
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(v["failed"], serde_json::json!([]), "{v}");
    assert_unsaturated(&v);
    assert!(std::fs::metadata(dir.join("demo.rrd")).unwrap().len() > 1_000_000);
    let info = draco()
        .current_dir(&dir)
        .args(["log", "info", "demo.lcmlog"])
        .output()
        .unwrap();
    assert!(info.status.success());
    let info = String::from_utf8_lossy(&info.stdout);
    for ch in [
        "DRACO_SENSORS",
        "DRACO_COMMAND",
        "DRACO_WBC",
        "DRACO_SIM_TRUTH",
    ] {
        assert!(info.contains(ch), "{ch} missing from the log:\n{info}");
    }
    // stamped with the simulation's clock, whatever the run's real-time factor: the 1 kHz
    // streams play back at 1 kHz
    let rtf = v["rtf"].as_f64().unwrap();
    let json = draco()
        .current_dir(&dir)
        .args(["log", "info", "demo.lcmlog", "--json"])
        .output()
        .unwrap();
    let j: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(j["clock"], "simulated", "{j}");
    let hz = j["channels"]["DRACO_SENSORS"]["rate_hz"].as_f64().unwrap();
    assert!(
        (hz - 1000.0).abs() < 1.0,
        "DRACO_SENSORS at {hz} Hz in a run at RTF {rtf}"
    );
}
