//! An installed `draco` (the binary alone, as `cargo install` leaves it) runs from outside
//! the source tree with the source tree out of its sight (a private mount namespace lays an
//! empty tmpfs over it): with `--robot-dir`, with `DRACO_ROBOT_DIR` and with a robot directory
//! installed beside the binary it runs balance without falling; with none it fails, naming
//! every place it looked.

mod common;

use common::copy_dir;

use std::path::{Path, PathBuf};
use std::process::Output;

/// Runs `exe ARGS` with the source tree hidden, from `cwd`, with `env` set.
fn run_hidden(exe: &Path, cwd: &Path, env: &[(&str, &Path)], args: &[&str]) -> Output {
    let script = "mount -t tmpfs none \"$0\" && cd \"$1\" && shift && exec \"$@\"";
    let mut c = std::process::Command::new("unshare");
    c.args(["-m", "sh", "-c", script])
        .arg(common::root())
        .arg(cwd)
        .arg(exe)
        .args(args)
        .env_remove("DRACO_ROBOT_DIR");
    for (k, v) in env {
        c.env(k, v);
    }
    c.output()
        .expect("unshare (util-linux) is needed; run as root")
}

fn assert_balanced(what: &str, out: &Output) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{what}: draco sim failed:\n{stderr}");
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.lines().last().unwrap_or_default())
        .unwrap_or_else(|e| panic!("{what}: summary {text:?}: {e}\n{stderr}"));
    assert_eq!(v["fell"], false, "{what}: {v}");
    assert_eq!(v["scenario"], "balance", "{what}: {v}");
}

#[test]
fn installed_binary_finds_its_robot_directory_at_run_time() {
    let tmp: PathBuf = std::env::temp_dir().join(format!("draco-install-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let bin = tmp.join("prefix/bin");
    std::fs::create_dir_all(&bin).unwrap();
    let exe = bin.join("draco");
    std::fs::copy(env!("CARGO_BIN_EXE_draco"), &exe).unwrap();
    let robots = tmp.join("robots");
    copy_dir(&common::root().join("robots"), &robots);
    let cwd = tmp.join("elsewhere");
    std::fs::create_dir_all(&cwd).unwrap();
    let sim = [
        "sim",
        "--scenario",
        "balance",
        "--in-process",
        "--duration",
        "6",
        "--json",
    ];

    // nothing: an error that lists where it looked, and no run
    let out = run_hidden(&exe, &cwd, &[], &sim);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "ran without a robot directory:\n{stderr}"
    );
    for place in [
        bin.join("robots"),
        bin.join("../share/draco/robots"),
        common::root().join("robots"),
    ] {
        assert!(
            stderr.contains(&place.display().to_string()),
            "the error does not name {}:\n{stderr}",
            place.display()
        );
    }
    assert!(stderr.contains("--robot-dir"), "{stderr}");

    // a directory given explicitly that is not one is refused, not skipped
    let mut bad = vec!["--robot-dir", cwd.to_str().unwrap()];
    bad.extend(sim);
    let out = run_hidden(&exe, &cwd, &[], &bad);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("not a robot directory"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let mut flag = vec!["--robot-dir", robots.to_str().unwrap()];
    flag.extend(sim);
    assert_balanced("--robot-dir", &run_hidden(&exe, &cwd, &[], &flag));

    // installed beside the binary (PREFIX/share/draco/robots), and named by the environment:
    // only the first is run in full, the second is checked by `draco model info`
    copy_dir(&robots, &tmp.join("prefix/share/draco/robots"));
    assert_balanced("beside the binary", &run_hidden(&exe, &cwd, &[], &sim));
    std::fs::remove_dir_all(tmp.join("prefix/share")).unwrap();
    let env = run_hidden(
        &exe,
        &cwd,
        &[("DRACO_ROBOT_DIR", &robots)],
        &["model", "info"],
    );
    assert!(
        env.status.success() && String::from_utf8_lossy(&env.stdout).contains("l_knee_fe_jd"),
        "DRACO_ROBOT_DIR: {}",
        String::from_utf8_lossy(&env.stderr)
    );
    let _ = std::fs::remove_dir_all(&tmp);
}
