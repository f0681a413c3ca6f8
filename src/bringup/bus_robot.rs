//! The robot over its EtherCAT bus, for the `hil` and `hw` targets (docs/bringup.md,
//! "Targets"): the master on the robot's interface (`hw`) or on one end of a veth pair with the
//! software boards ([`super::boards`]) on the other (`hil`), and between master and boards the
//! robot's own bridge cycle (`hw_bridge::bridge`): the inputs decoded, the command through the
//! actuation map and the safety gate, the outputs encoded. The bus stays in PRE-OP until the
//! first cycle, so the identity and parameter steps run before anything can move.

use super::boards::{Boards, Winch};
use super::robot::{BusHealth, Gantry, PreOpBus, Reading, Robot};
use hw_bridge::bridge::Bridge;
use hw_bridge::master::Master;
use hw_bridge::timing::Samples;
use hw_bridge::{ActuationMap, ActuatorCommand, Mode, SafetyGate};
use std::time::{Duration, Instant};

/// The boards' current limit sent with every command (A), as `draco node hw` sends it.
const CURRENT_LIMIT_A: f64 = 20.0;

/// Round trips kept for the bus-health percentiles (one step's worth at 1 kHz).
const ROUND_TRIPS_KEPT: usize = 60_000;

/// Where the bus is.
enum Phase {
    PreOp(Box<PreOpBus>),
    Op(Box<Master>),
    /// Between the two, or after a failed transition.
    Gone,
}

/// The robot over the bus.
pub struct BusRobot {
    phase: Phase,
    bridge: Bridge,
    model: model::Model,
    expected: Vec<String>,
    dt: f64,
    cycles: u64,
    reading: Reading,
    estop: bool,
    bus_ok: bool,
    lost: u64,
    exchanges: u64,
    round_trip: Samples,
    pacer: Option<hw_bridge::timing::Pacer>,
    /// On the robot, the hoist is the operator's.
    operator: super::operator::OperatorGantry,
    // the software boards (`hil`) and their gantry outlive the master's frames (dropped after
    // `phase`)
    boards: Option<(Boards, Winch)>,
}

impl BusRobot {
    /// The robot behind `bus` (already in PRE-OP; on `hil`, `boards` answer on the far end),
    /// described by `model` and `cfg`, one cycle every `dt` s.
    pub fn new(
        bus: PreOpBus,
        boards: Option<(Boards, Winch)>,
        model: model::Model,
        cfg: &hw_bridge::BusConfig,
        dt: f64,
    ) -> anyhow::Result<Self> {
        let bridge = Bridge::new(cfg, &model, CURRENT_LIMIT_A)?;
        let na = bridge.map.len();
        let n = model.njoints();
        Ok(BusRobot {
            phase: Phase::PreOp(Box::new(bus)),
            expected: cfg.names(),
            dt,
            cycles: 0,
            reading: Reading::zero(na, n),
            estop: false,
            bus_ok: true,
            lost: 0,
            exchanges: 0,
            round_trip: Samples::with_capacity(ROUND_TRIPS_KEPT),
            // the robot's physics keeps the wall clock: its cycles are paced from the first
            pacer: boards.is_none().then(|| Self::pacer(dt)),
            operator: Default::default(),
            bridge,
            model,
            boards,
        })
    }

    fn pacer(dt: f64) -> hw_bridge::timing::Pacer {
        hw_bridge::timing::Pacer::new(Duration::from_secs_f64(dt))
    }

    /// PRE-OP → OP, refused unless the ring is the description's (whatever the script
    /// checked), then one exchange with the outputs off for the first inputs.
    fn ensure_op(&mut self) -> anyhow::Result<&mut Master> {
        if let Phase::PreOp(_) = self.phase {
            let Phase::PreOp(bus) = std::mem::replace(&mut self.phase, Phase::Gone) else {
                unreachable!()
            };
            let found: Vec<String> = bus.found().into_iter().map(|s| s.name).collect();
            if found != self.expected {
                anyhow::bail!(
                    "the ring {found:?} is not the description's {:?}: not going to OP",
                    self.expected
                );
            }
            self.phase = Phase::Op(Box::new(bus.into_op()?));
            self.exchange();
        }
        match &mut self.phase {
            Phase::Op(m) => Ok(m),
            _ => anyhow::bail!("the bus is not in OP (a transition failed)"),
        }
    }

    /// One process-data exchange of the outputs decided; a lost or short one latches the
    /// gate's bus fault at the next decision.
    fn exchange(&mut self) {
        let Phase::Op(m) = &mut self.phase else {
            return;
        };
        if let Some(p) = &mut self.pacer {
            p.wait();
        }
        let bridge = &self.bridge;
        m.with_io(|i, _, out| bridge.write(i, out));
        let t0 = Instant::now();
        let r = m.cycle();
        self.round_trip.push(t0.elapsed());
        self.bus_ok = matches!(&r, Ok(c) if c.healthy(m.names().len()));
        self.exchanges += 1;
        self.lost += !self.bus_ok as u64;
        self.cycles += 1;
    }

    fn decode(&mut self) {
        let Phase::Op(m) = &self.phase else {
            return;
        };
        let t = self.cycles as f64 * self.dt;
        let bridge = &mut self.bridge;
        m.with_io(|i, inp, _| bridge.read(i, inp));
        bridge.after_read(t);
        let r = &mut self.reading;
        r.t = t;
        r.actuators.copy_from_slice(bridge.actuator_states());
        // the process data carries one position per board: the motor side is not separate
        r.motor.copy_from_slice(bridge.actuator_states());
        r.temperature
            .copy_from_slice(bridge.actuator_temperatures());
        let rd = &bridge.readings;
        r.joints.q.copy_from_slice(&rd.joints.q);
        r.joints.qd.copy_from_slice(&rd.joints.qd);
        r.joints.tau.copy_from_slice(&rd.joints.tau);
        let s = &rd.sensillum;
        r.imu_quat = s.imu_quat;
        r.imu_gyro = s.imu_gyro;
        r.imu_accel = s.imu_accel;
        r.foot_force_z = s.force_z;
        r.foot_contact = s.force_z.map(|f| f > sim_bridge::sensors::FOOT_CONTACT_N);
    }
}

impl Robot for BusRobot {
    fn model(&self) -> &model::Model {
        &self.model
    }

    fn map(&self) -> &ActuationMap {
        &self.bridge.map
    }

    fn gate(&self) -> &SafetyGate {
        &self.bridge.gate
    }

    fn has_bus(&self) -> bool {
        true
    }

    fn pre_op(&mut self) -> Option<&mut PreOpBus> {
        match &mut self.phase {
            Phase::PreOp(b) => Some(b),
            _ => None,
        }
    }

    fn bus_health(&mut self) -> Option<BusHealth> {
        let p = self.round_trip.percentiles();
        let h = BusHealth {
            exchanges: self.exchanges,
            lost: self.lost,
            round_trip_p50_ms: p.p50 * 1e-3,
            round_trip_p99_ms: p.p99 * 1e-3,
            round_trip_max_ms: p.max * 1e-3,
        };
        self.round_trip.clear();
        (self.exchanges, self.lost) = (0, 0);
        Some(h)
    }

    fn read(&mut self) -> anyhow::Result<&Reading> {
        self.ensure_op()?;
        self.decode();
        Ok(&self.reading)
    }

    fn press_estop(&mut self) {
        self.estop = true;
    }

    fn arm(&mut self) -> bool {
        self.estop = false;
        self.bridge.gate.arm(self.reading.t)
    }

    fn act(&mut self, cmd: Option<&[ActuatorCommand]>) -> anyhow::Result<Mode> {
        let t = self.reading.t;
        if self.estop {
            self.bridge.gate.estop(t);
        }
        if let Some(c) = cmd {
            self.bridge.gate.command(t, c);
        }
        let mode = self.bridge.decide(t, self.bus_ok);
        self.exchange();
        Ok(mode)
    }

    fn outputs(&self) -> &[ActuatorCommand] {
        self.bridge.outputs()
    }

    /// On `hil` the software boards step their plant once per frame, so unpaced cycles are
    /// lockstep; on the robot they are never unpaced.
    fn pace(&mut self, on: bool) {
        self.pacer = (on || self.boards.is_none()).then(|| Self::pacer(self.dt));
    }

    fn gantry(&mut self, g: Gantry) -> anyhow::Result<()> {
        let Some((_, winch)) = &self.boards else {
            if let Some(i) = self.operator.instruct(g) {
                eprintln!("bringup: operator: {}", super::operator::say(i));
            }
            return Ok(());
        };
        *winch
            .lock()
            .map_err(|_| anyhow::anyhow!("the software boards' thread died"))? = Some(g);
        Ok(())
    }
}

/// The PDU timeout of the `hil` target: the software boards are a thread of a user-space
/// process on a shared machine, which silicon never is (as `draco hw scan --veth` allows).
pub const PDU_TIMEOUT: Duration = Duration::from_millis(250);
