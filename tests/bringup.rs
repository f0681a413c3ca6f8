//! `draco bringup` end to end on the simulated robot (docs/bringup.md): the default script is
//! proven by `check` and passes every step on a healthy robot; each fault the sim target
//! takes is caught by the step meant to catch it, named in the report, with a non-zero exit,
//! and the robot is never commanded outside the safety gate; a script asking for gains beyond
//! the gate is refused before anything moves; a bus fault on sim is refused with what it needs.

mod common;
use common::*;
use serde_json::Value;

fn script() -> String {
    root()
        .join("robots/draco3/bringup.toml")
        .display()
        .to_string()
}

/// `draco bringup run` of the default script on sim with the calibration ledger `ledger` and
/// `extra` arguments.
fn bringup(ledger: &std::path::Path, extra: &[&str]) -> std::process::Output {
    draco()
        .args(["bringup", "run", &script(), "--target", "sim", "--json"])
        .arg("--ledger")
        .arg(ledger)
        .args(extra)
        .output()
        .unwrap()
}

/// [`bringup`]'s exit code and JSON report.
fn report(ledger: &std::path::Path, extra: &[&str]) -> (i32, Value) {
    let out = bringup(ledger, extra);
    let text = String::from_utf8_lossy(&out.stdout);
    let json = text.lines().last().unwrap_or("null");
    let v: Value = serde_json::from_str(json).unwrap_or_else(|e| {
        panic!(
            "{extra:?}: no JSON report ({e}): {}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    (out.status.code().unwrap_or(-1), v)
}

/// The default script on sim with `faults` injected.
fn run_with(ledger: &std::path::Path, faults: &[&str]) -> (i32, Value) {
    let extra: Vec<&str> = faults.iter().flat_map(|f| ["--inject", f]).collect();
    report(ledger, &extra)
}

/// [`run_with`] on a ledger of its own (a first run: nothing to compare with).
fn run(faults: &[&str]) -> (i32, Value) {
    let dir = scratch(&format!(
        "bringup_{}",
        faults.join("_").replace([':', '='], "-")
    ));
    run_with(&dir.join("calibration.toml"), faults)
}

/// The gate took every command the run sent unchanged: none refused, none clamped.
fn inside_the_gate(v: &Value, what: &str) {
    assert_eq!(v["gate"]["clamped"], 0, "{what}: {}", v["gate"]);
    assert_eq!(v["gate"]["refused"], 0, "{what}: {}", v["gate"]);
}

#[test]
fn the_default_script_is_proven_and_passes_on_a_healthy_robot() {
    let out = draco()
        .args(["bringup", "check", &script()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("covers 25 of 25 actuators: ok"), "{text}");
    let ledger = scratch("bringup_healthy").join("calibration.toml");
    let (code, v) = run_with(&ledger, &[]);
    assert_eq!(code, 0, "{}", v["failed"]);
    assert_eq!(v["passed"], true);
    let steps = v["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 10);
    // the steps of the bus do not apply on sim; every other one passed
    for s in steps {
        if ["identity", "parameters", "bus_health"].contains(&s["kind"].as_str().unwrap()) {
            assert_eq!(s["outcome"], "n/a (no bus on this target)", "{s}");
            continue;
        }
        assert_eq!(s["outcome"], "passed", "{s}");
        assert!(!s["measurements"].as_array().unwrap().is_empty(), "{s}");
    }
    // the joint test measured every actuator
    let joints = &steps.iter().find(|s| s["name"] == "joints").unwrap()["measurements"];
    let polarity = joints
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["key"].as_str().unwrap().starts_with("polarity["))
        .count();
    assert_eq!(polarity, 25);
    inside_the_gate(&v, "healthy");
    // the first run wrote the ledger; a mis-zeroed joint now shows as a changed hanging reading,
    // and the failed run leaves the ledger as it was
    let written = std::fs::read_to_string(&ledger).unwrap();
    assert!(written.contains("L_Hip_FE"), "{written}");
    let (code, v) = run_with(&ledger, &["zero_offset:L_Hip_FE=0.05"]);
    assert_eq!(code, 1, "{v}");
    assert_eq!(v["failed_step"], "calibration");
    assert_eq!(
        v["failed"],
        serde_json::json!(["hanging_drift_rad[L_Hip_FE]"])
    );
    assert_eq!(std::fs::read_to_string(&ledger).unwrap(), written);
}

#[test]
fn each_sim_fault_is_caught_by_its_step() {
    let cases = [
        ("polarity:L_Hip_IE", "joints", "polarity[L_Hip_IE]"),
        ("stuck_encoder:L_Hip_AA", "joints", "range[L_Hip_AA]"),
        (
            "gear:L_Hip_IE=1.5",
            "joints",
            "encoder_disagreement_rad[L_Hip_IE]",
        ),
        (
            "encoder_jump:R_Knee_FE=0.2",
            "sensors",
            "encoder_jump_rad[R_Knee_FE]",
        ),
        ("imu_freeze", "sensors", "imu_fresh_fraction"),
        ("imu_flip", "sensors", "imu_gravity_direction_err_rad"),
        ("foot_offset=40", "sensors", "sole_zero_offset_n[left]"),
    ];
    for (fault, step, key) in cases.into_iter().chain(MOTOR_FAULTS) {
        let (code, v) = run(&[fault]);
        assert_eq!(code, 1, "{fault}: {v}");
        assert_eq!(v["failed_step"], step, "{fault}");
        let failed = failed_keys(&v);
        assert!(
            failed.iter().any(|k| k == key),
            "{fault}: failed {failed:?}"
        );
        assert_eq!(v["faults"], serde_json::json!([fault]));
        // the run stopped there, in damping, with the last cycles kept
        assert!(stopped_after(&v, step), "{fault}");
        assert!(!v["last_cycles"].as_array().unwrap().is_empty());
        inside_the_gate(&v, fault);
    }
}

#[test]
fn from_a_step_skips_what_is_before_it_but_never_a_safety_step_or_the_arming() {
    let dir = scratch("bringup_from");
    let (ledger, log, rrd) = (
        dir.join("calibration.toml"),
        dir.join("run.lcmlog"),
        dir.join("run.rrd"),
    );
    let (code, v) = report(
        &ledger,
        &[
            "--from",
            "gravity",
            "--log",
            log.to_str().unwrap(),
            "--rrd",
            rrd.to_str().unwrap(),
        ],
    );
    assert_eq!(code, 0, "{}", v["failed"]);
    let outcome = |name: &str| {
        v["steps"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == name)
            .unwrap()["outcome"]
            .clone()
    };
    for name in ["estop", "sensors", "arming", "gravity"] {
        assert_eq!(outcome(name), "passed", "{name}");
    }
    for name in ["calibration", "joints"] {
        assert_eq!(outcome(name), "skipped (--from)", "{name}");
    }
    // a skipped calibration writes no ledger
    assert!(!ledger.exists());
    // the log has every cycle's sample and command, stamped in simulated time
    assert_eq!(v["log"], log.to_str().unwrap());
    let cycles = v["cycles"].as_u64().unwrap();
    let events: Vec<_> = lcm::log::LogReader::open(&log).unwrap().collect();
    let count = |ch: &str| events.iter().filter(|e| e.channel == ch).count() as u64;
    assert_eq!(count(lcmtypes::channels::SENSORS), cycles);
    assert_eq!(count(lcmtypes::channels::COMMAND), cycles);
    assert!(count(lcmtypes::channels::BRIDGE_STATUS) >= cycles / 100);
    let last = events.last().unwrap().timestamp;
    assert!(
        (last as f64 * 1e-6 - cycles as f64 * 1e-3).abs() < 0.01,
        "{last} µs, {cycles} cycles"
    );
    // the .rrd: rerun's own check, then every cycle's joints read back by rerun-sdk
    assert_eq!(v["rrd"], rrd.to_str().unwrap());
    let verify = std::process::Command::new(rerun_cli())
        .args(["rrd", "verify"])
        .arg(&rrd)
        .output()
        .expect("rerun CLI from rerun-sdk");
    assert!(verify.status.success(), "rerun rrd verify: {verify:?}");
    let back = read_back(&[&rrd], 0.0);
    let file = &back["files"][rrd.to_str().unwrap()];
    for entity in ["/joints/q", "/joints/tau"] {
        assert_eq!(file["rows"][entity], cycles, "{entity}: {file}");
    }
    assert_eq!(
        sorted_strings(&file["joint_names"]),
        sorted_strings(&back["urdf_joints"])
    );
}

#[test]
fn gains_beyond_the_gate_and_bus_faults_on_sim_are_refused() {
    let text = std::fs::read_to_string(script()).unwrap();
    let stiff = text.replacen("stiffness = 0.1 ", "stiffness = 1.5 ", 1);
    assert_ne!(stiff, text);
    let path = scratch("bringup_stiff").join("bringup.toml");
    std::fs::write(&path, stiff).unwrap();
    let out = draco()
        .args(["bringup", "check", path.to_str().unwrap()])
        .output()
        .unwrap();
    let said = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(
        said.contains("arming: stiffness and damping are fractions"),
        "{said}"
    );
    let ledger = scratch("bringup_bus").join("calibration.toml");
    let out = bringup(&ledger, &["--inject", "drop_frames=3"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("needs --target hil"), "{err}");
}
