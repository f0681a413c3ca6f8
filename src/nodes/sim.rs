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
use sim_bridge::SimCore;
use std::time::{Duration, Instant};

pub mod ethercat;
mod start;

use ethercat::EcatSide;
use start::urdf_hash;
pub use start::{base_for, standing_start, terrain_in_the_world};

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
    /// With `ethercat`: each frame is answered at once with the inputs latched after the last
    /// step, and its outputs act after the reply (as boards sampling at SYNC0 do: one cycle of
    /// delay); otherwise the frame's outputs act and the plant steps before the reply
    /// (lockstep HIL).
    pub ethercat_latched: bool,
    /// How the plant differs from the model (sim_bridge/src/perturb.rs).
    pub perturbation: sim_bridge::perturb::Perturbation,
    /// Where the perturbed URDF is written when the perturbation changes masses (default: the
    /// temporary directory).
    pub plant_urdf: Option<std::path::PathBuf>,
    /// The ground's shape, its frame at the start's mid-foot (docs/draco3.md "Terrain").
    pub terrain: planner::Terrain,
    /// Bullet steps on a thread of its own while the stack computes: the command answering
    /// sample k acts from step k + 1 on, one step of actuation delay (docs/architecture.md
    /// "Pipelined runs"). Lockstep on LCM only.
    pub pipelined: bool,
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
            ethercat_latched: false,
            solver_iterations: None,
            solver_residual: None,
            perturbation: Default::default(),
            plant_urdf: None,
            terrain: planner::Terrain::flat(),
            pipelined: false,
        }
    }
}

/// The sim node: the simulated robot ([`SimCore`]) served on LCM, or on EtherCAT with the
/// truth and status on LCM.
pub struct SimNode {
    core: SimCore,
    /// The plant's own model: the truth's CoM is the perturbed robot's.
    model: model::Model,
    data: model::Data,
    opts: SimOptions,
    commands: Option<Inbox<command_t>>,
    ctrl: Option<Inbox<sim_ctrl_t>>,
    /// The mode of the last admitted command (`None` before the first).
    cmd_mode: Option<i8>,
    cmd_time: f64,
    /// Which DRACO_COMMAND messages are taken (src/nodes/admission.rs).
    cmd_order: CommandOrder,
    seq: i64,
    waiting_since: Option<Instant>,
    started: Instant,
    t0_sim: f64,
    status: bridge_status_t,
    loop_times: Vec<f64>,
    last_step: Instant,
    q: Vec<f64>,
    v: Vec<f64>,
    model_hash: String,
    ecat: Option<Box<EcatSide>>,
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
            start,
        } = start::load_plant(&opts)?;
        let mut core = SimCore::new(plant, &model, start, &opts.perturbation, opts.noise)?;
        if opts.pipelined {
            if opts.realtime || opts.ethercat.is_some() {
                anyhow::bail!(
                    "a pipelined sim steps in lockstep on LCM: not with --realtime or EtherCAT"
                );
            }
            core.pipeline()?;
        }
        let status = bridge_status_t {
            bridge: "sim".into(),
            ..Default::default()
        };
        let mut node = SimNode {
            core,
            data: model::Data::new(&model),
            cmd_mode: None,
            commands: None,
            ctrl: None,
            cmd_time: f64::NEG_INFINITY,
            cmd_order: CommandOrder::new(),
            seq: 0,
            waiting_since: None,
            started: Instant::now(),
            t0_sim: 0.0,
            status,
            loop_times: Vec::with_capacity(128),
            last_step: Instant::now(),
            q: vec![0.0; model.nq],
            v: vec![0.0; model.nv],
            model_hash: urdf_hash(&dir.urdf()),
            ecat: None,
            plant_urdf,
            model,
            opts,
        };
        if let Some(iface) = node.opts.ethercat.clone() {
            node.ecat = Some(Box::new(EcatSide::open(
                &iface,
                &node.model,
                &mut node.core,
            )?));
        }
        Ok(node)
    }

    /// DRACO_SENSORS of the core's current sample.
    fn sample(&mut self) -> sensors_t {
        let m = self.core.sample();
        sensors_t {
            utime: utime(m.t),
            seq: self.seq,
            q: m.q.as_slice().try_into().expect("27 joints"),
            qd: m.qd.as_slice().try_into().expect("27 joints"),
            tau: m.tau.as_slice().try_into().expect("27 joints"),
            imu_quat: m.imu_quat,
            imu_gyro: m.imu_gyro,
            imu_accel: m.imu_accel,
            foot_force_z: m.foot_force_z,
            foot_contact: m.foot_contact,
        }
    }

    fn publish_sample(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let msg = self.sample();
        self.cmd_order.sent(msg.stamp());
        lcm.publish(channels::SENSORS, &msg)?;
        self.publish_truth(lcm)
    }

    /// DRACO_SIM_TRUTH of the current state.
    fn publish_truth(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let s = self.core.state();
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
        let commanded = |m: i8| self.cmd_mode == Some(m);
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
            st.utime = utime(self.core.state().t);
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
                utime: utime(self.core.state().t),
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
            let core = &mut self.core;
            match c.action {
                sim_ctrl_t::PUSH => {
                    // no link, or the torso: at the torso's CoM, where the model puts it
                    let on_torso = c.link.is_empty() || c.link == model::description::TORSO;
                    core.push(c.force, (!on_torso).then_some(c.point), c.duration);
                }
                sim_ctrl_t::GANTRY_HOLD => core.set_gantry(true)?,
                sim_ctrl_t::GANTRY_RELEASE => core.set_gantry(false)?,
                sim_ctrl_t::RESET => core.reset()?,
                sim_ctrl_t::PAUSE => core.set_paused(true),
                sim_ctrl_t::RESUME => core.set_paused(false),
                _ => {}
            }
        }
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
        self.core.step(damping)?;
        self.stepped(damping, lcm)
    }

    /// After a step (plain or pipelined): its timing, the next sample and the periodic status;
    /// the wait for the command answering that sample starts.
    fn stepped(&mut self, damping: bool, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        self.loop_times.push(self.core.last_step_wall_s() * 1e6);
        self.seq += 1;
        self.publish_sample(lcm)?;
        self.periodic(lcm, damping)?;
        self.last_step = Instant::now();
        self.waiting_since = Some(self.last_step);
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
        self.t0_sim = self.core.state().t;
        if self.ecat.is_some() {
            return self.publish_truth(lcm);
        }
        self.publish_sample(lcm)?;
        self.periodic(lcm, false)?;
        self.waiting_since = Some(Instant::now());
        Ok(())
    }

    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<bool> {
        if !(self.opts.pipelined && self.core.in_flight()) {
            // a pipelined step in flight: the controls wait for its end (`poll_pipelined`)
            self.handle_sim_ctrl()?;
        }
        if let Some(d) = self.opts.duration {
            if self.core.state().t - self.t0_sim >= d - 1e-9 {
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
            let now = utime(self.core.state().t);
            let watchdog = (self.opts.watchdog * 1e6).round() as i64;
            let Ok(sample_us) = self.cmd_order.admit(c.stamp(), now, watchdog) else {
                self.status.commands_rejected += 1;
                continue;
            };
            answered |= c.seq == self.seq;
            self.cmd_time = sample_us as f64 * 1e-6;
            self.cmd_mode = Some(c.mode);
            super::command_msg::read_command(&c, self.core.command_mut());
        }
        if self.opts.pipelined && self.seq > 0 {
            return self.poll_pipelined(answered, lcm);
        }
        // lockstep; pipelined, the first step (it waits for the first command)
        if self.core.paused() {
            return Ok(true);
        }
        if self.opts.realtime {
            let t = self.core.state().t;
            let due = self.started + Duration::from_secs_f64(t - self.t0_sim);
            if Instant::now() < due {
                return Ok(true);
            }
            let stale = t - self.cmd_time > self.opts.watchdog;
            if stale && self.cmd_mode.is_some() {
                self.status.watchdog_trips += 1;
            }
            self.step(stale, lcm)?;
            return Ok(true);
        }
        let Some(damping) = self.lockstep_due(answered) else {
            return Ok(true);
        };
        self.step(damping, lcm)?;
        if self.opts.pipelined {
            // from here on each step runs while the stack answers the sample before it
            self.begin_next(damping)?;
        }
        Ok(true)
    }
}

impl SimNode {
    /// Lockstep, pipelined, after the first step (docs/architecture.md "Pipelined runs"):
    /// sample i is out and Bullet steps i → i+1 with the command answering i − 1. The command
    /// answering i (`answered`), or the lockstep timeout, ends that step, publishes sample
    /// i+1, takes the simulator's controls and starts the next step with that command (in
    /// damping after a timeout). The first step waits for the first command, as in lockstep,
    /// and the second applies it again: `--actuation-delay-steps 1` exactly.
    fn poll_pipelined(&mut self, answered: bool, lcm: &mut lcm::Lcm) -> anyhow::Result<bool> {
        if !self.core.in_flight() {
            // paused between steps
            self.begin_next(false)?;
            return Ok(true);
        }
        let Some(damping) = self.lockstep_due(answered) else {
            return Ok(true);
        };
        self.core.finish_step()?;
        self.stepped(damping, lcm)?;
        self.begin_next(damping)?;
        Ok(true)
    }

    /// Whether the lockstep steps now, and in damping: `Some(false)` once the command answering
    /// the current sample is in (`answered`), `Some(true)` once the wait for it has timed out
    /// (counted), else `None`.
    fn lockstep_due(&mut self, answered: bool) -> Option<bool> {
        let timed_out = !answered
            && self
                .waiting_since
                .is_some_and(|w| w.elapsed() > self.opts.lockstep_timeout);
        if !(answered || timed_out) {
            return None;
        }
        if timed_out {
            self.status.lockstep_timeouts += 1;
        }
        Some(timed_out)
    }

    /// Pipelined, between two steps: the simulator's controls, then the next step started
    /// (in damping when `damping`), unless they paused the simulator.
    fn begin_next(&mut self, damping: bool) -> anyhow::Result<()> {
        self.handle_sim_ctrl()?;
        if !self.core.paused() {
            self.core.begin_step(damping)?;
        }
        Ok(())
    }

    /// Lockstep timeouts so far.
    pub fn lockstep_timeouts(&self) -> i64 {
        self.status.lockstep_timeouts
    }

    /// Wall time spent stepping the plant (Bullet's step and the state read) so far, s.
    pub fn plant_wall_s(&self) -> f64 {
        self.core.plant_wall_s()
    }
}
