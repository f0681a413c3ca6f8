//! `draco model eval --json` against Pinocchio 4.1.0, through the CLI as outside tools use it.

mod common;

use common::{draco, python, root};

fn check(fixed: bool, seed: u64) {
    let info = draco().args(["model", "info", "--json"]).output().unwrap();
    assert!(info.status.success());
    let info: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    // a deterministic state inside the joint limits
    let mut s = seed;
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut q: Vec<f64> = if fixed {
        vec![]
    } else {
        vec![0.3, -0.2, 0.9, 0.1, -0.2, 0.3]
    };
    if !fixed {
        let n = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + 0.81f64).sqrt();
        q[3] /= n;
        q[4] /= n;
        q[5] /= n;
        q.push(0.9 / n);
    }
    for j in info["joints"].as_array().unwrap() {
        let (lo, hi) = (j["lower"].as_f64().unwrap(), j["upper"].as_f64().unwrap());
        q.push(lo + (hi - lo) * next());
    }
    let nv = if fixed { 27 } else { 33 };
    let v: Vec<f64> = (0..nv).map(|_| 2.0 * next() - 1.0).collect();
    let join = |x: &[f64]| {
        x.iter()
            .map(|x| format!("{x:.17}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let (qs, vs) = (join(&q), join(&v));
    let (qa, va) = (format!("--q={qs}"), format!("--v={vs}"));
    let mut args = vec!["model", "eval", "--json", &qa, &va];
    if fixed {
        args.push("--fixed-base");
    }
    let out = draco().args(&args).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let urdf = root().join("robots/draco3/draco3.urdf");
    let mut py = std::process::Command::new(python())
        .arg(root().join("tests/python/model_eval_check.py"))
        .arg(&urdf)
        .arg(if fixed { "0" } else { "1" })
        .arg(&qs)
        .arg(&vs)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write;
    py.stdin.take().unwrap().write_all(&out.stdout).unwrap();
    let res = py.wait_with_output().unwrap();
    println!("{}", String::from_utf8_lossy(&res.stdout));
    assert!(
        res.status.success(),
        "draco model eval differs from Pinocchio"
    );
}

#[test]
fn eval_json_matches_pinocchio_floating() {
    check(false, 11);
}

#[test]
fn eval_json_matches_pinocchio_fixed() {
    check(true, 12);
}

#[test]
fn eval_rejects_bad_input() {
    let out = draco()
        .args(["model", "eval", "--q", "1,2,3"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nq = 34"));
    let mut q = vec!["0"; 34];
    q[6] = "2";
    let q = q.join(",");
    let out = draco().args(["model", "eval", "--q", &q]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("unit quaternion"));
}
