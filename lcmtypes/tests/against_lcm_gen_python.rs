//! Oracle: the Python classes `lcm-gen -p` 1.3.1 generates. Random instances of every type
//! cross both ways, compared field for field and byte for byte.

mod common;
use common::*;
use lcmtypes::{type_by_name, ALL_TYPES, SCHEMA_JSON};
use serde_json::Value;
use std::process::Command;

#[test]
fn random_instances_cross_rust_and_python_both_ways() {
    let dir = scratch("lcmgen-py");
    let gen = dir.join("gen");
    std::fs::create_dir_all(&gen).unwrap();
    lcm_gen(&["-p", "--ppath", gen.to_str().unwrap()]);
    std::fs::write(dir.join("schema.json"), SCHEMA_JSON).unwrap();

    let mut rust = Vec::new();
    for t in ALL_TYPES {
        for seed in 0..200u64 {
            let value: Value = serde_json::from_str(&(t.sample_json)(seed)).unwrap();
            rust.push(serde_json::json!({"type": t.name, "hex": hex(&(t.sample_bytes)(seed)), "value": value}));
        }
    }
    std::fs::write(dir.join("rust.json"), serde_json::to_string(&rust).unwrap()).unwrap();

    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/lcm_interop.py");
    let out = Command::new(python())
        .arg(script)
        .arg(&gen)
        .arg(dir.join("schema.json"))
        .arg(dir.join("rust.json"))
        .arg(dir.join("py.json"))
        .arg("200")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python side failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );

    let py: Vec<Value> =
        serde_json::from_str(&std::fs::read_to_string(dir.join("py.json")).unwrap()).unwrap();
    assert_eq!(py.len(), ALL_TYPES.len() * 200);
    for s in &py {
        let name = s["type"].as_str().unwrap();
        let bytes = unhex(s["hex"].as_str().unwrap());
        let info = type_by_name(name).unwrap();
        let ours: Value = serde_json::from_str(&(info.decode_json)(&bytes).unwrap()).unwrap();
        assert_eq!(ours, s["value"], "{name}: Rust decode of Python bytes");
        assert_eq!(
            reencode(name, &bytes),
            bytes,
            "{name}: Rust re-encoding differs"
        );
    }
}

/// Decode with the typed API and encode again.
fn reencode(name: &str, bytes: &[u8]) -> Vec<u8> {
    use lcmtypes::Message;
    macro_rules! re {
        ($($t:ty),*) => {
            $(if name == <$t>::TYPE_NAME { return <$t>::decode(bytes).unwrap().encode().unwrap(); })*
        };
    }
    use lcmtypes::{draco::*, exlcm::*, lcmtest::*};
    re!(
        sensors_t,
        command_t,
        state_t,
        plan_t,
        footstep_t,
        dcm_segment_t,
        user_cmd_t,
        wbc_t,
        sim_truth_t,
        sim_ctrl_t,
        bridge_status_t,
        robot_info_t,
        reply_t,
        example_t,
        example_list_t,
        node_t,
        pose_t,
        robot_t,
        muldim_array_t,
        exampleconst_t,
        grammar_t
    );
    panic!("type {name} missing from reencode")
}
