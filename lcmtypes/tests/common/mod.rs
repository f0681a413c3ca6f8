//! Helpers shared by the oracle tests: run the real lcm-gen 1.3.1 and find the test venv.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// Every `.lcm` file of the crate.
pub fn lcm_files() -> Vec<PathBuf> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, out)
            } else if p.extension().is_some_and(|x| x == "lcm") {
                out.push(p)
            }
        }
    }
    let mut v = Vec::new();
    walk(&Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm"), &mut v);
    v.sort();
    v
}

/// A fresh scratch directory under the target dir.
pub fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run `lcm-gen` with `args` over every `.lcm` file.
pub fn lcm_gen(args: &[&str]) {
    let out = Command::new("lcm-gen")
        .args(args)
        .args(lcm_files())
        .output()
        .expect("lcm-gen (Debian liblcm-bin 1.3.1) must be installed: run scripts/setup.sh");
    assert!(
        out.status.success(),
        "lcm-gen failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The Python of the test venv (`DRACO_PYTHON`, else `<workspace>/.venv/bin/python`).
pub fn python() -> PathBuf {
    if let Ok(p) = std::env::var("DRACO_PYTHON") {
        return PathBuf::from(p);
    }
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    assert!(
        p.exists(),
        "test venv missing at {}: run scripts/setup.sh",
        p.display()
    );
    p
}

pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

pub fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}
