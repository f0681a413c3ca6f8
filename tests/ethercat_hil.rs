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
        .args(["hw", "scan", "--veth", "--cycles", "10000", "--json"])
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
    let p = &v["period_us"];
    assert!(f(p, "p50") > 900.0 && f(p, "p50") < 1100.0, "period {p}");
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
