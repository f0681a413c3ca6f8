//! IMU alignment (docs/draco3.md "IMU alignment"): the tilt of the IMU's mounting against the
//! URDF's, measured once while the robot stands still on both soles.
//!
//! With both soles flat on level ground, "up" in the base frame is the soles' normal
//! `u_kin = R_bs e_z`, from the joint encoders alone. The IMU gives it as
//! `u_imu = R̂_wbᵀ e_z`, with `R̂_wb = R_w,imu R_b,imuᵀ` the orientation the nominal mounting
//! implies. A mounting turned by `D` in the base frame (`R̂_wb = R_wb D`) makes
//! `u_imu = Dᵀ u_kin`, so `D` is the rotation taking `u_imu` onto `u_kin` — its tilt part;
//! yaw is not observable from gravity and is left alone. The corrected mounting is
//! `D R_b,imu`. The same measurement underlies the leveling step of strapdown initial
//! alignment (Titterton & Weston, "Strapdown Inertial Navigation Technology", 2nd ed.,
//! §10.3), with the legs as the level reference.

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

/// Time constant of the low-pass on the soles' share of the weight (s): a contact solver's
/// force jitters from one millisecond to the next.
const LOAD_FILTER_S: f64 = 0.1;

/// When and how far the alignment corrects (`[imu_alignment]` of `estimator.toml`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct AlignmentConfig {
    /// Whether the estimator aligns the IMU at all (off by default: docs/draco3.md "IMU
    /// alignment" has the robustness matrix both ways).
    pub enabled: bool,
    /// Share of the robot's weight the two soles must carry together to count as standing:
    /// soles that touch the ground under a robot on the gantry carry a few newtons.
    pub min_weight_share: f64,
    /// How long the robot must have stood before a sample counts (s): set down, it settles on
    /// its soles first.
    pub settle: f64,
    /// Standing time the measurement averages (s).
    pub duration: f64,
    /// How long the correction takes to come in, along the shortest rotation (s): a step in
    /// the base orientation would jolt the controller's torso task.
    pub blend: f64,
    /// Largest gyro rate a sample may show to count as standing still (rad/s).
    pub max_rate: f64,
    /// Largest tilt the alignment applies (rad): a larger one is a robot that does not stand
    /// on level ground, or an IMU that came loose, and is reported, not applied.
    pub max_tilt: f64,
    /// Largest angle between the two soles' normals (rad): soles that disagree by more stand
    /// on uneven ground or read a mis-zeroed joint, and are no level to align on.
    pub max_sole_disagreement: f64,
}

impl Default for AlignmentConfig {
    fn default() -> Self {
        AlignmentConfig {
            enabled: false,
            min_weight_share: 0.8,
            settle: 0.5,
            duration: 0.5,
            blend: 0.5,
            max_rate: 0.1,
            max_tilt: 0.05,
            max_sole_disagreement: 0.005,
        }
    }
}

/// What the alignment concluded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Alignment {
    /// Still measuring (or disabled).
    Pending,
    /// The mounting's tilt `D` (base frame), applied.
    Applied(UnitQuaternion<f64>),
    /// Not applied: a tilt larger than `max_tilt` (rad).
    TooTilted(f64),
    /// Not applied: the soles' normals differ by more than `max_sole_disagreement` (rad).
    SolesDisagree(f64),
}

/// The measurement in progress and its outcome.
#[derive(Clone, Debug)]
pub struct ImuAlignment {
    cfg: AlignmentConfig,
    dt: f64,
    standing_for: f64,
    load_share: f64,
    blended: f64,
    needed: usize,
    count: usize,
    sum_soles: [Vector3<f64>; 2],
    sum_imu: Vector3<f64>,
    /// The outcome so far.
    pub result: Alignment,
}

impl ImuAlignment {
    /// A measurement of `cfg.duration` at the estimator's period `dt` (s).
    pub fn new(cfg: AlignmentConfig, dt: f64) -> Self {
        ImuAlignment {
            cfg,
            dt,
            standing_for: 0.0,
            load_share: 0.0,
            blended: 0.0,
            needed: (cfg.duration / dt).ceil().max(1.0) as usize,
            count: 0,
            sum_soles: [Vector3::zeros(); 2],
            sum_imu: Vector3::zeros(),
            result: Alignment::Pending,
        }
    }

    /// Whether it still reads samples: enabled and measuring, or bringing its correction in.
    pub fn active(&self) -> bool {
        match self.result {
            Alignment::Pending => self.cfg.enabled,
            Alignment::Applied(_) => self.blended < 1.0,
            Alignment::TooTilted(_) | Alignment::SolesDisagree(_) => false,
        }
    }

    /// One sample: the soles' normals (left, right) and `u_imu`, "up" in the base frame from
    /// the legs and from the IMU; whether both soles are loaded and the share of the robot's
    /// weight they carry together (standing: both loaded, the share low-passed over
    /// [`LOAD_FILTER_S`] at least `min_weight_share`), and the gyro rate (rad/s). Once the
    /// mounting tilt
    /// `D` is measured, returns on each sample of the next `blend` seconds the part of it to
    /// apply, `slerp(I, D, s)` with `s` rising linearly to 1, then nothing.
    pub fn update(
        &mut self,
        soles: &[Vector3<f64>; 2],
        u_imu: &Vector3<f64>,
        both_loaded: bool,
        load_share: f64,
        gyro: &Vector3<f64>,
    ) -> Option<UnitQuaternion<f64>> {
        self.load_share += (load_share - self.load_share) * self.dt / (LOAD_FILTER_S + self.dt);
        let standing = both_loaded && self.load_share >= self.cfg.min_weight_share;
        if let Alignment::Applied(d) = self.result {
            if self.blended >= 1.0 {
                return None;
            }
            self.blended = (self.blended + self.dt / self.cfg.blend.max(self.dt)).min(1.0);
            return Some(UnitQuaternion::identity().slerp(&d, self.blended));
        }
        if !self.cfg.enabled || self.result != Alignment::Pending {
            return None;
        }
        if !standing {
            self.standing_for = 0.0;
            return None;
        }
        self.standing_for += self.dt;
        if self.standing_for < self.cfg.settle || gyro.norm() > self.cfg.max_rate {
            return None;
        }
        self.sum_soles[0] += soles[0];
        self.sum_soles[1] += soles[1];
        self.sum_imu += u_imu;
        self.count += 1;
        if self.count < self.needed {
            return None;
        }
        let [l, r] = self.sum_soles;
        let apart = l.angle(&r);
        if apart > self.cfg.max_sole_disagreement {
            self.result = Alignment::SolesDisagree(apart);
            return None;
        }
        let d = UnitQuaternion::rotation_between(&self.sum_imu, &(l + r))
            .unwrap_or_else(UnitQuaternion::identity);
        if d.angle() > self.cfg.max_tilt {
            self.result = Alignment::TooTilted(d.angle());
            return None;
        }
        self.result = Alignment::Applied(d);
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on() -> AlignmentConfig {
        AlignmentConfig {
            enabled: true,
            ..AlignmentConfig::default()
        }
    }

    #[test]
    fn a_tilted_mounting_is_measured_after_the_standing_time_and_only_then() {
        let dt = 0.001;
        let mut a = ImuAlignment::new(on(), dt);
        // the IMU mounted 1° off in roll and 0.5° in pitch: it sees "up" turned by Dᵀ
        let d = UnitQuaternion::from_euler_angles(0.01745, -0.0087, 0.0);
        let u_kin = Vector3::new(0.02, -0.01, 1.0).normalize();
        let soles = [u_kin; 2];
        let u_imu = d.inverse() * u_kin;
        let still = Vector3::zeros();
        let cfg = on();
        let samples = |t: f64| (t / dt).round() as usize;
        // on the gantry, then standing but settling (twice, a lift between): no sample counts;
        // standing and moving: none counts
        for _ in 0..2000 {
            assert!(a.update(&soles, &u_imu, false, 0.0, &still).is_none());
        }
        for _ in 0..2 {
            for _ in 0..samples(0.9 * cfg.settle) {
                assert!(a.update(&soles, &u_imu, true, 1.0, &still).is_none());
            }
            assert!(a.update(&soles, &u_imu, false, 0.0, &still).is_none());
        }
        let turning = Vector3::new(0.0, 2.0 * cfg.max_rate, 0.0);
        for _ in 0..3000 {
            assert!(a.update(&soles, &u_imu, true, 1.0, &turning).is_none());
        }
        assert_eq!(a.result, Alignment::Pending);
        // `duration` of still standing measures it
        for _ in 0..samples(cfg.duration) {
            assert!(a.update(&soles, &u_imu, true, 1.0, &still).is_none());
        }
        let Alignment::Applied(got) = a.result else {
            panic!("not measured: {:?}", a.result)
        };
        assert!((got * u_imu - u_kin).norm() < 1e-12);
        // then it comes in over `blend`, never turning back, and stays
        let mut last = 0.0;
        let mut parts = Vec::new();
        while let Some(c) = a.update(&soles, &u_imu, true, 1.0, &still) {
            assert!(c.angle() > last);
            last = c.angle();
            parts.push(c);
        }
        assert_eq!(parts.len(), samples(cfg.blend));
        assert!(parts.last().unwrap().angle_to(&got) < 1e-12);
        assert!(!a.active(), "done: the estimator stops feeding it");
        assert!(
            a.update(&soles, &u_imu, true, 1.0, &still).is_none(),
            "once"
        );
    }

    #[test]
    fn a_one_sample_dip_of_the_load_does_not_restart_the_settling_but_a_lift_does() {
        let dt = 0.001;
        let mut a = ImuAlignment::new(on(), dt);
        let (up, still) = (Vector3::z(), Vector3::zeros());
        for _ in 0..400 {
            a.update(&[up; 2], &up, true, 1.0, &still);
        }
        let before = a.standing_for;
        assert!(before > 0.2, "standing for {before}");
        a.update(&[up; 2], &up, true, 0.3, &still);
        assert!(a.standing_for > before, "a 1 ms dip restarted it");
        // the gantry's light touch: both soles loaded, a tenth of the weight on them
        for _ in 0..1000 {
            a.update(&[up; 2], &up, true, 0.1, &still);
        }
        assert_eq!(a.standing_for, 0.0);
    }

    #[test]
    fn a_tilt_past_the_limit_or_soles_that_disagree_are_refused_and_disabled_measures_nothing() {
        let dt = 0.01;
        let u_kin = Vector3::z();
        let soles = [u_kin; 2];
        let u_imu = UnitQuaternion::from_euler_angles(0.1, 0.0, 0.0) * u_kin;
        let mut a = ImuAlignment::new(on(), dt);
        for _ in 0..200 {
            assert!(a
                .update(&soles, &u_imu, true, 1.0, &Vector3::zeros())
                .is_none());
        }
        assert!(matches!(a.result, Alignment::TooTilted(t) if (t - 0.1).abs() < 1e-9));
        // a knee encoder 0.02 rad off tilts one sole's normal in pitch
        let bent = UnitQuaternion::from_euler_angles(0.0, 0.02, 0.0) * u_kin;
        let mut c = ImuAlignment::new(on(), dt);
        for _ in 0..200 {
            assert!(c
                .update(&[u_kin, bent], &u_kin, true, 1.0, &Vector3::zeros())
                .is_none());
        }
        assert!(matches!(c.result, Alignment::SolesDisagree(t) if (t - 0.02).abs() < 1e-9));
        let mut b = ImuAlignment::new(AlignmentConfig::default(), dt);
        for _ in 0..200 {
            assert!(b
                .update(&soles, &u_imu, true, 1.0, &Vector3::zeros())
                .is_none());
        }
        assert_eq!(b.result, Alignment::Pending);
        assert!(!a.active() && !c.active() && !b.active());
    }
}
