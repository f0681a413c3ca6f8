//! `draco cmd` against live nodes as processes on UDP multicast (in a private network
//! namespace): a behaviour request hears the answer of the node that takes it, and a refusal
//! says why and what to send first, with a non-zero exit.

mod common;

use common::{draco, in_private_netns, KillOnDrop};
use std::process::Output;

fn cmd(args: &[&str]) -> Output {
    draco().arg("cmd").args(args).output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Sends `args` until the node answers (it may still be starting): the first answered output.
fn answered(args: &[&str]) -> Output {
    for _ in 0..60 {
        let out = cmd(&[args, &["--wait", "0.5"]].concat());
        if !text(&out.stderr).contains("no answer from the") {
            return out;
        }
    }
    panic!("no node answered draco cmd {}", args.join(" "));
}

#[test]
fn draco_cmd_hears_why_a_request_is_refused() {
    if in_private_netns("draco_cmd_hears_why_a_request_is_refused") {
        return;
    }
    // nobody listens: the request fails and names who should have answered
    let out = cmd(&["stand", "--wait", "0.3"]);
    assert!(!out.status.success());
    assert!(
        text(&out.stderr).contains("no answer from the ctrl"),
        "{}",
        text(&out.stderr)
    );
    let _ctl = KillOnDrop(draco().args(["node", "ctrl"]).spawn().unwrap());
    let _pln = KillOnDrop(draco().args(["node", "planner"]).spawn().unwrap());
    // balance before the robot stands: refused, with what to send first
    let out = answered(&["balance"]);
    let err = text(&out.stderr);
    assert!(!out.status.success(), "a refusal exits non-zero");
    assert!(
        err.contains("balance refused in state Idle") && err.contains("send initialize"),
        "{err}"
    );
    // initialize is always admitted
    let out = answered(&["initialize"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(
        text(&out.stdout).contains("ctrl: initialize accepted; state Initialize"),
        "{}",
        text(&out.stdout)
    );
    // the planner answers walks: none without a state estimate
    let out = answered(&["walk", "--steps", "2"]);
    let err = text(&out.stderr);
    assert!(
        !out.status.success() && err.contains("no DRACO_STATE"),
        "{err}"
    );
}
