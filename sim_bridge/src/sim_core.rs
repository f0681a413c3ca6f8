//! The simulated robot as both bridges serve it (docs/architecture.md, "The sim node"): the
//! plant, each board's joint-impedance firmware, the sensors (mounting, noise, latency) and the
//! simulator's controls (pushes, the gantry, reset, pause). The LCM adapter feeds it commands
//! and publishes its samples; the EtherCAT adapter has the software boards compute the torques
//! and steps it with those. It knows no transport.

use crate::delay::DelayLine;
use crate::firmware::SetPoint;
use crate::noise::{NoiseConfig, Readings, SensorNoise};
use crate::perturb::Perturbation;
use crate::plant::{PlantError, PlantState};
use crate::sensors::{Mounting, SensorSample, UnknownJoint, FOOT_CONTACT_N};
use crate::{Firmware, JointMode, Plant, Push};
use std::time::Instant;

/// Why a core cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum CoreError {
    /// The model is not DRACO 3's.
    #[error(transparent)]
    Description(#[from] model::DescriptionError),
    /// A perturbation names a joint the model lacks.
    #[error(transparent)]
    UnknownJoint(#[from] UnknownJoint),
}

/// Where a run starts, and where a reset returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Start {
    /// Joint positions (model order).
    pub q: Vec<f64>,
    /// torso_link position (m); upright.
    pub base: [f64; 3],
}

/// The joint command the boards hold: each joint's mode and set-points (model order).
#[derive(Debug, Default, PartialEq)]
pub struct JointCommands {
    /// Whether any command has arrived (the joints are off until one does).
    pub present: bool,
    /// Each joint's mode.
    pub mode: Vec<JointMode>,
    /// Each joint's set-points.
    pub set_point: Vec<SetPoint>,
}

impl Clone for JointCommands {
    fn clone(&self) -> Self {
        let mut c = JointCommands::default();
        c.clone_from(self);
        c
    }

    /// Copies into the buffers already held (no allocation once they have the size).
    fn clone_from(&mut self, c: &Self) {
        self.present = c.present;
        self.mode.clone_from(&c.mode);
        self.set_point.clone_from(&c.set_point);
    }
}

/// The simulated robot: plant, firmware, sensors and the simulator's controls.
pub struct SimCore {
    plant: Plant,
    firmware: Firmware,
    noise: Option<SensorNoise>,
    mounting: Mounting,
    /// The command the boards hold now.
    latest: JointCommands,
    /// The command the actuators apply: `latest` of `actuation_delay_steps` steps ago.
    commands: DelayLine<JointCommands>,
    /// The readings the stack sees: those of `sensor_delay_steps` samples ago.
    samples: DelayLine<SensorSample>,
    reading: SensorSample,
    delivered: SensorSample,
    tau: Vec<f64>,
    start: Start,
    /// Where a push with no point applies: the torso's CoM frame, in torso_link (m).
    torso_com: [f64; 3],
    paused: bool,
    plant_wall: f64,
    last_step_wall: f64,
}

impl SimCore {
    /// The core of `plant` (loaded from `model`, reset to `start`), with the sensor side of
    /// perturbation `p` and sensor noise `noise` (`None`: perfect sensors).
    pub fn new(
        plant: Plant,
        model: &model::Model,
        start: Start,
        p: &Perturbation,
        noise: Option<NoiseConfig>,
    ) -> Result<Self, CoreError> {
        let parts = model::Parts::resolve(model)?;
        let n = model.njoints();
        let idle = JointCommands {
            present: false,
            mode: vec![JointMode::Off; n],
            set_point: vec![SetPoint::default(); n],
        };
        let reading = SensorSample {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            tau: vec![0.0; n],
            ..Default::default()
        };
        Ok(SimCore {
            firmware: Firmware::draco3(model, &parts),
            noise: noise.map(|c| SensorNoise::new(c, plant.dt())),
            mounting: Mounting::new(p, model)?,
            commands: DelayLine::new(p.actuation_delay_steps, &idle),
            samples: DelayLine::new(p.sensor_delay_steps, &reading),
            latest: idle,
            delivered: reading.clone(),
            reading,
            tau: vec![0.0; n],
            start,
            torso_com: model.frames[parts.torso].placement.translation.into(),
            paused: false,
            plant_wall: 0.0,
            last_step_wall: 0.0,
            plant,
        })
    }

    /// What the plant measures and knows after the last step (the truth).
    pub fn state(&self) -> &PlantState {
        &self.plant.state
    }

    /// The command the boards hold, to overwrite in place; the actuators apply it from the
    /// step `actuation_delay_steps` after this one.
    pub fn command_mut(&mut self) -> &mut JointCommands {
        &mut self.latest
    }

    /// One step: each joint's firmware torque from the applied command (damping when
    /// `damping`, off before any command), then the plant.
    pub fn step(&mut self, damping: bool) -> Result<(), PlantError> {
        self.firmware_torques(damping);
        self.timed_step()
    }

    /// Each joint's firmware torque from the command applied now, set in the plant.
    fn firmware_torques(&mut self, damping: bool) {
        let applied = self.commands.push(&self.latest);
        let s = &self.plant.state;
        for (j, t) in self.tau.iter_mut().enumerate() {
            let (mode, sp) = match (applied.present, damping) {
                (true, false) => (applied.mode[j], applied.set_point[j]),
                (true, true) => (JointMode::Damping, SetPoint::default()),
                (false, _) => (JointMode::Off, SetPoint::default()),
            };
            *t = self.firmware.torque(j, mode, &sp, s.q[j], s.qd[j]);
        }
        self.plant.set_torques(&self.tau);
    }

    /// Steps Bullet on a thread of its own from now on: [`SimCore::begin_step`] and
    /// [`SimCore::finish_step`] take the place of [`SimCore::step`] (docs/architecture.md
    /// "Pipelined runs").
    pub fn pipeline(&mut self) -> Result<(), PlantError> {
        self.plant.pipeline()
    }

    /// The first half of [`SimCore::step`]: the firmware torques set and Bullet's step
    /// started; the stack may compute meanwhile. `state` stays the last step's.
    pub fn begin_step(&mut self, damping: bool) -> Result<(), PlantError> {
        self.firmware_torques(damping);
        let t0 = Instant::now();
        self.plant.begin_step()?;
        self.last_step_wall = t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// The second half: waits for the step and reads the state. The wall time counted is the
    /// caller's, in both halves, not the stepping thread's.
    pub fn finish_step(&mut self) -> Result<(), PlantError> {
        let t0 = Instant::now();
        self.plant.finish_step()?;
        self.last_step_wall += t0.elapsed().as_secs_f64();
        self.plant_wall += self.last_step_wall;
        Ok(())
    }

    /// Whether a pipelined step is in flight.
    pub fn in_flight(&self) -> bool {
        self.plant.in_flight()
    }

    /// One step with joint torques computed elsewhere (the software boards' firmware).
    pub fn step_torques(&mut self, tau: &[f64]) -> Result<(), PlantError> {
        self.plant.set_torques(tau);
        self.timed_step()
    }

    fn timed_step(&mut self) -> Result<(), PlantError> {
        let t0 = Instant::now();
        self.plant.step()?;
        self.last_step_wall = t0.elapsed().as_secs_f64();
        self.plant_wall += self.last_step_wall;
        Ok(())
    }

    /// The sensor sample the stack sees now: the plant's readings through the sensors'
    /// mounting, noise and contact threshold, as they were `sensor_delay_steps` samples ago,
    /// stamped with the current time. Each call draws noise and advances the latency.
    pub fn sample(&mut self) -> &SensorSample {
        let (r, s) = (&mut self.reading, &self.plant.state);
        r.t = s.t;
        r.q.copy_from_slice(&s.q);
        r.qd.copy_from_slice(&s.qd);
        r.tau.copy_from_slice(&s.tau);
        r.imu_quat = s.imu_quat;
        r.imu_gyro = s.imu_gyro;
        r.imu_accel = s.imu_accel;
        r.foot_force_z = s.foot_force_z;
        self.mounting.apply(r);
        if let Some(n) = &mut self.noise {
            n.apply(Readings {
                q: &mut r.q,
                qd: &mut r.qd,
                tau: &mut r.tau,
                imu_quat: &mut r.imu_quat,
                imu_gyro: &mut r.imu_gyro,
                imu_accel: &mut r.imu_accel,
                foot_force_z: &mut r.foot_force_z,
            });
        }
        r.foot_contact = r.foot_force_z.map(|f| f > FOOT_CONTACT_N);
        self.delivered.clone_from(self.samples.push(r));
        self.delivered.t = s.t;
        &self.delivered
    }

    /// A push of `force` (N, world frame) at `point` of torso_link (default: the torso's CoM)
    /// for `duration` (s).
    pub fn push(&mut self, force: [f64; 3], point: Option<[f64; 3]>, duration: f64) {
        self.plant.push(Push {
            force,
            point: point.unwrap_or(self.torso_com),
            remaining: duration,
        });
    }

    /// Holds the torso where it is (a gantry), or releases it.
    pub fn set_gantry(&mut self, hold: bool) -> Result<(), PlantError> {
        self.plant.set_gantry(hold)
    }

    /// Pays the gantry's winch out (`Plant::set_gantry_winch`).
    pub fn set_gantry_winch(&mut self, lowered: f64, max_force: f64) -> Result<(), PlantError> {
        self.plant.set_gantry_winch(lowered, max_force)
    }

    /// Back to the start, at rest, on the gantry.
    pub fn reset(&mut self) -> Result<(), PlantError> {
        self.plant.set_gantry(false)?;
        self.plant
            .reset(self.start.base, [1.0, 0.0, 0.0, 0.0], &self.start.q)?;
        self.plant.set_gantry(true)
    }

    /// Stops (`true`) or resumes stepping; the adapters skip their steps while paused.
    pub fn set_paused(&mut self, paused: bool) {
        self.paused = paused;
    }

    /// Whether the simulator is paused.
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// Wall time spent in the plant's steps so far (Bullet's step and the state read), s.
    pub fn plant_wall_s(&self) -> f64 {
        self.plant_wall
    }

    /// Wall time of the last plant step, s.
    pub fn last_step_wall_s(&self) -> f64 {
        self.last_step_wall
    }
}
