//! The rerun visualisation end to end: a short `balance` run, as separate processes (the viz
//! node on UDP inside a private network namespace) and in process, writes an `.rrd` and an `.lcmlog`;
//! `draco log to-rrd` converts the log; rerun-sdk 0.36.3 (Python, the test venv) reads both
//! files back and `rerun rrd verify` checks them.

mod common;

use common::{
    draco, in_private_netns, num as f, read_back, rerun_cli, scratch, sim_summary, sorted_strings,
};

#[test]
fn balance_rrd_live_and_converted_read_back() {
    if in_private_netns("balance_rrd_live_and_converted_read_back") {
        return;
    }
    live_and_converted_agree("viz-rrd", &[]);
}

/// In process the `.lcmlog` and the `.rrd` are written on the recorder thread, behind a queue:
/// both must still hold every message (the converted log's rows equal the live recording's).
#[test]
fn in_process_recording_thread_loses_nothing() {
    live_and_converted_agree("viz-rrd-inproc", &["--in-process"]);
}

/// A `balance` run writing `live.rrd` and `run.lcmlog`; the log converted by `draco log
/// to-rrd`; both files verified by the rerun CLI and read back by rerun-sdk.
fn live_and_converted_agree(tag: &str, mode: &[&str]) {
    let dir = scratch(tag);
    let (live, log, conv) = (
        dir.join("live.rrd"),
        dir.join("run.lcmlog"),
        dir.join("converted.rrd"),
    );
    let v = sim_summary(
        &[
            "--scenario",
            "balance",
            "--duration",
            "8",
            "--rrd",
            live.to_str().unwrap(),
            "--log",
            log.to_str().unwrap(),
        ]
        .iter()
        .chain(mode)
        .copied()
        .collect::<Vec<_>>(),
    );
    assert_eq!(v["fell"], false, "{v}");
    assert!(f(&v, "com_drift_m") <= 0.005, "{v}");
    let st = draco()
        .args(["log", "to-rrd"])
        .args([&log, &conv])
        .status()
        .unwrap();
    assert!(st.success(), "draco log to-rrd failed");
    if mode.contains(&"--in-process") {
        // on memq every step's DRACO_SENSORS reaches the recorder (steps 0..=N)
        let info = draco().args(["log", "info"]).arg(&log).output().unwrap();
        let info = String::from_utf8_lossy(&info.stdout);
        let n: u64 = info
            .lines()
            .find_map(|l| l.strip_prefix("DRACO_SENSORS "))
            .and_then(|l| l.split_whitespace().next()?.parse().ok())
            .unwrap_or_else(|| panic!("no DRACO_SENSORS in draco log info:\n{info}"));
        let steps = (f(&v, "sim_time_s") * 1000.0).round() as u64;
        assert_eq!(n, steps + 1, "the recording lost DRACO_SENSORS messages");
    }
    let verify = std::process::Command::new(rerun_cli())
        .args(["rrd", "verify"])
        .args([&live, &conv])
        .output()
        .expect("rerun CLI from rerun-sdk");
    assert!(
        verify.status.success(),
        "rerun rrd verify:\n{}{}",
        String::from_utf8_lossy(&verify.stdout),
        String::from_utf8_lossy(&verify.stderr)
    );

    // balance starts at 5 s (after Initialize, Standup and settling)
    let r = read_back(&[&live, &conv], 5.5);
    let files = &r["files"];
    let (a, b) = (
        &files[live.to_str().unwrap()],
        &files[conv.to_str().unwrap()],
    );
    for (name, x) in [("live", a), ("converted", b)] {
        let ours = sorted_strings(&x["joint_names"]);
        assert_eq!(ours.len(), 27, "{name}: {ours:?}");
        assert_eq!(
            ours,
            sorted_strings(&r["urdf_joints"]),
            "{name}: joint names differ from the URDF's"
        );
        let com = f(x, "com_z_err_max_m");
        assert!(f(x, "com_samples") > 5000.0, "{name}: {x}");
        assert!(com <= 0.02, "{name}: CoM height error {com}");
        let (sum, mg) = (f(x, "foot_force_sum_mean_n"), f(&r, "mg_n"));
        assert!(f(x, "foot_force_samples") > 1000.0, "{name}: {x}");
        assert!(
            (sum - mg).abs() <= 0.05 * mg,
            "{name}: foot forces {sum} N vs m g {mg} N"
        );
        println!("{name}: CoM z error {com:.4} m, foot forces {sum:.1} N (m g {mg:.1} N)");
    }
    assert_eq!(a["rows"], b["rows"], "live and converted rows differ");
    assert_eq!(a["static_rows"], b["static_rows"]);
    let rows = a["rows"].as_object().unwrap();
    for e in [
        "/joints/q",
        "/joints/tau",
        "/series/com/truth",
        "/series/icp/des",
        "/transforms/estimated",
        "/transforms/truth",
        "/world/contacts/truth",
        "/world/support_polygon",
        "/log/state",
    ] {
        assert!(rows.contains_key(e), "{e} missing: {rows:?}");
    }
    println!("{} entities, rows: {rows:?}", rows.len());
}

/// Sends SIGNAL to a child (through kill(1), to stay free of libc bindings).
fn signal(child: &std::process::Child, sig: &str) {
    let st = std::process::Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

#[test]
fn connect_streams_to_a_rerun_grpc_server() {
    use std::io::BufRead;
    if in_private_netns("connect_streams_to_a_rerun_grpc_server") {
        return;
    }
    let dir = scratch("viz-grpc");
    let (log, got, conv) = (
        dir.join("short.lcmlog"),
        dir.join("grpc.rrd"),
        dir.join("converted.rrd"),
    );
    let st = draco()
        .args([
            "sim",
            "--scenario",
            "balance",
            "--duration",
            "3",
            "--in-process",
            "--log",
        ])
        .arg(&log)
        .output()
        .unwrap();
    assert!(st.status.success());
    // a rerun gRPC server (the pip wheel's) saving what it receives, as a viewer elsewhere would
    let server_log = std::fs::File::create(dir.join("server.log")).unwrap();
    let server = std::process::Command::new(rerun_cli())
        .args(["--serve-grpc", "--port", "9877", "--save"])
        .arg(&got)
        .stdout(server_log.try_clone().unwrap())
        .stderr(server_log)
        .spawn()
        .unwrap();
    let server = common::KillOnDrop(server);
    let t0 = std::time::Instant::now();
    while !std::fs::read_to_string(dir.join("server.log"))
        .unwrap_or_default()
        .contains("Listening for gRPC")
    {
        assert!(
            t0.elapsed().as_secs() < 60,
            "the rerun server did not start"
        );
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let mut viz = draco()
        .args([
            "node",
            "viz",
            "--connect",
            "rerun+http://127.0.0.1:9877/proxy",
        ])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut line = String::new();
    std::io::BufReader::new(viz.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert_eq!(line.trim(), "viz: ready");
    let play = std::process::Command::new("lcm-logplayer")
        .args(["-s", "1.0"])
        .arg(&log)
        .output()
        .expect("lcm-logplayer (liblcm-bin)");
    assert!(play.status.success());
    std::thread::sleep(std::time::Duration::from_millis(500));
    signal(&viz, "-TERM");
    assert!(viz.wait().unwrap().success(), "the viz node failed");
    std::thread::sleep(std::time::Duration::from_millis(500));
    signal(&server.0, "-INT");
    let mut server = server;
    let t0 = std::time::Instant::now();
    while server.0.try_wait().unwrap().is_none() {
        assert!(t0.elapsed().as_secs() < 30, "the rerun server did not stop");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let st = draco()
        .args(["log", "to-rrd"])
        .args([&log, &conv])
        .status()
        .unwrap();
    assert!(st.success());
    let r = read_back(&[&got, &conv], 0.0);
    let (a, b) = (
        &r["files"][got.to_str().unwrap()],
        &r["files"][conv.to_str().unwrap()],
    );
    assert!(
        a["rows"].as_object().is_some_and(|m| m.len() > 40),
        "little arrived over gRPC: {a}"
    );
    assert_eq!(a["rows"], b["rows"], "gRPC and converted rows differ");
    assert!(f(a, "com_z_err_max_m") <= 0.02);
}
