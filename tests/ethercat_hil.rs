//! The EtherCAT path on real sockets, inside a private network namespace: the master on one
//! end of a veth pair, the 27 software SubDevices on the other; then hardware in the loop,
//! the controller driving Bullet through `draco node hw` and the emulated boards, judged on
//! simulator truth with the sim issue's thresholds.

mod common;

use common::{draco, in_private_netns, num as f, sim_summary as run};

#[test]
fn veth_master_brings_27_subdevices_to_op_and_exchanges_10000_cycles() {
    if in_private_netns("veth_master_brings_27_subdevices_to_op_and_exchanges_10000_cycles") {
        return;
    }
    let out = draco()
        // the SubDevices are a thread of a user-space process: a loaded CI machine can stall
        // it past ethercrab's 30 ms, which silicon never does
        .args(["hw", "scan", "--veth", "--cycles", "10000", "--json"])
        .args(["--pdu-timeout-ms", "250"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_str(stdout.lines().last().unwrap()).unwrap();
    println!("{v}");
    assert_eq!(v["subdevices"], 27);
    assert_eq!(v["cycles"], 10000);
    assert_eq!(v["wkc_errors"], 0);
    // the cycle timing is reported, not asserted: it is wall time on a shared machine (CI
    // measured p50 1106.8 us while the HIL test ran beside it); it belongs to `draco hw scan`
    for k in ["period_us", "exchange_us", "wake_late_us"] {
        assert!(f(&v[k], "p50") > 0.0, "{k}: {v}");
    }
}

#[test]
fn hil_balance_and_sway_through_ethercat() {
    if in_private_netns("hil_balance_and_sway_through_ethercat") {
        return;
    }
    let v = run(&["--scenario", "balance", "--via-ethercat"]);
    assert_eq!(v["mode"], "processes via EtherCAT");
    assert_eq!(v["fell"], false, "{v}");
    assert!(f(&v, "knee_gap_max_rad") <= 0.01, "{v}");
    assert!(f(&v, "com_drift_m") <= 0.005, "{v}");
    let v = run(&["--scenario", "sway", "--via-ethercat"]);
    assert_eq!(v["fell"], false, "{v}");
    assert!(f(&v, "knee_gap_max_rad") <= 0.01, "{v}");
    assert!(f(&v, "sway_amp_err_m") <= 0.005, "{v}");
    assert!(f(&v, "torso_rp_max_rad") <= 0.02, "{v}");
}

#[test]
fn hil_killing_ctrl_trips_the_watchdog_and_estop_damps() {
    use common::{damping_after_last_command, initialize_until_running, wait_for, KillOnDrop};
    use lcmtypes::draco::bridge_status_t;
    if in_private_netns("hil_killing_ctrl_trips_the_watchdog_and_estop_damps") {
        return;
    }
    let common::BridgeWatch {
        mut lcm,
        status,
        sensors,
        commands,
    } = common::watch_bridge();
    let (m, d) = ("draco-ecat0", "draco-ecat1");
    let ip = |a: &[&str]| {
        assert!(std::process::Command::new("ip")
            .args(a)
            .status()
            .unwrap()
            .success())
    };
    ip(&["link", "add", m, "type", "veth", "peer", "name", d]);
    ip(&["link", "set", m, "up"]);
    ip(&["link", "set", d, "up"]);
    let ready = |args: &[&str], prefix: &str| {
        use std::io::BufRead;
        let mut c = draco()
            .args(args)
            .stdout(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        std::io::BufReader::new(c.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        assert!(line.starts_with(prefix), "{args:?}: {line}");
        KillOnDrop(c)
    };
    let spawn = |args: &[&str]| KillOnDrop(draco().args(args).spawn().unwrap());
    let _est = spawn(&["node", "estimator"]);
    let mut ctl = spawn(&["node", "ctrl"]);
    let _sim = ready(
        &["node", "sim", "--ethercat", d, "--duration", "120"],
        "sim:",
    );
    let _hw = ready(
        &[
            "node",
            "hw",
            "--iface",
            m,
            "--arm",
            "--lockstep-ms",
            "5",
            "--pdu-timeout-ms",
            "250",
        ],
        "hw: OP",
    );
    initialize_until_running(&mut lcm, &status, &commands, "hw");
    ctl.0.kill().unwrap();
    ctl.0.wait().unwrap();
    let (answered, damp) = damping_after_last_command(&mut lcm, &status, &commands, &sensors);
    // the controller's silence starts with the first sample it leaves unanswered
    let dt_ms = (damp.utime - (answered + 1000)) as f64 / 1000.0;
    println!(
        "watchdog: damping decided {dt_ms:.1} ms of bus time after the first unanswered sample"
    );
    assert!(
        dt_ms <= 5.0 + 1e-9,
        "damping {dt_ms} ms after the controller stopped"
    );
    assert!(damp.watchdog_trips >= 1);
    assert_ne!(damp.faults & bridge_status_t::FAULT_WATCHDOG, 0);
    // the trip holds: a new ctrl's fresh commands are damped until an explicit re-arm
    let _ctl = spawn(&["node", "ctrl"]);
    let t_trip = damp.utime;
    wait_for(&mut lcm, &commands, 60.0, |c| c.utime > t_trip).expect("the new ctrl never answered");
    let resumed = |s: &bridge_status_t| s.utime > t_trip && s.mode == bridge_status_t::MODE_RUNNING;
    assert!(
        wait_for(&mut lcm, &status, 2.0, resumed).is_none(),
        "the bridge resumed after a watchdog trip without a re-arm"
    );
    let t_new = commands.borrow().iter().map(|c| c.utime).max().unwrap();
    let held = status
        .borrow()
        .iter()
        .rev()
        .find(|s| s.utime >= t_new - 200_000)
        .cloned()
        .expect("a status while the new ctrl answered");
    assert_eq!(held.mode, bridge_status_t::MODE_DAMPING, "{held:?}");
    assert_ne!(held.faults & bridge_status_t::FAULT_WATCHDOG, 0);
    assert!(draco().args(["cmd", "arm"]).status().unwrap().success());
    wait_for(&mut lcm, &status, 30.0, resumed).expect("the re-armed bridge never ran the commands");
    // e-stop from DRACO_USER_CMD: damping (flagged), then off after estop_off_after_s
    assert!(draco().args(["cmd", "estop"]).status().unwrap().success());
    let e = wait_for(&mut lcm, &status, 30.0, |s| {
        s.faults & bridge_status_t::FAULT_ESTOP != 0
    })
    .expect("e-stop never reported");
    assert!(e.mode == bridge_status_t::MODE_DAMPING || e.mode == bridge_status_t::MODE_OFF);
    wait_for(&mut lcm, &status, 60.0, |s| {
        s.mode == bridge_status_t::MODE_OFF
    })
    .expect("never off after the e-stop");
}
