//! The robot directory, found at run time: the folder that holds `draco3/` (the URDF, the
//! controller, estimator, sensor and EtherCAT configuration, the `.params` files) and
//! `ground/` (the simulated floor). Libraries never look for it themselves; the program that
//! uses them resolves it once (docs/robot-directory.md: `--robot-dir`, `DRACO_ROBOT_DIR`, the
//! directory installed beside the binary, the source tree) and hands it down.

use std::path::{Path, PathBuf};

/// The file whose presence marks a robot directory.
const MARKER: &str = "draco3/draco3.urdf";

/// Where a candidate robot directory came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotDirSource {
    /// Given on the command line (`--robot-dir`).
    Flag,
    /// The `DRACO_ROBOT_DIR` environment variable.
    Environment,
    /// Installed beside the binary.
    BesideBinary,
    /// The source tree the binary was built from.
    SourceTree,
}

impl std::fmt::Display for RobotDirSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RobotDirSource::Flag => "--robot-dir",
            RobotDirSource::Environment => "DRACO_ROBOT_DIR",
            RobotDirSource::BesideBinary => "beside the binary",
            RobotDirSource::SourceTree => "the source tree",
        })
    }
}

/// A place looked at for a robot directory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Candidate {
    pub source: RobotDirSource,
    pub path: PathBuf,
}

/// No robot directory was found.
#[derive(Clone, Debug, thiserror::Error, PartialEq, Eq)]
pub enum RobotDirError {
    /// A directory given explicitly does not hold the robot's files.
    #[error("{given_by} {path}: not a robot directory (no {marker})", path = .path.display(), marker = MARKER)]
    NotARobotDir {
        given_by: RobotDirSource,
        path: PathBuf,
    },
    /// None of the places looked at holds the robot's files.
    #[error("no robot directory (a folder with {MARKER}) found; looked at:{}\n  give one with --robot-dir DIR or DRACO_ROBOT_DIR=DIR", list(.0))]
    NotFound(Vec<Candidate>),
}

fn list(c: &[Candidate]) -> String {
    c.iter()
        .map(|c| format!("\n  {} ({})", c.path.display(), c.source))
        .collect()
}

/// A robot directory: the files of DRACO 3 and its simulated ground.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RobotDir {
    root: PathBuf,
    source: RobotDirSource,
}

impl RobotDir {
    /// `path` as a robot directory, if it holds the robot's files.
    pub fn new(path: impl Into<PathBuf>, source: RobotDirSource) -> Result<Self, RobotDirError> {
        let root = path.into();
        if root.join(MARKER).is_file() {
            Ok(RobotDir { root, source })
        } else {
            Err(RobotDirError::NotARobotDir {
                given_by: source,
                path: root,
            })
        }
    }

    /// The first candidate that holds the robot's files. An explicit candidate (flag or
    /// environment) that does not is an error at once, never skipped for a later one.
    pub fn resolve(candidates: &[Candidate]) -> Result<Self, RobotDirError> {
        for c in candidates {
            match RobotDir::new(&c.path, c.source) {
                Ok(d) => return Ok(d),
                Err(e)
                    if matches!(c.source, RobotDirSource::Flag | RobotDirSource::Environment) =>
                {
                    return Err(e)
                }
                Err(_) => {}
            }
        }
        Err(RobotDirError::NotFound(candidates.to_vec()))
    }

    /// The directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Where it was found.
    pub fn source(&self) -> RobotDirSource {
        self.source
    }

    /// A file of DRACO 3's folder (`draco3/NAME`).
    pub fn draco3(&self, name: &str) -> PathBuf {
        self.root.join("draco3").join(name)
    }

    /// The DRACO 3 URDF.
    pub fn urdf(&self) -> PathBuf {
        self.draco3("draco3.urdf")
    }

    /// The whole-body controller's configuration.
    pub fn wbc_toml(&self) -> PathBuf {
        self.draco3("wbc.toml")
    }

    /// The state estimator's configuration.
    pub fn estimator_toml(&self) -> PathBuf {
        self.draco3("estimator.toml")
    }

    /// The simulated sensors' noise model.
    pub fn sensors_toml(&self) -> PathBuf {
        self.draco3("sensors.toml")
    }

    /// The EtherCAT bus description.
    pub fn ethercat_toml(&self) -> PathBuf {
        self.draco3("ethercat.toml")
    }

    /// The simulated ground's URDF.
    pub fn ground_urdf(&self) -> PathBuf {
        self.root.join("ground/ground.urdf")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> PathBuf {
        let d = std::env::temp_dir().join(format!("robot_dir_test_{}", std::process::id()));
        std::fs::create_dir_all(d.join("good/draco3")).unwrap();
        std::fs::write(d.join("good/draco3/draco3.urdf"), "<robot/>").unwrap();
        std::fs::create_dir_all(d.join("empty")).unwrap();
        d
    }

    fn cand(source: RobotDirSource, path: PathBuf) -> Candidate {
        Candidate { source, path }
    }

    #[test]
    fn first_holding_candidate_wins_and_explicit_ones_are_never_skipped() {
        let d = tree();
        let good = d.join("good");
        let empty = d.join("empty");
        let r = RobotDir::resolve(&[
            cand(RobotDirSource::BesideBinary, empty.clone()),
            cand(RobotDirSource::SourceTree, good.clone()),
        ])
        .unwrap();
        assert_eq!(r.root(), good);
        assert_eq!(r.source(), RobotDirSource::SourceTree);
        assert_eq!(r.urdf(), good.join("draco3/draco3.urdf"));
        let e = RobotDir::resolve(&[
            cand(RobotDirSource::Flag, empty.clone()),
            cand(RobotDirSource::SourceTree, good),
        ])
        .unwrap_err();
        assert!(matches!(e, RobotDirError::NotARobotDir { .. }), "{e}");
        let looked = vec![cand(RobotDirSource::BesideBinary, empty.clone())];
        let e = RobotDir::resolve(&looked).unwrap_err();
        let text = e.to_string();
        assert!(text.contains(&empty.display().to_string()), "{text}");
        assert!(text.contains("beside the binary"), "{text}");
        assert_eq!(e, RobotDirError::NotFound(looked));
        std::fs::remove_dir_all(d).unwrap();
    }
}
