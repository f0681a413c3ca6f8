//! A bring-up cycle allocates nothing once the run is set up: the session's read, decide,
//! gate and act, the joint test's and the gravity hold's model torques (per-thread counting
//! allocator). The robot here is the real actuation map and safety gate in front of boards
//! that reach their set points at once: the Bullet plant of the `sim` target allocates in its
//! own step, which is the simulator's and not the robot's.

use draco::bringup::gantry_dynamics::GantryDynamics;
use draco::bringup::robot::{Gantry, Reading, Robot};
use draco::bringup::session::Session;
use hw_bridge::{ActuationMap, ActuatorCommand, BusConfig, Mode, SafetyConfig, SafetyGate};

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::*;

/// Boards that reach their set points at once, behind the robot's map and gate.
struct Loopback {
    model: model::Model,
    map: ActuationMap,
    gate: SafetyGate,
    reading: Reading,
    out: Vec<ActuatorCommand>,
}

impl Loopback {
    fn new() -> Self {
        let dir = draco::robot::dir().unwrap();
        let model = model::draco3(dir, model::BaseKind::Floating).unwrap();
        let bus = BusConfig::load(dir.ethercat_toml()).unwrap();
        let map = ActuationMap::new(&bus, &model).unwrap();
        let gate = SafetyGate::new(SafetyConfig::new(&bus, &map, map.limits(&model)));
        Loopback {
            reading: Reading::zero(map.len(), model.njoints()),
            out: vec![ActuatorCommand::default(); map.len()],
            model,
            map,
            gate,
        }
    }
}

impl Robot for Loopback {
    fn model(&self) -> &model::Model {
        &self.model
    }
    fn map(&self) -> &ActuationMap {
        &self.map
    }
    fn gate(&self) -> &SafetyGate {
        &self.gate
    }
    fn read(&mut self) -> anyhow::Result<&Reading> {
        let r = &mut self.reading;
        r.t += 1e-3;
        for ((a, m), o) in r.actuators.iter_mut().zip(&mut r.motor).zip(&self.out) {
            (a.q, a.qd, a.tau) = (o.q, o.qd, o.tau);
            *m = *a;
        }
        self.map.joint_state(&r.actuators, &mut r.joints);
        r.imu_accel = [0.0, 0.0, 9.81];
        Ok(&self.reading)
    }
    fn press_estop(&mut self) {
        self.gate.estop(self.reading.t);
    }
    fn arm(&mut self) -> bool {
        self.gate.arm(self.reading.t)
    }
    fn act(&mut self, cmd: Option<&[ActuatorCommand]>) -> anyhow::Result<Mode> {
        let t = self.reading.t;
        if let Some(c) = cmd {
            self.gate.command(t, c);
        }
        Ok(self.gate.output(t, &self.reading.actuators, &mut self.out))
    }
    fn outputs(&self) -> &[ActuatorCommand] {
        &self.out
    }
    fn gantry(&mut self, _g: Gantry) -> anyhow::Result<()> {
        Ok(())
    }
}

#[test]
fn a_bring_up_cycle_does_not_allocate() {
    let ledger = std::env::temp_dir().join("draco-no-alloc-ledger.toml");
    let mut s = Session::new(Box::new(Loopback::new()), 1e-3, ledger);
    let map = s.robot.map().clone();
    let mut dynamics = GantryDynamics::new(s.robot.model(), &map).unwrap();
    // warm-up: the first cycles zero the monitors
    for _ in 0..10 {
        s.cycle(|_, _| false).unwrap();
    }
    let unarmed = allocations(|| {
        for _ in 0..100 {
            s.cycle(|_, _| false).unwrap();
        }
    });
    assert_eq!(unarmed, 0, "100 cycles with the outputs off allocated");
    assert!(s.robot.arm());
    let commanded = allocations(|| {
        for k in 0..3000 {
            let mode = s
                .cycle(|r, cmd| {
                    dynamics.torques(&map, &r.joints.q, Some((2, 0.1)));
                    cmd[2].q = 0.01 * (k as f64 * 1e-3).sin();
                    cmd[2].kp = 10.0;
                    cmd[2].tau = dynamics.actuators[2].tau;
                    true
                })
                .unwrap();
            assert_eq!(mode, Mode::Running);
        }
    });
    // (3000 cycles: the 2 s trace ring has wrapped)
    assert_eq!(commanded, 0, "3000 commanded cycles allocated");
    assert_eq!(s.robot.gate().stats().refused, 0);
    assert_eq!(s.trace().count(), 2000);
    let last = s.trace().last().unwrap();
    assert!((last.t - s.reading().t).abs() < 1e-12);
}
