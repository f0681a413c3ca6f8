//! Closed-loop scenarios in Bullet, judged on simulator truth (DRACO_SIM_TRUTH): the whole stack
//! (sim bridge, estimator, WBC) in one process on memq:// and as separate processes on UDP
//! multicast inside a private network namespace.

mod common;

use common::{
    collect, damping_after_last_command, draco, in_private_netns, initialize_until_running,
    num as f, scratch, sim_summary as run, wait_for, KillOnDrop,
};
use serde_json::Value;

fn assert_standing(v: &Value) {
    assert_eq!(v["fell"], false, "the robot fell: {v}");
    assert!(
        f(v, "knee_gap_max_rad") <= 0.01,
        "knee gap {}",
        v["knee_gap_max_rad"]
    );
}

#[test]
fn balance_in_process() {
    let dir = scratch("balance-inproc");
    let log = dir.join("run.lcmlog");
    let v = run(&[
        "--scenario",
        "balance",
        "--in-process",
        "--log",
        log.to_str().unwrap(),
    ]);
    assert_standing(&v);
    assert!(
        f(&v, "com_drift_m") <= 0.005,
        "CoM drift {}",
        v["com_drift_m"]
    );
    assert!(
        std::fs::metadata(&log).unwrap().len() > 1_000_000,
        "log too small"
    );
}

/// The count a node printed for `counter` when it stopped (`NODE: stopped; NAME N, ...`).
fn stopped_counter(stderr: &str, node: &str, counter: &str) -> u64 {
    let line = stderr
        .lines()
        .find(|l| l.starts_with(&format!("{node}: stopped;")))
        .unwrap_or_else(|| panic!("{node} printed no counters:\n{stderr}"));
    line.split([';', ','])
        .find_map(|part| part.trim().strip_prefix(counter)?.trim().parse().ok())
        .unwrap_or_else(|| panic!("{node}: no {counter:?} in {line:?}"))
}

#[test]
fn balance_as_processes_through_a_flood_of_forged_and_replayed_messages() {
    if in_private_netns("balance_as_processes_through_a_flood_of_forged_and_replayed_messages") {
        return;
    }
    // on DRACO_SENSORS, DRACO_STATE and DRACO_COMMAND, 200 rounds a second of: an all-0xff
    // body (seq -1, NaN), a replay from 50 messages back, a copy 1,000 seq ahead, a copy of
    // the next seq with its time 1 s back
    let flood = KillOnDrop(
        draco()
            .args([
                "selftest",
                "bus-flood",
                "--rate",
                "200",
                "--duration-s",
                "900",
            ])
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap(),
    );
    let out = draco()
        .args(["sim", "--json", "--scenario", "balance"])
        .output()
        .unwrap();
    drop(flood);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "draco sim failed:\n{stderr}");
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    println!("{v}");
    assert_standing(&v);
    assert!(
        f(&v, "com_drift_m") <= 0.005,
        "CoM drift {}",
        v["com_drift_m"]
    );
    // every node met the flood, dropped it and counted it
    let counted = [
        ("estimator", "samples dropped (out of order)"),
        ("ctrl", "samples dropped (out of order)"),
        ("ctrl", "states dropped (out of order)"),
        ("sim", "commands rejected"),
    ];
    for (node, counter) in counted {
        let n = stopped_counter(&stderr, node, counter);
        println!("{node}: {counter} {n}");
        assert!(n >= 1000, "{node}: {counter} only {n}");
    }
}

#[test]
fn sway_in_process() {
    let v = run(&["--scenario", "sway", "--in-process"]);
    assert_standing(&v);
    assert!(
        f(&v, "sway_amp_err_m") <= 0.005,
        "sway amplitude error {}",
        v["sway_amp_err_m"]
    );
    assert!(
        f(&v, "torso_rp_max_rad") <= 0.01,
        "torso roll/pitch {}",
        v["torso_rp_max_rad"]
    );
}

/// An IMU mounted 1° off in roll, with the robot's own configuration (the IMU alignment on,
/// the contact feet's references following their soles): while the robot stands, the
/// estimator measures on the soles the tilt the simulator gave the IMU, within 1 mrad, and the
/// sway then holds the true torso within its 0.01 rad (without the alignment the torso leans
/// by the mounting's 0.0175 rad; docs/draco3.md "IMU alignment").
#[test]
fn a_tilted_imu_is_measured_on_the_soles_by_the_alignment() {
    let tilt = 0.01745;
    let out = draco()
        .args(["sim", "--json", "--scenario", "sway", "--in-process"])
        .arg(format!("--imu-tilt={tilt}"))
        .output()
        .expect("draco sim");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let v: Value = serde_json::from_str(String::from_utf8_lossy(&out.stdout).trim())
        .unwrap_or_else(|e| panic!("no summary ({e}):\n{stderr}"));
    common::assert_unsaturated(&v);
    assert_standing(&v);
    assert!(
        f(&v, "torso_rp_max_rad") <= 0.01,
        "torso roll/pitch {}",
        v["torso_rp_max_rad"]
    );
    // "... mounting turned by roll R mrad, pitch P mrad": R is the tilt, in the estimator's sense
    let line = stderr
        .lines()
        .find(|l| l.contains("IMU aligned"))
        .unwrap_or_else(|| panic!("no alignment reported:\n{stderr}"));
    let roll: f64 = line
        .split("roll ")
        .nth(1)
        .and_then(|r| r.split(" mrad").next())
        .and_then(|r| r.trim().parse().ok())
        .unwrap_or_else(|| panic!("no roll in {line:?}"));
    assert!(
        (roll.abs() - tilt * 1e3).abs() < 1.0,
        "measured {roll} mrad against {} mrad",
        tilt * 1e3
    );
}

#[test]
fn squat_in_process() {
    let v = run(&["--scenario", "squat", "--in-process"]);
    assert_standing(&v);
    assert!(
        f(&v, "squat_range_m") >= 0.30,
        "squat range tracked {}",
        v["squat_range_m"]
    );
    assert!(
        f(&v, "base_z_rms_err_m") <= 0.005,
        "base height RMS error {}",
        v["base_z_rms_err_m"]
    );
}

#[test]
fn one_leg_in_process() {
    let v = run(&["--scenario", "one_leg", "--in-process"]);
    assert_standing(&v);
    // the right sole, asked for 0.10 m, stays within 5 mm of it for the whole 10 s hold
    assert!(
        f(&v, "hold_duration_s") >= 10.0 - 0.002,
        "hold {} s",
        v["hold_duration_s"]
    );
    for k in ["hold_height_min_m", "hold_height_max_m"] {
        assert!((f(&v, k) - 0.10).abs() <= 0.005, "{k} {}", v[k]);
    }
    // CoM against the WBC's reference over the whole sequence (shift, lift, hold, land, back)
    assert!(
        f(&v, "com_err_max_m") <= 0.01,
        "CoM error {}",
        v["com_err_max_m"]
    );
}

/// The DRACO_COMMAND payloads of a log, in order.
fn commands(path: &std::path::Path) -> Vec<Vec<u8>> {
    commands_before(path, None)
}

/// The DRACO_COMMAND payloads of a log published before its first message on `channel`.
fn commands_before(path: &std::path::Path, channel: Option<&str>) -> Vec<Vec<u8>> {
    lcm::log::LogReader::open(path)
        .unwrap()
        .take_while(|e| Some(e.channel.as_str()) != channel)
        .filter(|e| e.channel == "DRACO_COMMAND")
        .map(|e| e.data)
        .collect()
}

#[test]
fn lockstep_runs_are_deterministic() {
    let dir = scratch("determinism");
    let (a, b) = (dir.join("a.lcmlog"), dir.join("b.lcmlog"));
    for p in [&a, &b] {
        run(&[
            "--scenario",
            "balance",
            "--in-process",
            "--duration",
            "6",
            "--log",
            p.to_str().unwrap(),
        ]);
    }
    let (ca, cb) = (commands(&a), commands(&b));
    assert!(ca.len() > 5000, "{} commands", ca.len());
    assert_eq!(ca.len(), cb.len());
    let first_diff = ca.iter().zip(&cb).position(|(x, y)| x != y);
    assert_eq!(first_diff, None, "command streams differ");
}

/// `--pipeline` (Bullet steps while the stack computes, docs/architecture.md "Pipelined
/// runs") is a lockstep run whose commands act one step late: until the first simulator
/// control (the gantry's release, which a pipelined run also takes a step late) its commands
/// are those of `--actuation-delay-steps 1`, bit for bit; then it balances on its own.
#[test]
fn a_pipelined_run_is_a_run_with_one_step_of_actuation_delay() {
    let dir = scratch("pipeline");
    let (piped, delayed) = (dir.join("piped.lcmlog"), dir.join("delayed.lcmlog"));
    let mut summaries = Vec::new();
    for (log, flag) in [
        (&piped, "--pipeline"),
        (&delayed, "--actuation-delay-steps=1"),
    ] {
        let v = run(&[
            "--scenario",
            "balance",
            "--in-process",
            "--duration",
            "8",
            flag,
            "--log",
            log.to_str().unwrap(),
        ]);
        assert_standing(&v);
        assert_eq!(v["failed"], serde_json::json!([]), "{v}");
        summaries.push(v);
    }
    assert_eq!(summaries[0]["pipeline"]["enabled"], true);
    assert_eq!(summaries[0]["pipeline"]["actuation_delay_steps"], 1);
    assert_eq!(summaries[1]["pipeline"]["actuation_delay_steps"], 0);
    let (a, b) = (
        commands_before(&piped, Some("DRACO_SIM_CTRL")),
        commands(&delayed),
    );
    assert!(a.len() > 2000, "{} commands before the release", a.len());
    let first_diff = a.iter().zip(&b).position(|(x, y)| x != y);
    assert_eq!(
        first_diff, None,
        "the command streams differ before the release"
    );
    assert!(commands(&piped).len() > 7000);
}

#[test]
fn bad_push_argument_is_rejected() {
    let out = draco().args(["sim", "--push", "1,2,3"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("T,FX,FY,FZ,DURATION"));
}

#[test]
fn a_recording_that_cannot_be_written_fails_the_run() {
    // /dev/full takes the open and refuses every write (ENOSPC)
    let out = draco()
        .args([
            "sim",
            "--scenario",
            "balance",
            "--duration",
            "1",
            "--in-process",
        ])
        .args(["--log", "/dev/full", "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a lost recording passed: {err}");
    assert!(
        err.contains("/dev/full") && err.contains("could not be written"),
        "{err}"
    );
    assert!(
        out.stdout.is_empty(),
        "a summary was printed for a lost recording"
    );
}

#[test]
fn nan_commands_are_refused_while_the_ctrl_runs_and_killing_it_gives_damping() {
    use lcmtypes::draco::{bridge_status_t, command_t};
    if in_private_netns("nan_commands_are_refused_while_the_ctrl_runs_and_killing_it_gives_damping")
    {
        return;
    }
    let common::BridgeWatch {
        mut lcm,
        status,
        sensors,
        commands,
    } = common::watch_bridge();
    let spawn = |args: &[&str]| KillOnDrop(draco().args(args).spawn().unwrap());
    let _est = spawn(&["node", "estimator"]);
    let mut ctl = spawn(&["node", "ctrl"]);
    let _sim = spawn(&[
        "node",
        "sim",
        "--duration",
        "120",
        "--lockstep-timeout-ms",
        "20",
    ]);
    let running = initialize_until_running(&mut lcm, &status, &commands, "sim");
    // while the ctrl runs: NaN commands answering the current sample are refused, counted,
    // and the bridge keeps running the ctrl's own commands
    for _ in 0..5 {
        let s = sensors.borrow().last().cloned().unwrap();
        let mut bad = command_t {
            seq: s.seq,
            utime: s.utime,
            mode: command_t::MODE_JOINT_IMPEDANCE,
            ..Default::default()
        };
        bad.joint_mode = [command_t::MODE_JOINT_IMPEDANCE; 27];
        bad.tau_ff[3] = f64::NAN;
        lcm.publish("DRACO_COMMAND", &bad).unwrap();
        lcm.handle_timeout(50).unwrap();
    }
    let refused = wait_for(&mut lcm, &status, 30.0, |s| s.commands_rejected >= 1)
        .expect("NaN command not counted");
    assert_eq!(refused.mode, bridge_status_t::MODE_RUNNING, "{refused:?}");
    ctl.0.kill().unwrap();
    ctl.0.wait().unwrap();
    let (answered_utime, damp) = damping_after_last_command(&mut lcm, &status, &commands, &sensors);
    let dt_ms = (damp.utime - answered_utime) as f64 / 1000.0;
    println!(
        "damping {dt_ms:.1} ms of sim time after the last sample the ctrl answered; {} timeouts",
        damp.lockstep_timeouts
    );
    assert!(
        dt_ms <= 10.0,
        "damping came {dt_ms} ms (sim) after the last command"
    );
    assert!(damp.lockstep_timeouts > running.lockstep_timeouts);
}

#[test]
fn gravcomp_osc_in_process() {
    let v = run(&["--scenario", "gravcomp_osc", "--in-process"]);
    assert!(
        f(&v, "knee_gap_max_rad") <= 0.01,
        "knee gap {}",
        v["knee_gap_max_rad"]
    );
    assert!(
        f(&v, "foot_err_max_m") <= 0.001,
        "foot tracking error {}",
        v["foot_err_max_m"]
    );
}

#[test]
fn push_const_in_process() {
    let v = run(&["--scenario", "push_const", "--in-process"]);
    assert_standing(&v);
    // issue 18 §6: 60 N laterally and 45 N forward, each held 2 s from truth
    assert!(
        f(&v, "push_max_held_n") >= 60.0,
        "largest lateral push held {}",
        v["push_max_held_n"]
    );
    assert!(
        f(&v, "push_fwd_max_held_n") >= 45.0,
        "largest forward push held {}",
        v["push_fwd_max_held_n"]
    );
}

#[test]
fn push_impulse_in_process() {
    let v = run(&["--scenario", "push_impulse", "--in-process"]);
    assert_standing(&v);
    assert!(
        f(&v, "impulse_max_ns") >= 8.0,
        "largest impulse survived {}",
        v["impulse_max_ns"]
    );
}

/// Issue 19 §4: forward impulses of 10, 12, … 20 N s, 3 s apart, from wherever the last one
/// left the feet: each survived (from truth) with at most two recovery steps, and at least one
/// taken (the ankle alone falls at 15 N s: `push_impulse --push-axis forward
/// --no-capture-step`).
#[test]
fn push_step_in_process() {
    let v = run(&["--scenario", "push_step", "--in-process"]);
    assert_standing(&v);
    assert_eq!(v["push_axis"], "forward", "{v}");
    assert!(f(&v, "impulse_max_ns") >= 20.0, "{v}");
    assert!(f(&v, "recovery_steps") >= 1.0, "{v}");
    assert!(f(&v, "recovery_steps_max") <= 2.0, "{v}");
}

/// Issue 19 §4: a 20 N s forward impulse (0.1 s) the ankle cannot hold — standing on its
/// soles alone the robot falls — is caught by a capture step (docs/draco3.md "Push recovery by
/// stepping"): the robot lands a step, ends back in Balance, and no torque or joint left its
/// range. Both runs from simulator truth, the same push at the same time.
#[test]
fn a_forward_push_past_the_ankle_is_caught_by_a_capture_step() {
    let sim = |extra: &[&str]| -> Value {
        let out = draco()
            .args(["sim", "--json", "--scenario", "balance", "--in-process"])
            .args(["--duration", "10", "--push", "6,200,0,0,0.1"])
            .args(extra)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        serde_json::from_str(text.lines().last().unwrap()).unwrap()
    };
    let stepping = sim(&[]);
    assert_eq!(stepping["fell"], false, "{stepping}");
    assert!(f(&stepping, "touchdowns") >= 1.0, "{stepping}");
    assert_eq!(
        stepping["walk_finished"], true,
        "back in Balance: {stepping}"
    );
    assert!(f(&stepping, "tau_ratio_max") <= 1.0, "{stepping}");
    assert_eq!(f(&stepping, "q_range_samples"), 0.0, "{stepping}");
    let ankle = sim(&["--no-capture-step"]);
    assert_eq!(ankle["fell"], true, "{ankle}");
}

#[test]
fn a_fall_fails_the_run_and_names_itself() {
    // 300 N s sideways at 6 s, while balancing: far beyond the 8 N s the robot survives
    let out = draco()
        .args(["sim", "--json", "--scenario", "balance", "--in-process"])
        .args(["--duration", "9", "--push", "6,0,600,0,0.5"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    let text = String::from_utf8_lossy(&out.stdout);
    let v: Value = serde_json::from_str(text.lines().last().unwrap()).unwrap();
    assert_eq!(v["fell"], true, "{v}");
    assert_eq!(v["failed"][0], "fell", "{v}");
    assert!(stderr.contains("scenario balance failed: fell"), "{stderr}");
}

/// The controller and estimator keep the nominal model while the plant is heavier, its torso
/// CoM 2 cm forward, its set-points 2 ms late, its samples 1 ms late, its IMU tilted 1°, a knee
/// encoder mis-zeroed by 0.02 rad and its joints and soles with friction: balance still holds,
/// and the summary names the perturbed URDF the plant loaded.
#[test]
fn balance_holds_on_a_plant_that_is_not_the_model() {
    let dir = scratch("perturbed-plant");
    let log = dir.join("run.lcmlog");
    let v = run(&[
        "--scenario",
        "balance",
        "--in-process",
        "--log",
        log.to_str().unwrap(),
        "--plant-mass-scale",
        "1.1",
        "--plant-com-offset",
        "0.02,0,0",
        "--actuation-delay-steps",
        "2",
        "--sensor-delay-steps",
        "1",
        "--imu-tilt",
        "0.0175",
        "--encoder-offset",
        "l_knee_fe_jd=0.02",
        "--joint-friction",
        "2",
        "--friction",
        "0.6",
        "--noise-seed",
        "7",
    ]);
    assert_standing(&v);
    assert!(
        f(&v, "com_drift_m") <= 0.005,
        "CoM drift {}",
        v["com_drift_m"]
    );
    let urdf = v["plant"]["urdf"]
        .as_str()
        .expect("the perturbed URDF is named");
    assert_eq!(std::path::Path::new(urdf), log.with_extension("plant.urdf"));
    let plant = model::Model::from_urdf_file(urdf, model::BaseKind::Floating).unwrap();
    let mass = |m: &model::Model| m.bodies.iter().map(|b| b.inertia.mass).sum::<f64>();
    let nominal = model::Model::from_urdf_file(
        common::root().join("robots/draco3/draco3.urdf"),
        model::BaseKind::Floating,
    )
    .unwrap();
    assert!((mass(&plant) / mass(&nominal) - 1.1).abs() < 1e-9);
    assert_eq!(v["plant"]["actuation_delay_steps"], 2);
}

#[test]
fn a_perturbation_naming_what_the_robot_lacks_is_refused() {
    let out = draco()
        .args([
            "sim",
            "--in-process",
            "--duration",
            "0.1",
            "--encoder-offset",
            "l_knee=0.1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no joint l_knee"), "{stderr}");
}

/// Stands the robot up off the gantry (as processes), optionally starts a walk and waits for a
/// swing, then kills the ctrl: the bridge gives damping within the watchdog.
fn kill_the_ctrl_off_the_gantry(walking: bool, name: &str) {
    use ctrl::controller::StateId;
    use lcmtypes::draco::{bridge_status_t, wbc_t};
    if in_private_netns(name) {
        return;
    }
    let common::BridgeWatch {
        mut lcm,
        status,
        sensors,
        commands,
    } = common::watch_bridge();
    let wbc = collect::<wbc_t>(&mut lcm, "DRACO_WBC");
    let spawn = |args: &[&str]| KillOnDrop(draco().args(args).spawn().unwrap());
    let _est = spawn(&["node", "estimator"]);
    let _pln = spawn(&["node", "planner"]);
    let mut ctl = spawn(&["node", "ctrl"]);
    let _sim = spawn(&[
        "node",
        "sim",
        "--duration",
        "120",
        "--lockstep-timeout-ms",
        "20",
    ]);
    let init = initialize_until_running(&mut lcm, &status, &commands, "sim");
    let request =
        |args: &[&str]| assert!(draco().arg("cmd").args(args).status().unwrap().success());
    let state_is = |lcm: &mut lcm::Lcm, s: StateId, secs: f64| {
        wait_for(lcm, &wbc, secs, |w| StateId::try_from(w.state) == Ok(s))
            .unwrap_or_else(|| panic!("the ctrl never reached {s:?}"))
    };
    // Initialize lasts its 2 s joint move (sim time); then stand, leave the gantry, balance
    wait_for(&mut lcm, &wbc, 60.0, |w| w.utime > init.utime + 2_500_000).expect("the sim stopped");
    // the scenarios' sequence: the gantry lets go 0.3 s into Standup
    request(&["stand"]);
    let stand = state_is(&mut lcm, StateId::Standup, 60.0);
    wait_for(&mut lcm, &wbc, 60.0, |w| w.utime > stand.utime + 300_000).expect("the sim stopped");
    request(&["gantry-release"]);
    state_is(&mut lcm, StateId::Balance, 60.0);
    // 1.5 s (sim) standing on its own feet before walking or the kill
    let released = wbc.borrow().last().map_or(0, |w| w.utime);
    let standing = wait_for(&mut lcm, &wbc, 60.0, |w| w.utime > released + 1_500_000)
        .expect("the sim stopped");
    let at = if walking {
        request(&["walk", "--steps", "6", "--step-length", "0.1"]);
        state_is(&mut lcm, StateId::Swing, 60.0)
    } else {
        standing
    };
    assert_ne!(StateId::try_from(at.state), Ok(StateId::Damping), "{at:?}");
    let running = status.borrow().last().cloned().unwrap();
    assert_eq!(running.mode, bridge_status_t::MODE_RUNNING, "{running:?}");
    ctl.0.kill().unwrap();
    ctl.0.wait().unwrap();
    let (answered_utime, damp) = damping_after_last_command(&mut lcm, &status, &commands, &sensors);
    let dt_ms = (damp.utime - answered_utime) as f64 / 1000.0;
    println!(
        "killed in {:?} at t = {:.3} s: damping {dt_ms:.1} ms (sim) after the last answered sample",
        StateId::try_from(at.state),
        at.utime as f64 * 1e-6
    );
    assert!(
        dt_ms <= 10.0,
        "damping came {dt_ms} ms (sim) after the last command"
    );
}

#[test]
fn killing_the_ctrl_while_the_robot_stands_gives_damping() {
    kill_the_ctrl_off_the_gantry(
        false,
        "killing_the_ctrl_while_the_robot_stands_gives_damping",
    );
}

#[test]
fn killing_the_ctrl_mid_swing_gives_damping() {
    kill_the_ctrl_off_the_gantry(true, "killing_the_ctrl_mid_swing_gives_damping");
}

/// The left hand reaches 0.4 m ahead, 0.3 m left and 0.8 m up (stance frame) and holds it
/// within 3 cm on each axis for the whole hold, judged on the true hand; the stop brings it
/// back and the robot balances again, never saturating (`sim_summary`).
#[test]
fn reach_in_process() {
    let v = run(&["--scenario", "reach", "--in-process"]);
    assert_standing(&v);
    assert!(
        f(&v, "reach_hold_s") >= 1.5 - 0.002,
        "hold {}",
        v["reach_hold_s"]
    );
    for k in ["reach_err_x_m", "reach_err_y_m", "reach_err_z_m"] {
        assert!(f(&v, k) <= 0.03, "{k} {}", v[k]);
    }
    assert_eq!(v["reach_target_m"], serde_json::json!([0.4, 0.3, 0.8]));
    assert_eq!(v["reach_returned"], true, "{v}");
}
