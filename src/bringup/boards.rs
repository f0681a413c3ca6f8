//! The far side of the `hil` target (docs/bringup.md, "Targets"): the robot hanging on its
//! gantry in Bullet, behind the software SubDevices of its bus on one end of a veth pair, with
//! the bus faults injected where a real bus would have them: a board's identity, its place on
//! the ring, the parameters it holds, and the replies it sends. Each process-data frame is
//! answered with what the boards latched, then its outputs act for one plant step (lockstep:
//! bus time is cycles × 1 ms).
//!
//! The plant is built inside the serving thread (a Bullet client stays on its thread).

use super::faults::{BusFault, FaultKind, Injected};
use super::robot::{Gantry, Reading};
use crate::nodes::sim::ethercat::PlantBoards;
use hw_bridge::esc::SoftSubDevice;
use hw_bridge::io::BusIo;
use hw_bridge::ring::Ring;
use hw_bridge::sii::Identity;
use hw_bridge::softbus::ActuatorFault;
use hw_bridge::transport::{is_main_device_frame, RawSocket};
use hw_bridge::Board;
use hw_bridge::BusConfig;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

/// When `drop_frames` strikes: after this many process-data frames (0.5 s of cycles).
const DROP_AFTER_CYCLES: u64 = 500;

/// A bus fault on the board at `position` of the description (when it is on one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardFault {
    /// What is wrong.
    pub fault: BusFault,
    /// The board's position in the description.
    pub position: Option<usize>,
}

/// The gantry's winch as the bring-up works it, taken by the boards' thread before the next
/// plant step.
pub type Winch = std::sync::Arc<std::sync::Mutex<Option<Gantry>>>;

/// The serving thread; stopped and joined on drop.
pub type Boards = hw_bridge::transport::ServingThread;

/// Serves the hanging robot's bus on `iface` with `faults`, its sensor noise seeded by
/// `noise_seed`; returns once the boards answer frames (or why they cannot).
pub fn spawn(
    iface: &str,
    bus: BusConfig,
    faults: Vec<BoardFault>,
    sensor_faults: Vec<Injected>,
    noise_seed: Option<u64>,
    winch: Winch,
) -> anyhow::Result<Boards> {
    let sock = RawSocket::open(iface)
        .map_err(|e| anyhow::anyhow!("EtherCAT interface {iface}: {e} (needs CAP_NET_RAW)"))?;
    sock.set_timeout(Duration::from_millis(5))?;
    let stop = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = mpsc::channel::<anyhow::Result<()>>();
    let halt = stop.clone();
    let thread = std::thread::Builder::new()
        .name("hil-boards".into())
        .spawn(move || {
            let side = BoardsSide::new(&bus, &faults, sensor_faults, noise_seed);
            match side {
                Ok(mut side) => {
                    let _ = ready_tx.send(Ok(()));
                    side.serve(&sock, &halt, &winch);
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                }
            }
        })?;
    let boards = Boards {
        stop,
        thread: Some(thread),
    };
    ready_rx
        .recv()
        .map_err(|_| anyhow::anyhow!("the software boards' thread ended before serving"))??;
    Ok(boards)
}

/// What answers the frames: the plant, the ring, the reply faults and the faults of the
/// boards' sensors and loops.
struct BoardsSide {
    core: sim_bridge::SimCore,
    ring: Ring,
    firmware: PlantBoards,
    replies: ReplyFaults,
    sensors: SensorFaults,
    cycles: u64,
}

impl BoardsSide {
    fn new(
        bus: &BusConfig,
        faults: &[BoardFault],
        sensor_faults: Vec<Injected>,
        noise_seed: Option<u64>,
    ) -> anyhow::Result<Self> {
        let (core, model, dt) = super::target::hanging_robot(noise_seed)?;
        let io = BusIo::new(bus, &model.joint_names)?;
        let mut firmware = PlantBoards::new(bus, &model)?;
        for f in &sensor_faults {
            if let (Some(loop_fault), Some(a)) = (loop_fault(f.kind), f.actuator) {
                firmware.set_fault(a, loop_fault);
            }
        }
        let na = hw_bridge::ActuationMap::new(bus, &model)?.len();
        let mut side = BoardsSide {
            core,
            ring: Ring::new(devices(bus, &io, faults)?),
            firmware,
            replies: ReplyFaults::new(faults),
            sensors: SensorFaults {
                faults: sensor_faults,
                reading: Reading::zero(na, model.njoints()),
                first: None,
                io,
                dt,
            },
            cycles: 0,
        };
        // (a ring with a board missing or extra never reaches OP: nothing to latch for it)
        if side.ring.devices.len() == bus.subdevice.len() {
            side.firmware.latch(&mut side.core, &mut side.ring);
            side.sensors.corrupt(&mut side.ring, 0);
        }
        Ok(side)
    }

    fn serve(&mut self, sock: &RawSocket, stop: &AtomicBool, winch: &Winch) {
        let mut frame = vec![0u8; 2048];
        while !stop.load(Ordering::Relaxed) {
            let n = match sock.recv(&mut frame) {
                Ok(Some(n)) => n,
                Ok(None) => continue,
                Err(_) => break,
            };
            if !is_main_device_frame(&frame[..n]) {
                continue;
            }
            let mut cyclic = false;
            let ok = self.ring.process(&mut frame[..n], &mut |_| cyclic = true);
            self.cycles += cyclic as u64;
            if ok && (!cyclic || self.replies.send(self.cycles)) {
                let _ = sock.send(&frame[..n]);
            }
            if cyclic && self.act(winch).is_err() {
                stop.store(true, Ordering::Relaxed);
            }
        }
    }

    /// After a process-data frame's reply, which carried what the boards had latched: the
    /// gantry as asked, the frame's outputs act for one plant step, and the boards latch the
    /// inputs the next frame reads (as boards sampling at SYNC0 do: one cycle of delay, and the
    /// plant's step is not inside the bus's round trip).
    fn act(&mut self, winch: &Winch) -> Result<(), sim_bridge::plant::PlantError> {
        if let Ok(Some(g)) = winch.lock().map(|mut w| w.take()) {
            g.work(&mut self.core)?;
        }
        self.firmware.apply(&mut self.core, &self.ring, true)?;
        self.firmware.latch(&mut self.core, &mut self.ring);
        self.sensors.corrupt(&mut self.ring, self.cycles + 1);
        Ok(())
    }
}

/// The fault a board's loop has for `kind` (a reversed torque, a wrong ratio), if any.
fn loop_fault(kind: FaultKind) -> Option<ActuatorFault> {
    match kind {
        FaultKind::Polarity => Some(ActuatorFault {
            torque_sign: -1.0,
            ..Default::default()
        }),
        FaultKind::Gear(k) => Some(ActuatorFault {
            ratio: k,
            ..Default::default()
        }),
        FaultKind::TorqueConstant(k) => Some(ActuatorFault {
            torque_gain: k,
            ..Default::default()
        }),
        _ => None,
    }
}

/// The ring the master finds: the description's boards with the identity faults (a wrong
/// product or revision, two boards exchanged, one missing, one extra) and each board holding its
/// parameter file's values (as flashed), one of them wrong with the `param` fault.
fn devices(
    bus: &BusConfig,
    io: &BusIo,
    faults: &[BoardFault],
) -> anyhow::Result<Vec<SoftSubDevice>> {
    let mut ids = hw_bridge::softbus::identities(bus, io);
    for f in faults {
        match (f.fault, f.position) {
            (BusFault::Product, Some(i)) => ids[i].product ^= 0x0100,
            (BusFault::Revision, Some(i)) => ids[i].revision += 1,
            _ => {}
        }
    }
    let params = bus.load_params()?;
    let mut devices: Vec<SoftSubDevice> = ids
        .into_iter()
        .enumerate()
        .map(|(i, id)| hw_bridge::softbus::build_one(bus, io, i, id))
        .collect();
    for (d, p) in devices.iter_mut().zip(&params) {
        for (index, v) in p.iter().flat_map(|p| p.entries()) {
            d.od.set(index, 0, v.as_f64());
        }
    }
    for f in faults {
        match (f.fault, f.position) {
            (BusFault::Param(value), Some(i)) => {
                let Some((index, v)) = params[i].as_ref().and_then(|p| p.entries().next()) else {
                    anyhow::bail!(
                        "--inject param: board {} has no parameter file",
                        bus.subdevice[i].name
                    );
                };
                let wrong = value.unwrap_or(if v.as_f64() == 0.0 {
                    1.0
                } else {
                    2.0 * v.as_f64()
                });
                devices[i].od.set(index, 0, wrong);
            }
            (BusFault::Swap, Some(i)) if i + 1 < devices.len() => devices.swap(i, i + 1),
            (BusFault::Missing, Some(i)) => {
                devices.remove(i);
            }
            (BusFault::Extra, _) => {
                let last = bus.subdevice.len() - 1;
                let id = Identity {
                    serial: 9999,
                    name: "EXTRA".into(),
                    description: "a board the manifest does not have".into(),
                    ..hw_bridge::softbus::identities(bus, io).swap_remove(last)
                };
                devices.push(hw_bridge::softbus::build_one(bus, io, last, id));
            }
            _ => {}
        }
    }
    Ok(devices)
}

/// The faults of the boards' sensors, applied to the inputs they send: the same as the `sim`
/// target's ([`Injected::apply`] on the reading decoded from the inputs, encoded back).
struct SensorFaults {
    faults: Vec<Injected>,
    reading: Reading,
    first: Option<Reading>,
    io: BusIo,
    dt: f64,
}

impl SensorFaults {
    /// Corrupts the inputs of the `cycle`-th process-data frame.
    fn corrupt(&mut self, ring: &mut Ring, cycle: u64) {
        if self.faults.is_empty() {
            return;
        }
        let (io, r) = (&self.io, &mut self.reading);
        r.t = cycle as f64 * self.dt;
        let mut a = 0;
        for (i, d) in ring.devices.iter_mut().enumerate() {
            match io.boards[i] {
                Board::Joint(_) | Board::RollingKnee(..) => {
                    let v = io.actuator_inputs(d.inputs_mut());
                    (r.actuators[a], r.temperature[a]) = (v.state, v.temperature);
                    a += 1;
                }
                Board::Sensillum => {
                    let s = io.sensillum_inputs(d.inputs_mut());
                    (r.imu_quat, r.imu_gyro, r.imu_accel) = (s.imu_quat, s.imu_gyro, s.imu_accel);
                    r.foot_force_z = s.force_z;
                }
                Board::Medulla => {}
            }
        }
        let first = self.first.get_or_insert_with(|| r.clone());
        for f in &self.faults {
            f.apply(r.t, first, r);
        }
        let mut a = 0;
        for (i, d) in ring.devices.iter_mut().enumerate() {
            match io.boards[i] {
                Board::Joint(_) | Board::RollingKnee(..) => {
                    let mut v = io.actuator_inputs(d.inputs_mut());
                    (v.state, v.temperature) = (r.actuators[a], r.temperature[a]);
                    io.put_actuator_inputs(d.inputs_mut(), &v);
                    a += 1;
                }
                Board::Sensillum => {
                    let mut s = io.sensillum_inputs(d.inputs_mut());
                    (s.imu_quat, s.imu_gyro, s.imu_accel) = (r.imu_quat, r.imu_gyro, r.imu_accel);
                    s.force_z = r.foot_force_z;
                    io.put_sensillum_inputs(d.inputs_mut(), &s);
                }
                Board::Medulla => {}
            }
        }
    }
}

/// The faults of the replies to process-data frames: a run of lost ones, random losses, and a
/// delay on each.
struct ReplyFaults {
    drop: u32,
    loss: f64,
    delay: Duration,
    rng: SplitMix64,
}

impl ReplyFaults {
    fn new(faults: &[BoardFault]) -> Self {
        let mut r = ReplyFaults {
            drop: 0,
            loss: 0.0,
            delay: Duration::ZERO,
            rng: SplitMix64(0x5eed_d8ac_0003),
        };
        for f in faults {
            match f.fault {
                BusFault::DropFrames(n) => r.drop = n,
                BusFault::FrameLoss(p) => r.loss = p,
                BusFault::Delay(ms) => r.delay = Duration::from_secs_f64(ms.max(0.0) * 1e-3),
                _ => {}
            }
        }
        r
    }

    /// Whether the reply to the `cycle`-th process-data frame leaves (after its delay).
    fn send(&mut self, cycle: u64) -> bool {
        let dropped = cycle > DROP_AFTER_CYCLES && cycle <= DROP_AFTER_CYCLES + self.drop as u64;
        let lost = self.loss > 0.0 && self.rng.uniform() < self.loss;
        if !self.delay.is_zero() {
            std::thread::sleep(self.delay);
        }
        !(dropped || lost)
    }
}

/// SplitMix64 (Steele, Lea & Flood 2014): a seeded stream of uniform numbers for the losses,
/// the same in every run.
struct SplitMix64(u64);

impl SplitMix64 {
    /// A uniform number in [0, 1).
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}
