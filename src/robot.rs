//! The robot directory of this run, resolved once at run time (docs/robot-directory.md):
//! `--robot-dir`, then `DRACO_ROBOT_DIR`, then a `robots/` folder installed beside the binary
//! (`BIN/robots` or `BIN/../share/draco/robots`), then the source tree the binary was built
//! from. Child processes (`draco sim` starting nodes) inherit the choice through
//! `DRACO_ROBOT_DIR`.

use model::robot_dir::{Candidate, RobotDir, RobotDirError, RobotDirSource};
use std::path::PathBuf;
use std::sync::OnceLock;

/// The environment variable naming the robot directory.
pub const ENV: &str = "DRACO_ROBOT_DIR";

static FLAG: OnceLock<Option<PathBuf>> = OnceLock::new();
static DIR: OnceLock<Result<RobotDir, RobotDirError>> = OnceLock::new();

/// Records `--robot-dir` (call once, before the first [`dir`]); it is passed on to child
/// processes through [`ENV`].
pub fn set_flag(path: Option<PathBuf>) {
    if let Some(p) = &path {
        let abs = std::path::absolute(p).unwrap_or_else(|_| p.clone());
        // main calls this before any thread is started
        std::env::set_var(ENV, &abs);
    }
    let _ = FLAG.set(path);
}

/// The places looked at, in order.
pub fn candidates() -> Vec<Candidate> {
    let mut c = Vec::new();
    // the flag is also exported to ENV for child processes: look at it once, as the flag
    if let Some(Some(p)) = FLAG.get() {
        c.push(Candidate {
            source: RobotDirSource::Flag,
            path: p.clone(),
        });
    } else if let Some(p) = std::env::var_os(ENV).filter(|p| !p.is_empty()) {
        c.push(Candidate {
            source: RobotDirSource::Environment,
            path: p.into(),
        });
    }
    if let Some(bin) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(PathBuf::from))
    {
        for p in [bin.join("robots"), bin.join("../share/draco/robots")] {
            c.push(Candidate {
                source: RobotDirSource::BesideBinary,
                path: p,
            });
        }
    }
    c.push(Candidate {
        source: RobotDirSource::SourceTree,
        path: PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/robots")),
    });
    c
}

/// The robot directory of this run.
pub fn dir() -> Result<&'static RobotDir, RobotDirError> {
    DIR.get_or_init(|| RobotDir::resolve(&candidates()))
        .as_ref()
        .map_err(Clone::clone)
}
