//! `draco reach`: the hand-reach map (Bang et al. 2023 Fig. 7C; docs/ihwbc.md "Reaching").
//! The left hand reaches each target of a grid at x = 0.4 m in the stance frame, over the
//! robot's left side, each target one closed-loop `draco sim --scenario reach` run in Bullet
//! through the campaign runner; a target is reachable when its run passes (each axis held
//! within 3 cm for the whole hold, every torque inside its limit, no fall). Writes the map as
//! JSON and as a PNG, and prints the reachable heights, the knee range and the largest knee
//! torque. `--shard I/N` runs a slice of the grid; `--merge DIR...` joins slices.

mod plot;

use super::campaign::{parse_shard, run_all, run_sim, Shard, SimRun};
use anyhow::Context;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The targets' distance ahead of the soles' midpoint (m), as in the paper's study.
pub const REACH_X: f64 = 0.4;

/// The grid's spacing (m), as in the paper's study.
pub const GRID_STEP: f64 = 0.1;

#[derive(clap::Args)]
pub struct ReachArgs {
    /// Runs at a time (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Print the map as JSON.
    #[arg(long)]
    pub json: bool,
    /// Directory for reach.json and reach.png.
    #[arg(long, default_value = "reach")]
    pub out: PathBuf,
    /// Lateral positions y (m, left of the soles' midpoint; default 0 to 0.8 every 0.1).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub y: Vec<f64>,
    /// Heights z (m above the ground; default 0 to 1.8 every 0.1).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub z: Vec<f64>,
    /// Run only the I-th of N disjoint slices of the grid (1-based), e.g. 3/8.
    #[arg(long, value_name = "I/N", value_parser = parse_shard, conflicts_with = "merge")]
    pub shard: Option<Shard>,
    /// Instead of running: join the maps these directories hold (written with --shard).
    #[arg(long, num_args = 1.., value_name = "DIR")]
    pub merge: Vec<PathBuf>,
}

/// One target of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Position in the whole grid (shards take `index % N == I - 1`).
    pub index: usize,
    /// Left of the soles' midpoint (m).
    pub y: f64,
    /// Above the ground (m).
    pub z: f64,
}

/// A target's outcome, from its run's summary (simulator truth).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Cell {
    /// The target.
    #[serde(flatten)]
    pub target: Target,
    /// The run's exit code (0 reached, 1 not reached or fell, 2 the run failed).
    pub exit: i32,
    /// Whether every check of the run passed.
    pub reachable: bool,
    /// Whether the robot fell.
    pub fell: bool,
    /// What failed, or the run's error.
    pub failed: Vec<String>,
    /// Largest |hand − target| per axis over the hold (m).
    pub err_m: Option<[f64; 3]>,
    /// Knee angles over the hold (deg, both knees, min and max).
    pub knee_deg: Option<[f64; 2]>,
    /// The base height over the hold (m, min and max).
    pub base_z_m: Option<[f64; 2]>,
    /// The most-loaded actuator's |τ| over its limit, over the hold.
    pub tau_ratio_max: Option<f64>,
    /// That actuator's joint.
    pub tau_joint: Option<String>,
    /// The knees' largest torque on the total knee angle over the hold (N m).
    pub knee_tau_nm: Option<f64>,
}

/// The map: the grid and its cells.
#[derive(Serialize, Deserialize)]
pub struct Map {
    /// The targets' x (m).
    pub x: f64,
    /// The grid's y values (m).
    pub y: Vec<f64>,
    /// The grid's z values (m).
    pub z: Vec<f64>,
    /// The slice run, if not the whole grid.
    pub shard: Option<Shard>,
    /// The cells, in grid order.
    pub cells: Vec<Cell>,
}

/// `a, a + step, ..., b` (rounded to the millimetre, so the grid prints as written).
fn range(a: f64, b: f64, step: f64) -> Vec<f64> {
    let n = ((b - a) / step).round() as usize;
    (0..=n)
        .map(|i| ((a + i as f64 * step) * 1000.0).round() / 1000.0)
        .collect()
}

/// Every target, z outermost then y (grid order).
fn grid(y: &[f64], z: &[f64]) -> Vec<Target> {
    z.iter()
        .flat_map(|&z| y.iter().map(move |&y| (y, z)))
        .enumerate()
        .map(|(index, (y, z))| Target { index, y, z })
        .collect()
}

fn pair(v: &Value) -> Option<[f64; 2]> {
    Some([v.get(0)?.as_f64()?, v.get(1)?.as_f64()?])
}

/// A cell from its run's verdict.
fn cell(target: Target, v: super::campaign::Verdict) -> Cell {
    let s = v.summary.unwrap_or(Value::Null);
    let f = |k: &str| s[k].as_f64();
    let err = match (f("reach_err_x_m"), f("reach_err_y_m"), f("reach_err_z_m")) {
        (Some(x), Some(y), Some(z)) => Some([x, y, z]),
        _ => None,
    };
    Cell {
        target,
        exit: v.exit,
        reachable: v.exit == 0,
        fell: s["fell"] == json!(true),
        failed: v.failed,
        err_m: err,
        knee_deg: pair(&s["reach_knee_deg"]),
        base_z_m: pair(&s["reach_base_z_m"]),
        tau_ratio_max: f("reach_tau_ratio_max"),
        tau_joint: s["reach_tau_joint"].as_str().map(String::from),
        knee_tau_nm: f("reach_knee_tau_nm"),
    }
}

/// Runs the targets, `jobs` at a time, with a progress line per target.
fn run_targets(targets: Vec<Target>, jobs: usize) -> anyhow::Result<Vec<Cell>> {
    let total = targets.len();
    let mut reachable = 0;
    let spawn = |t: &Target| {
        SimRun {
            scenario: "reach",
            seed: 1,
            options: vec![format!("--reach-target={REACH_X},{},{}", t.y, t.z)],
            // the map needs the reach and its hold, not the return the scenario ends with
            duration: Some(crate::scenario::REACH_MAP_S),
        }
        .spawn()
    };
    let mut cells = run_all(targets, jobs, spawn, |t, child, n| {
        let c = cell(t, run_sim(child)?);
        reachable += usize::from(c.reachable);
        eprintln!(
            "reach [{n:>3}/{total}] y {:.2} z {:.2} {}  ({reachable} reachable)",
            c.target.y,
            c.target.z,
            if c.reachable {
                "reachable".to_string()
            } else {
                c.failed.join("; ")
            }
        );
        Ok(c)
    })?;
    cells.sort_by_key(|c| c.target.index);
    Ok(cells)
}

/// What the map says: the reachable heights, the knee range, the largest knee torque.
pub fn findings(m: &Map) -> Value {
    let ok: Vec<&Cell> = m.cells.iter().filter(|c| c.reachable).collect();
    let z = |pick: fn(f64, f64) -> f64| ok.iter().map(|c| c.target.z).reduce(pick);
    let knee = ok.iter().filter_map(|c| c.knee_deg);
    let knee_min = knee.clone().map(|k| k[0]).reduce(f64::min);
    let knee_max = knee.map(|k| k[1]).reduce(f64::max);
    let torque = ok
        .iter()
        .filter_map(|c| c.knee_tau_nm.map(|t| (t, c)))
        .max_by(|a, b| a.0.total_cmp(&b.0));
    json!({
        "cells": m.cells.len(),
        "reachable": ok.len(),
        "lowest_reachable_z_m": z(f64::min),
        "highest_reachable_z_m": z(f64::max),
        "knee_range_deg": knee_min.zip(knee_max).map(|(a, b)| [a, b]),
        "knee_tau_max_nm": torque.map(|t| t.0),
        "knee_tau_max_cell": torque.map(|t| [t.1.target.y, t.1.target.z]),
        "fell": m.cells.iter().filter(|c| c.fell).count(),
        // runs that could not be judged (exit 2: a node died, bad arguments)
        "errors": m.cells.iter().filter(|c| !matches!(c.exit, 0 | 1)).count(),
    })
}

/// The map in text: z rows from the top, `#` reachable, `.` not, `x` fell.
pub fn text_map(m: &Map) -> String {
    let mut s = format!("x = {} m; columns y = {:?} m\n", m.x, m.y);
    for &z in m.z.iter().rev() {
        s.push_str(&format!("z {z:>4.1} |"));
        for &y in &m.y {
            let c = m.cells.iter().find(|c| c.target.y == y && c.target.z == z);
            s.push_str(match c {
                Some(c) if c.reachable => " #",
                Some(c) if c.fell => " x",
                Some(_) => " .",
                None => "  ",
            });
        }
        s.push('\n');
    }
    s
}

const MAP_JSON: &str = "reach.json";
const MAP_PNG: &str = "reach.png";

fn write(out: &Path, m: &Map, findings: &Value) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut doc = serde_json::to_value(m)?;
    doc["findings"] = findings.clone();
    std::fs::write(out.join(MAP_JSON), serde_json::to_string_pretty(&doc)?)?;
    plot::write_png(&out.join(MAP_PNG), m)
}

fn read(dir: &Path) -> anyhow::Result<Map> {
    let p = dir.join(MAP_JSON);
    let text = std::fs::read_to_string(&p).with_context(|| format!("reading {}", p.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", p.display()))
}

/// Joins shards of one grid.
fn merge(dirs: &[PathBuf]) -> anyhow::Result<Map> {
    let mut maps = dirs.iter().map(|d| read(d));
    let mut m = maps.next().context("--merge needs a directory")??;
    for other in maps {
        let o = other?;
        anyhow::ensure!(
            o.x == m.x && o.y == m.y && o.z == m.z,
            "the maps to merge cover different grids"
        );
        m.cells.extend(o.cells);
    }
    m.cells.sort_by_key(|c| c.target.index);
    let n = m.cells.len();
    m.cells.dedup_by_key(|c| c.target.index);
    anyhow::ensure!(n == m.cells.len(), "a target appears in two shards");
    m.shard = None;
    Ok(m)
}

/// `draco reach`: `Ok(false)` when a run could not be judged (an error, not an unreachable
/// target).
pub fn run(a: ReachArgs) -> anyhow::Result<bool> {
    let m = if a.merge.is_empty() {
        let y = if a.y.is_empty() {
            range(0.0, 0.8, GRID_STEP)
        } else {
            a.y.clone()
        };
        let z = if a.z.is_empty() {
            range(0.0, 1.8, GRID_STEP)
        } else {
            a.z.clone()
        };
        let mine: Vec<Target> = grid(&y, &z)
            .into_iter()
            .filter(|t| a.shard.is_none_or(|s| t.index % s.count == s.index - 1))
            .collect();
        let jobs = a
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let cells = run_targets(mine, jobs)?;
        Map {
            x: REACH_X,
            y,
            z,
            shard: a.shard,
            cells,
        }
    } else {
        merge(&a.merge)?
    };
    let f = findings(&m);
    write(&a.out, &m, &f)?;
    if a.json {
        println!("{}", json!({"x": m.x, "cells": m.cells, "findings": f}));
    } else {
        print!("{}", text_map(&m));
        for (k, v) in f.as_object().into_iter().flatten() {
            println!("  {k:<24} {v}");
        }
        println!(
            "  map                      {}",
            a.out.join(MAP_PNG).display()
        );
    }
    Ok(f["errors"] == json!(0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_spans_the_papers_study_and_shards_split_it() {
        let (y, z) = (range(0.0, 0.8, GRID_STEP), range(0.0, 1.8, GRID_STEP));
        assert_eq!((y.len(), z.len()), (9, 19));
        assert_eq!((y[3], z[18]), (0.3, 1.8));
        let g = grid(&y, &z);
        assert_eq!(g.len(), 171);
        assert_eq!((g[10].y, g[10].z), (0.1, 0.1));
        let mut seen = vec![0; g.len()];
        for s in 0..4 {
            for t in g.iter().filter(|t| t.index % 4 == s) {
                seen[t.index] += 1;
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
    }
}
