//! The `sim` target of a bring-up run (docs/bringup.md, "Targets"): the simulated robot on its
//! gantry behind the same actuation map and safety gate as the robot's bridge
//! (`hw_bridge::mapping`, `hw_bridge::safety`), each board's impedance law applied on its own
//! encoder ([`hw_bridge::softbus::board_torque`]), and the injected faults where a board or a
//! sensor would have them.

use super::faults::{Fault, FaultKind, Injected, TargetError};
use super::robot::{Gantry, Reading, Robot};
use hw_bridge::io::ActuatorOutputs;
use hw_bridge::pdo::{CW_ENABLE, MODE_IMPEDANCE};
use hw_bridge::softbus::{board_torque, WINDING_AT_REST_C};
use hw_bridge::{
    ActuationMap, ActuatorCommand, ActuatorState, BusConfig, JointState, Mode, SafetyConfig,
    SafetyGate,
};
use sim_bridge::SimCore;

/// The simulated robot behind the gate.
pub struct SimRobot {
    core: SimCore,
    map: ActuationMap,
    gate: SafetyGate,
    injected: Vec<Injected>,
    /// The model the plant was loaded from.
    model: model::Model,
    true_joints: JointState,
    true_act: Vec<ActuatorState>,
    reading: Reading,
    first: Option<Reading>,
    first_true: Option<Vec<ActuatorState>>,
    /// The absolute readings the motor encoders were zeroed from.
    motor_zero: Option<Vec<ActuatorState>>,
    /// Each board's configured ratio over its real one (the gear fault; 1 when right).
    ratio_error: Vec<f64>,
    act_cmd: Vec<ActuatorCommand>,
    out: Vec<ActuatorCommand>,
    tau_act: Vec<f64>,
    tau_joint: Vec<f64>,
    estop: bool,
}

impl SimRobot {
    /// The robot `core` (loaded from `model`, on its gantry) behind the gate of `bus`, with
    /// `faults` injected.
    pub fn new(
        core: SimCore,
        model: model::Model,
        bus: &BusConfig,
        faults: &[Fault],
    ) -> anyhow::Result<Self> {
        let map = ActuationMap::new(bus, &model)?;
        let gate = SafetyGate::new(SafetyConfig::new(bus, &map, map.limits(&model)));
        let injected = faults
            .iter()
            .map(|f| match f.kind {
                FaultKind::Bus(_) => Err(TargetError::NeedsBus(f.text.clone())),
                _ => Injected::resolve(f, map.names()),
            })
            .collect::<Result<Vec<_>, _>>()?;
        let (n, na) = (model.njoints(), map.len());
        let mut ratio_error = vec![1.0; na];
        for f in &injected {
            if let (FaultKind::Gear(k), Some(a)) = (f.kind, f.actuator) {
                ratio_error[a] = k;
            }
        }
        let joints = || JointState {
            q: vec![0.0; n],
            qd: vec![0.0; n],
            tau: vec![0.0; n],
        };
        Ok(SimRobot {
            core,
            gate,
            injected,
            true_joints: joints(),
            true_act: vec![ActuatorState::default(); na],
            reading: Reading::zero(na, n),
            first: None,
            first_true: None,
            motor_zero: None,
            ratio_error,
            act_cmd: vec![ActuatorCommand::default(); na],
            out: vec![ActuatorCommand::default(); na],
            tau_act: vec![0.0; na],
            tau_joint: vec![0.0; n],
            estop: false,
            map,
            model,
        })
    }
}

impl Robot for SimRobot {
    fn model(&self) -> &model::Model {
        &self.model
    }

    /// The actuation map (ring order of the actuators, their names and boards).
    fn map(&self) -> &ActuationMap {
        &self.map
    }

    /// The gate's settings (each actuator's limits and gain bounds).
    fn gate(&self) -> &SafetyGate {
        &self.gate
    }

    /// The sensors of this cycle, through the boards and the injected faults.
    fn read(&mut self) -> anyhow::Result<&Reading> {
        let s = self.core.sample();
        let t = s.t;
        self.true_joints.q.copy_from_slice(&s.q);
        self.true_joints.qd.copy_from_slice(&s.qd);
        self.true_joints.tau.copy_from_slice(&s.tau);
        let r = &mut self.reading;
        r.t = t;
        r.imu_quat = s.imu_quat;
        r.imu_gyro = s.imu_gyro;
        r.imu_accel = s.imu_accel;
        r.foot_force_z = s.foot_force_z;
        r.foot_contact = s.foot_contact;
        self.map
            .actuator_state(&self.true_joints, &mut self.true_act);
        r.actuators.copy_from_slice(&self.true_act);
        r.temperature.fill(WINDING_AT_REST_C);
        let first = self.first.get_or_insert_with(|| r.clone());
        for f in &self.injected {
            f.apply(t, first, r);
        }
        let first_true = self.first_true.get_or_insert_with(|| self.true_act.clone());
        let zero = self.motor_zero.get_or_insert_with(|| r.actuators.clone());
        // the incremental motor encoder, zeroed from the absolute sensor at power-up, through
        // the board's configured ratio (wrong by the gear fault's factor)
        for (a, m) in r.motor.iter_mut().enumerate() {
            let k = self.ratio_error[a];
            m.q = zero[a].q + k * (self.true_act[a].q - first_true[a].q);
            m.qd = k * self.true_act[a].qd;
            m.tau = self.true_act[a].tau;
        }
        self.map.joint_state(&r.actuators, &mut r.joints);
        Ok(&self.reading)
    }

    /// Presses (or holds) the e-stop input.
    fn press_estop(&mut self) {
        self.estop = true;
    }

    /// Arms the gate (after an e-stop: the explicit re-arm).
    fn arm(&mut self) -> bool {
        self.estop = false;
        self.gate.arm(self.reading.t)
    }

    /// Offers `cmd` (ring order, board side) answering this cycle's reading, decides the
    /// outputs, applies each board's torque and steps the plant. Returns the outputs' mode
    /// (a refused command shows in the gate's counters).
    fn act(&mut self, cmd: Option<&[ActuatorCommand]>) -> anyhow::Result<Mode> {
        let t = self.reading.t;
        if self.estop {
            self.gate.estop(t);
        }
        if let Some(c) = cmd {
            self.act_cmd.copy_from_slice(c);
            self.gate.command(t, &self.act_cmd);
        }
        let mode = self.gate.output(t, &self.reading.actuators, &mut self.out);
        let limits = &self.gate.config().limits;
        for (a, tau) in self.tau_act.iter_mut().enumerate() {
            let o = ActuatorOutputs {
                control_word: if mode == Mode::Off { 0 } else { CW_ENABLE },
                mode: MODE_IMPEDANCE,
                cmd: self.out[a],
                current_limit: 0.0,
            };
            *tau = board_torque(&o, &self.reading.motor[a], limits[a].effort, 0.0);
        }
        for f in &self.injected {
            match (f.kind, f.actuator) {
                (FaultKind::Polarity, Some(a)) => self.tau_act[a] = -self.tau_act[a],
                (FaultKind::TorqueConstant(k), Some(a)) => self.tau_act[a] *= k,
                _ => {}
            }
        }
        self.map.joint_torques(&self.tau_act, &mut self.tau_joint);
        self.core.step_torques(&self.tau_joint)?;
        Ok(mode)
    }

    /// The outputs the gate decided this cycle (board side).
    fn outputs(&self) -> &[ActuatorCommand] {
        &self.out
    }

    fn gantry(&mut self, g: Gantry) -> anyhow::Result<()> {
        Ok(g.work(&mut self.core)?)
    }
}
