//! The plant options shared by `draco sim` and `draco node sim` (README, "A plant that differs
//! from the model"): they change the simulated robot and its sensors only; the estimator and
//! the controller keep the nominal model.

use sim_bridge::perturb::{parse_named, parse_xyz, Perturbation};
use std::path::PathBuf;

/// How the plant differs from the model.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct PlantArgs {
    /// Every link's mass and inertia times S.
    #[arg(long, value_name = "S")]
    pub plant_mass_scale: Option<f64>,
    /// One link's mass and inertia times S (repeatable).
    #[arg(long, value_name = "LINK=S", value_parser = parse_named)]
    pub plant_link_mass: Vec<(String, f64)>,
    /// The torso link's centre of mass moved by X,Y,Z (m, torso frame).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_xyz, allow_hyphen_values = true)]
    pub plant_com_offset: Option<[f64; 3]>,
    /// Ground and sole friction coefficient (default 1.0).
    #[arg(long, value_name = "MU")]
    pub friction: Option<f64>,
    /// Coulomb friction on every actuated joint (N m).
    #[arg(long, value_name = "NM", default_value_t = 0.0)]
    pub joint_friction: f64,
    /// Set-points applied N steps (ms) late.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub actuation_delay_steps: usize,
    /// The stack sees each sample N steps (ms) late.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub sensor_delay_steps: usize,
    /// IMU mounting error: the IMU turned by RAD about its x axis.
    #[arg(
        long,
        value_name = "RAD",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    pub imu_tilt: f64,
    /// A mis-zeroed encoder: JOINT reports RAD more than it is (repeatable).
    #[arg(long, value_name = "JOINT=RAD", value_parser = parse_named, allow_hyphen_values = true)]
    pub encoder_offset: Vec<(String, f64)>,
    /// Seed of the sensor noise (default: sensors.toml's).
    #[arg(long, value_name = "N")]
    pub noise_seed: Option<u64>,
    /// Where the perturbed URDF is written when masses change (default: beside the --log, or
    /// the temporary directory).
    #[arg(long, value_name = "PATH")]
    pub plant_urdf: Option<PathBuf>,
}

impl PlantArgs {
    /// The perturbation these options describe.
    pub fn perturbation(&self) -> Perturbation {
        Perturbation {
            mass_scale: self.plant_mass_scale,
            link_mass: self.plant_link_mass.clone(),
            torso_com_offset: self.plant_com_offset,
            friction: self.friction,
            joint_friction: self.joint_friction,
            actuation_delay_steps: self.actuation_delay_steps,
            sensor_delay_steps: self.sensor_delay_steps,
            imu_tilt: self.imu_tilt,
            encoder_offset: self.encoder_offset.clone(),
        }
    }

    /// The sensor noise of the robot directory with `--noise-seed`, or none.
    pub fn noise(&self, no_noise: bool) -> anyhow::Result<Option<sim_bridge::noise::NoiseConfig>> {
        if no_noise {
            return Ok(None);
        }
        let mut c = sim_bridge::noise::NoiseConfig::draco3(crate::robot::dir()?)?;
        if let Some(s) = self.noise_seed {
            c.seed = s;
        }
        Ok(Some(c))
    }

    /// These options as `draco node sim` arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut v = Vec::new();
        let mut opt = |k: &str, x: Option<String>| {
            if let Some(x) = x {
                v.push(format!("--{k}={x}"));
            }
        };
        opt(
            "plant-mass-scale",
            self.plant_mass_scale.map(|s| s.to_string()),
        );
        opt(
            "plant-com-offset",
            self.plant_com_offset
                .map(|[x, y, z]| format!("{x},{y},{z}")),
        );
        opt("friction", self.friction.map(|f| f.to_string()));
        opt("joint-friction", Some(self.joint_friction.to_string()));
        opt(
            "actuation-delay-steps",
            Some(self.actuation_delay_steps.to_string()),
        );
        opt(
            "sensor-delay-steps",
            Some(self.sensor_delay_steps.to_string()),
        );
        opt("imu-tilt", Some(self.imu_tilt.to_string()));
        opt("noise-seed", self.noise_seed.map(|s| s.to_string()));
        opt(
            "plant-urdf",
            self.plant_urdf.as_ref().map(|p| p.display().to_string()),
        );
        for (l, s) in &self.plant_link_mass {
            v.push(format!("--plant-link-mass={l}={s}"));
        }
        for (j, r) in &self.encoder_offset {
            v.push(format!("--encoder-offset={j}={r}"));
        }
        v
    }
}
