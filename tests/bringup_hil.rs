//! `draco bringup` on the `hil` target (docs/bringup.md), inside a private network namespace:
//! the master on one end of a veth pair, the software boards and the hanging robot in Bullet on
//! the other. The default script passes every step on a healthy bus; each bus fault is caught by
//! the step meant to catch it, named in the report, with a non-zero exit, and the robot is never
//! commanded outside the safety gate.

mod common;
use common::*;
use serde_json::Value;

/// The default script on hil with `args`; its exit code, JSON report and stderr.
fn hil(name: &str, args: &[&str]) -> (i32, Value, String) {
    let script = root().join("robots/draco3/bringup.toml");
    let ledger = scratch(name).join("calibration.toml");
    let out = draco()
        .args([
            "bringup",
            "run",
            script.to_str().unwrap(),
            "--target",
            "hil",
        ])
        .args(["--json", "--ledger", ledger.to_str().unwrap()])
        .args(args)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(text.lines().last().unwrap_or("null"))
        .unwrap_or_else(|e| panic!("{args:?}: no JSON report ({e}): {err}"));
    (out.status.code().unwrap_or(-1), v, err)
}

/// The runs of this file one at a time: the bus step times each exchange against the 1 ms
/// cycle, and on two cores two runs at once (each a master, a Bullet plant and their threads)
/// measure each other.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn step<'a>(v: &'a Value, name: &str) -> &'a Value {
    v["steps"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == name)
        .unwrap_or_else(|| panic!("no step {name}: {v}"))
}

fn measured(v: &Value, step_name: &str, key: &str) -> f64 {
    step(v, step_name)["measurements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["key"] == key)
        .unwrap_or_else(|| panic!("{step_name} has no {key}"))["value"]
        .as_f64()
        .unwrap()
}

/// The default script with `fault` injected stops at `step_name`, which failed on a gate whose
/// key contains `key`, exits 1 naming it, with nothing after it run and the gate never clamping
/// or refusing a command. Returns the report.
fn caught(name: &str, fault: &str, step_name: &str, key: &str) -> Value {
    let (code, v, err) = hil(name, &["--inject", fault]);
    assert_eq!(code, 1, "{fault}: {v}\n{err}");
    assert_eq!(v["failed_step"], step_name, "{fault}: {}", v["failed"]);
    let failed = failed_keys(&v);
    assert!(
        failed.iter().any(|k| k.contains(key)),
        "{fault}: failed {failed:?}"
    );
    assert_eq!(v["faults"], serde_json::json!([fault]));
    assert!(err.contains(&format!("step {step_name} failed")), "{err}");
    assert!(stopped_after(&v, step_name), "{fault}");
    assert_eq!(v["gate"]["clamped"], 0, "{fault}");
    assert_eq!(v["gate"]["refused"], 0, "{fault}");
    v
}

#[test]
fn the_default_script_passes_on_the_software_bus() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if !common::keeps_real_time("the_default_script_passes_on_the_software_bus")
        || in_private_netns("the_default_script_passes_on_the_software_bus")
    {
        return;
    }
    let (code, v, err) = hil("bringup_hil_healthy", &[]);
    assert_eq!(code, 0, "{}\n{err}", v["failed"]);
    assert_eq!(v["target"], "hil");
    for s in v["steps"].as_array().unwrap() {
        assert_eq!(s["outcome"], "passed", "{s}");
    }
    // the ring is the manifest's, every board's parameters are its file's (read, not written)
    assert_eq!(measured(&v, "identity", "boards_found"), 27.0);
    assert!(measured(&v, "parameters", "parameters_checked") >= 27.0);
    assert_eq!(measured(&v, "parameters", "parameters_written"), 0.0);
    assert!(!err.contains("writing"), "{err}");
    // two seconds of exchanges, none lost; every later step ran over the bus
    // (2,000 cycles, and the first exchange at OP when the bus step is the first to cycle)
    assert!(measured(&v, "bus", "exchanges") >= 2000.0);
    assert_eq!(measured(&v, "bus", "exchanges_lost"), 0.0);
    assert!(v["cycles"].as_u64().unwrap() > 50_000, "{}", v["cycles"]);
    assert_eq!(v["gate"]["clamped"], 0, "{}", v["gate"]);
    assert_eq!(v["gate"]["refused"], 0, "{}", v["gate"]);
}

#[test]
fn each_bus_fault_is_caught_by_its_step() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if in_private_netns("each_bus_fault_is_caught_by_its_step") {
        return;
    }
    let cases = [
        ("product:R_Knee_FE", "identity", "R_Knee_FE: product"),
        ("revision:L_Hip_IE", "identity", "L_Hip_IE: revision"),
        ("swap:L_Hip_AA", "identity", "order: L_Hip_AA at position 2"),
        ("missing:R_Ankle_FE", "identity", "missing: R_Ankle_FE"),
        ("extra", "identity", "extra: EXTRA"),
        ("param:R_Knee_FE", "parameters", "param[R_Knee_FE"),
        ("drop_frames=5", "bus", "exchanges_lost"),
        ("frame_loss=0.01", "bus", "exchanges_lost"),
        ("delay=2", "bus", "round_trip_p50_ms"),
    ];
    for (fault, step_name, key) in cases {
        let v = caught("bringup_hil_fault", fault, step_name, key);
        if step_name != "bus" {
            assert_eq!(v["cycles"], 0, "{fault}: cycles ran before OP was allowed");
        }
    }
    // with --write-params the file's values are written (and logged), then read back right;
    // the late replies then stop the run at the bus step
    let (code, v, err) = hil(
        "bringup_hil_fault",
        &[
            "--inject",
            "param:R_Knee_FE",
            "--inject",
            "delay=2",
            "--write-params",
        ],
    );
    assert_eq!(code, 1, "{v}");
    assert_eq!(step(&v, "parameters")["outcome"], "passed", "{v}");
    assert!(measured(&v, "parameters", "parameters_written") >= 27.0);
    assert!(
        err.contains("writing") && err.contains("R_Knee_FE"),
        "{err}"
    );
    assert_eq!(v["failed_step"], "bus");
}

#[test]
fn each_joint_and_sensor_fault_is_caught_through_the_bus_too() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if !common::keeps_real_time("each_joint_and_sensor_fault_is_caught_through_the_bus_too")
        || in_private_netns("each_joint_and_sensor_fault_is_caught_through_the_bus_too")
    {
        return;
    }
    // the boards apply the sim target's faults to their loops and their inputs; the process
    // data has one position per board, so a wrong ratio shows as range, not disagreement
    let cases = [
        ("polarity:L_Hip_IE", "joints", "polarity[L_Hip_IE]"),
        ("gear:L_Hip_IE=1.5", "joints", "range[L_Hip_IE]"),
        ("stuck_encoder:L_Hip_AA", "joints", "range[L_Hip_AA]"),
        // the jump comes 1 s in, during the bus step: every step watches the encoders
        (
            "encoder_jump:R_Knee_FE=0.2",
            "bus",
            "encoder_jump_rad[R_Knee_FE]",
        ),
        ("imu_freeze", "sensors", "imu_fresh_fraction"),
        ("imu_flip", "sensors", "imu_gravity_direction_err_rad"),
        ("foot_offset=40", "sensors", "sole_zero_offset_n[left]"),
    ];
    for (fault, step_name, key) in cases.into_iter().chain(MOTOR_FAULTS) {
        caught("bringup_hil_sensor_fault", fault, step_name, key);
    }
}
