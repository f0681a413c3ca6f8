//! What the robot's sensors report in one cycle, and the two ways a perturbed plant's sensors
//! lie about it (README, "A plant that differs from the model"): an IMU mounted turned and
//! mis-zeroed encoders.

use crate::perturb::Perturbation;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The sole force above which a sample flags its foot in contact (N): well above the sensors'
/// noise, well below a loaded sole's share of the robot's weight.
pub const FOOT_CONTACT_N: f64 = 30.0;

/// One cycle of the robot's sensors (joints in model order).
#[derive(Debug, Default, PartialEq)]
pub struct SensorSample {
    /// Plant time of the sample (s).
    pub t: f64,
    /// Encoder positions (rad).
    pub q: Vec<f64>,
    /// Encoder velocities (rad/s).
    pub qd: Vec<f64>,
    /// Measured joint torques (N m).
    pub tau: Vec<f64>,
    /// IMU attitude (w, x, y, z).
    pub imu_quat: [f64; 4],
    /// Gyro, in the IMU frame (rad/s).
    pub imu_gyro: [f64; 3],
    /// Specific force, in the IMU frame (m/s²).
    pub imu_accel: [f64; 3],
    /// Sole normal forces, left and right (N).
    pub foot_force_z: [f64; 2],
    /// Each sole's force above [`FOOT_CONTACT_N`].
    pub foot_contact: [bool; 2],
}

impl Clone for SensorSample {
    fn clone(&self) -> Self {
        let mut s = SensorSample::default();
        s.clone_from(self);
        s
    }

    /// Copies into the buffers already held (no allocation once they have the size).
    fn clone_from(&mut self, s: &Self) {
        self.t = s.t;
        self.q.clone_from(&s.q);
        self.qd.clone_from(&s.qd);
        self.tau.clone_from(&s.tau);
        self.imu_quat = s.imu_quat;
        self.imu_gyro = s.imu_gyro;
        self.imu_accel = s.imu_accel;
        self.foot_force_z = s.foot_force_z;
        self.foot_contact = s.foot_contact;
    }
}

/// An encoder that reads `offset` more than the joint's angle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderOffset {
    /// The mis-zeroed joint.
    pub joint: model::JointId,
    /// What it adds (rad).
    pub offset: f64,
}

/// The perturbation has an encoder offset on a joint the model lacks.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--encoder-offset: the model has no joint {0}")]
pub struct UnknownJoint(pub String);

/// How the sensors are mounted relative to where the model has them.
#[derive(Clone, Debug)]
pub struct Mounting {
    /// Rotation of the IMU's frame relative to the model's IMU frame (about x).
    imu_mount: UnitQuaternion<f64>,
    encoder_offset: Vec<EncoderOffset>,
}

impl Mounting {
    /// The mounting of `p`, with joint names resolved in `model`.
    pub fn new(p: &Perturbation, model: &model::Model) -> Result<Self, UnknownJoint> {
        let encoder_offset = p
            .encoder_offset
            .iter()
            .map(|(name, off)| {
                let joint = model
                    .joint_id(name)
                    .ok_or_else(|| UnknownJoint(name.clone()))?;
                Ok(EncoderOffset {
                    joint,
                    offset: *off,
                })
            })
            .collect::<Result<_, UnknownJoint>>()?;
        Ok(Mounting {
            imu_mount: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), p.imu_tilt),
            encoder_offset,
        })
    }

    /// What a turned IMU and mis-zeroed encoders report instead of the truth in `m`: the
    /// sensor frame is the IMU frame turned by `R_m`, so it reports `R R_m`, `R_mᵀ ω`, `R_mᵀ a`.
    pub fn apply(&self, m: &mut SensorSample) {
        for e in &self.encoder_offset {
            m.q[e.joint] += e.offset;
        }
        if self.imu_mount.angle() == 0.0 {
            return;
        }
        let [w, x, y, z] = m.imu_quat;
        let r = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
        let q = (r * self.imu_mount).into_inner();
        m.imu_quat = [q.w, q.i, q.j, q.k];
        let inv = self.imu_mount.inverse();
        m.imu_gyro = (inv * Vector3::from(m.imu_gyro)).into();
        m.imu_accel = (inv * Vector3::from(m.imu_accel)).into();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one_joint() -> model::Model {
        model::Model::from_urdf_str(
            r#"<robot name="r"><link name="a"/><link name="b"/>
            <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
            model::BaseKind::Fixed,
        )
        .unwrap()
    }

    #[test]
    fn a_tilted_imu_reports_gravity_turned_by_its_tilt() {
        let p = Perturbation {
            imu_tilt: 0.1,
            ..Default::default()
        };
        let f = Mounting::new(&p, &one_joint()).unwrap();
        let mut m = SensorSample {
            imu_quat: [1.0, 0.0, 0.0, 0.0],
            imu_accel: [0.0, 0.0, 9.81],
            ..Default::default()
        };
        f.apply(&mut m);
        // the sensor's y axis now leans toward world z: gravity shows on +y
        assert!(
            (m.imu_accel[1] - 9.81 * 0.1f64.sin()).abs() < 1e-12,
            "{:?}",
            m.imu_accel
        );
        assert!((m.imu_accel[2] - 9.81 * 0.1f64.cos()).abs() < 1e-12);
        assert!(
            (m.imu_quat[1] - (0.05f64).sin()).abs() < 1e-12,
            "{:?}",
            m.imu_quat
        );
    }

    #[test]
    fn an_offset_names_a_joint_of_the_model() {
        let p = Perturbation {
            encoder_offset: vec![("j".into(), 0.02), ("k".into(), 0.01)],
            ..Default::default()
        };
        let e = Mounting::new(&p, &one_joint()).unwrap_err();
        assert_eq!(e, UnknownJoint("k".into()));
        let ok = Perturbation {
            encoder_offset: vec![("j".into(), 0.02)],
            ..Default::default()
        };
        let mut m = SensorSample {
            q: vec![0.5],
            ..Default::default()
        };
        Mounting::new(&ok, &one_joint()).unwrap().apply(&mut m);
        assert!((m.q[0] - 0.52).abs() < 1e-15, "{:?}", m.q);
    }
}
