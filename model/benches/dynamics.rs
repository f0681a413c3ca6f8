//! `cargo bench -p model --bench dynamics`: our CRBA, RNEA, all frame Jacobians and CCRBA on the
//! DRACO 3 URDF against Pinocchio 4.1.0's C++ on the same URDF, same protocol (16 random
//! states in a warm loop, best of 7 repetitions), same run. Prints ns per call and ours/Pinocchio.
//! The peer is built by `model/bench/build_pin_timing.sh` (needs the test venv and libeigen3-dev).

use ::model::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn best_ns(iters: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let t0 = Instant::now();
        for i in 0..iters {
            f(i);
        }
        best = best.min(t0.elapsed().as_nanos() as f64 / iters as f64);
    }
    best
}

struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Why the Pinocchio peer gave no timing.
#[derive(Debug, thiserror::Error)]
enum PeerError {
    /// It could not be started.
    #[error("running {0}: {1}")]
    Spawn(PathBuf, std::io::Error),
    /// Its build script failed.
    #[error("build_pin_timing.sh failed")]
    Build,
    /// It failed, saying this on stderr.
    #[error("the peer failed: {0}")]
    Run(String),
    /// Its output is not the JSON it prints.
    #[error("the peer's output: {0}")]
    Output(serde_json::Error),
}

fn peer(urdf: &Path, iters: usize) -> Result<serde_json::Value, PeerError> {
    let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench");
    let exe = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("pin_timing");
    let src_time = std::fs::metadata(here.join("pin_timing.cpp"))
        .and_then(|m| m.modified())
        .ok();
    let exe_time = std::fs::metadata(&exe).and_then(|m| m.modified()).ok();
    if exe_time.is_none() || src_time > exe_time || !exe.with_extension("model.bin").exists() {
        eprintln!("building the Pinocchio C++ peer (about a minute)...");
        let st = Command::new(here.join("build_pin_timing.sh"))
            .arg(&exe)
            .arg(urdf)
            .status()
            .map_err(|e| PeerError::Spawn(here.join("build_pin_timing.sh"), e))?;
        if !st.success() {
            return Err(PeerError::Build);
        }
    }
    let out = Command::new(&exe)
        .arg(exe.with_extension("model.bin"))
        .arg(iters.to_string())
        .output()
        .map_err(|e| PeerError::Spawn(exe.clone(), e))?;
    if !out.status.success() {
        return Err(PeerError::Run(
            String::from_utf8_lossy(&out.stderr).into_owned(),
        ));
    }
    serde_json::from_slice(&out.stdout).map_err(PeerError::Output)
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let iters = 20_000;
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let mut d = Data::new(&m);
    let mut rng = Lcg(3);
    let mut states = Vec::new();
    for _ in 0..16 {
        let mut q = m.neutral();
        for x in q.iter_mut().take(3) {
            *x = 2.0 * rng.uniform() - 1.0;
        }
        let quat: Vec<f64> = (0..4).map(|_| rng.uniform() - 0.5).collect();
        let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
        for i in 0..4 {
            q[3 + i] = quat[i] / n;
        }
        for (i, l) in m.limits.iter().enumerate() {
            q[7 + i] = l.lower + (l.upper - l.lower) * rng.uniform();
        }
        let v: Vec<f64> = (0..m.nv).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        let a: Vec<f64> = (0..m.nv).map(|_| 2.0 * rng.uniform() - 1.0).collect();
        states.push((q, v, a));
    }
    let mut j = nalgebra::Matrix6xX::zeros(m.nv);
    let mut sink = 0.0;
    let crba_ns = best_ns(iters, |i| {
        sink += crba(&m, &mut d, &states[i & 15].0)[(0, 0)]
    });
    let rnea_ns = best_ns(iters, |i| {
        let (q, v, a) = &states[i & 15];
        sink += rnea(&m, &mut d, q, v, a)[0];
    });
    let jac_ns = best_ns(iters, |i| {
        compute_joint_jacobians(&m, &mut d, &states[i & 15].0);
        update_frame_placements(&m, &mut d);
        for f in m.frame_ids() {
            frame_jacobian(&m, &d, f, ReferenceFrame::LocalWorldAligned, &mut j);
            sink += j[(0, 0)];
        }
    });
    let ccrba_ns = best_ns(iters, |i| {
        let (q, v, _) = &states[i & 15];
        sink += ccrba(&m, &mut d, q, v)[(0, 0)];
    });
    let all_ns = best_ns(iters, |i| {
        let (q, v, _) = &states[i & 15];
        compute_all_terms(&m, &mut d, q, v);
        sink += d.m[(0, 0)];
    });
    std::hint::black_box(sink);
    let ours = [
        ("crba", crba_ns),
        ("rnea", rnea_ns),
        ("frame_jacobians", jac_ns),
        ("ccrba", ccrba_ns),
    ];
    println!(
        "DRACO 3, nv = {}, {} frames; ns per call, best of 7 x {iters}",
        m.nv,
        m.frames.len()
    );
    match peer(&robot_dir().urdf(), iters) {
        Ok(p) => {
            println!(
                "{:<18} {:>10} {:>14} {:>8}",
                "algorithm", "ours", "Pinocchio C++", "ratio"
            );
            for (name, t) in ours {
                let pt = p[format!("{name}_ns")].as_f64().unwrap();
                println!("{name:<18} {t:>10.1} {pt:>14.1} {:>8.2}", t / pt);
            }
        }
        Err(e) => {
            println!("(Pinocchio peer unavailable: {e})");
            for (name, t) in ours {
                println!("{name:<18} {t:>10.1}");
            }
        }
    }
    println!(
        "{:<18} {all_ns:>10.1}   (compute_all_terms: everything one WBC tick needs)",
        "all_terms"
    );
}

/// The source tree's robot directory.
fn robot_dir() -> ::model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    ::model::RobotDir::new(root, ::model::RobotDirSource::SourceTree).unwrap()
}
