//! `draco campaign`: robustness as a matrix of scenarios × plant perturbations × noise seeds
//! (README, "Campaigns"). Each cell is one `draco sim --in-process` run, an independent
//! process; `--jobs` of them run at a time. `--shard I/N` runs the I-th of N disjoint slices
//! of the matrix, so a Slurm job array or a Kubernetes indexed job runs the slices unchanged,
//! and `draco campaign merge` joins what they wrote.

mod limit;
mod soak;

use anyhow::Context;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

#[derive(clap::Subcommand)]
pub enum CampaignCmd {
    /// Run the robustness matrix (or a shard of it).
    Robustness(RobustnessArgs),
    /// Join the shards in DIR... into one table.
    Merge(MergeArgs),
    /// One long run walking back and forth, turning and stepping in place: resident memory
    /// over time, the estimator's drift, the longest tick, any fall.
    Soak(SoakArgs),
}

#[derive(clap::Args)]
pub struct SoakArgs {
    /// Simulated minutes.
    #[arg(long, default_value_t = 30.0)]
    pub minutes: f64,
    /// Noise seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Directory for soak.json and soak.md.
    #[arg(long, default_value = "campaign")]
    pub out: PathBuf,
    /// Print the run's summary as JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct RobustnessArgs {
    /// Cells run at a time (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only the I-th of N disjoint slices of the matrix (1-based), e.g. 3/8.
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// Directory for the results (cells as JSON, the table as Markdown).
    #[arg(long, default_value = "campaign")]
    pub out: PathBuf,
    /// Only these scenarios (comma-separated; default: the whole matrix's).
    #[arg(long, value_delimiter = ',')]
    pub scenarios: Vec<String>,
    /// Only these perturbations (comma-separated names of the matrix).
    #[arg(long, value_delimiter = ',')]
    pub perturbations: Vec<String>,
    /// Noise seeds per cell.
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Simulated duration of each run (default: each scenario's own).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Print the cells as JSON.
    #[arg(long)]
    pub json: bool,
    /// Instead of the matrix: bisect each scenario's largest passing value of this family
    /// (mass_up, mass_down, torso_com_x, torso_com_y, friction, joint_friction,
    /// actuation_delay, sensor_delay, imu_tilt); a value passes when all --seeds pass.
    #[arg(long, value_name = "FAMILY")]
    pub find_limit: Option<String>,
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Directories written by `draco campaign robustness --shard`.
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Directory for the merged results.
    #[arg(long, default_value = "campaign")]
    pub out: PathBuf,
    /// Print the cells as JSON.
    #[arg(long)]
    pub json: bool,
}

/// One slice of N.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1-based index.
    pub index: usize,
    /// Number of slices.
    pub count: usize,
}

/// A `--shard` value that names no slice.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--shard {0:?}: expected I/N with 1 <= I <= N")]
pub struct ShardError(String);

/// Parses `I/N`.
pub fn parse_shard(s: &str) -> Result<Shard, ShardError> {
    let bad = || ShardError(s.into());
    let (i, n) = s.split_once('/').ok_or_else(bad)?;
    let (index, count): (usize, usize) = (
        i.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if index == 0 || index > count {
        return Err(bad());
    }
    Ok(Shard { index, count })
}

/// The default matrix's scenarios.
pub const SCENARIOS: [&str; 7] = [
    "balance",
    "sway",
    "squat",
    "one_leg",
    "push_const",
    "step_in_place",
    "walk_forward",
];

/// The default matrix's perturbations: name and `draco sim` options.
pub const PERTURBATIONS: [(&str, &[&str]); 14] = [
    ("nominal", &[]),
    ("mass_x0.85", &["--plant-mass-scale=0.85"]),
    ("mass_x1.15", &["--plant-mass-scale=1.15"]),
    ("torso_com_x+3cm", &["--plant-com-offset=0.03,0,0"]),
    ("torso_com_x-3cm", &["--plant-com-offset=-0.03,0,0"]),
    ("torso_com_y+3cm", &["--plant-com-offset=0,0.03,0"]),
    ("torso_com_y-3cm", &["--plant-com-offset=0,-0.03,0"]),
    ("friction_0.4", &["--friction=0.4"]),
    ("joint_friction_2nm", &["--joint-friction=2"]),
    ("actuation_delay_2", &["--actuation-delay-steps=2"]),
    ("sensor_delay_2", &["--sensor-delay-steps=2"]),
    ("imu_tilt_1deg", &["--imu-tilt=0.01745"]),
    ("knee_encoder_0.02", &["--encoder-offset=l_knee_fe_jd=0.02"]),
    (
        "combination",
        &[
            "--plant-mass-scale=1.1",
            "--plant-com-offset=0.02,0.02,0",
            "--friction=0.6",
            "--joint-friction=1",
            "--actuation-delay-steps=1",
            "--sensor-delay-steps=1",
            "--imu-tilt=0.01",
        ],
    ),
];

/// One cell of the matrix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Position in the whole matrix (shards take `index % N == I - 1`).
    pub index: usize,
    /// Scenario.
    pub scenario: String,
    /// Perturbation name.
    pub perturbation: String,
    /// Noise seed.
    pub seed: u64,
}

/// A cell's outcome.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Outcome {
    /// The cell.
    #[serde(flatten)]
    pub cell: Cell,
    /// `draco sim`'s exit code (0 pass, 1 fell or a check failed, 2 error).
    pub exit: i32,
    /// Whether every check passed.
    pub pass: bool,
    /// What failed (`fell` first), or the error.
    pub failed: Vec<String>,
    /// The scenario's checks: key, value, bound, pass.
    pub checks: Value,
}

/// The whole matrix in a fixed order, filtered by name.
fn matrix(a: &RobustnessArgs) -> anyhow::Result<Vec<Cell>> {
    let keep = |list: &[String], name: &str| list.is_empty() || list.iter().any(|x| x == name);
    for p in &a.perturbations {
        anyhow::ensure!(
            PERTURBATIONS.iter().any(|(n, _)| n == p),
            "no perturbation {p} in the matrix (have: {})",
            PERTURBATIONS.map(|(n, _)| n).join(", ")
        );
    }
    let mut cells = Vec::new();
    for s in SCENARIOS.iter().filter(|s| keep(&a.scenarios, s)) {
        for (p, _) in PERTURBATIONS
            .iter()
            .filter(|(p, _)| keep(&a.perturbations, p))
        {
            for seed in 1..=a.seeds {
                cells.push(Cell {
                    index: cells.len(),
                    scenario: s.to_string(),
                    perturbation: p.to_string(),
                    seed,
                });
            }
        }
    }
    anyhow::ensure!(!cells.is_empty(), "the filters leave no cell");
    Ok(cells)
}

/// One `draco sim --in-process --json` run.
pub struct SimRun<'a> {
    /// The scenario.
    pub scenario: &'a str,
    /// Its noise seed.
    pub seed: u64,
    /// The perturbation's options.
    pub options: Vec<String>,
    /// Simulated duration (default: the scenario's own).
    pub duration: Option<f64>,
}

impl SimRun<'_> {
    /// Starts the run, its output piped.
    pub fn spawn(&self) -> anyhow::Result<Child> {
        self.spawn_with(Stdio::piped())
    }

    /// Starts the run, its summary piped and its stderr to `stderr`.
    pub fn spawn_with(&self, stderr: Stdio) -> anyhow::Result<Child> {
        let mut cmd = Command::new(std::env::current_exe()?);
        if let Ok(dir) = crate::robot::dir() {
            cmd.arg("--robot-dir").arg(dir.root());
        }
        cmd.args(["sim", "--in-process", "--json", "--scenario", self.scenario])
            .arg(format!("--noise-seed={}", self.seed))
            .args(&self.options);
        if let Some(d) = self.duration {
            cmd.arg(format!("--duration={d}"));
        }
        Ok(cmd.stdout(Stdio::piped()).stderr(stderr).spawn()?)
    }
}

fn spawn(cell: &Cell, duration: Option<f64>) -> anyhow::Result<Child> {
    let (_, opts) = PERTURBATIONS
        .iter()
        .find(|(n, _)| *n == cell.perturbation)
        .context("perturbation")?;
    SimRun {
        scenario: &cell.scenario,
        seed: cell.seed,
        options: opts.iter().map(|o| o.to_string()).collect(),
        duration,
    }
    .spawn()
}

/// A finished run's verdict.
pub struct Verdict {
    /// `draco sim`'s exit code (0 pass, 1 fell or a check failed, 2 error).
    pub exit: i32,
    /// What failed (`fell` first), or the error.
    pub failed: Vec<String>,
    /// The scenario's checks.
    pub checks: Value,
    /// The whole summary, when the run printed one.
    pub summary: Option<Value>,
}

/// Waits for a run and reads its summary.
pub fn run_sim(child: Child) -> anyhow::Result<Verdict> {
    let out = child.wait_with_output()?;
    let exit = out.status.code().unwrap_or(-1);
    let stdout = String::from_utf8_lossy(&out.stdout);
    let summary: Option<Value> = stdout
        .lines()
        .last()
        .and_then(|l| serde_json::from_str(l).ok());
    let (failed, checks) = match &summary {
        Some(s) => (
            s["failed"]
                .as_array()
                .map(|v| {
                    v.iter()
                        .filter_map(|x| x.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default(),
            s["checks"].clone(),
        ),
        None => {
            let err = String::from_utf8_lossy(&out.stderr);
            let last = err.lines().last().unwrap_or("no summary").to_string();
            (vec![last], Value::Null)
        }
    };
    Ok(Verdict {
        exit,
        failed,
        checks,
        summary,
    })
}

fn outcome(cell: Cell, child: Child) -> anyhow::Result<Outcome> {
    let v = run_sim(child)?;
    Ok(Outcome {
        pass: v.exit == 0,
        exit: v.exit,
        cell,
        failed: v.failed,
        checks: v.checks,
    })
}

/// The campaign runner: starts a run per item, `jobs` at a time, in order, and hands each
/// finished run to `finish` (with the number finished so far) as it ends.
pub fn run_all<T, O>(
    items: Vec<T>,
    jobs: usize,
    spawn: impl Fn(&T) -> anyhow::Result<Child>,
    mut finish: impl FnMut(T, Child, usize) -> anyhow::Result<O>,
) -> anyhow::Result<Vec<O>> {
    let mut queue = items.into_iter();
    let mut running: Vec<(T, Child)> = Vec::new();
    let mut done = Vec::new();
    loop {
        while running.len() < jobs.max(1) {
            let Some(item) = queue.next() else { break };
            let child = spawn(&item)?;
            running.push((item, child));
        }
        if running.is_empty() {
            break;
        }
        // the oldest running item finishes first often enough: wait for it
        let (item, child) = running.remove(0);
        done.push(finish(item, child, done.len() + 1)?);
    }
    Ok(done)
}

/// Runs `cells`, `jobs` at a time, in order of index, with a progress line per cell.
fn run_cells(cells: Vec<Cell>, jobs: usize, duration: Option<f64>) -> anyhow::Result<Vec<Outcome>> {
    let total = cells.len();
    let mut passed = 0;
    let mut done = run_all(
        cells,
        jobs,
        |c| spawn(c, duration),
        |c, child, n| {
            let o = outcome(c, child)?;
            passed += usize::from(o.pass);
            eprintln!(
                "campaign [{n:>4}/{total}] {} {:<14} {:<20} seed {}  ({passed} passed)",
                if o.pass { "pass" } else { "FAIL" },
                o.cell.scenario,
                o.cell.perturbation,
                o.cell.seed
            );
            Ok(o)
        },
    )?;
    done.sort_by_key(|o| o.cell.index);
    Ok(done)
}

/// The results file of a (shard of a) campaign.
#[derive(Serialize, Deserialize)]
struct Results {
    shard: Option<Shard>,
    /// Cells in the whole matrix.
    matrix_cells: usize,
    cells: Vec<Outcome>,
}

const RESULTS: &str = "cells.json";
const TABLE: &str = "table.md";

fn write(out: &Path, r: &Results) -> anyhow::Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join(RESULTS), serde_json::to_string_pretty(r)?)?;
    std::fs::write(out.join(TABLE), table(&r.cells))?;
    Ok(())
}

/// Markdown: one row per scenario and perturbation, the seeds that passed, and what failed.
pub fn table(cells: &[Outcome]) -> String {
    let mut s =
        String::from("| scenario | perturbation | passed | failed checks |\n|---|---|---|---|\n");
    let mut i = 0;
    while i < cells.len() {
        let (sc, p) = (&cells[i].cell.scenario, &cells[i].cell.perturbation);
        let group: Vec<&Outcome> = cells[i..]
            .iter()
            .take_while(|o| &o.cell.scenario == sc && &o.cell.perturbation == p)
            .collect();
        let passed = group.iter().filter(|o| o.pass).count();
        let mut failed: Vec<String> = group
            .iter()
            .flat_map(|o| {
                o.failed
                    .iter()
                    .map(move |f| format!("seed {}: {f}", o.cell.seed))
            })
            .collect();
        failed.dedup();
        s.push_str(&format!(
            "| {sc} | {p} | {passed}/{} | {} |\n",
            group.len(),
            failed.join("; ")
        ));
        i += group.len();
    }
    s
}

fn report(r: &Results, json: bool) {
    if json {
        println!("{}", json!(r.cells));
    } else {
        print!("{}", table(&r.cells));
    }
    let failed = r.cells.iter().filter(|o| !o.pass).count();
    eprintln!(
        "campaign: {} of {} cells passed ({} in the matrix)",
        r.cells.len() - failed,
        r.cells.len(),
        r.matrix_cells
    );
}

/// `draco campaign`: exits 1 when a cell failed.
pub fn run(c: CampaignCmd) -> anyhow::Result<bool> {
    let r = match c {
        CampaignCmd::Robustness(a) if a.find_limit.is_some() => return find_limit(&a),
        CampaignCmd::Soak(a) => return soak::soak(a.minutes, a.seed, &a.out, a.json),
        CampaignCmd::Robustness(a) => {
            let all = matrix(&a)?;
            let matrix_cells = all.len();
            let mine: Vec<Cell> = match a.shard {
                Some(s) => all
                    .into_iter()
                    .filter(|c| c.index % s.count == s.index - 1)
                    .collect(),
                None => all,
            };
            let cells = run_cells(mine, jobs(&a), a.duration)?;
            let r = Results {
                shard: a.shard,
                matrix_cells,
                cells,
            };
            write(&a.out, &r)?;
            report(&r, a.json);
            r
        }
        CampaignCmd::Merge(a) => {
            let mut cells = Vec::new();
            let mut matrix_cells = None;
            for d in &a.dirs {
                let p = d.join(RESULTS);
                let text = std::fs::read_to_string(&p)
                    .with_context(|| format!("reading {}", p.display()))?;
                let r: Results = serde_json::from_str(&text)
                    .with_context(|| format!("parsing {}", p.display()))?;
                anyhow::ensure!(
                    *matrix_cells.get_or_insert(r.matrix_cells) == r.matrix_cells,
                    "{} is a shard of another matrix",
                    p.display()
                );
                cells.extend(r.cells);
            }
            cells.sort_by_key(|o: &Outcome| o.cell.index);
            let before = cells.len();
            cells.dedup_by_key(|o| o.cell.index);
            anyhow::ensure!(before == cells.len(), "a cell appears in two shards");
            let matrix_cells = matrix_cells.unwrap_or(0);
            if cells.len() != matrix_cells {
                eprintln!(
                    "campaign merge: {} of the matrix's {matrix_cells} cells present",
                    cells.len()
                );
            }
            let r = Results {
                shard: None,
                matrix_cells,
                cells,
            };
            write(&a.out, &r)?;
            report(&r, a.json);
            r
        }
    };
    Ok(r.cells.iter().all(|o| o.pass))
}

fn jobs(a: &RobustnessArgs) -> usize {
    a.jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// `--find-limit FAMILY`: every scenario's search, written to `DIR/limit-FAMILY.json` and
/// `.md`; `Ok(false)` when a scenario fails on the nominal plant.
fn find_limit(a: &RobustnessArgs) -> anyhow::Result<bool> {
    let f = limit::family(a.find_limit.as_deref().expect("checked"))?;
    let scenarios: Vec<String> = if a.scenarios.is_empty() {
        SCENARIOS.iter().map(|s| s.to_string()).collect()
    } else {
        a.scenarios.clone()
    };
    let searches = limit::find_limits(f, &scenarios, a.seeds.max(1), jobs(a), a.duration)?;
    let (json, md) = (limit::json(f, &searches), limit::table(f, &searches));
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let base = a.out.join(format!("limit-{}", f.name));
    std::fs::write(
        base.with_extension("json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    std::fs::write(base.with_extension("md"), &md)?;
    if a.json {
        println!("{json}");
    } else {
        print!("{md}");
    }
    Ok(searches.iter().all(|s| s.passing.is_some()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_the_matrix_into_disjoint_slices_that_cover_it() {
        assert_eq!(parse_shard("2/5"), Ok(Shard { index: 2, count: 5 }));
        assert!(parse_shard("0/5").is_err() && parse_shard("6/5").is_err());
        let a = RobustnessArgs {
            jobs: None,
            shard: None,
            out: PathBuf::new(),
            scenarios: vec![],
            perturbations: vec![],
            seeds: 3,
            duration: None,
            json: false,
            find_limit: None,
        };
        let all = matrix(&a).unwrap();
        assert_eq!(all.len(), SCENARIOS.len() * PERTURBATIONS.len() * 3);
        let mut seen = vec![0; all.len()];
        for i in 1..=4 {
            for c in all.iter().filter(|c| c.index % 4 == i - 1) {
                seen[c.index] += 1;
            }
        }
        assert!(seen.iter().all(|&n| n == 1));
    }
}
