//! `draco node hw`: the EtherCAT bridge on LCM. Each cycle it encodes the safety gate's
//! outputs, exchanges process data, decodes the boards into DRACO_SENSORS (seq = cycle), and
//! takes DRACO_COMMAND into the gate. Pacing: real time (hardware; absolute deadlines at the
//! bus rate) or lockstep (HIL on the software SubDevices: the next cycle waits for the command
//! answering the last sample, with a timeout that is counted). DRACO_USER_CMD e-stop and the
//! Medulla's e-stop input stop the robot. Publishes DRACO_BRIDGE_STATUS at 10 Hz.

use super::admission::{CommandOrder, Stamped};
use super::{inbox, utime, Inbox, Node};
use hw_bridge::bridge::Bridge;
use hw_bridge::master::{Master, MasterError};
use hw_bridge::timing::{Pacer, Samples};
use hw_bridge::{BusConfig, JointCommand, Mode};
use lcmtypes::channels;
use lcmtypes::draco::{bridge_status_t, command_t, robot_info_t, sensors_t, user_cmd_t};
use std::time::{Duration, Instant};

/// How close to a real-time cycle's deadline commands stop being waited for: the pacer's own
/// final spin.
const SPIN: Duration = Duration::from_micros(50);

fn arr(v: &[f64]) -> [f64; 27] {
    let mut a = [0.0; 27];
    a.copy_from_slice(v);
    a
}

/// How the cycle is paced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pacing {
    /// Absolute deadlines at the bus rate.
    Realtime,
    /// After the command answering the last sample, or this wall-time timeout.
    Lockstep(Duration),
}

/// The hw node.
pub struct HwNode {
    master: Master,
    bridge: Bridge,
    pacing: Pacing,
    pacer: Pacer,
    period: f64,
    started: Instant,
    arm: bool,
    seq: i64,
    commands: Option<Inbox<command_t>>,
    user: Option<Inbox<user_cmd_t>>,
    answered: bool,
    waiting_since: Instant,
    jc: JointCommand,
    status: bridge_status_t,
    wake: Samples,
    exchange: Samples,
    bad_cycles: i64,
    model_joints: Vec<String>,
    damping_kd: f64,
    watchdog_us: i64,
    /// Which DRACO_COMMAND messages are taken (src/nodes/admission.rs).
    cmd_order: CommandOrder,
    lost: Option<String>,
    /// Bus time of the last cycle [s].
    last_cycle_t: Option<f64>,
    /// How the last cycle's wake missed its deadline.
    last_wake_late: Duration,
    /// The bridge's own timing at the first watchdog trip.
    first_trip: Option<TripTiming>,
}

/// The bridge's own timing at a watchdog trip: whether the bridge itself was late (a long gap
/// since its previous cycle) or the stack's answer was.
#[derive(Debug, Clone, Copy)]
struct TripTiming {
    /// The cycle that tripped.
    cycle: i64,
    /// Age of the newest answered sample [s].
    age_s: f64,
    /// Bus time since the cycle before [s].
    gap_s: f64,
    /// How late this cycle's wake was [s].
    wake_late_s: f64,
}

impl HwNode {
    /// A node over a master already in OP. `arm`: torque allowed once commands arrive.
    pub fn new(master: Master, bus: &BusConfig, pacing: Pacing, arm: bool) -> anyhow::Result<Self> {
        let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
        let bridge = Bridge::new(bus, &model, 20.0)?;
        let n = model.njoints();
        let period = 1.0 / bus.cycle_hz;
        Ok(HwNode {
            master,
            bridge,
            pacing,
            pacer: Pacer::new(Duration::from_secs_f64(period)),
            period,
            started: Instant::now(),
            arm,
            seq: 0,
            commands: None,
            user: None,
            answered: false,
            waiting_since: Instant::now(),
            jc: JointCommand::zeros(n),
            status: bridge_status_t {
                bridge: "hw".into(),
                ..Default::default()
            },
            wake: Samples::with_capacity(200),
            exchange: Samples::with_capacity(200),
            bad_cycles: 0,
            model_joints: model.joint_names.clone(),
            damping_kd: bus.damping_kd,
            watchdog_us: (bus.watchdog_ms * 1e3).round() as i64,
            cmd_order: CommandOrder::new(),
            lost: None,
            last_cycle_t: None,
            last_wake_late: Duration::ZERO,
            first_trip: None,
        })
    }

    /// Bus time of this cycle [s]: cycles × period in lockstep, wall time in real time.
    fn now(&self) -> f64 {
        match self.pacing {
            Pacing::Lockstep(_) => self.seq as f64 * self.period,
            Pacing::Realtime => self.started.elapsed().as_secs_f64(),
        }
    }

    /// Bus time of the sample the next cycle publishes.
    fn next_sample_time(&self) -> f64 {
        match self.pacing {
            Pacing::Lockstep(_) => (self.seq + 1) as f64 * self.period,
            Pacing::Realtime => self.started.elapsed().as_secs_f64(),
        }
    }

    /// `DRACO_COMMAND` → joint command; per-joint damping and off modes become gains.
    fn take_command(&mut self, c: &command_t) {
        let j = &mut self.jc;
        for i in 0..j.q.len() {
            let (q, qd, tau, kp, kd) = match c.joint_mode[i] {
                command_t::MODE_JOINT_IMPEDANCE => {
                    (c.q_des[i], c.qd_des[i], c.tau_ff[i], c.kp[i], c.kd[i])
                }
                command_t::MODE_DAMPING => (0.0, 0.0, 0.0, 0.0, self.damping_kd),
                _ => (0.0, 0.0, 0.0, 0.0, 0.0),
            };
            (j.q[i], j.qd[i], j.tau[i], j.kp[i], j.kd[i]) = (q, qd, tau, kp, kd);
        }
    }

    /// Offers the commands received to the gate.
    fn take_commands(&mut self) {
        let now = self.now();
        let inbox = self.commands.as_ref().expect("attached").clone();
        while let Some(c) = inbox.borrow_mut().pop_front() {
            // answers a sample this bridge sent, advancing, not stale; the watchdog counts
            // from that sample's time
            let Ok(sample_us) = self
                .cmd_order
                .admit(c.stamp(), utime(now), self.watchdog_us)
            else {
                continue;
            };
            self.take_command(&c);
            if self.bridge.command(sample_us as f64 * 1e-6, &self.jc) {
                self.answered |= c.seq == self.seq;
            }
        }
    }

    fn cycle(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let now = self.now();
        let t = self.next_sample_time();
        let (bridge, master) = (&mut self.bridge, &mut self.master);
        master.with_io(|i, _, out| bridge.write(i, out));
        let t0 = Instant::now();
        let r = master.cycle();
        self.exchange.push(t0.elapsed());
        let healthy = match &r {
            Ok(r) => r.healthy(master.names().len()),
            Err(_) => false,
        };
        if let (Ok(c), Pacing::Realtime) = (&r, self.pacing) {
            if let Some((_, wait)) = c.dc {
                self.pacer.align(wait.saturating_sub(t0.elapsed()));
            }
        }
        if !healthy {
            self.bad_cycles += 1;
            if self.lost.is_none() {
                // the first bad cycle: find out which boards are gone (named in the status)
                self.lost = Some(master.absent().join(", "));
            }
        }
        master.with_io(|i, inp, _| bridge.read(i, inp));
        bridge.after_read(now);
        let trips = bridge.gate.stats().watchdog_trips;
        let mode = bridge.decide(now, healthy);
        let stats = bridge.gate.stats();
        if stats.watchdog_trips > trips && self.first_trip.is_none() {
            self.first_trip = Some(TripTiming {
                cycle: self.seq + 1,
                age_s: stats.watchdog_age_us as f64 * 1e-6,
                gap_s: self.last_cycle_t.map_or(0.0, |t| now - t),
                wake_late_s: self.last_wake_late.as_secs_f64(),
            });
        }
        self.last_cycle_t = Some(now);
        self.seq += 1;
        let rd = &bridge.readings;
        let s = &rd.sensillum;
        let msg = sensors_t {
            utime: utime(t),
            seq: self.seq,
            q: arr(&rd.joints.q),
            qd: arr(&rd.joints.qd),
            tau: arr(&rd.joints.tau),
            imu_quat: s.imu_quat,
            imu_gyro: s.imu_gyro,
            imu_accel: s.imu_accel,
            foot_force_z: s.force_z,
            foot_contact: [s.force_z[0] > 30.0, s.force_z[1] > 30.0],
        };
        self.cmd_order.sent(msg.stamp());
        lcm.publish(channels::SENSORS, &msg)?;
        self.status_message(lcm, now, mode, r.err())?;
        self.answered = false;
        self.waiting_since = Instant::now();
        Ok(())
    }

    /// DRACO_BRIDGE_STATUS (at 10 Hz and on a mode change); `utime` is the bus time of the
    /// decision it reports.
    fn status_message(
        &mut self,
        lcm: &mut lcm::Lcm,
        now: f64,
        mode: Mode,
        err: Option<MasterError>,
    ) -> anyhow::Result<()> {
        let m = match mode {
            Mode::Off => bridge_status_t::MODE_OFF,
            Mode::Damping => bridge_status_t::MODE_DAMPING,
            Mode::Running => bridge_status_t::MODE_RUNNING,
            Mode::Fault => bridge_status_t::MODE_FAULT,
        };
        if self.seq % 100 != 0 && m == self.status.mode && err.is_none() {
            return Ok(());
        }
        let g = self.bridge.gate.stats();
        let st = &mut self.status;
        st.utime = utime(now);
        st.cycles = self.seq;
        st.mode = m;
        st.watchdog_trips = g.watchdog_trips as i64;
        st.commands_rejected = (g.refused + self.cmd_order.dropped()) as i64;
        st.commands_clamped = g.clamped as i64;
        st.decode_failures = lcm.decode_failures() as i64;
        st.faults = (if g.faults > 0 && mode == Mode::Fault {
            bridge_status_t::FAULT_BUS
        } else {
            0
        }) | (if g.estops > 0 && mode != Mode::Running {
            bridge_status_t::FAULT_ESTOP
        } else {
            0
        }) | (if mode == Mode::Damping && g.watchdog_trips > 0 {
            bridge_status_t::FAULT_WATCHDOG
        } else {
            0
        });
        st.fault_text = match (&err, mode) {
            (Some(e), _) => e.to_string(),
            (None, Mode::Fault) => format!(
                "bus fault: {} bad cycles (working counter or SubDevice state); not answering: {}",
                self.bad_cycles,
                match self.lost.as_deref() {
                    Some("") | None => "none",
                    Some(l) => l,
                }
            ),
            (None, Mode::Damping) if g.watchdog_trips > 0 => format!(
                "watchdog: a command came too late ({} trips){}; damping until re-armed",
                g.watchdog_trips,
                self.first_trip.map_or(String::new(), |f| format!(
                    ", the first at cycle {}: the newest answered sample {:.1} ms old, \
                     {:.1} ms of bus time since the cycle before, the wake {:.2} ms late",
                    f.cycle,
                    f.age_s * 1e3,
                    f.gap_s * 1e3,
                    f.wake_late_s * 1e3
                ))
            ),
            _ => String::new(),
        };
        let p = self.exchange.percentiles();
        (st.loop_p50_us, st.loop_p99_us, st.loop_max_us) = (p.p50, p.p99, p.max);
        self.exchange.clear();
        self.wake.clear();
        lcm.publish(channels::BRIDGE_STATUS, &self.status)?;
        if self.seq % 1000 == 0 {
            let info = robot_info_t {
                utime: self.status.utime,
                robot: "draco3".into(),
                n_joints: self.model_joints.len() as i32,
                joint_names: self.model_joints.clone(),
                ..Default::default()
            };
            lcm.publish(channels::ROBOT_INFO, &info)?;
        }
        Ok(())
    }

    /// Cycles so far and those with a bus error.
    pub fn counts(&self) -> (i64, i64) {
        (self.seq, self.bad_cycles)
    }
}

impl Node for HwNode {
    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        self.commands = Some(inbox(lcm, channels::COMMAND, 64)?);
        self.user = Some(inbox(lcm, channels::USER_CMD, 64)?);
        self.started = Instant::now();
        if self.arm {
            self.bridge.gate.arm(0.0);
        }
        self.cycle(lcm)
    }

    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<bool> {
        let now = self.now();
        let user = self.user.as_ref().expect("attached").clone();
        while let Some(u) = user.borrow_mut().pop_front() {
            match u.behavior {
                user_cmd_t::ESTOP => self.bridge.gate.estop(now),
                user_cmd_t::ARM if self.arm => {
                    if self.bridge.gate.arm(now) {
                        eprintln!("hw: t {now:.3} s: armed, gains ramp in");
                    } else {
                        eprintln!("hw: t {now:.3} s: already armed and running, nothing changes");
                    }
                }
                user_cmd_t::ARM => {
                    eprintln!("hw: arm refused: the bridge was started without --arm")
                }
                _ => {}
            }
        }
        self.take_commands();
        match self.pacing {
            Pacing::Realtime => {
                // commands are taken as they arrive, up to the deadline: an answer that came
                // in time acts in the very next cycle
                while let Some(left) = self.pacer.until_deadline().checked_sub(SPIN) {
                    if hw_bridge::timing::wait_readable(lcm.fileno(), left)? {
                        lcm.handle_pending()?;
                        self.take_commands();
                    }
                }
                let late = self.pacer.wait();
                self.wake.push(late);
                self.last_wake_late = late;
                self.cycle(lcm)?;
            }
            Pacing::Lockstep(timeout) => {
                if self.answered {
                    self.cycle(lcm)?;
                } else if self.waiting_since.elapsed() > timeout {
                    self.status.lockstep_timeouts += 1;
                    self.cycle(lcm)?;
                }
            }
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use hw_bridge::{ActuationMap, ActuatorCommand, BusConfig, JointCommand, SafetyConfig};

    /// What the controller asks of each actuator in normal running (its `[impedance]` gains)
    /// lies inside the gate's gain bounds: the gate clamps only what is abnormal.
    #[test]
    fn the_controllers_gains_lie_inside_the_gates_bounds() {
        let root = concat!(env!("CARGO_MANIFEST_DIR"), "/robots");
        let dir = model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap();
        let model = model::draco3(&dir, model::BaseKind::Floating).unwrap();
        let cfg = ctrl::config::WbcConfig::draco3(&dir).unwrap();
        let bus = BusConfig::load(dir.ethercat_toml()).unwrap();
        let map = ActuationMap::new(&bus, &model).unwrap();
        let gate = SafetyConfig::new(&bus, &map, map.limits(&model));
        let n = model.njoints();
        let mut jc = JointCommand {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            tau: vec![0.0; n],
            kp: vec![0.0; n],
            kd: vec![0.0; n],
        };
        for (j, name) in model.joint_names.iter().enumerate() {
            let (kp, kd) = cfg.impedance_of(name);
            (jc.kp[j], jc.kd[j]) = (kp, kd);
        }
        let mut act = vec![ActuatorCommand::default(); map.len()];
        map.actuator_commands(&jc, &mut act);
        for ((a, g), name) in act.iter().zip(&gate.gains).zip(map.names()) {
            assert!(a.kp > 0.0, "{name}: no stiffness from wbc.toml");
            assert!(
                a.kp <= g.kp_max && a.kd <= g.kd_max,
                "{name}: the controller's {a:?} exceeds the gate's {g:?}"
            );
        }
    }
}
