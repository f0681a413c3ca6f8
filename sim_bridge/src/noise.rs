//! Sensor noise of the simulated robot (issue 7), seeded so a run is repeatable: an IMU of the
//! paper's VectorNav VN-100 class (white noise from the datasheet densities, a constant bias
//! drawn at start plus a bias random walk; the AHRS attitude with white noise and a small
//! roll/pitch bias), quantised joint encoders with velocity and torque noise, and sole-force
//! noise. Discrete white noise of density `N` sampled at `dt` has `σ = N / √dt`.

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

/// Noise densities and levels (`robots/draco3/sensors.toml`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct NoiseConfig {
    /// Seed of the generator.
    pub seed: u64,
    /// Gyro white-noise density (rad/s/√Hz); VN-100: 0.0035 °/s/√Hz.
    pub gyro_noise_density: f64,
    /// Standard deviation of the gyro's constant bias (rad/s).
    pub gyro_bias_sigma: f64,
    /// Gyro bias random walk (rad/s/√s).
    pub gyro_bias_walk: f64,
    /// Accelerometer white-noise density (m/s²/√Hz); VN-100: 0.14 mg/√Hz.
    pub accel_noise_density: f64,
    /// Standard deviation of the accelerometer's constant bias (m/s²).
    pub accel_bias_sigma: f64,
    /// Accelerometer bias random walk (m/s²/√s).
    pub accel_bias_walk: f64,
    /// White noise on the attitude the IMU reports (rad per axis).
    pub attitude_noise: f64,
    /// Standard deviation of a constant roll/pitch error of the reported attitude (rad).
    pub attitude_bias_sigma: f64,
    /// Encoder resolution (rad): positions are rounded to it.
    pub encoder_resolution: f64,
    /// White noise on joint velocities (rad/s).
    pub joint_vel_noise: f64,
    /// White noise on joint torques (N m).
    pub joint_torque_noise: f64,
    /// White noise on sole normal forces (N).
    pub foot_force_noise: f64,
}

impl NoiseConfig {
    /// DRACO 3's sensor model: `draco3/sensors.toml` of the robot directory.
    pub fn draco3(dir: &model::RobotDir) -> Result<Self, NoiseConfigError> {
        let path = dir.sensors_toml();
        let text = std::fs::read_to_string(&path).map_err(|source| NoiseConfigError::Io {
            path: path.clone(),
            source,
        })?;
        toml::from_str(&text).map_err(|source| NoiseConfigError::Parse { path, source })
    }
}

/// The sensor model's file cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum NoiseConfigError {
    /// It could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// It is not valid TOML for the sensor model.
    #[error("parsing {path}: {source}")]
    Parse {
        /// The file.
        path: std::path::PathBuf,
        /// Cause.
        source: toml::de::Error,
    },
}

/// SplitMix64 with Box–Muller normals (Steele et al., "Fast splittable pseudorandom number
/// generators", OOPSLA 2014).
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    spare: Option<f64>,
}

impl Rng {
    /// A generator from `seed`.
    pub fn new(seed: u64) -> Self {
        Rng {
            state: seed,
            spare: None,
        }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal.
    pub fn normal(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u, v) = (self.uniform(), self.uniform());
        let r = (-2.0 * u.ln()).sqrt();
        let a = std::f64::consts::TAU * v;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }

    fn normal3(&mut self, sigma: f64) -> Vector3<f64> {
        Vector3::new(self.normal(), self.normal(), self.normal()) * sigma
    }
}

/// The sensor readings noise is applied to, in place.
pub struct Readings<'a> {
    /// Joint positions (rad).
    pub q: &'a mut [f64],
    /// Joint velocities (rad/s).
    pub qd: &'a mut [f64],
    /// Joint torques (N m).
    pub tau: &'a mut [f64],
    /// IMU attitude (w, x, y, z).
    pub imu_quat: &'a mut [f64; 4],
    /// Gyro (rad/s).
    pub imu_gyro: &'a mut [f64; 3],
    /// Specific force (m/s²).
    pub imu_accel: &'a mut [f64; 3],
    /// Sole normal forces (N).
    pub foot_force_z: &'a mut [f64; 2],
}

/// The noise process: generator state and the current biases.
#[derive(Clone, Debug)]
pub struct SensorNoise {
    cfg: NoiseConfig,
    dt: f64,
    rng: Rng,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    attitude_bias: UnitQuaternion<f64>,
}

impl SensorNoise {
    /// Draws the constant biases from `cfg.seed`; samples come every `dt` seconds.
    pub fn new(cfg: NoiseConfig, dt: f64) -> Self {
        let mut rng = Rng::new(cfg.seed);
        let gyro_bias = rng.normal3(cfg.gyro_bias_sigma);
        let accel_bias = rng.normal3(cfg.accel_bias_sigma);
        let (r, p) = (
            rng.normal() * cfg.attitude_bias_sigma,
            rng.normal() * cfg.attitude_bias_sigma,
        );
        SensorNoise {
            cfg,
            dt,
            rng,
            gyro_bias,
            accel_bias,
            attitude_bias: UnitQuaternion::from_euler_angles(r, p, 0.0),
        }
    }

    /// Current gyro and accelerometer biases.
    pub fn biases(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.gyro_bias, self.accel_bias)
    }

    /// Corrupts one sample.
    pub fn apply(&mut self, r: Readings<'_>) {
        let c = self.cfg;
        let sq = self.dt.sqrt();
        self.gyro_bias += self.rng.normal3(c.gyro_bias_walk * sq);
        self.accel_bias += self.rng.normal3(c.accel_bias_walk * sq);
        let g = Vector3::from(*r.imu_gyro)
            + self.gyro_bias
            + self.rng.normal3(c.gyro_noise_density / sq);
        let a = Vector3::from(*r.imu_accel)
            + self.accel_bias
            + self.rng.normal3(c.accel_noise_density / sq);
        *r.imu_gyro = g.into();
        *r.imu_accel = a.into();
        let [w, x, y, z] = *r.imu_quat;
        let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let e = UnitQuaternion::from_scaled_axis(self.rng.normal3(c.attitude_noise));
        let n = (self.attitude_bias * e * q).into_inner();
        *r.imu_quat = [n.w, n.i, n.j, n.k];
        for v in r.q.iter_mut() {
            if c.encoder_resolution > 0.0 {
                *v = (*v / c.encoder_resolution).round() * c.encoder_resolution;
            }
        }
        for v in r.qd.iter_mut() {
            *v += self.rng.normal() * c.joint_vel_noise;
        }
        for v in r.tau.iter_mut() {
            *v += self.rng.normal() * c.joint_torque_noise;
        }
        for f in r.foot_force_z.iter_mut() {
            *f = (*f + self.rng.normal() * c.foot_force_noise).max(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_have_unit_variance_and_a_seed_repeats() {
        let mut r = Rng::new(42);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| r.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.01,
            "{mean} {var}"
        );
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        assert!((0..100).all(|_| a.normal() == b.normal()));
    }
}

#[cfg(test)]
mod model_tests {
    use super::*;

    fn cfg() -> NoiseConfig {
        NoiseConfig {
            seed: 3,
            gyro_noise_density: 6.1e-5,
            gyro_bias_sigma: 0.0,
            gyro_bias_walk: 0.0,
            accel_noise_density: 1.4e-3,
            accel_bias_sigma: 0.0,
            accel_bias_walk: 0.0,
            attitude_noise: 5e-4,
            attitude_bias_sigma: 0.0,
            encoder_resolution: 3.835e-4,
            joint_vel_noise: 0.01,
            joint_torque_noise: 0.2,
            foot_force_noise: 2.0,
        }
    }

    #[test]
    fn sample_statistics_follow_the_densities() {
        let (dt, n) = (0.001, 20_000);
        let mut noise = SensorNoise::new(cfg(), dt);
        let (mut gyro, mut force, mut att) = (Vec::new(), Vec::new(), Vec::new());
        let mut quantised = true;
        for _ in 0..n {
            let (mut q, mut qd, mut tau) = ([0.1234567; 27], [0.0; 27], [0.0; 27]);
            let (mut quat, mut g, mut a, mut f) = (
                [1.0, 0.0, 0.0, 0.0],
                [0.0; 3],
                [0.0, 0.0, 9.81],
                [100.0, 100.0],
            );
            noise.apply(Readings {
                q: &mut q,
                qd: &mut qd,
                tau: &mut tau,
                imu_quat: &mut quat,
                imu_gyro: &mut g,
                imu_accel: &mut a,
                foot_force_z: &mut f,
            });
            gyro.push(g[0]);
            force.push(f[1] - 100.0);
            att.push(2.0 * quat[1]);
            let k = q[5] / 3.835e-4;
            quantised &= (k - k.round()).abs() < 1e-9;
        }
        let sd = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / x.len() as f64).sqrt()
        };
        let want_gyro = 6.1e-5 / dt.sqrt();
        assert!(
            (sd(&gyro) / want_gyro - 1.0).abs() < 0.03,
            "{} vs {want_gyro}",
            sd(&gyro)
        );
        assert!((sd(&force) / 2.0 - 1.0).abs() < 0.03);
        assert!((sd(&att) / 5e-4 - 1.0).abs() < 0.03);
        assert!(quantised, "positions land on the encoder grid");
    }
}
