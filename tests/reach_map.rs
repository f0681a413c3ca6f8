//! `draco reach`: a two-target map in two shards, merged as a Slurm array's tasks would
//! merge it, judged on simulator truth: a target in front of the robot is reachable, one
//! above its head is not, and the robot stays up reaching for it.

mod common;

use common::{assert_success, draco, scratch, two_shards};
use serde_json::Value;

/// Width and height of a PNG, from its IHDR chunk.
fn png_size(path: &std::path::Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is no PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes(b[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn a_map_in_two_shards_finds_the_reachable_target_and_not_the_one_overhead() {
    let dir = scratch("reach-map");
    let args = ["reach", "--y", "0.3", "--z", "0.8,1.9"];
    let [a, b] = two_shards(&dir, &args);
    let merged = dir.join("merged");
    let out = draco()
        .args(["reach", "--json", "--out"])
        .arg(&merged)
        .arg("--merge")
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap();
    assert_success(&out);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let cells = v["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2, "{v}");
    let (low, high) = (&cells[0], &cells[1]);
    assert_eq!(
        (low["z"].as_f64(), high["z"].as_f64()),
        (Some(0.8), Some(1.9))
    );
    assert_eq!(low["reachable"], true, "{low}");
    for e in low["err_m"].as_array().unwrap() {
        assert!(e.as_f64().unwrap() <= 0.03, "{low}");
    }
    assert_eq!(high["reachable"], false, "{high}");
    assert_eq!(
        high["fell"], false,
        "reaching overhead fells the robot: {high}"
    );
    let f = &v["findings"];
    assert_eq!(f["highest_reachable_z_m"], 0.8, "{f}");
    assert_eq!(f["lowest_reachable_z_m"], 0.8, "{f}");
    // one column, two rows of 32 px squares with their borders
    assert_eq!(png_size(&merged.join("reach.png")), (33, 65));
    let doc: Value =
        serde_json::from_str(&std::fs::read_to_string(merged.join("reach.json")).unwrap()).unwrap();
    assert_eq!(doc["findings"], *f);
}
