//! Where a bring-up runs (`--target`): `sim`, the simulated robot hung on its gantry with its
//! legs and arms down, unpowered, as a robot is before bring-up (docs/bringup.md, "Targets").
//! `hil` and `hw` drive the bus; they are the next targets.

use super::faults::Fault;
use super::robot::SimRobot;
use super::session::Session;
use sim_bridge::{Plant, PlantConfig, SimCore, Start};

/// The soles' height above the ground with the legs hanging straight (m).
const HANG_HEIGHT: f64 = 0.10;

/// The unpowered actuators' static friction (N m): what keeps an unpowered joint where it
/// is (the neck, whose head hangs in front of it, would otherwise fall forward). The gravity
/// hold measures against it.
const ACTUATOR_FRICTION_NM: f64 = 0.5;

/// The targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// Bullet, the boards emulated behind the robot's safety gate.
    Sim,
    /// The software SubDevices over a veth pair.
    Hil,
    /// The robot.
    Hw,
}

/// The `sim` target's session: DRACO 3 in Bullet at rest with every joint at zero (limbs
/// hanging), on the gantry, with the sensor noise of `sensors.toml` and `faults` injected; its
/// calibration ledger at `ledger`.
pub fn sim_session(
    faults: &[Fault],
    noise_seed: Option<u64>,
    ledger: std::path::PathBuf,
) -> anyhow::Result<Session> {
    let dir = crate::robot::dir()?;
    let model = model::draco3(dir, model::BaseKind::Floating)?;
    let q0 = vec![0.0; model.njoints()];
    let base = crate::nodes::sim::base_for(&model, &q0, HANG_HEIGHT)?;
    let cfg = PlantConfig {
        joint_friction: ACTUATOR_FRICTION_NM,
        ..PlantConfig::draco3(dir)
    };
    let mut plant = Plant::new(&model, cfg)?;
    plant.reset(base, [1.0, 0.0, 0.0, 0.0], &q0)?;
    plant.set_gantry(true)?;
    let dt = plant.dt();
    let mut noise = sim_bridge::noise::NoiseConfig::draco3(dir)?;
    if let Some(s) = noise_seed {
        noise.seed = s;
    }
    let start = Start { q: q0, base };
    let core = SimCore::new(plant, &model, start, &Default::default(), Some(noise))?;
    let bus = hw_bridge::BusConfig::load(dir.ethercat_toml())?;
    Ok(Session::new(
        SimRobot::new(core, model, &bus, faults)?,
        dt,
        ledger,
    ))
}
