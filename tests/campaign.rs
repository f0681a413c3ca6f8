//! `draco campaign`: two shards of a small matrix run as independent `draco sim` processes and
//! merge into one table, as a Slurm array's tasks would.

mod common;

use common::{assert_success, draco, scratch, two_shards};
use serde_json::Value;

#[test]
fn two_shards_merge_into_the_whole_matrix() {
    let dir = scratch("campaign");
    let [a, b] = two_shards(
        &dir,
        &[
            "campaign",
            "robustness",
            "--scenarios",
            "balance",
            "--perturbations",
            "nominal,mass_x1.15",
            "--seeds",
            "1",
            "--duration",
            "5",
        ],
    );
    let merged = dir.join("merged");
    let out = draco()
        .args(["campaign", "merge", "--json", "--out"])
        .arg(&merged)
        .arg(&a)
        .arg(&b)
        .output()
        .unwrap();
    assert_success(&out);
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

/// `draco campaign ARGS --json --out DIR`, which must succeed; its JSON.
fn campaign_json(args: &[&str], dir: &std::path::Path) -> Value {
    let out = draco()
        .arg("campaign")
        .args(args)
        .args(["--json", "--out"])
        .arg(dir)
        .output()
        .unwrap();
    assert_success(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn find_limit_brackets_the_heaviest_plant_balance_holds() {
    let dir = scratch("campaign-limit");
    let v = campaign_json(
        &[
            "robustness",
            "--find-limit",
            "mass_up",
            "--scenarios",
            "balance",
            "--seeds",
            "1",
            "--duration",
            "6",
            "--jobs",
            "1",
        ],
        &dir,
    );
    let s = &v["scenarios"][0];
    let (passing, failing) = (
        s["passing"].as_f64().unwrap(),
        s["failing"].as_f64().unwrap(),
    );
    // the matrix's heavier plant (× 1.15) passes, so the limit lies beyond it, and the
    // bracket is the family's resolution
    assert!(passing >= 1.15 && failing > passing, "{s}");
    assert!(failing - passing <= v["resolution"].as_f64().unwrap() + 1e-12);
    let probes = s["probes"].as_array().unwrap();
    let at = |x: f64| {
        probes
            .iter()
            .find(|p| p["value"].as_f64() == Some(x))
            .unwrap()
    };
    assert_eq!(at(passing)["pass"], true);
    assert_eq!(at(failing)["pass"], false);
    assert!(!at(failing)["failed"].as_array().unwrap().is_empty(), "{s}");
    let md = std::fs::read_to_string(dir.join("limit-mass_up.md")).unwrap();
    assert!(md.contains("| balance |"), "{md}");
}

#[test]
fn a_short_soak_walks_there_and_back_with_flat_memory() {
    let dir = scratch("campaign-soak");
    let v = campaign_json(&["soak", "--minutes", "1.5"], &dir);
    assert_eq!(v["fell"], false, "{v}");
    let num = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"));
    // 2.5 m out, a half turn, 2.5 m back, a half turn, steps in place: home again
    assert!(num("path_m") >= 4.5, "path {}", num("path_m"));
    assert!(
        num("displacement_m") <= 0.5,
        "ended {} m away",
        num("displacement_m")
    );
    assert!(num("rss_growth_mb") <= 5.0);
    assert!(num("estimator_drift_max_m").is_finite());
    let rows = v["soak_samples"]["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 9, "a sample every 10 s of 90 s");
    let md = std::fs::read_to_string(dir.join("soak.md")).unwrap();
    assert!(md.contains("resident memory"), "{md}");
}
