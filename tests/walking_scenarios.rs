//! Stepping and walking in Bullet with noisy sensors (issues 6 and 7), judged on simulator
//! truth against DRACO_PLAN: the planner, estimator, WBC and sim bridge in one process on
//! memq://, and as separate processes on UDP multicast inside a private network namespace.
//! The recorded runs are replayed through both estimators by `draco est-eval`.

mod common;

use common::{draco, in_private_netns, num as f, scratch, sim_summary as run};
use serde_json::Value;

/// No fall, knees closed, every planned footstep landed and the walk ended in Balance.
fn assert_walked(v: &Value, steps: u64) {
    assert_eq!(v["fell"], false, "the robot fell: {v}");
    assert!(f(v, "knee_gap_max_rad") <= 0.01, "knee gap: {v}");
    assert_eq!(v["walk_finished"], true, "walk unfinished: {v}");
    assert_eq!(v["footsteps_planned"].as_u64(), Some(steps), "{v}");
    assert_eq!(v["touchdowns"].as_u64(), Some(steps), "{v}");
}

/// The DCM within 2 cm of its plan, the torso within 0.02 rad of upright and every sole landed
/// within `footstep` metres of its planned footstep, from simulator truth.
fn assert_tracked(v: &Value, footstep: f64) {
    assert!(f(v, "dcm_err_max_m") <= 0.02, "DCM error: {v}");
    assert!(f(v, "torso_roll_max_rad") <= 0.02, "torso roll: {v}");
    assert!(f(v, "torso_pitch_max_rad") <= 0.02, "torso pitch: {v}");
    assert!(
        f(v, "footstep_err_max_m") <= footstep,
        "footstep error: {v}"
    );
}

fn est_eval(log: &std::path::Path) -> (Value, String) {
    let out = draco()
        .args(["est-eval", "--json"])
        .arg(log)
        .output()
        .expect("draco est-eval");
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "est-eval failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_str(text.trim()).expect("est-eval JSON");
    println!("{v}");
    (v, text)
}

/// Issue 7 on a recorded noisy run: the KF's velocity RMSE ≤ 0.02 m/s and below the kinematic
/// estimator's, horizontal drift ≤ 2 % of the distance walked, every touchdown and lift-off
/// detected within 10 ms; a second replay gives the same bytes.
fn assert_estimators(log: &std::path::Path) {
    let (e, text) = est_eval(log);
    let (kin, kf) = (&e["kinematic"], &e["kf"]);
    assert!(f(kf, "vel_rmse_mps") <= 0.02, "KF velocity RMSE: {e}");
    assert!(
        f(kf, "vel_rmse_mps") < f(kin, "vel_rmse_mps"),
        "KF not better than kinematic: {e}"
    );
    for est in [kin, kf] {
        assert!(f(est, "drift_pct_of_distance") <= 2.0, "drift: {e}");
        assert!(f(est, "contact_events") >= 20.0, "contact events: {e}");
        assert_eq!(f(est, "contact_missed"), 0.0, "missed contact events: {e}");
        assert!(
            f(est, "contact_timing_err_max_s") <= 0.010,
            "contact timing: {e}"
        );
    }
    let (_, again) = est_eval(log);
    assert_eq!(text, again, "est-eval is not deterministic");
}

#[test]
fn step_in_place_tracks_the_dcm_plan() {
    let log = scratch("step-in-place").join("run.lcmlog");
    let v = run(&[
        "--scenario",
        "step_in_place",
        "--in-process",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_walked(&v, 20);
    assert_tracked(&v, 0.005);
    assert_estimators(&log);
}

#[test]
fn walk_forward_five_metres() {
    let log = scratch("walk-forward").join("run.lcmlog");
    let v = run(&[
        "--scenario",
        "walk_forward",
        "--in-process",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_walked(&v, 21);
    assert!(f(&v, "distance_m") >= 4.95, "distance: {v}");
    assert!(f(&v, "speed_mps") >= 0.2, "speed: {v}");
    let l = f(&v, "step_length_m");
    assert!((l - 0.25).abs() <= 0.01, "step length {l}: {v}");
    assert_tracked(&v, 0.01);
    assert_estimators(&log);
}

#[test]
fn step_in_place_with_the_kalman_filter() {
    let v = run(&[
        "--scenario",
        "step_in_place",
        "--in-process",
        "--estimator",
        "kf",
    ]);
    assert_walked(&v, 20);
    assert_tracked(&v, 0.005);
}

#[test]
fn walk_forward_with_the_kalman_filter() {
    let v = run(&[
        "--scenario",
        "walk_forward",
        "--in-process",
        "--estimator",
        "kf",
    ]);
    assert_walked(&v, 21);
    assert!(f(&v, "distance_m") >= 4.95, "distance: {v}");
    assert!(f(&v, "speed_mps") >= 0.2, "speed: {v}");
    assert_tracked(&v, 0.01);
}

#[test]
fn est_eval_refuses_a_log_without_truth() {
    let dir = scratch("est-eval-bad");
    let log = dir.join("empty.lcmlog");
    std::fs::write(&log, b"").unwrap();
    let out = draco().args(["est-eval"]).arg(&log).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "est-eval accepted a log without a run"
    );
    assert!(
        err.contains("DRACO_SIM_TRUTH") || err.contains("DRACO_SENSORS"),
        "{err}"
    );
}

#[test]
fn turn_ninety_degrees_in_place() {
    let v = run(&["--scenario", "turn", "--in-process"]);
    assert_eq!(v["fell"], false, "{v}");
    assert_eq!(v["walk_finished"], true, "{v}");
    let e = (f(&v, "turn_rad") - std::f64::consts::FRAC_PI_2).abs();
    assert!(e <= 5f64.to_radians(), "turn off by {e} rad: {v}");
    assert_tracked(&v, 0.01);
}

#[test]
fn strafe_half_a_metre() {
    let v = run(&["--scenario", "strafe", "--in-process"]);
    assert_eq!(v["fell"], false, "{v}");
    assert_eq!(v["walk_finished"], true, "{v}");
    assert!((f(&v, "strafe_m") - 0.5).abs() <= 0.02, "strafe: {v}");
    assert_tracked(&v, 0.01);
}

#[test]
fn stepping_as_processes() {
    if in_private_netns("stepping_as_processes") {
        return;
    }
    let v = run(&["--scenario", "step_in_place", "--steps", "4"]);
    assert_walked(&v, 4);
    assert!(f(&v, "dcm_err_max_m") <= 0.02, "DCM error: {v}");
}

/// A 4-step walk asked with `extra` for 8 s: the planner refuses it and the robot stands on.
fn assert_walk_refused(extra: &[&str]) {
    let mut args = vec!["--scenario", "walk", "--in-process", "--steps", "4"];
    args.extend(extra);
    args.extend(["--duration", "8"]);
    let v = run(&args);
    assert_eq!(v["fell"], false, "{v}");
    assert!(v.get("touchdowns").is_none(), "no plan expected: {v}");
    assert!(f(&v, "plans_refused") >= 1.0, "{v}");
}

#[test]
fn over_long_walk_is_refused_and_the_robot_keeps_standing() {
    assert_walk_refused(&["--step-length", "0.9"]);
}

#[test]
fn stop_ends_the_walk_at_the_next_touchdown() {
    let v = run(&[
        "--scenario",
        "walk",
        "--in-process",
        "--steps",
        "12",
        "--step-length",
        "0.2",
        "--stop-after",
        "4",
    ]);
    assert_eq!(v["fell"], false, "{v}");
    assert_eq!(
        v["walk_finished"], true,
        "the robot did not come back to Balance: {v}"
    );
    let n = f(&v, "touchdowns");
    assert!(
        (2.0..12.0).contains(&n),
        "{n} touchdowns for a walk stopped after 4 s: {v}"
    );
}

#[test]
fn a_walk_lifts_its_soles_to_the_swing_height_asked_for() {
    let v = run(&[
        "--scenario",
        "walk",
        "--in-process",
        "--steps",
        "4",
        "--step-length",
        "0.2",
        "--swing-height",
        "0.12",
    ]);
    assert_walked(&v, 4);
    assert_tracked(&v, 0.02);
    // the sole's apex from truth: the robot's own swing height is 0.05 m
    let apex = f(&v, "swing_height_max_m");
    assert!((apex - 0.12).abs() <= 0.015, "swing apex {apex} m: {v}");
}

#[test]
fn a_swing_height_beyond_the_limit_is_refused_and_the_robot_keeps_standing() {
    // step_limits.max_swing_height is 0.30 m
    assert_walk_refused(&["--swing-height", "0.5"]);
}

/// `--step-time 0.8` (the robot's own is 1.0 s): the plan the controller receives on
/// DRACO_PLAN lifts a sole every 0.8 s and swings it for 0.48 s (the configured 0.4 / 0.6
/// split of double and single support), and the robot walks it within the walking checks.
#[test]
fn a_walk_steps_at_the_step_time_asked_for() {
    use lcmtypes::Message;
    let log = scratch("step-time").join("walk.lcmlog");
    let v = run(&[
        "--scenario",
        "walk",
        "--in-process",
        "--steps",
        "6",
        "--step-length",
        "0.25",
        "--step-time",
        "0.8",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_walked(&v, 6);
    assert_tracked(&v, 0.02);
    let first_plan = lcm::log::LogReader::open(&log)
        .unwrap()
        .find(|ev| ev.channel == lcmtypes::channels::PLAN)
        .map(|ev| lcmtypes::draco::plan_t::decode(&ev.data).unwrap())
        .expect("a DRACO_PLAN in the log");
    let steps = &first_plan.footsteps;
    assert_eq!(steps.len(), 6);
    for s in steps {
        let swing = s.t_touchdown - s.t_liftoff;
        assert!((swing - 0.48).abs() < 1e-9, "a swing of {swing} s");
    }
    for w in steps.windows(2) {
        let period = w[1].t_liftoff - w[0].t_liftoff;
        assert!((period - 0.8).abs() < 1e-9, "a step every {period} s");
    }
}

#[test]
fn a_step_time_below_the_limit_is_refused_and_the_robot_keeps_standing() {
    // step_limits.min_step_time is 0.75 s
    assert_walk_refused(&["--step-time", "0.5"]);
}

/// `draco cii --single-step`: the CII study over the swing of a simulated 0.2 m step (issue
/// 19 §5), both designs replaying the same joints. The swing found is the single support of
/// the robot's DCM plan, and the proximal knee disturbs the centroidal inertia less than the
/// collocated one, in base and in world axes (Bang et al. 2023, Fig. 6); `--from-log` on the
/// kept log gives the same study.
#[test]
fn cii_over_a_simulated_step_finds_the_proximal_knee_disturbs_less() {
    let log = scratch("cii-step").join("step.lcmlog");
    let study = |args: &[&str]| -> Value {
        let out = draco()
            .args(["cii", "--json"])
            .args(args)
            .output()
            .expect("draco cii");
        common::assert_success(&out);
        serde_json::from_slice(&out.stdout).expect("JSON")
    };
    let v = study(&["--single-step", "--keep-log", log.to_str().unwrap()]);
    let t_ss = ctrl::config::WbcConfig::load(common::root().join("robots/draco3/wbc.toml"))
        .unwrap()
        .walking
        .t_ss;
    let n = v["swing"]["configurations"].as_f64().unwrap();
    assert!(
        n >= 0.75 * t_ss * 1000.0 && n <= t_ss * 1000.0 + 1.0,
        "a swing of {n} samples against a {t_ss} s single support: {v}"
    );
    assert_eq!(v["swing"]["foot"], "r_foot_contact", "{v}");
    for frame in ["base", "world"] {
        let range = |design: &str| f(&v["frames"][frame][design], "range");
        assert!(
            range("proximal") < range("collocated"),
            "{frame}: proximal {} against collocated {}",
            range("proximal"),
            range("collocated")
        );
    }
    let again = study(&["--from-log", log.to_str().unwrap()]);
    assert_eq!(again["frames"], v["frames"]);
}

/// Issue 19 §2: five 0.15 m risers of 0.30 m treads up, across the 1.5 m landing and down again
/// at 1.3 s a step, judged on simulator truth: no fall, every footstep landed within 2 cm of
/// its foothold, a sole on the landing 0.75 m up, the CoM past the last riser on the ground
/// (4.2 m from the start's mid-foot), no torque or joint range exceeded. The run's exit is
/// not asked for: the walk's DCM (5.6 cm) and torso-pitch (0.026 rad) checks fail on stairs,
/// and the command says so.
#[test]
fn five_stairs_up_and_down_without_a_fall() {
    let out = draco()
        .args(["sim", "--json", "--scenario", "walk", "--in-process"])
        .args([
            "--steps",
            "16",
            "--step-length",
            "0.30",
            "--step-time",
            "1.3",
        ])
        .args(["--terrain", "stairs:rise=0.15,run=0.30,count=5"])
        .output()
        .expect("draco sim");
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(text.lines().last().unwrap_or_default())
        .unwrap_or_else(|e| panic!("summary: {e}: {}", String::from_utf8_lossy(&out.stderr)));
    println!("{v}");
    common::assert_unsaturated(&v);
    assert_walked(&v, 16);
    assert!(f(&v, "footstep_err_max_m") <= 0.02, "footstep error: {v}");
    let top = f(&v, "highest_landing_m");
    assert!((top - 0.75).abs() < 1e-9, "highest landing {top}: {v}");
    assert!(f(&v, "distance_m") >= 4.2, "distance: {v}");
    // whatever fails is named, and the exit says so
    let failed = v["failed"].as_array().expect("failed checks");
    assert_eq!(out.status.success(), failed.is_empty(), "{v}");
}
