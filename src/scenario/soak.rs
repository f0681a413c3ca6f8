//! The soak's measurements (`draco sim --scenario soak`, `draco campaign soak`; README,
//! "Campaigns"): every `SAMPLE_EVERY_S` of simulated time, the process's resident memory, the
//! controller's longest tick of the window and the estimator's drift (its base position
//! against the simulator's, in the frame fixed when Balance began); over the run, whether the
//! memory stayed flat.

use serde_json::{json, Map, Value};

/// Simulated time between two samples (s).
pub const SAMPLE_EVERY_S: f64 = 10.0;

/// Samples before this simulated time are the warm-up (buffers growing to their size): the
/// memory's growth is counted from the first sample after it (s).
pub const WARM_UP_S: f64 = 60.0;

/// One sample.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Sample {
    t: f64,
    rss_mb: f64,
    tick_max_us: f64,
    drift_m: f64,
}

/// The soak's series.
#[derive(Debug, Default)]
pub struct SoakTracker {
    samples: Vec<Sample>,
    tick_max_us: f64,
    tick_max_all_us: f64,
    drift_m: f64,
    drift_max_m: f64,
    /// Distance the base travelled over the ground (truth, m) and where it was.
    path_m: f64,
    last_xy: Option<[f64; 2]>,
    first_xy: Option<[f64; 2]>,
}

/// This process's resident memory (MB), `VmRSS` of `/proc/self/status`.
pub fn resident_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0 / 1e6)
}

impl SoakTracker {
    /// A DRACO_WBC's tick time (µs).
    pub fn on_tick(&mut self, us: f64) {
        self.tick_max_us = self.tick_max_us.max(us);
    }

    /// A truth sample at `t`: the estimator's base `est` against the truth `truth` (x, y),
    /// `origin` the estimator frame's offset fixed at Balance (none before).
    pub fn on_truth(
        &mut self,
        t: f64,
        truth: [f64; 2],
        est: Option<[f64; 3]>,
        origin: Option<[f64; 2]>,
    ) {
        self.first_xy.get_or_insert(truth);
        if let Some(p) = self.last_xy.replace(truth) {
            self.path_m += (truth[0] - p[0]).hypot(truth[1] - p[1]);
        }
        if let (Some(e), Some(o)) = (est, origin) {
            self.drift_m = (truth[0] - e[0] - o[0]).hypot(truth[1] - e[1] - o[1]);
            self.drift_max_m = self.drift_max_m.max(self.drift_m);
        }
        let due = self
            .samples
            .last()
            .map_or(SAMPLE_EVERY_S, |s| s.t + SAMPLE_EVERY_S);
        if t >= due {
            self.samples.push(Sample {
                t,
                rss_mb: resident_mb().unwrap_or(f64::NAN),
                tick_max_us: self.tick_max_us,
                drift_m: self.drift_m,
            });
            self.tick_max_all_us = self.tick_max_all_us.max(self.tick_max_us);
            self.tick_max_us = 0.0;
        }
    }

    /// Growth of the resident memory from the first sample after the warm-up to the last (MB);
    /// `None` until there are two.
    pub fn rss_growth_mb(&self) -> Option<f64> {
        let after: Vec<&Sample> = self.samples.iter().filter(|s| s.t >= WARM_UP_S).collect();
        match (after.first(), after.last()) {
            (Some(a), Some(b)) if after.len() >= 2 => Some(b.rss_mb - a.rss_mb),
            _ => None,
        }
    }

    /// The summary's soak entries.
    pub fn summary(&self, m: &mut Map<String, Value>) {
        let series: Vec<Value> = self
            .samples
            .iter()
            .map(|s| json!([s.t, s.rss_mb, s.tick_max_us, s.drift_m]))
            .collect();
        m.insert(
            "soak_samples".into(),
            json!({"columns": ["t_s", "rss_mb", "tick_max_us", "estimator_drift_m"], "rows": series}),
        );
        if let Some(g) = self.rss_growth_mb() {
            m.insert("rss_growth_mb".into(), json!(g));
        }
        m.insert(
            "tick_time_max_us".into(),
            json!(self.tick_max_all_us.max(self.tick_max_us)),
        );
        m.insert("estimator_drift_m".into(), json!(self.drift_m));
        m.insert("estimator_drift_max_m".into(), json!(self.drift_max_m));
        m.insert("path_m".into(), json!(self.path_m));
        if let (Some(a), Some(b)) = (self.first_xy, self.last_xy) {
            m.insert(
                "displacement_m".into(),
                json!((b[0] - a[0]).hypot(b[1] - a[1])),
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_every_ten_seconds_and_growth_after_the_warm_up() {
        let mut s = SoakTracker::default();
        for k in 0..=1200 {
            let t = k as f64 * 0.1;
            s.on_tick(if k == 700 { 900.0 } else { 100.0 });
            s.on_truth(
                t,
                [t * 0.01, 0.0],
                Some([t * 0.01 - 0.002, 0.0, 0.9]),
                Some([0.0, 0.0]),
            );
        }
        assert_eq!(s.samples.len(), 12);
        assert!((s.samples[0].t - 10.0).abs() < 1e-9);
        assert_eq!(
            s.samples.iter().map(|x| x.tick_max_us).fold(0.0, f64::max),
            900.0
        );
        assert!((s.drift_m - 0.002).abs() < 1e-12);
        assert!((s.path_m - 1.2).abs() < 1e-9, "{}", s.path_m);
        let g = s.rss_growth_mb().unwrap();
        assert!(g.is_finite() && g.abs() < 50.0, "{g}");
        assert!(resident_mb().unwrap() > 1.0);
    }
}
