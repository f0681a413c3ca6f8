//! The joints in the viewer: what each measured (DRACO_SENSORS: `joints/q`, `qd`, `tau`, and
//! the soles' forces) and what was sent to the bridge for it (DRACO_COMMAND: `joints/q_des`,
//! `tau_ff`), the command on the tick of the sample it answers. A bring-up run's recording has
//! no estimator or controller channels: these plots are what it shows.

use super::{Logger, Stream};
use crate::paths::{JOINTS, SERIES};
use lcmtypes::draco::{command_t, sensors_t};

impl Logger {
    /// DRACO_SENSORS: every joint's reading and the soles' forces.
    pub(super) fn on_sensors(&mut self, m: &sensors_t) -> anyhow::Result<()> {
        self.set_time(m.utime, Some((Stream::Sensors, m.seq)));
        self.q_enc = m.q;
        for (name, v) in [("q", &m.q), ("qd", &m.qd), ("tau", &m.tau)] {
            self.scalars(JOINTS, name, v)?;
        }
        self.scalars(SERIES, "foot_force/measured", &m.foot_force_z)
    }

    /// DRACO_COMMAND: each joint's position set point and feed-forward torque, on the tick of
    /// the sample before it.
    pub(super) fn on_command(&mut self, m: &command_t) -> anyhow::Result<()> {
        self.set_time(m.utime, None);
        self.scalars(JOINTS, "q_des", &m.q_des)?;
        self.scalars(JOINTS, "tau_ff", &m.tau_ff)
    }
}
