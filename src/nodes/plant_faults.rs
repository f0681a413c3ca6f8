//! The sim node's share of a plant perturbation (sim_bridge/src/perturb.rs): set-points applied
//! late, samples delivered late, a tilted IMU and mis-zeroed encoders. The plant's own share
//! (masses, friction) is in the URDF and the plant configuration.

use lcmtypes::draco::{command_t, sensors_t};
use nalgebra::{UnitQuaternion, Vector3};
use sim_bridge::perturb::Perturbation;
use std::collections::VecDeque;

/// A fixed delay of `steps` pushes: each push returns what was pushed `steps` pushes before
/// (the first value until then).
#[derive(Debug, Clone)]
pub struct DelayLine<T> {
    buf: VecDeque<T>,
    steps: usize,
}

impl<T: Clone> DelayLine<T> {
    /// A delay of `steps`.
    pub fn new(steps: usize) -> Self {
        DelayLine {
            buf: VecDeque::with_capacity(steps + 1),
            steps,
        }
    }

    /// Pushes `x` and returns the value `steps` pushes old.
    pub fn push(&mut self, x: T) -> T {
        self.buf.push_back(x);
        if self.buf.len() > self.steps {
            self.buf.pop_front().expect("not empty")
        } else {
            self.buf.front().expect("not empty").clone()
        }
    }
}

/// The sim node's faults of one run.
pub struct PlantFaults {
    commands: DelayLine<Option<command_t>>,
    samples: DelayLine<sensors_t>,
    /// Rotation of the IMU's frame relative to where the model has it (about x).
    imu_mount: UnitQuaternion<f64>,
    /// `(model joint, offset)`.
    encoder_offset: Vec<(usize, f64)>,
}

impl PlantFaults {
    /// From `p`, with joint names resolved in `model`.
    pub fn new(p: &Perturbation, model: &model::Model) -> anyhow::Result<Self> {
        let encoder_offset = p
            .encoder_offset
            .iter()
            .map(|(name, off)| {
                model.joint_id(name).map(|j| (j, *off)).ok_or_else(|| {
                    anyhow::anyhow!("--encoder-offset: the model has no joint {name}")
                })
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(PlantFaults {
            commands: DelayLine::new(p.actuation_delay_steps),
            samples: DelayLine::new(p.sensor_delay_steps),
            imu_mount: UnitQuaternion::from_axis_angle(&Vector3::x_axis(), p.imu_tilt),
            encoder_offset,
        })
    }

    /// The command the actuators apply this step, given the latest one.
    pub fn applied_command(&mut self, latest: &Option<command_t>) -> Option<command_t> {
        self.commands.push(latest.clone())
    }

    /// What a tilted IMU and mis-zeroed encoders report instead of the truth in `m`: the
    /// sensor frame is the IMU frame turned by `R_m`, so it reports `R R_m`, `R_mᵀ ω`, `R_mᵀ a`.
    pub fn mount(&self, m: &mut sensors_t) {
        for &(j, off) in &self.encoder_offset {
            m.q[j] += off;
        }
        if self.imu_mount.angle() == 0.0 {
            return;
        }
        let [w, x, y, z] = m.imu_quat;
        let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let q = (r * self.imu_mount).into_inner();
        m.imu_quat = [q.w, q.i, q.j, q.k];
        let inv = self.imu_mount.inverse();
        m.imu_gyro = (inv * Vector3::from(m.imu_gyro)).into();
        m.imu_accel = (inv * Vector3::from(m.imu_accel)).into();
    }

    /// The sample the stack sees now: the readings of `steps` samples ago under the current
    /// sequence number and time (the bridge's stamps stay its own).
    pub fn delivered(&mut self, m: sensors_t) -> sensors_t {
        let (seq, utime) = (m.seq, m.utime);
        let mut out = self.samples.push(m);
        out.seq = seq;
        out.utime = utime;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delay_line_returns_what_was_pushed_steps_ago() {
        let mut d = DelayLine::new(2);
        let out: Vec<i32> = (1..=5).map(|x| d.push(x)).collect();
        assert_eq!(out, [1, 1, 1, 2, 3]);
        let mut none = DelayLine::new(0);
        assert_eq!((1..=3).map(|x| none.push(x)).collect::<Vec<_>>(), [1, 2, 3]);
    }

    #[test]
    fn a_tilted_imu_reports_gravity_turned_by_its_tilt() {
        let p = Perturbation {
            imu_tilt: 0.1,
            ..Default::default()
        };
        let model = model::Model::from_urdf_str(
            r#"<robot name="r"><link name="a"/><link name="b"/>
            <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
            <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
            model::BaseKind::Fixed,
        )
        .unwrap();
        let f = PlantFaults::new(&p, &model).unwrap();
        let mut m = sensors_t {
            imu_quat: [1.0, 0.0, 0.0, 0.0],
            imu_accel: [0.0, 0.0, 9.81],
            ..Default::default()
        };
        f.mount(&mut m);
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
}
