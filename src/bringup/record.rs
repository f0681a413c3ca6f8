//! The `.lcmlog` of a bring-up run (`draco bringup run --log PATH`, docs/bringup.md "Report"):
//! every cycle's DRACO_SENSORS (the joints as the boards read them, the IMU, the soles) and
//! DRACO_COMMAND (what the gate sent the boards, in joint space: the ramp, the damping, the
//! e-stop's off), and DRACO_BRIDGE_STATUS at 10 Hz and on a change of mode, stamped in
//! simulated time; `draco log to-rrd` and lcm-logplayer read it like any run's.

use super::robot::Reading;
use crate::nodes::utime;
use hw_bridge::{ActuationMap, ActuatorCommand, JointCommand, Mode};
use lcmtypes::draco::{bridge_status_t, command_t, sensors_t};
use lcmtypes::{channels, Message};
use std::path::{Path, PathBuf};

/// A bring-up run's log.
pub struct Recording {
    log: lcm::log::LogWriter,
    /// Where it is written.
    pub path: PathBuf,
    joint: JointCommand,
    last_mode: Option<Mode>,
}

fn wire_mode(m: Mode) -> i8 {
    match m {
        Mode::Running => command_t::MODE_JOINT_IMPEDANCE,
        Mode::Damping | Mode::Fault => command_t::MODE_DAMPING,
        Mode::Off => command_t::MODE_OFF,
    }
}

impl Recording {
    /// A log at `path` for `joints` joints.
    pub fn create(path: &Path, joints: usize) -> anyhow::Result<Self> {
        let zeros = || vec![0.0; joints];
        Ok(Recording {
            log: lcm::log::LogWriter::create(path)?,
            path: path.into(),
            joint: JointCommand {
                q: zeros(),
                qd: zeros(),
                tau: zeros(),
                kp: zeros(),
                kd: zeros(),
            },
            last_mode: None,
        })
    }

    fn put(&mut self, t: f64, channel: &str, m: &impl Message) -> anyhow::Result<()> {
        Ok(self.log.write(utime(t), channel, &m.encode()?)?)
    }

    /// Cycle `seq`: the reading `r`, and the outputs `out` the gate decided in `mode`.
    pub fn cycle(
        &mut self,
        seq: u64,
        map: &ActuationMap,
        r: &Reading,
        out: &[ActuatorCommand],
        mode: Mode,
    ) -> anyhow::Result<()> {
        let seq = seq as i64;
        let j = &r.joints;
        let sensors = sensors_t {
            utime: utime(r.t),
            seq,
            q: j.q.as_slice().try_into()?,
            qd: j.qd.as_slice().try_into()?,
            tau: j.tau.as_slice().try_into()?,
            imu_quat: r.imu_quat,
            imu_gyro: r.imu_gyro,
            imu_accel: r.imu_accel,
            foot_force_z: r.foot_force_z,
            foot_contact: r.foot_contact,
        };
        self.put(r.t, channels::SENSORS, &sensors)?;
        map.joint_command(out, &mut self.joint);
        let c = &self.joint;
        let wire = wire_mode(mode);
        let command = command_t {
            utime: utime(r.t),
            seq,
            mode: wire,
            joint_mode: [wire; model::description::JOINT_COUNT],
            q_des: c.q.as_slice().try_into()?,
            qd_des: c.qd.as_slice().try_into()?,
            tau_ff: c.tau.as_slice().try_into()?,
            kp: c.kp.as_slice().try_into()?,
            kd: c.kd.as_slice().try_into()?,
            knee_int_force: [0.0; 2],
        };
        self.put(r.t, channels::COMMAND, &command)?;
        if seq % 100 == 0 || self.last_mode != Some(mode) {
            let status = bridge_status_t {
                utime: utime(r.t),
                bridge: "bringup-sim".into(),
                mode: match mode {
                    Mode::Running => bridge_status_t::MODE_RUNNING,
                    Mode::Off => bridge_status_t::MODE_OFF,
                    Mode::Damping | Mode::Fault => bridge_status_t::MODE_DAMPING,
                },
                cycles: seq,
                ..Default::default()
            };
            self.put(r.t, channels::BRIDGE_STATUS, &status)?;
            self.last_mode = Some(mode);
        }
        Ok(())
    }
}
