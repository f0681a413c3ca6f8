//! Helpers for the end-to-end tests.
#![allow(dead_code)]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Root of the workspace.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The `draco` binary under test.
pub fn draco() -> Command {
    Command::new(env!("CARGO_BIN_EXE_draco"))
}

/// The `draco` binary under test at SCHED_FIFO `priority` (`chrt`; a real-time run).
pub fn draco_fifo(priority: u32) -> Command {
    let mut c = Command::new("chrt");
    c.args(["-f", &priority.to_string()])
        .arg(env!("CARGO_BIN_EXE_draco"));
    c
}

/// Copies the directory tree `from` to `to`.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let dst = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &dst);
        } else {
            std::fs::copy(e.path(), dst).unwrap();
        }
    }
}

/// A fresh scratch directory.
pub fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `draco ARGS --jobs 1 --shard I/2 --out DIR/shard-I` for both halves, as a Slurm
/// array's two tasks would; the two output directories.
pub fn two_shards(dir: &Path, args: &[&str]) -> [PathBuf; 2] {
    ["1", "2"].map(|i| {
        let out = dir.join(format!("shard-{i}"));
        let st = draco()
            .args(args)
            .args(["--jobs", "1", "--shard", &format!("{i}/2"), "--out"])
            .arg(&out)
            .status()
            .unwrap();
        assert!(st.success(), "draco {args:?} --shard {i}/2");
        out
    })
}

/// The Python of the test venv (`DRACO_PYTHON`, else `<workspace>/.venv/bin/python`).
pub fn python() -> PathBuf {
    if let Ok(p) = std::env::var("DRACO_PYTHON") {
        return PathBuf::from(p);
    }
    let p = root().join(".venv/bin/python");
    assert!(
        p.exists(),
        "test venv missing at {}: run scripts/setup.sh",
        p.display()
    );
    p
}

/// Run the named test of this binary again inside a private network namespace
/// (`unshare -n`, loopback up, multicast routed to it), so UDP multicast never leaves the
/// machine. The namespace also has its own PID namespace, so every process the test spawned
/// dies with it even when the test panics, and the whole run is killed after
/// `NETNS_DEADLINE`. Returns true in the parent (which has asserted the child passed); false
/// inside the namespace, where the caller does the real work.
pub fn in_private_netns(test_name: &str) -> bool {
    if std::env::var_os("DRACO_IN_NETNS").is_some() {
        return false;
    }
    let exe = std::env::current_exe().unwrap();
    let script = "ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo && exec \"$0\" \"$@\"";
    let mut child = Command::new("unshare")
        .args(["-n", "-p", "-f", "--kill-child", "sh", "-c", script])
        .arg(&exe)
        .args(["--exact", test_name, "--nocapture", "--test-threads=1"])
        .env("DRACO_IN_NETNS", "1")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("unshare (util-linux) and ip (iproute2) are needed; run as root");
    let drain = |r: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            buf
        })
    };
    let out = drain(child.stdout.take().map(|r| Box::new(r) as _));
    let err = drain(child.stderr.take().map(|r| Box::new(r) as _));
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t0.elapsed() > NETNS_DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.join().unwrap()),
        String::from_utf8_lossy(&err.join().unwrap())
    );
    println!("{text}");
    let status = status
        .unwrap_or_else(|| panic!("{test_name} in private netns killed after {NETNS_DEADLINE:?}"));
    assert!(status.success(), "test in private netns failed");
    assert!(
        text.contains("1 passed"),
        "the test did not run inside the namespace"
    );
    true
}

/// Longest a namespaced test may run before it is killed and fails.
pub const NETNS_DEADLINE: Duration = Duration::from_secs(600);

/// A child process killed (and reaped) when dropped, so a failing test leaves nothing running.
pub struct KillOnDrop(pub std::process::Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Runs `draco sim --json ARGS` and returns its summary (the last stdout line).
pub fn sim_summary(args: &[&str]) -> serde_json::Value {
    let run = sim_outcome(args);
    assert!(run.passed, "draco sim {args:?} failed:\n{}", run.stderr);
    assert_unsaturated(&run.summary);
    run.summary
}

/// How a `draco sim --json` run ended.
pub struct SimOutcome {
    /// Whether it exited 0.
    pub passed: bool,
    /// Its summary (the last stdout line; a run that fails a check still prints one).
    pub summary: serde_json::Value,
    pub stderr: String,
}

/// Runs `draco sim --json ARGS`.
pub fn sim_outcome(args: &[&str]) -> SimOutcome {
    let out = draco()
        .args(["sim", "--json"])
        .args(args)
        .output()
        .expect("draco sim");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(line)
        .unwrap_or_else(|e| panic!("draco sim {args:?}: summary {line:?}: {e}\n{stderr}"));
    println!("{v}");
    SimOutcome {
        passed: out.status.success(),
        summary: v,
        stderr,
    }
}

/// No actuator asked for more than its torque limit and no joint left its range, measured
/// before the plant's clamp (src/saturation.rs), in every scenario.
pub fn assert_unsaturated(v: &serde_json::Value) {
    assert!(num(v, "tau_ratio_max") <= 1.0, "torque saturation: {v}");
    assert_eq!(
        v["tau_clamped_samples"].as_u64(),
        Some(0),
        "clamped torques: {v}"
    );
    assert_eq!(
        v["q_range_samples"].as_u64(),
        Some(0),
        "joint beyond its range: {v}"
    );
}

/// Number `k` of a summary, or a panic naming it.
pub fn num(v: &serde_json::Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("summary lacks {k}: {v}"))
}

/// Waits (up to `secs` of wall time) for a message on `channel` satisfying `pred`.
pub fn wait_for<T: lcmtypes::Message + Clone + 'static>(
    lcm: &mut lcm::Lcm,
    inbox: &std::rc::Rc<std::cell::RefCell<Vec<T>>>,
    secs: f64,
    pred: impl Fn(&T) -> bool,
) -> Option<T> {
    let t0 = std::time::Instant::now();
    while t0.elapsed().as_secs_f64() < secs {
        lcm.handle_timeout(20).unwrap();
        if let Some(m) = inbox.borrow().iter().find(|m| pred(m)).cloned() {
            return Some(m);
        }
    }
    None
}

/// Collects every message on `ch`.
pub fn collect<T: lcmtypes::Message + 'static>(
    lcm: &mut lcm::Lcm,
    ch: &str,
) -> std::rc::Rc<std::cell::RefCell<Vec<T>>> {
    let v = std::rc::Rc::new(std::cell::RefCell::new(Vec::new()));
    let w = v.clone();
    lcm.subscribe::<T, _>(ch, 1000, move |_, m| w.borrow_mut().push(m))
        .unwrap();
    v
}

/// Waits for the ctrl's first command, then repeats Initialize until a DRACO_BRIDGE_STATUS
/// from `bridge` reports RUNNING; returns that status.
pub fn initialize_until_running(
    lcm: &mut lcm::Lcm,
    status: &std::rc::Rc<std::cell::RefCell<Vec<lcmtypes::draco::bridge_status_t>>>,
    commands: &std::rc::Rc<std::cell::RefCell<Vec<lcmtypes::draco::command_t>>>,
    bridge: &str,
) -> lcmtypes::draco::bridge_status_t {
    use lcmtypes::draco::bridge_status_t;
    // the ctrl answers the bridge before it is told anything; on a loaded machine that can
    // take a while, so wait for it, and repeat Initialize until the bridge runs
    wait_for(lcm, commands, 60.0, |_| true).expect("the ctrl never answered");
    for _ in 0..30 {
        assert!(draco()
            .args(["cmd", "initialize"])
            .status()
            .unwrap()
            .success());
        if let Some(s) = wait_for(lcm, status, 3.0, |s| {
            s.bridge == bridge && s.mode == bridge_status_t::MODE_RUNNING
        }) {
            return s;
        }
    }
    panic!("the {bridge} bridge never ran the controller's commands");
}

/// After the ctrl was killed: takes in everything for 1.5 s, then returns the utime of the
/// last sample the ctrl answered and the first damping status after it.
pub fn damping_after_last_command(
    lcm: &mut lcm::Lcm,
    status: &std::rc::Rc<std::cell::RefCell<Vec<lcmtypes::draco::bridge_status_t>>>,
    commands: &std::rc::Rc<std::cell::RefCell<Vec<lcmtypes::draco::command_t>>>,
    sensors: &std::rc::Rc<std::cell::RefCell<Vec<lcmtypes::draco::sensors_t>>>,
) -> (i64, lcmtypes::draco::bridge_status_t) {
    let t0 = Instant::now();
    while t0.elapsed().as_secs_f64() < 1.5 {
        lcm.handle_timeout(20).unwrap();
    }
    let last = commands.borrow().iter().map(|c| c.seq).max().unwrap();
    let answered = sensors
        .borrow()
        .iter()
        .find(|s| s.seq == last)
        .expect("the sample the ctrl last answered")
        .utime;
    let damp = status
        .borrow()
        .iter()
        .filter(|s| s.mode == lcmtypes::draco::bridge_status_t::MODE_DAMPING && s.utime > answered)
        .min_by_key(|s| s.utime)
        .cloned()
        .expect("no damping after the ctrl died");
    (answered, damp)
}

/// The channels a safety test watches, each collected from a UDP subscriber with a 4 MiB
/// socket buffer (every command must be seen to find the last one).
pub struct BridgeWatch {
    /// The bus.
    pub lcm: lcm::Lcm,
    /// DRACO_BRIDGE_STATUS.
    pub status: std::rc::Rc<std::cell::RefCell<Vec<lcmtypes::draco::bridge_status_t>>>,
    /// DRACO_SENSORS.
    pub sensors: std::rc::Rc<std::cell::RefCell<Vec<lcmtypes::draco::sensors_t>>>,
    /// DRACO_COMMAND.
    pub commands: std::rc::Rc<std::cell::RefCell<Vec<lcmtypes::draco::command_t>>>,
}

/// Subscribes to the bridge's status, samples and commands on the default UDP bus.
pub fn watch_bridge() -> BridgeWatch {
    let mut lcm = lcm::Lcm::new(Some(
        "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304",
    ))
    .unwrap();
    BridgeWatch {
        status: collect(&mut lcm, "DRACO_BRIDGE_STATUS"),
        sensors: collect(&mut lcm, "DRACO_SENSORS"),
        commands: collect(&mut lcm, "DRACO_COMMAND"),
        lcm,
    }
}

/// The keys a bring-up report's failed step failed on.
pub fn failed_keys(report: &serde_json::Value) -> Vec<String> {
    report["failed"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|k| k.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

/// Whether every step of a bring-up report after `step` is "not run" (the run stopped there).
pub fn stopped_after(report: &serde_json::Value, step: &str) -> bool {
    report["steps"]
        .as_array()
        .unwrap()
        .iter()
        .skip_while(|s| s["name"] != step)
        .skip(1)
        .all(|s| s["outcome"] == "not run")
}

/// The bring-up faults of a board's motor, each with the step and the gate that catch it, the
/// same on `sim` and `hil`: a motor that gives half the torque its board reports (the hip's
/// gravity load in its excursion shows it, against the model's `M(q) q̈ + g(q)`), and a hot
/// winding.
pub const MOTOR_FAULTS: [(&str, &str, &str); 2] = [
    (
        "torque_constant:L_Hip_FE=0.5",
        "joints",
        "torque_residual_rms_nm[L_Hip_FE]",
    ),
    (
        "overheat:R_Elbow=85",
        "joints",
        "hottest_winding_c[R_Elbow]",
    ),
];

/// The rerun CLI of the test venv (rerun-sdk's).
pub fn rerun_cli() -> PathBuf {
    python().parent().unwrap().join("rerun")
}

/// `tests/python/rrd_check.py` on `files`: each file's rows per entity, the joint names on
/// /joints/q, the CoM and foot-force checks from `from_s` s on (rerun-sdk and Pinocchio).
pub fn read_back(files: &[&Path], from_s: f64) -> serde_json::Value {
    let out = std::process::Command::new(python())
        .arg(root().join("tests/python/rrd_check.py"))
        .arg(root().join("robots/draco3/draco3.urdf"))
        .arg(from_s.to_string())
        .args(files)
        .output()
        .expect("python");
    assert!(
        out.status.success(),
        "rrd_check.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("rrd_check.py JSON")
}

/// The strings of the JSON array `v`, sorted (panics on anything else).
pub fn sorted_strings(v: &serde_json::Value) -> Vec<String> {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    let mut s: Vec<String> = a.iter().map(|n| n.as_str().unwrap().to_string()).collect();
    s.sort();
    s
}

/// Asserts that the command whose output is `out` succeeded, showing its stderr otherwise.
pub fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The in-process real-time factor below which this machine cannot run the wall-clock tests
/// (the 1 kHz real-time loop, the bring-up's bus timing against the 1 ms cycle): as processes
/// with a bus between them the stack costs more than in one process. Measured on a 2 GHz
/// two-core VM: the 3 s `balance` of [`keeps_real_time`] at 1.26× real time, and there the HIL
/// loop paced at 1 kHz kept a 1.8 ms median period, missed 70 % of its deadlines and fell.
pub const REAL_TIME_RTF_MIN: f64 = 1.5;

/// Whether this machine keeps real time for the wall-clock tests: a 3 s in-process `balance`
/// runs at [`REAL_TIME_RTF_MIN`] × real time or faster. Prints the measurement when it does not,
/// so a skipped test says why.
pub fn keeps_real_time(test_name: &str) -> bool {
    let out = draco()
        .args(["sim", "--scenario", "balance", "--in-process", "--json"])
        .args(["--duration", "3"])
        .output()
        .expect("draco sim");
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value =
        serde_json::from_str(text.lines().last().unwrap_or("null")).unwrap_or_default();
    let rtf = v["rtf"].as_f64().unwrap_or_else(|| {
        panic!(
            "no rtf in the summary: {text}\n{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    let keeps = rtf >= REAL_TIME_RTF_MIN;
    if !keeps {
        println!(
            "{test_name}: SKIPPED, this machine runs the stack at {rtf:.2}× real time in one \
             process (< {REAL_TIME_RTF_MIN}): it cannot keep a 1 kHz wall-clock loop"
        );
    }
    keeps
}
