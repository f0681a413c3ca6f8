//! `draco campaign`: two shards of a small matrix run as independent `draco sim` processes and
//! merge into one table, as a Slurm array's tasks would.

mod common;

use common::{draco, scratch};
use serde_json::Value;

#[test]
fn two_shards_merge_into_the_whole_matrix() {
    let dir = scratch("campaign");
    let shard = |i: &str| {
        let out = dir.join(format!("shard-{i}"));
        let st = draco()
            .args(["campaign", "robustness", "--scenarios", "balance"])
            .args([
                "--perturbations",
                "nominal,mass_x1.15",
                "--seeds",
                "1",
                "--duration",
                "5",
            ])
            .args(["--jobs", "1", "--shard", &format!("{i}/2"), "--out"])
            .arg(&out)
            .status()
            .unwrap();
        assert!(st.success(), "shard {i}/2");
        out
    };
    let (a, b) = (shard("1"), shard("2"));
    let merged = dir.join("merged");
    let out = draco()
        .args(["campaign", "merge", "--json", "--out"])
        .arg(&merged)
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let cells: Vec<Value> = serde_json::from_slice(&out.stdout).unwrap();
    let names: Vec<&str> = cells
        .iter()
        .map(|c| c["perturbation"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["nominal", "mass_x1.15"]);
    for c in &cells {
        assert_eq!(c["pass"], true, "{c}");
        let checks = c["checks"].as_array().unwrap();
        assert!(checks.iter().any(|k| k["key"] == "tau_ratio_max"), "{c}");
    }
    let table = std::fs::read_to_string(merged.join("table.md")).unwrap();
    assert!(table.contains("| balance | mass_x1.15 | 1/1 |"), "{table}");
}

#[test]
fn merging_shards_of_different_matrices_is_refused() {
    let dir = scratch("campaign-mismatch");
    for (name, n) in [("a", 10), ("b", 12)] {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let r = serde_json::json!({"shard": null, "matrix_cells": n, "cells": []});
        std::fs::write(d.join("cells.json"), r.to_string()).unwrap();
    }
    let out = draco()
        .args(["campaign", "merge", "--out"])
        .arg(dir.join("m"))
        .arg(dir.join("a"))
        .arg(dir.join("b"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("another matrix"));
}
