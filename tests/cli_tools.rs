//! The CLI's LCM tools end to end: `draco types`, `draco spy --check` (lcm-spy's own type
//! database over the jar built with lcm-gen -j / javac / jar), `draco log demo|info`.

mod common;
use common::*;
use lcm::log::LogWriter;
use lcmtypes::ALL_TYPES;
use serde_json::Value;

fn run_json(args: &[&str]) -> Value {
    let out = draco().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "draco {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn types_json_lists_every_project_type_with_fingerprint_and_channel() {
    let v = run_json(&["types", "--json"]);
    let list = v.as_array().unwrap();
    let draco: Vec<_> = ALL_TYPES
        .iter()
        .filter(|t| t.name.starts_with("draco."))
        .collect();
    assert_eq!(list.len(), draco.len());
    for (e, t) in list.iter().zip(&draco) {
        assert_eq!(e["name"], t.name);
        assert_eq!(e["fingerprint"], format!("0x{:016x}", t.fingerprint));
    }
    let sensors = list
        .iter()
        .find(|e| e["name"] == "draco.sensors_t")
        .unwrap();
    assert_eq!(sensors["channels"], serde_json::json!(["DRACO_SENSORS"]));
}

#[test]
fn types_sample_is_deterministic_and_decodes() {
    let a = draco()
        .args(["types", "--sample", "draco.wbc_t", "--seed", "42"])
        .output()
        .unwrap();
    let b = draco()
        .args(["types", "--sample", "draco.wbc_t", "--seed", "42"])
        .output()
        .unwrap();
    assert_eq!(a.stdout, b.stdout);
    let hex = String::from_utf8(a.stdout).unwrap();
    let t = lcmtypes::type_by_name("draco.wbc_t").unwrap();
    assert_eq!(hex.trim(), common_hex(&(t.sample_bytes)(42)));
    let v = run_json(&[
        "types",
        "--decode",
        hex.trim(),
        "--decode-type",
        "draco.wbc_t",
    ]);
    assert_eq!(
        v,
        serde_json::from_str::<Value>(&(t.sample_json)(42)).unwrap()
    );
    let bad = draco()
        .args(["types", "--decode", "00", "--decode-type", "draco.wbc_t"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
}

fn common_hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

#[test]
fn spy_check_finds_a_class_for_every_fingerprint() {
    let dir = scratch("spy-cache");
    let out = draco()
        .args(["spy", "--check", "--rebuild"])
        .env("XDG_CACHE_HOME", &dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for t in ALL_TYPES.iter().filter(|t| t.name.starts_with("draco.")) {
        let line = text.lines().find(|l| l.starts_with(t.name)).unwrap();
        assert!(line.ends_with(&format!("  {}", t.name)), "{line}");
    }
}

#[test]
fn log_info_counts_rates_and_decode_failures() {
    let dir = scratch("loginfo");
    let demo = dir.join("demo.lcmlog");
    assert!(draco()
        .args(["log", "demo"])
        .arg(&demo)
        .args(["--seconds", "2"])
        .status()
        .unwrap()
        .success());
    let v = run_json(&["log", "info", demo.to_str().unwrap(), "--json"]);
    let s = &v["channels"]["DRACO_SENSORS"];
    assert_eq!(s["count"], 2000);
    assert!((s["rate_hz"].as_f64().unwrap() - 1000.0).abs() < 1.0);
    assert_eq!(s["decode_failures"], 0);

    // A log with one good, one truncated and one foreign message on DRACO_STATE.
    let bad = dir.join("bad.lcmlog");
    let t = lcmtypes::type_by_name("draco.state_t").unwrap();
    let good = (t.sample_bytes)(1);
    {
        let mut w = LogWriter::create(&bad).unwrap();
        w.write(1_000_000, "DRACO_STATE", &good).unwrap();
        w.write(1_001_000, "DRACO_STATE", &good[..good.len() / 2])
            .unwrap();
        w.write(
            1_002_000,
            "DRACO_STATE",
            &(lcmtypes::type_by_name("draco.wbc_t").unwrap().sample_bytes)(1),
        )
        .unwrap();
    }
    let v = run_json(&["log", "info", bad.to_str().unwrap(), "--json"]);
    assert_eq!(v["channels"]["DRACO_STATE"]["count"], 3);
    assert_eq!(v["channels"]["DRACO_STATE"]["decode_failures"], 2);
}
