//! Where a bring-up runs (`--target`): `sim`, the simulated robot hung on its gantry with its
//! legs and arms down, unpowered, as a robot is before bring-up (docs/bringup.md, "Targets").
//! `hil` and `hw` drive the bus; they are the next targets.

use super::faults::Fault;
use super::session::Session;
use super::sim_robot::SimRobot;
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

/// DRACO 3 in Bullet at rest with every joint at zero (limbs hanging), on the gantry, with the
/// sensor noise of `sensors.toml` (seeded by `noise_seed` when given): the robot as it is
/// before bring-up. Returns the plant's core, its model and its step (s).
pub fn hanging_robot(noise_seed: Option<u64>) -> anyhow::Result<(SimCore, model::Model, f64)> {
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
    Ok((core, model, dt))
}

impl Target {
    /// Its name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Target::Sim => "sim",
            Target::Hil => "hil",
            Target::Hw => "hw",
        }
    }
}

/// The `sim` target's session: [`hanging_robot`] behind the gate with `faults` injected; its
/// calibration ledger at `ledger`.
pub fn sim_session(
    faults: &[Fault],
    noise_seed: Option<u64>,
    ledger: std::path::PathBuf,
) -> anyhow::Result<Session> {
    let (core, model, dt) = hanging_robot(noise_seed)?;
    let bus = hw_bridge::BusConfig::load(crate::robot::dir()?.ethercat_toml())?;
    Ok(Session::new(
        Box::new(SimRobot::new(core, model, &bus, faults)?),
        dt,
        ledger,
    ))
}

/// The `hil` target's session: the veth pair `VETH` made (inside `unshare -n`), the software
/// boards with `faults` on its far end ([`super::boards`]: the bus faults, and the joint and
/// sensor faults of the `sim` target applied by the boards), the master in PRE-OP on its near
/// end.
pub fn hil_session(
    faults: &[Fault],
    noise_seed: Option<u64>,
    ledger: std::path::PathBuf,
) -> anyhow::Result<Session> {
    use super::faults::FaultKind;
    let dir = crate::robot::dir()?;
    let bus = hw_bridge::BusConfig::load(dir.ethercat_toml())?;
    let (mut on_boards, mut sensors) = (Vec::new(), Vec::new());
    let model = model::draco3(dir, model::BaseKind::Floating)?;
    let actuators = hw_bridge::ActuationMap::new(&bus, &model)?;
    for f in faults {
        let FaultKind::Bus(fault) = f.kind else {
            sensors.push(super::faults::Injected::resolve(f, actuators.names())?);
            continue;
        };
        let position =
            match &f.board {
                Some(b) => Some(bus.subdevice.iter().position(|s| &s.name == b).ok_or_else(
                    || anyhow::anyhow!("--inject {}: ethercat.toml has no board {b}", f.text),
                )?),
                None => None,
            };
        on_boards.push(super::boards::BoardFault { fault, position });
    }
    let (near, far) = crate::cli::hw::VETH;
    hw_bridge::transport::create_veth(near, far).map_err(|e| {
        anyhow::anyhow!(
            "creating the veth pair {near} ⇄ {far}: {e} (run inside unshare -n as root)"
        )
    })?;
    let winch = super::boards::Winch::default();
    let boards = super::boards::spawn(
        far,
        bus.clone(),
        on_boards,
        sensors,
        noise_seed,
        winch.clone(),
    )?;
    let opts = hw_bridge::master::BringUpOptions {
        dc_sync0: None,
        pdu_timeout: Some(super::bus_robot::PDU_TIMEOUT),
    };
    bus_session(near, opts, Some((boards, winch)), &bus, ledger)
}

/// The `hw` target's session: the master in PRE-OP on the robot's interface `iface`, with
/// ethercrab's PDU timeout; no fault is injected into a robot.
pub fn hw_session(
    iface: &str,
    faults: &[Fault],
    ledger: std::path::PathBuf,
) -> anyhow::Result<Session> {
    if let Some(f) = faults.first() {
        anyhow::bail!(
            "--inject {}: faults are injected on sim and hil, never into the robot",
            f.text
        );
    }
    let bus = hw_bridge::BusConfig::load(crate::robot::dir()?.ethercat_toml())?;
    bus_session(iface, Default::default(), None, &bus, ledger)
}

/// A session over the bus on `iface`, brought to PRE-OP with `opts`.
fn bus_session(
    iface: &str,
    opts: hw_bridge::master::BringUpOptions,
    boards: Option<(super::boards::Boards, super::boards::Winch)>,
    bus: &hw_bridge::BusConfig,
    ledger: std::path::PathBuf,
) -> anyhow::Result<Session> {
    let link = hw_bridge::master::Link::Interface(iface.into());
    let pre = hw_bridge::master::Master::pre_op(link, opts)?;
    let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
    let dt = 1.0 / bus.cycle_hz;
    let robot = super::bus_robot::BusRobot::new(pre, boards, model, bus, dt)?;
    Ok(Session::new(Box::new(robot), dt, ledger))
}
