//! `draco node sim`: the Bullet plant on LCM. Lockstep (default): publish DRACO_SENSORS with
//! seq k, wait for the DRACO_COMMAND answering k (a timeout applies damping for that step and is
//! counted), apply it through the emulated joint-impedance firmware, step. Real time
//! (`--realtime`): step on the wall clock with the latest command; a command older than the
//! watchdog puts the joints in damping. DRACO_SIM_CTRL pushes, holds/releases the gantry,
//! resets and pauses. Publishes DRACO_SIM_TRUTH every step, DRACO_BRIDGE_STATUS at 10 Hz and
//! DRACO_ROBOT_INFO at 1 Hz.

use super::admission::{CommandOrder, Stamped};
use super::base_msg::{self, QuatInput};
use super::{inbox, utime, Inbox, Node};
use lcmtypes::channels;
use lcmtypes::draco::{
    bridge_status_t, command_t, robot_info_t, sensors_t, sim_ctrl_t, sim_truth_t,
};
use sim_bridge::firmware::SetPoint;
use sim_bridge::{Firmware, JointMode, Plant, Push};
use std::time::{Duration, Instant};

mod ethercat;
mod start;

use ethercat::EcatSide;
use start::urdf_hash;
pub use start::{base_for, standing_start};

/// The sole force above which a sensor sample flags its foot in contact (N): well above the
/// sensors' noise, well below a loaded sole's share of the robot's weight.
const FOOT_CONTACT_N: f64 = 30.0;

/// Options of the sim node.
#[derive(Clone, Debug)]
pub struct SimOptions {
    /// Step on the wall clock instead of lockstep.
    pub realtime: bool,
    /// Lockstep wait before a step is taken in damping (wall time).
    pub lockstep_timeout: Duration,
    /// Real-time watchdog: a command older than this (sim time) means damping.
    pub watchdog: f64,
    /// Start held by the gantry.
    pub gantry: bool,
    /// Stop after this much simulated time (s).
    pub duration: Option<f64>,
    /// Initial height of the sole frames above the ground (m).
    pub drop_height: f64,
    /// Bullet constraint-solver iterations per step (default: the plant's, 50).
    pub solver_iterations: Option<usize>,
    /// Bullet solver residual threshold (default: the plant's).
    pub solver_residual: Option<f64>,
    /// Sensor noise (`None`: perfect sensors).
    pub noise: Option<sim_bridge::noise::NoiseConfig>,
    /// Serve the joints and sensors as software EtherCAT SubDevices on this interface
    /// instead of DRACO_SENSORS / DRACO_COMMAND (hardware in the loop, `draco node hw`
    /// on the other end).
    pub ethercat: Option<String>,
    /// How the plant differs from the model (sim_bridge/src/perturb.rs).
    pub perturbation: sim_bridge::perturb::Perturbation,
    /// Where the perturbed URDF is written when the perturbation changes masses (default: the
    /// temporary directory).
    pub plant_urdf: Option<std::path::PathBuf>,
}

impl Default for SimOptions {
    fn default() -> Self {
        SimOptions {
            realtime: false,
            lockstep_timeout: Duration::from_millis(200),
            watchdog: 0.005,
            gantry: true,
            duration: None,
            drop_height: 0.005,
            noise: None,
            ethercat: None,
            solver_iterations: None,
            solver_residual: None,
            perturbation: Default::default(),
            plant_urdf: None,
        }
    }
}

/// The sim node.
pub struct SimNode {
    plant: Plant,
    model: model::Model,
    /// The model's `torso_com_link` frame, where a push with no link applies.
    torso_com: usize,
    data: model::Data,
    firmware: Firmware,
    opts: SimOptions,
    commands: Option<Inbox<command_t>>,
    ctrl: Option<Inbox<sim_ctrl_t>>,
    cmd: Option<command_t>,
    cmd_time: f64,
    /// Which DRACO_COMMAND messages are taken (src/nodes/admission.rs).
    cmd_order: CommandOrder,
    seq: i64,
    noise: Option<sim_bridge::noise::SensorNoise>,
    waiting_since: Option<Instant>,
    started: Instant,
    t0_sim: f64,
    paused: bool,
    initial: (Vec<f64>, [f64; 3]),
    status: bridge_status_t,
    loop_times: Vec<f64>,
    /// Wall time spent in the plant's steps (Bullet and the state read), s.
    plant_wall: f64,
    /// Joint torques of the emulated firmware for the next step (model order).
    tau: Vec<f64>,
    last_step: Instant,
    q: Vec<f64>,
    v: Vec<f64>,
    model_hash: String,
    ecat: Option<Box<EcatSide>>,
    faults: super::plant_faults::PlantFaults,
    /// The URDF the plant loaded (the perturbed copy when masses differ from the model's).
    pub plant_urdf: std::path::PathBuf,
}

impl SimNode {
    /// Loads DRACO 3 standing in its nominal posture, soles `drop_height` above the ground.
    pub fn new(opts: SimOptions) -> anyhow::Result<Self> {
        let dir = crate::robot::dir()?;
        let start::Loaded {
            plant,
            model,
            urdf: plant_urdf,
            q0,
            base,
        } = start::load_plant(&opts)?;
        let faults = super::plant_faults::PlantFaults::new(&opts.perturbation, &model)?;
        let noise = opts
            .noise
            .map(|c| sim_bridge::noise::SensorNoise::new(c, 0.001));
        let data = model::Data::new(&model);
        let firmware = start::firmware_of(&model);
        let status = bridge_status_t {
            bridge: "sim".into(),
            ..Default::default()
        };
        let (nq, nv) = (model.nq, model.nv);
        Ok(SimNode {
            plant,
            data,
            firmware,
            opts,
            commands: None,
            ctrl: None,
            cmd: None,
            cmd_time: f64::NEG_INFINITY,
            cmd_order: CommandOrder::new(),
            seq: 0,
            waiting_since: None,
            started: Instant::now(),
            t0_sim: 0.0,
            paused: false,
            initial: (q0, base),
            status,
            loop_times: Vec::with_capacity(128),
            plant_wall: 0.0,
            tau: vec![0.0; model.njoints()],
            last_step: Instant::now(),
            q: vec![0.0; nq],
            v: vec![0.0; nv],
            model_hash: urdf_hash(&dir.urdf()),
            noise,
            ecat: None,
            faults,
            plant_urdf,
            torso_com: model::Parts::resolve(&model)?.torso,
            model,
        })
        .and_then(|mut n| {
            if let Some(iface) = n.opts.ethercat.clone() {
                n.ecat = Some(Box::new(EcatSide::open(&iface, &n.model)?));
            }
            Ok(n)
        })
    }

    /// The sensor sample of the current state (noise applied when configured).
    fn sample(&mut self) -> sensors_t {
        let s = &self.plant.state;
        let th = FOOT_CONTACT_N;
        let mut msg = sensors_t {
            utime: utime(s.t),
            seq: self.seq,
            q: s.q.as_slice().try_into().expect("27 joints"),
            qd: s.qd.as_slice().try_into().expect("27 joints"),
            tau: s.tau.as_slice().try_into().expect("27 joints"),
            imu_quat: s.imu_quat,
            imu_gyro: s.imu_gyro,
            imu_accel: s.imu_accel,
            foot_force_z: s.foot_force_z,
            foot_contact: [false; 2],
        };
        self.faults.mount(&mut msg);
        if let Some(n) = &mut self.noise {
            n.apply(sim_bridge::noise::Readings {
                q: &mut msg.q,
                qd: &mut msg.qd,
                tau: &mut msg.tau,
                imu_quat: &mut msg.imu_quat,
                imu_gyro: &mut msg.imu_gyro,
                imu_accel: &mut msg.imu_accel,
                foot_force_z: &mut msg.foot_force_z,
            });
        }
        msg.foot_contact = [msg.foot_force_z[0] > th, msg.foot_force_z[1] > th];
        self.faults.delivered(msg)
    }

    fn publish_sample(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let msg = self.sample();
        self.cmd_order.sent(msg.stamp());
        lcm.publish(channels::SENSORS, &msg)?;
        self.publish_truth(lcm)
    }

    /// DRACO_SIM_TRUTH of the current state.
    fn publish_truth(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let s = &self.plant.state;
        // truth, with the CoM from our model at the true state
        let base = base_msg::WireBase {
            position: &s.base_pos,
            quat_wxyz: &s.base_quat,
            lin_vel_world: &s.base_lin_vel,
            ang_vel_world: &s.base_ang_vel,
        };
        let joints = (&s.q[..], &s.qd[..]);
        base_msg::set_q_v(
            &base,
            joints,
            QuatInput::Normalized,
            &mut self.q,
            &mut self.v,
        );
        let com = model::center_of_mass(&self.model, &mut self.data, &self.q, &self.v);
        let truth = sim_truth_t {
            utime: utime(s.t),
            seq: self.seq,
            base_pos: s.base_pos,
            base_quat: s.base_quat,
            base_lin_vel: s.base_lin_vel,
            base_ang_vel: s.base_ang_vel,
            com_pos: com.into(),
            com_vel: self.data.vcom.into(),
            q: s.q.as_slice().try_into().expect("27 joints"),
            qd: s.qd.as_slice().try_into().expect("27 joints"),
            tau_demand: s.tau_demand.as_slice().try_into().expect("27 joints"),
            lfoot_wrench: s.foot_wrench[0],
            rfoot_wrench: s.foot_wrench[1],
            push_force: s.push_force,
        };
        Ok(lcm.publish(channels::SIM_TRUTH, &truth)?)
    }

    fn periodic(&mut self, lcm: &mut lcm::Lcm, damping: bool) -> anyhow::Result<()> {
        let k = self.seq;
        let commanded = |m: i8| self.cmd.as_ref().is_some_and(|c| c.mode == m);
        let mode = if damping || commanded(command_t::MODE_DAMPING) {
            bridge_status_t::MODE_DAMPING
        } else if commanded(command_t::MODE_JOINT_IMPEDANCE) {
            bridge_status_t::MODE_RUNNING
        } else {
            bridge_status_t::MODE_OFF
        };
        // at 10 Hz, and at once when the mode changes
        if k % 100 == 0 || mode != self.status.mode {
            let st = &mut self.status;
            st.utime = utime(self.plant.state.t);
            st.cycles = k;
            st.mode = mode;
            st.faults = if damping {
                bridge_status_t::FAULT_WATCHDOG
            } else {
                0
            };
            st.fault_text = if damping {
                "no command for this step: damping".into()
            } else {
                String::new()
            };
            st.decode_failures = lcm.decode_failures() as i64;
            let mut t = std::mem::take(&mut self.loop_times);
            if !t.is_empty() {
                t.sort_by(f64::total_cmp);
                st.loop_p50_us = t[t.len() / 2];
                st.loop_p99_us = t[(t.len() * 99) / 100];
                st.loop_max_us = *t.last().unwrap();
            }
            t.clear();
            self.loop_times = t;
            lcm.publish(channels::BRIDGE_STATUS, &self.status)?;
        }
        if k % 1000 == 0 {
            let info = robot_info_t {
                utime: utime(self.plant.state.t),
                robot: "draco3".into(),
                model_hash: self.model_hash.clone(),
                n_joints: self.model.njoints() as i32,
                joint_names: self.model.joint_names.clone(),
                n_frames: self.model.frames.len() as i32,
                frame_names: self.model.frames.iter().map(|f| f.name.clone()).collect(),
            };
            lcm.publish(channels::ROBOT_INFO, &info)?;
        }
        Ok(())
    }

    fn handle_sim_ctrl(&mut self) -> anyhow::Result<()> {
        let inbox = self.ctrl.as_ref().expect("attached").clone();
        while let Some(c) = inbox.borrow_mut().pop_front() {
            match c.action {
                sim_ctrl_t::PUSH => {
                    let point = if c.link.is_empty() || c.link == model::description::TORSO {
                        // torso_com_link on the torso, where the model puts the torso's CoM
                        self.model.frames[self.torso_com]
                            .placement
                            .translation
                            .into()
                    } else {
                        c.point
                    };
                    self.plant.push(Push {
                        force: c.force,
                        point,
                        remaining: c.duration,
                    });
                }
                sim_ctrl_t::GANTRY_HOLD => self.plant.set_gantry(true)?,
                sim_ctrl_t::GANTRY_RELEASE => self.plant.set_gantry(false)?,
                sim_ctrl_t::RESET => {
                    self.plant.set_gantry(false)?;
                    let (q0, base) = self.initial.clone();
                    self.plant.reset(base, [1.0, 0.0, 0.0, 0.0], &q0)?;
                    self.plant.set_gantry(true)?;
                }
                sim_ctrl_t::PAUSE => self.paused = true,
                sim_ctrl_t::RESUME => self.paused = false,
                _ => {}
            }
        }
        Ok(())
    }

    /// The emulated firmware's joint torques for the current command, into `self.tau`.
    fn torques(&mut self, damping: bool) {
        let applied = self.faults.applied_command(&self.cmd);
        let s = &self.plant.state;
        for (j, t) in self.tau.iter_mut().enumerate() {
            *t = {
                let (mode, sp) = match (&applied, damping) {
                    (Some(c), false) => {
                        let mode = match c.joint_mode[j] {
                            command_t::MODE_JOINT_IMPEDANCE => JointMode::JointImpedance,
                            command_t::MODE_DAMPING => JointMode::Damping,
                            _ => JointMode::Off,
                        };
                        (
                            mode,
                            SetPoint {
                                q: c.q_des[j],
                                qd: c.qd_des[j],
                                tau: c.tau_ff[j],
                                kp: c.kp[j],
                                kd: c.kd[j],
                            },
                        )
                    }
                    (Some(_), true) => (JointMode::Damping, SetPoint::default()),
                    (None, _) => (JointMode::Off, SetPoint::default()),
                };
                self.firmware.torque(j, mode, &sp, s.q[j], s.qd[j])
            };
        }
    }

    /// One plant step, timed (the status window and the in-process `wall_s`).
    fn step_plant(&mut self) -> Result<(), sim_bridge::plant::PlantError> {
        let t0 = Instant::now();
        self.plant.step()?;
        let dt = t0.elapsed().as_secs_f64();
        self.plant_wall += dt;
        self.loop_times.push(dt * 1e6);
        Ok(())
    }

    fn valid(c: &command_t) -> bool {
        c.q_des
            .iter()
            .chain(&c.qd_des)
            .chain(&c.tau_ff)
            .chain(&c.kp)
            .chain(&c.kd)
            .all(|x| x.is_finite())
            && c.kp.iter().chain(&c.kd).all(|x| *x >= 0.0)
    }

    fn step(&mut self, damping: bool, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        self.torques(damping);
        self.plant.set_torques(&self.tau);
        self.step_plant()?;
        self.seq += 1;
        self.publish_sample(lcm)?;
        self.periodic(lcm, damping)?;
        self.last_step = Instant::now();
        Ok(())
    }
}

impl Node for SimNode {
    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![
            ("steps", self.seq.max(0) as u64),
            (
                "commands rejected",
                self.status.commands_rejected.max(0) as u64,
            ),
            (
                "lockstep timeouts",
                self.status.lockstep_timeouts.max(0) as u64,
            ),
        ]
    }

    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        self.commands = Some(inbox(lcm, channels::COMMAND, 64)?);
        self.ctrl = Some(inbox(lcm, channels::SIM_CTRL, 64)?);
        self.started = Instant::now();
        self.t0_sim = self.plant.state.t;
        if self.ecat.is_some() {
            return self.publish_truth(lcm);
        }
        self.publish_sample(lcm)?;
        self.periodic(lcm, false)?;
        self.waiting_since = Some(Instant::now());
        Ok(())
    }

    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<bool> {
        self.handle_sim_ctrl()?;
        if let Some(d) = self.opts.duration {
            if self.plant.state.t - self.t0_sim >= d - 1e-9 {
                return Ok(false);
            }
        }
        if self.ecat.is_some() {
            self.poll_ethercat(lcm)?;
            return Ok(true);
        }
        // take the commands that arrived
        let inbox = self.commands.as_ref().expect("attached").clone();
        let mut answered = false;
        while let Some(c) = inbox.borrow_mut().pop_front() {
            if !Self::valid(&c) {
                self.status.commands_rejected += 1;
                continue;
            }
            let now = utime(self.plant.state.t);
            let watchdog = (self.opts.watchdog * 1e6).round() as i64;
            let Ok(sample_us) = self.cmd_order.admit(c.stamp(), now, watchdog) else {
                self.status.commands_rejected += 1;
                continue;
            };
            answered |= c.seq == self.seq;
            self.cmd_time = sample_us as f64 * 1e-6;
            self.cmd = Some(c);
        }
        if self.paused {
            return Ok(true);
        }
        if self.opts.realtime {
            let due = self.started + Duration::from_secs_f64(self.plant.state.t - self.t0_sim);
            if Instant::now() < due {
                return Ok(true);
            }
            let stale = self.plant.state.t - self.cmd_time > self.opts.watchdog;
            if stale && self.cmd.is_some() {
                self.status.watchdog_trips += 1;
            }
            self.step(stale, lcm)?;
            return Ok(true);
        }
        if answered {
            self.step(false, lcm)?;
            self.waiting_since = Some(Instant::now());
        } else if self
            .waiting_since
            .is_some_and(|w| w.elapsed() > self.opts.lockstep_timeout)
        {
            self.status.lockstep_timeouts += 1;
            self.step(true, lcm)?;
            self.waiting_since = Some(Instant::now());
        }
        Ok(true)
    }
}

impl SimNode {
    /// Lockstep timeouts so far.
    pub fn lockstep_timeouts(&self) -> i64 {
        self.status.lockstep_timeouts
    }

    /// Wall time spent stepping the plant (Bullet's step and the state read) so far, s.
    pub fn plant_wall_s(&self) -> f64 {
        self.plant_wall
    }
}
