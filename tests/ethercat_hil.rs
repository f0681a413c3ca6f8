//! The EtherCAT path on real sockets, inside a private network namespace: the master on one
//! end of a veth pair, the 27 software SubDevices on the other; then hardware in the loop,
//! the controller driving Bullet through `draco node hw` and the emulated boards, judged on
//! simulator truth with the sim issue's thresholds.

mod common;

use common::{draco, in_private_netns, num as f, sim_summary as run};

/// The runs of this file one at a time: the real-time run puts a stack at SCHED_FIFO, which on
/// two cores starves any stack beside it (a lockstep HIL run beside it hung in CI), and the
/// real-time run must not share its cores either.
static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn veth_master_brings_27_subdevices_to_op_and_exchanges_10000_cycles() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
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
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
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

/// The HIL stack as processes on a veth pair made here: estimator, ctrl, the sim serving the
/// software SubDevices, and the hw node (in lockstep when `lockstep_ms` is given, else paced on
/// the wall clock, every process at SCHED_FIFO 10 and the boards latched, as `draco sim
/// --realtime` runs them). Each is killed when dropped.
struct HilStack {
    _estimator: common::KillOnDrop,
    ctrl: common::KillOnDrop,
    _sim: common::KillOnDrop,
    _hw: common::KillOnDrop,
}

fn hil_stack(lockstep_ms: Option<&str>) -> HilStack {
    use common::KillOnDrop;
    let (m, d) = ("draco-ecat0", "draco-ecat1");
    let ip = |a: &[&str]| {
        assert!(std::process::Command::new("ip")
            .args(a)
            .status()
            .unwrap()
            .success())
    };
    // (a run before this one in the namespace may have made the pair)
    let _ = std::process::Command::new("ip")
        .args(["link", "del", m])
        .stderr(std::process::Stdio::null())
        .status();
    ip(&["link", "add", m, "type", "veth", "peer", "name", d]);
    ip(&["link", "set", m, "up"]);
    ip(&["link", "set", d, "up"]);
    let realtime = lockstep_ms.is_none();
    let draco = || {
        if realtime {
            common::draco_fifo(10)
        } else {
            draco()
        }
    };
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
    let estimator = spawn(&["node", "estimator"]);
    let ctrl = spawn(&["node", "ctrl"]);
    let mut sim_args = vec!["node", "sim", "--ethercat", d, "--duration", "120"];
    if realtime {
        sim_args.push("--latched");
    }
    let sim = ready(&sim_args, "sim:");
    let mut hw_args = vec![
        "node",
        "hw",
        "--iface",
        m,
        "--arm",
        "--pdu-timeout-ms",
        "250",
    ];
    if let Some(ms) = lockstep_ms {
        hw_args.extend(["--lockstep-ms", ms]);
    }
    let hw = ready(&hw_args, "hw: OP");
    HilStack {
        _estimator: estimator,
        ctrl,
        _sim: sim,
        _hw: hw,
    }
}

/// Kills the stack's ctrl once it runs; returns how long after the last sample it answered the
/// bridge decided damping (ms of the bridge's time) and that decision.
fn kill_the_ctrl(
    w: &mut common::BridgeWatch,
    stack: &mut HilStack,
) -> (f64, lcmtypes::draco::bridge_status_t) {
    use common::{damping_after_last_command, initialize_until_running};
    initialize_until_running(&mut w.lcm, &w.status, &w.commands, "hw");
    stack.ctrl.0.kill().unwrap();
    stack.ctrl.0.wait().unwrap();
    let (answered, damp) =
        damping_after_last_command(&mut w.lcm, &w.status, &w.commands, &w.sensors);
    ((damp.utime - answered) as f64 / 1000.0, damp)
}

#[test]
fn hil_killing_ctrl_trips_the_watchdog_and_estop_damps() {
    use common::wait_for;
    use lcmtypes::draco::bridge_status_t;
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if in_private_netns("hil_killing_ctrl_trips_the_watchdog_and_estop_damps") {
        return;
    }
    let mut w = common::watch_bridge();
    let mut stack = hil_stack(Some("5"));
    let (after_answered_ms, damp) = kill_the_ctrl(&mut w, &mut stack);
    // the controller's silence starts with the first sample it leaves unanswered
    let dt_ms = after_answered_ms - 1.0;
    println!(
        "watchdog: damping decided {dt_ms:.1} ms of bus time after the first unanswered sample"
    );
    assert!(
        dt_ms <= 5.0 + 1e-9,
        "damping {dt_ms} ms after the controller stopped"
    );
    assert!(damp.watchdog_trips >= 1);
    assert_ne!(damp.faults & bridge_status_t::FAULT_WATCHDOG, 0);
    let common::BridgeWatch {
        mut lcm,
        status,
        commands,
        ..
    } = w;
    // the trip holds: a new ctrl's fresh commands are damped until an explicit re-arm
    let _ctl = common::KillOnDrop(draco().args(["node", "ctrl"]).spawn().unwrap());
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
    assert!(held.fault_text.starts_with("watchdog"), "{held:?}");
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

#[test]
fn hil_in_real_time_balances_and_its_watchdog_counts_wall_time() {
    use lcmtypes::draco::bridge_status_t;
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    if !common::keeps_real_time("hil_in_real_time_balances_and_its_watchdog_counts_wall_time")
        || in_private_netns("hil_in_real_time_balances_and_its_watchdog_counts_wall_time")
    {
        return;
    }
    // 10 s of balance after the 5 s of initialize, stand-up and settling, paced at 1 kHz
    let v = balance_in_real_time();
    println!("{}", v["deadlines"]);
    assert_eq!(v["mode"], "processes via EtherCAT, real time");
    assert_eq!(v["fell"], false, "{v}");
    assert!(f(&v, "knee_gap_max_rad") <= 0.01, "{v}");
    assert_eq!(v["bridge_watchdog_trips"], 0, "{v}");
    let samples = v["deadlines"]["samples"].as_f64().unwrap();
    assert!(samples >= 14_000.0, "{}", v["deadlines"]);
    // the ctrl killed: damping within the 5 ms watchdog, counted on the wall clock, decided
    // at the first 1 ms cycle past it
    let mut w = common::watch_bridge();
    let mut stack = hil_stack(None);
    let (dt_ms, damp) = kill_the_ctrl(&mut w, &mut stack);
    println!(
        "real time: damping decided {dt_ms:.2} ms of wall time after the last answered sample"
    );
    // (the two stamps are whole µs of the bridge's clock: past 5 ms can read 5.000)
    assert!(
        dt_ms >= watchdog_ms() - 0.002,
        "damping {dt_ms} ms: before the watchdog ran out"
    );
    assert!(
        dt_ms <= watchdog_ms() + 1.0 + 0.5,
        "damping {dt_ms} ms after the last answered sample"
    );
    assert_ne!(damp.faults & bridge_status_t::FAULT_WATCHDOG, 0);
}

/// Runs in which the machine itself stalled past the watchdog and the run failed, before one
/// ran without: on the two-core VM of CI, 1 run in 8 with a log being written (a 14 ms
/// stall), none in 8 without.
const MACHINE_STALL_RETRIES: usize = 3;

/// The bridge's watchdog [ms], from the robot's bus description (`watchdog_ms`).
fn watchdog_ms() -> f64 {
    let toml = common::root().join("robots/draco3/ethercat.toml");
    hw_bridge::BusConfig::load(toml).unwrap().watchdog_ms
}

/// A stall of the machine past the watchdog is taken for a trip's cause when it began before
/// the observer received the watchdog's fault and ended at most this long before it. The bridge trips at
/// the first cycle past the stall and publishes its status at once, so milliseconds; a second
/// is generous, and a stall during stand-up or shutdown is not taken for the cause. A stall of
/// the CPU running the controller can end after the fault is seen: the bridge on the other CPU
/// trips while it lasts (measured: a 5.2 ms stall that ended 2 ms after).
const STALL_BEFORE_FAULT_S: f64 = 1.0;

/// A hiccup of the machine (a probe's wake later than half the watchdog) is taken for a trip's
/// cause when it began before the fault was seen and ended at most this long before: the
/// watchdog's 5 ms and the observer's own delay (it runs under time sharing).
const HICCUP_BEFORE_FAULT_S: f64 = 0.05;

/// `balance` for 15 s in real time via EtherCAT, which must pass every check, unless the
/// watchdog tripped on a stall that is not the stack's: the machine probe
/// (src/cli/sim/machine_probe.rs) saw a CPU of the machine itself stall for half the bridge's
/// watchdog or more just before (the stack needs about one of the two CPUs; losing one for
/// that long leaves it behind by as much), or the bridge's own cycle that tripped came longer than the watchdog after the one
/// before, so that no answer, however quick, could have kept it (the bus exchange with the
/// simulated SubDevices, a user-space process here and hardware on the robot, had stalled). Then the run
/// may fail, but only by that trip (damping, named in the summary), and it is run again, at
/// most [`MACHINE_STALL_RETRIES`] times.
fn balance_in_real_time() -> serde_json::Value {
    let args = [
        "--scenario",
        "balance",
        "--via-ethercat",
        "--realtime",
        "--duration",
        "15",
    ];
    for attempt in 1..=MACHINE_STALL_RETRIES + 1 {
        let run = common::sim_outcome(&args);
        let v = run.summary;
        if run.passed {
            common::assert_unsaturated(&v);
            return v;
        }
        let failed = format!("draco sim {args:?} failed:\n{v}\n{}", run.stderr);
        assert!(v["bridge_watchdog_trips"].as_i64() >= Some(1), "{failed}");
        let seen = v["bridge_first_fault"]["seen_at_s"]
            .as_f64()
            .expect(&failed);
        // a stall's `at_s` is the late wake that ended it: it began `late_ms` before
        let began_before = |list: &str, window: f64| {
            v["machine"][list]
                .as_array()
                .expect("machine probe")
                .iter()
                .filter_map(|s| Some((s["at_s"].as_f64()?, s["late_ms"].as_f64()? * 1e-3)))
                .find(|&(end, late)| end - late <= seen && end >= seen - window)
                .map(|(end, _)| end)
        };
        let stalled = began_before("first_stalls", STALL_BEFORE_FAULT_S)
            .or_else(|| began_before("first_hiccups", HICCUP_BEFORE_FAULT_S));
        let cycle = v["bridge_first_fault"]["cycles"].as_i64().expect(&failed);
        let bridge_late = v["deadlines"]["periods_over_watchdog"]
            .as_array()
            .expect("deadlines")
            .iter()
            .any(|p| p["seq"] == cycle && p["period_us"].as_f64() > Some(watchdog_ms() * 1e3));
        assert!(
            stalled.is_some() || bridge_late,
            "neither the machine nor the bridge's own cycle stalled before the trip: {failed}"
        );
        println!(
            "attempt {attempt}: the watchdog's fault (cycle {cycle}) was seen at {seen:.3} s \
             after a stall of the machine at {stalled:?} s or of the bridge's own cycle \
             ({bridge_late}); the run failed: again"
        );
    }
    panic!(
        "the machine stalled past the watchdog in each of {} runs",
        MACHINE_STALL_RETRIES + 1
    );
}
