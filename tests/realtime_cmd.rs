//! A real-time stack of separate processes on UDP multicast, operated by `draco cmd` alone, as
//! a user at the robot would: initialize, stand, gantry release, balance, a push, a short walk.
//! Simulator truth says whether the robot stayed up. Alone in its test binary, so no other test
//! competes with its wall-clock deadlines.

mod common;

use common::{collect, draco, in_private_netns, wait_for, KillOnDrop};
use ctrl::controller::StateId;
use lcmtypes::draco::{sim_truth_t, wbc_t};
use std::process::Output;
use std::time::{Duration, Instant};

fn cmd(args: &[&str]) -> Output {
    draco().arg("cmd").args(args).output().unwrap()
}

/// `draco cmd ARGS`, which must be taken.
fn request(args: &[&str]) {
    let out = cmd(args);
    assert!(
        out.status.success(),
        "draco cmd {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Handles the bus for `secs` of wall time.
fn run_for(lcm: &mut lcm::Lcm, secs: f64) {
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs_f64(secs) {
        lcm.handle_timeout(10).unwrap();
    }
}

#[test]
fn a_realtime_stack_driven_by_draco_cmd_alone_stays_up() {
    if in_private_netns("a_realtime_stack_driven_by_draco_cmd_alone_stays_up") {
        return;
    }
    let mut lcm = lcm::Lcm::new(Some(
        "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304",
    ))
    .unwrap();
    let truth = collect::<sim_truth_t>(&mut lcm, "DRACO_SIM_TRUTH");
    let wbc = collect::<wbc_t>(&mut lcm, "DRACO_WBC");
    let spawn = |args: &[&str]| KillOnDrop(draco().args(args).spawn().unwrap());
    let _est = spawn(&["node", "estimator"]);
    let _pln = spawn(&["node", "planner"]);
    let _ctl = spawn(&["node", "ctrl"]);
    let _sim = spawn(&["node", "sim", "--realtime", "--duration", "60"]);
    // the ctrl answers once it is up
    let up = (0..60).any(|_| cmd(&["initialize", "--wait", "0.5"]).status.success());
    assert!(up, "the ctrl never took initialize");
    run_for(&mut lcm, 2.5);
    request(&["stand"]);
    run_for(&mut lcm, 0.3);
    request(&["gantry-release"]);
    let released = truth.borrow().last().map_or(0, |s| s.utime);
    let state_is = |lcm: &mut lcm::Lcm, s: StateId, secs: f64| {
        wait_for(lcm, &wbc, secs, |w| StateId::try_from(w.state) == Ok(s))
            .unwrap_or_else(|| panic!("the ctrl never reached {s:?}"))
    };
    state_is(&mut lcm, StateId::Balance, 10.0);
    run_for(&mut lcm, 1.0);
    request(&["balance"]);
    request(&["push", "--force", "0,30,0", "--push-duration", "0.5"]);
    run_for(&mut lcm, 2.5);
    request(&["walk", "--steps", "4", "--step-length", "0.1"]);
    state_is(&mut lcm, StateId::Swing, 10.0);
    let walking = wbc.borrow().last().map_or(0, |w| w.utime);
    wait_for(&mut lcm, &wbc, 30.0, |w| {
        w.utime > walking && StateId::try_from(w.state) == Ok(StateId::Balance)
    })
    .expect("the walk never ended in Balance");
    run_for(&mut lcm, 1.0);
    // from the release on: the torso above 0.45 m and tilted less than 0.6 rad, as the
    // scenarios judge a fall; the ctrl never in damping
    let after: Vec<sim_truth_t> = truth
        .borrow()
        .iter()
        .filter(|s| s.utime > released)
        .cloned()
        .collect();
    assert!(
        after.len() > 5000,
        "{} truth samples after the release",
        after.len()
    );
    let fell = after.iter().find(|s| {
        let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            s.base_quat[0],
            s.base_quat[1],
            s.base_quat[2],
            s.base_quat[3],
        ));
        let (roll, pitch, _) = q.euler_angles();
        s.base_pos[2] < 0.45 || roll.abs() > 0.6 || pitch.abs() > 0.6
    });
    assert!(
        fell.is_none(),
        "the robot fell at t = {:?}",
        fell.map(|s| s.utime)
    );
    let damped = wbc
        .borrow()
        .iter()
        .any(|w| StateId::try_from(w.state) == Ok(StateId::Damping));
    assert!(!damped, "the ctrl went to damping");
    let span = (after.last().unwrap().utime - after[0].utime) as f64 * 1e-6;
    println!(
        "stood, balanced, took a 30 N push and walked 4 steps: {span:.1} s simulated after the release"
    );
}
