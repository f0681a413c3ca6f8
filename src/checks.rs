//! A scenario's pass/fail checks on its summary (README, "Scenarios"): the robot must not
//! fall, and each metric the scenario exists to show must lie inside its bound. `draco sim`
//! puts every check in the summary (`checks`, `failed`) and exits 1 when one fails.

use crate::scenario::{ScenarioKind, ONE_LEG_HEIGHT};
use serde_json::{json, Map, Value};

/// What a metric must satisfy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// value ≤ limit.
    AtMost(f64),
    /// value ≥ limit.
    AtLeast(f64),
    /// |value − target| ≤ tolerance.
    Within {
        /// The value asked for.
        target: f64,
        /// The largest error allowed.
        tolerance: f64,
    },
}

impl Bound {
    /// Whether `v` satisfies the bound.
    pub fn holds(self, v: f64) -> bool {
        match self {
            Bound::AtMost(l) => v <= l,
            Bound::AtLeast(l) => v >= l,
            Bound::Within { target, tolerance } => (v - target).abs() <= tolerance,
        }
    }

    /// The bound as text (`<= 0.01`).
    pub fn describe(self) -> String {
        match self {
            Bound::AtMost(l) => format!("<= {l}"),
            Bound::AtLeast(l) => format!(">= {l}"),
            Bound::Within { target, tolerance } => format!("{target} ± {tolerance}"),
        }
    }
}

/// One check: summary key and bound.
#[derive(Debug, Clone, Copy)]
pub struct Check {
    /// The summary's key.
    pub key: &'static str,
    /// What its value must satisfy.
    pub bound: Bound,
}

const fn at_most(key: &'static str, l: f64) -> Check {
    Check {
        key,
        bound: Bound::AtMost(l),
    }
}

const fn at_least(key: &'static str, l: f64) -> Check {
    Check {
        key,
        bound: Bound::AtLeast(l),
    }
}

/// The rolling knee's two joints stay together in every scenario [rad].
const KNEE_GAP: Check = at_most("knee_gap_max_rad", 0.01);

/// No actuator is asked for more torque than it has, and no joint leaves its range, in any
/// scenario (measured before the plant's clamp: src/saturation.rs).
const SATURATION: [Check; 3] = [
    at_most("tau_ratio_max", 1.0),
    at_most("tau_clamped_samples", 0.0),
    at_most("q_range_samples", 0.0),
];

/// Checks of every scenario judged only where the run measures them: a real-time run's
/// bridge must never have gone to damping on its watchdog (src/cli/sim/deadlines.rs).
const WHERE_MEASURED: [Check; 1] = [at_most("bridge_watchdog_trips", 0.0)];

/// The checks of scenario `kind` (beyond not falling).
pub fn checks(kind: ScenarioKind) -> Vec<Check> {
    let hold = |key| Check {
        key,
        bound: Bound::Within {
            target: ONE_LEG_HEIGHT,
            tolerance: 0.005,
        },
    };
    let walking = [
        at_most("dcm_err_max_m", 0.02),
        at_most("torso_roll_max_rad", 0.02),
        at_most("torso_pitch_max_rad", 0.02),
    ];
    let mut c = vec![KNEE_GAP];
    c.extend(SATURATION);
    match kind {
        ScenarioKind::Balance => c.push(at_most("com_drift_m", 0.005)),
        ScenarioKind::Sway => c.extend([
            at_most("sway_amp_err_m", 0.005),
            at_most("torso_rp_max_rad", 0.01),
        ]),
        ScenarioKind::Squat => c.extend([
            at_least("squat_range_m", 0.30),
            at_most("base_z_rms_err_m", 0.005),
        ]),
        ScenarioKind::OneLeg => c.extend([
            at_least("hold_duration_s", 10.0 - 0.002),
            hold("hold_height_min_m"),
            hold("hold_height_max_m"),
            at_most("com_err_max_m", 0.01),
        ]),
        ScenarioKind::GravcompOsc => c.push(at_most("foot_err_max_m", 0.001)),
        // issue 18 §6's goals; the static bounds are 68 N and 47 N without a lean (README)
        ScenarioKind::PushConst => c.extend([
            at_least("push_max_held_n", 60.0),
            at_least("push_fwd_max_held_n", 45.0),
        ]),
        ScenarioKind::PushImpulse => c.push(at_least("impulse_max_ns", 8.0)),
        // issue 19 §4: 20 N s survived, each impulse with one or two recovery steps at most
        ScenarioKind::PushStep => c.extend([
            at_least("impulse_max_ns", 20.0),
            at_most("recovery_steps_max", 2.0),
        ]),
        // resident memory flat over the run: nothing held grows with time
        ScenarioKind::Soak => c.push(at_most("rss_growth_mb", 5.0)),
        ScenarioKind::StepInPlace => {
            c.extend(walking);
            c.push(at_most("footstep_err_max_m", 0.005));
        }
        // landed within 1 cm of the plan at the scenarios' steps of up to 0.25 m (issue 19 §1)
        ScenarioKind::WalkForward | ScenarioKind::Turn | ScenarioKind::Strafe => {
            c.extend(walking);
            c.push(at_most("footstep_err_max_m", 0.01));
        }
        // `walk` takes any step length: 2 cm at the paper's 0.43 m steps (issue 19 §1)
        ScenarioKind::Walk => {
            c.extend(walking);
            c.push(at_most("footstep_err_max_m", 0.02));
        }
        // the paper's reachability (Fig. 7C): each axis within 3 cm for the whole hold (of at
        // least 1.5 s), every torque inside its limit (SATURATION, over the whole run)
        ScenarioKind::Reach => c.extend([
            at_least("reach_hold_s", crate::scenario::REACH_HELD_MIN_S - 0.002),
            at_most("reach_err_x_m", REACH_TOLERANCE),
            at_most("reach_err_y_m", REACH_TOLERANCE),
            at_most("reach_err_z_m", REACH_TOLERANCE),
        ]),
        _ => {}
    }
    c
}

/// A reach target is reached when the hand holds it within this on each axis (m; Bang et
/// al. 2023 §4.1.3's criterion, docs/ihwbc.md "Reaching").
pub const REACH_TOLERANCE: f64 = 0.03;

/// Evaluates `kind`'s checks on `summary` and adds `checks` (each key, value, bound, pass;
/// a metric the run did not reach, e.g. with a shortened `--duration`, is listed as not
/// measured) and `failed` (what failed, `fell` first). Returns whether all passed.
pub fn judge(kind: ScenarioKind, summary: &mut Value) -> bool {
    let mut failed = Vec::new();
    if summary["fell"] != json!(false) {
        failed.push("fell".to_string());
    }
    let mut rows = Vec::new();
    let measured = WHERE_MEASURED
        .into_iter()
        .filter(|c| summary.get(c.key).is_some());
    for c in checks(kind).into_iter().chain(measured) {
        let mut row = Map::new();
        row.insert("key".into(), json!(c.key));
        row.insert("bound".into(), json!(c.bound.describe()));
        match summary[c.key].as_f64() {
            Some(v) => {
                let pass = c.bound.holds(v);
                if !pass {
                    failed.push(format!("{} {v} (must be {})", c.key, c.bound.describe()));
                }
                row.insert("value".into(), json!(v));
                row.insert("pass".into(), json!(pass));
            }
            None => {
                row.insert("value".into(), Value::Null);
                row.insert("pass".into(), json!("not measured"));
            }
        }
        rows.push(Value::Object(row));
    }
    let ok = failed.is_empty();
    if let Some(m) = summary.as_object_mut() {
        m.insert("checks".into(), Value::Array(rows));
        m.insert("failed".into(), json!(failed));
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fall_and_a_metric_out_of_bounds_fail_a_missing_one_is_not_measured() {
        let mut s = json!({"fell": false, "knee_gap_max_rad": 0.001, "com_drift_m": 0.002});
        assert!(judge(ScenarioKind::Balance, &mut s));
        assert_eq!(s["failed"], json!([]));
        let mut s = json!({"fell": true, "knee_gap_max_rad": 0.001, "com_drift_m": 0.02});
        assert!(!judge(ScenarioKind::Balance, &mut s));
        assert_eq!(s["failed"][0], "fell");
        assert!(s["failed"][1]
            .as_str()
            .unwrap()
            .starts_with("com_drift_m 0.02"));
        let mut s = json!({"fell": false, "knee_gap_max_rad": 0.001, "hold_height_min_m": 0.094});
        assert!(!judge(ScenarioKind::OneLeg, &mut s), "6 mm short of 0.10 m");
        assert_eq!(s["checks"][1]["pass"], "not measured", "{s}");
    }

    #[test]
    fn a_watchdog_trip_fails_a_run_that_measured_it_and_is_no_row_where_not() {
        let stood = json!({"fell": false, "knee_gap_max_rad": 0.001, "com_drift_m": 0.002});
        let mut s = stood.clone();
        judge(ScenarioKind::Balance, &mut s);
        let rows = s["checks"].as_array().unwrap();
        assert!(
            rows.iter().all(|r| r["key"] != "bridge_watchdog_trips"),
            "{s}"
        );
        let mut s = stood;
        s["bridge_watchdog_trips"] = json!(1);
        assert!(!judge(ScenarioKind::Balance, &mut s));
        assert_eq!(
            s["failed"],
            json!(["bridge_watchdog_trips 1 (must be <= 0)"])
        );
    }
}
