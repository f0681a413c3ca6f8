//! A plant that differs from the controller's model (README, "Simulation"): the options of
//! `draco sim --plant-*` change what Bullet simulates and what the sensors report, never the
//! model the estimator and the controller use. Mass changes are written into a copy of the URDF
//! that the plant loads (and the truth's CoM is computed from); the rest act in the plant and
//! the sim node.

use std::path::{Path, PathBuf};

/// Everything the plant may get wrong relative to the model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Perturbation {
    /// Every link's mass and inertia times this (1 = nominal).
    pub mass_scale: Option<f64>,
    /// One link's mass and inertia times a factor, `(link, factor)` (after `mass_scale`).
    pub link_mass: Vec<(String, f64)>,
    /// Offset of the torso link's centre of mass (m, in `torso_link`).
    pub torso_com_offset: Option<[f64; 3]>,
    /// Ground and sole friction coefficient (default: the plant's).
    pub friction: Option<f64>,
    /// Coulomb friction torque on every actuated joint (N m).
    pub joint_friction: f64,
    /// Set-points applied this many 1 ms steps late.
    pub actuation_delay_steps: usize,
    /// The stack sees each sample this many steps late.
    pub sensor_delay_steps: usize,
    /// IMU mounting error: rotation of the IMU about its x axis (rad).
    pub imu_tilt: f64,
    /// Mis-zeroed encoders, `(joint, offset)` added to what the encoder reports (rad).
    pub encoder_offset: Vec<(String, f64)>,
}

/// Why a perturbation cannot be applied.
#[derive(Debug, thiserror::Error)]
pub enum PerturbError {
    /// The URDF could not be read, parsed or written.
    #[error("{path}: {source}")]
    Urdf {
        /// File.
        path: PathBuf,
        /// Cause.
        source: urdf_rs::UrdfError,
    },
    /// Writing the perturbed URDF failed.
    #[error("writing {path}: {source}")]
    Write {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// A link or joint the perturbation names does not exist.
    #[error("the URDF has no {kind} {name}")]
    Unknown {
        /// "link" or "joint".
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A value is out of range.
    #[error("{0}")]
    Invalid(String),
}

/// The link whose centre of mass `torso_com_offset` moves.
pub const TORSO_LINK: &str = "torso_link";

impl Perturbation {
    /// Whether the URDF itself changes.
    pub fn changes_urdf(&self) -> bool {
        self.mass_scale.is_some() || !self.link_mass.is_empty() || self.torso_com_offset.is_some()
    }

    /// Checks that every value is in range and every link it names is in `links` (the
    /// joints of `encoder_offset` are checked against the model by the sim node).
    pub fn validate(&self, links: &[String]) -> Result<(), PerturbError> {
        let positive = |what: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(PerturbError::Invalid(format!(
                    "{what} must be positive, not {v}"
                )))
            }
        };
        if let Some(s) = self.mass_scale {
            positive("--plant-mass-scale", s)?;
        }
        for (link, s) in &self.link_mass {
            positive("--plant-link-mass", *s)?;
            if !links.contains(link) {
                return Err(PerturbError::Unknown {
                    kind: "link",
                    name: link.clone(),
                });
            }
        }
        if let Some(f) = self.friction {
            positive("--friction", f)?;
        }
        if !(self.joint_friction >= 0.0 && self.joint_friction.is_finite()) {
            return Err(PerturbError::Invalid(
                "--joint-friction must be >= 0".into(),
            ));
        }
        Ok(())
    }

    /// Where a run writes its perturbed URDF when told nowhere: beside its log `RUN.lcmlog` as
    /// `RUN.plant.urdf`, else in the temporary directory under the process id.
    pub fn default_urdf_path(log: Option<&Path>) -> PathBuf {
        match log {
            Some(l) => l.with_extension("plant.urdf"),
            None => std::env::temp_dir().join(format!("draco-plant-{}.urdf", std::process::id())),
        }
    }

    /// Writes `urdf` with the mass changes applied to `out` (returns `out`).
    pub fn write_urdf(&self, urdf: &Path, out: &Path) -> Result<PathBuf, PerturbError> {
        let err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| PerturbError::Urdf { path, source }
        };
        let mut robot = urdf_rs::read_file(urdf).map_err(err(urdf))?;
        let names: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
        self.validate(&names)?;
        for link in &mut robot.links {
            let mut s = self.mass_scale.unwrap_or(1.0);
            for (name, f) in &self.link_mass {
                if *name == link.name {
                    s *= f;
                }
            }
            scale_inertial(&mut link.inertial, s);
            if link.name == TORSO_LINK {
                if let Some(d) = self.torso_com_offset {
                    for (x, dx) in link.inertial.origin.xyz.0.iter_mut().zip(d) {
                        *x += dx;
                    }
                }
            }
        }
        let text = urdf_rs::write_to_string(&robot).map_err(err(out))?;
        std::fs::write(out, text).map_err(|source| PerturbError::Write {
            path: out.to_path_buf(),
            source,
        })?;
        Ok(out.to_path_buf())
    }
}

/// Mass and rotational inertia times `s` (a uniformly denser link: same centre of mass).
fn scale_inertial(i: &mut urdf_rs::Inertial, s: f64) {
    i.mass.value *= s;
    let t = &mut i.inertia;
    for v in [
        &mut t.ixx, &mut t.ixy, &mut t.ixz, &mut t.iyy, &mut t.iyz, &mut t.izz,
    ] {
        *v *= s;
    }
}

/// A command-line value of a perturbation that does not parse.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{text:?}: expected {expected}")]
pub struct ValueError {
    /// What was given.
    pub text: String,
    /// The form expected.
    pub expected: &'static str,
}

/// Parses `NAME=VALUE` (the repeatable `--plant-link-mass` and `--encoder-offset`).
pub fn parse_named(s: &str) -> Result<(String, f64), ValueError> {
    let bad = || ValueError {
        text: s.into(),
        expected: "NAME=VALUE, VALUE a number",
    };
    let (name, v) = s.split_once('=').ok_or_else(bad)?;
    let v: f64 = v.trim().parse().map_err(|_| bad())?;
    Ok((name.to_string(), v))
}

/// Parses `X,Y,Z` (metres).
pub fn parse_xyz(s: &str) -> Result<[f64; 3], ValueError> {
    let bad = || ValueError {
        text: s.into(),
        expected: "X,Y,Z, three numbers",
    };
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    v.try_into().map_err(|_| bad())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn named_and_xyz_values_parse_and_bad_ones_say_why() {
        assert_eq!(
            parse_named("torso_link=1.1"),
            Ok(("torso_link".into(), 1.1))
        );
        assert!(parse_named("torso_link").is_err());
        assert_eq!(parse_xyz("0.01,0,-0.02"), Ok([0.01, 0.0, -0.02]));
        assert!(parse_xyz("0.01,0").is_err());
    }
}
