//! `draco campaign robustness --find-limit FAMILY`: each scenario's largest passing value of
//! one plant perturbation, by bisection between the nominal plant (which must pass) and the
//! family's far end (README, "Campaigns"). A value passes when every seed's run passes.
//! Each scenario's search is sequential; the scenarios' searches run side by side, `--jobs`
//! runs at a time.

use super::{run_sim, SimRun};
use serde::Serialize;
use serde_json::Value;
use std::process::Child;

/// A perturbation with one value to search, as `draco sim` options.
#[derive(Debug)]
pub struct Family {
    /// Its name on the command line.
    pub name: &'static str,
    /// What it changes, with its unit.
    pub what: &'static str,
    /// The nominal plant's value.
    pub nominal: f64,
    /// The far end of the search (the limit is reported as beyond it when it passes).
    pub far: f64,
    /// Bisection stops when the bracket is this narrow.
    pub resolution: f64,
    /// Whether the value is a whole number (delays in steps).
    pub integer: bool,
    /// `draco sim` options for a value.
    pub options: fn(f64) -> Vec<String>,
}

/// The families `--find-limit` knows.
pub const FAMILIES: [Family; 9] = [
    Family {
        name: "mass_up",
        what: "every link's mass and inertia, times",
        nominal: 1.0,
        far: 2.0,
        resolution: 0.02,
        integer: false,
        options: |x| vec![format!("--plant-mass-scale={x}")],
    },
    Family {
        name: "mass_down",
        what: "every link's mass and inertia, times",
        nominal: 1.0,
        far: 0.3,
        resolution: 0.02,
        integer: false,
        options: |x| vec![format!("--plant-mass-scale={x}")],
    },
    Family {
        name: "torso_com_x",
        what: "the torso's CoM moved forward (m)",
        nominal: 0.0,
        far: 0.3,
        resolution: 0.005,
        integer: false,
        options: |x| vec![format!("--plant-com-offset={x},0,0")],
    },
    Family {
        name: "torso_com_y",
        what: "the torso's CoM moved left (m)",
        nominal: 0.0,
        far: 0.3,
        resolution: 0.005,
        integer: false,
        options: |x| vec![format!("--plant-com-offset=0,{x},0")],
    },
    Family {
        name: "friction",
        what: "the ground's friction coefficient",
        nominal: 1.0,
        far: 0.05,
        resolution: 0.02,
        integer: false,
        options: |x| vec![format!("--friction={x}")],
    },
    Family {
        name: "joint_friction",
        what: "Coulomb friction on every actuated joint (N m)",
        nominal: 0.0,
        far: 10.0,
        resolution: 0.25,
        integer: false,
        options: |x| vec![format!("--joint-friction={x}")],
    },
    Family {
        name: "actuation_delay",
        what: "set-points applied late (1 ms steps)",
        nominal: 0.0,
        far: 20.0,
        resolution: 1.0,
        integer: true,
        options: |x| vec![format!("--actuation-delay-steps={x}")],
    },
    Family {
        name: "sensor_delay",
        what: "samples seen late (1 ms steps)",
        nominal: 0.0,
        far: 20.0,
        resolution: 1.0,
        integer: true,
        options: |x| vec![format!("--sensor-delay-steps={x}")],
    },
    Family {
        name: "imu_tilt",
        what: "the IMU's mounting tilted (rad)",
        nominal: 0.0,
        far: 0.2,
        resolution: 0.005,
        integer: false,
        options: |x| vec![format!("--imu-tilt={x}")],
    },
];

/// A family by name, or the names there are.
pub fn family(name: &str) -> anyhow::Result<&'static Family> {
    FAMILIES.iter().find(|f| f.name == name).ok_or_else(|| {
        let names: Vec<&str> = FAMILIES.iter().map(|f| f.name).collect();
        anyhow::anyhow!(
            "--find-limit {name}: no such family (have: {})",
            names.join(", ")
        )
    })
}

/// One run of a search.
#[derive(Clone, Debug, Serialize)]
pub struct Probe {
    /// The value tried.
    pub value: f64,
    /// Its seed.
    pub seed: u64,
    /// Whether it passed.
    pub pass: bool,
    /// What failed.
    pub failed: Vec<String>,
}

/// One scenario's search and, once done, its limit.
#[derive(Clone, Debug, Serialize)]
pub struct Search {
    /// The scenario.
    pub scenario: String,
    /// Largest value found passing (towards `far`).
    pub passing: Option<f64>,
    /// Nearest value found failing.
    pub failing: Option<f64>,
    /// Every run, in order.
    pub probes: Vec<Probe>,
    /// The seeds still to run at the value being tried.
    #[serde(skip)]
    pending: Vec<u64>,
    #[serde(skip)]
    trying: Option<f64>,
    #[serde(skip)]
    trying_failed: bool,
}

impl Search {
    fn new(scenario: &str) -> Self {
        Search {
            scenario: scenario.into(),
            passing: None,
            failing: None,
            probes: Vec::new(),
            pending: Vec::new(),
            trying: None,
            trying_failed: false,
        }
    }

    /// Whether the search has its answer: the nominal failed, the far end passed, or the
    /// bracket is narrower than the resolution.
    pub fn done(&self, f: &Family) -> bool {
        match (self.passing, self.failing) {
            (None, Some(_)) => true,
            (Some(p), None) => p == f.far,
            (Some(p), Some(q)) => (q - p).abs() <= f.resolution,
            (None, None) => false,
        }
    }

    /// The next value to try: the nominal, then the far end, then the bracket's middle.
    fn next_value(&self, f: &Family) -> f64 {
        match (self.passing, self.failing) {
            (None, _) => f.nominal,
            (Some(_), None) => f.far,
            (Some(p), Some(q)) => {
                let m = 0.5 * (p + q);
                if f.integer {
                    // strictly inside the bracket
                    let r = m.round();
                    if r == p || r == q {
                        p + (q - p).signum()
                    } else {
                        r
                    }
                } else {
                    m
                }
            }
        }
    }

    /// The next run to start (value and seed), if any.
    fn next_run(&mut self, f: &Family, seeds: u64) -> Option<(f64, u64)> {
        if self.done(f) {
            return None;
        }
        if self.trying.is_none() {
            self.trying = Some(self.next_value(f));
            self.trying_failed = false;
            self.pending = (1..=seeds).rev().collect();
        }
        let seed = self.pending.pop()?;
        Some((self.trying.expect("set"), seed))
    }

    /// Records a run; the value is judged once all its seeds ran (or one failed).
    fn record(&mut self, p: Probe) {
        self.trying_failed |= !p.pass;
        self.probes.push(p);
        if self.trying_failed || self.pending.is_empty() {
            let v = self.trying.take().expect("a value being tried");
            self.pending.clear();
            if self.trying_failed {
                self.failing = Some(v);
            } else {
                self.passing = Some(v);
            }
        }
    }
}

/// Runs every scenario's search, `jobs` runs at a time, with a progress line per run.
pub fn find_limits(
    f: &Family,
    scenarios: &[String],
    seeds: u64,
    jobs: usize,
    duration: Option<f64>,
) -> anyhow::Result<Vec<Search>> {
    let mut searches: Vec<Search> = scenarios.iter().map(|s| Search::new(s)).collect();
    // each search has at most one run out: the next value depends on its result
    let mut running: Vec<(usize, f64, u64, Child)> = Vec::new();
    loop {
        for (i, s) in searches.iter_mut().enumerate() {
            if running.len() >= jobs || running.iter().any(|r| r.0 == i) {
                continue;
            }
            if let Some((value, seed)) = s.next_run(f, seeds) {
                let run = SimRun {
                    scenario: &s.scenario,
                    seed,
                    options: (f.options)(value),
                    duration,
                };
                running.push((i, value, seed, run.spawn()?));
            }
        }
        if running.is_empty() {
            break;
        }
        let (i, value, seed, child) = running.remove(0);
        let v = run_sim(child)?;
        let pass = v.exit == 0;
        eprintln!(
            "find-limit {} {:<14} {value:>8.4} seed {seed}: {}",
            f.name,
            searches[i].scenario,
            if pass { "pass" } else { "FAIL" }
        );
        searches[i].record(Probe {
            value,
            seed,
            pass,
            failed: v.failed,
        });
    }
    Ok(searches)
}

/// Markdown: each scenario's limit of family `f`.
pub fn table(f: &Family, searches: &[Search]) -> String {
    let mut s = format!(
        "{}: {} (nominal {}, searched to {})\n\n| scenario | largest passing | smallest failing | runs | what failed there |\n|---|---|---|---|---|\n",
        f.name, f.what, f.nominal, f.far
    );
    let show = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.4}"));
    for r in searches {
        let last_fail = r
            .probes
            .iter()
            .rev()
            .find(|p| !p.pass && Some(p.value) == r.failing)
            .map(|p| p.failed.join("; "))
            .unwrap_or_default();
        let passing = match (r.passing, r.failing) {
            (Some(p), None) if p == f.far => format!("≥ {p:.4}"),
            (p, _) => show(p),
        };
        s.push_str(&format!(
            "| {} | {passing} | {} | {} | {last_fail} |\n",
            r.scenario,
            show(r.failing),
            r.probes.len()
        ));
    }
    s
}

/// The searches as JSON.
pub fn json(f: &Family, searches: &[Search]) -> Value {
    serde_json::json!({
        "family": f.name,
        "what": f.what,
        "nominal": f.nominal,
        "far": f.far,
        "resolution": f.resolution,
        "scenarios": searches,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A search against a scenario that passes where `passes` says.
    fn search(f: &Family, passes: impl Fn(f64) -> bool, seeds: u64) -> Search {
        let mut s = Search::new("x");
        while let Some((value, seed)) = s.next_run(f, seeds) {
            s.record(Probe {
                value,
                seed,
                pass: passes(value),
                failed: vec![],
            });
        }
        s
    }

    #[test]
    fn bisection_brackets_the_limit_to_the_resolution() {
        let f = family("mass_up").unwrap();
        let s = search(f, |x| x <= 1.37, 1);
        let (p, q) = (s.passing.unwrap(), s.failing.unwrap());
        assert!(p <= 1.37 && q > 1.37 && q - p <= f.resolution, "{p} {q}");
        // nominal, far end, then halving 1.0 down to 0.02: 6 more
        assert_eq!(s.probes.len(), 8);
        // towards a smaller value, and in whole steps
        let f = family("friction").unwrap();
        let s = search(f, |x| x >= 0.31, 1);
        assert!(s.passing.unwrap() >= 0.31 && s.failing.unwrap() < 0.31);
        let f = family("sensor_delay").unwrap();
        let s = search(f, |x| x <= 6.0, 3);
        assert_eq!((s.passing, s.failing), (Some(6.0), Some(7.0)));
        assert!(s.probes.iter().all(|p| p.value.fract() == 0.0));
    }

    #[test]
    fn a_failing_nominal_or_a_passing_far_end_ends_the_search() {
        let f = family("imu_tilt").unwrap();
        let s = search(f, |_| false, 2);
        assert_eq!((s.passing, s.failing, s.probes.len()), (None, Some(0.0), 1));
        let s = search(f, |_| true, 2);
        assert_eq!((s.passing, s.failing, s.probes.len()), (Some(0.2), None, 4));
        assert!(family("nope").unwrap_err().to_string().contains("mass_up"));
    }
}
