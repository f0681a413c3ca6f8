//! One cycle of the hardware bridge, bus-agnostic: decode every board's inputs into the
//! model's joint state and sensors, pass the controller's joint command through the actuation
//! map and the safety gate, encode every board's outputs. No allocation per cycle.

use crate::bus::{Board, BusConfig, BusError};
use crate::io::{ActuatorOutputs, BusIo, MedullaInputs, SensillumInputs};
use crate::mapping::{ActuationMap, ActuatorCommand, ActuatorState, JointCommand, JointState};
use crate::pdo::{CW_ENABLE, MODE_DAMPING, MODE_IMPEDANCE, MODE_OFF};
use crate::safety::{Mode, SafetyConfig, SafetyGate};
use model::Model;

/// The bridge's view of the robot after a cycle.
#[derive(Debug, Clone)]
pub struct Readings {
    /// Joints in model order.
    pub joints: JointState,
    /// Foot sensors and IMU.
    pub sensillum: SensillumInputs,
    /// Power board.
    pub medulla: MedullaInputs,
}

/// The cycle logic.
pub struct Bridge {
    /// Layouts.
    pub io: BusIo,
    /// Joints ⇄ actuators.
    pub map: ActuationMap,
    /// The safety gate.
    pub gate: SafetyGate,
    actuator_of: Vec<Option<usize>>,
    act_state: Vec<ActuatorState>,
    act_temperature: Vec<f64>,
    act_cmd: Vec<ActuatorCommand>,
    out: Vec<ActuatorCommand>,
    mode: Mode,
    /// Latest readings.
    pub readings: Readings,
    current_limit: f64,
}

impl Bridge {
    /// The bridge for `bus` on `model`, unarmed.
    pub fn new(bus: &BusConfig, model: &Model, current_limit: f64) -> Result<Self, BusError> {
        let io = BusIo::new(bus, &model.joint_names)?;
        let map = ActuationMap::new(bus, model)?;
        let gate = SafetyGate::new(SafetyConfig::new(bus, &map, map.limits(model)));
        let mut k = 0;
        let actuator_of = io
            .boards
            .iter()
            .map(|b| {
                matches!(b, Board::Joint(_) | Board::RollingKnee(..)).then(|| {
                    k += 1;
                    k - 1
                })
            })
            .collect();
        let n = map.len();
        let nj = model.joint_names.len();
        Ok(Bridge {
            io,
            gate,
            actuator_of,
            act_state: vec![ActuatorState::default(); n],
            act_temperature: vec![0.0; n],
            act_cmd: vec![ActuatorCommand::default(); n],
            out: vec![ActuatorCommand::default(); n],
            mode: Mode::Off,
            readings: Readings {
                joints: JointState {
                    q: vec![0.0; nj],
                    qd: vec![0.0; nj],
                    tau: vec![0.0; nj],
                },
                sensillum: SensillumInputs::default(),
                medulla: MedullaInputs::default(),
            },
            map,
            current_limit,
        })
    }

    /// The outputs' mode after the last [`Bridge::decide`].
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Each actuator's last reading (ring order, board side).
    pub fn actuator_states(&self) -> &[ActuatorState] {
        &self.act_state
    }

    /// Each actuator's last winding temperature (°C, ring order).
    pub fn actuator_temperatures(&self) -> &[f64] {
        &self.act_temperature
    }

    /// The outputs of the last [`Bridge::decide`] (ring order, board side).
    pub fn outputs(&self) -> &[ActuatorCommand] {
        &self.out
    }

    /// Decode SubDevice `i`'s inputs.
    pub fn read(&mut self, i: usize, inputs: &[u8]) {
        match self.io.boards[i] {
            Board::Medulla => self.readings.medulla = self.io.medulla_inputs(inputs),
            Board::Sensillum => self.readings.sensillum = self.io.sensillum_inputs(inputs),
            _ => {
                if let Some(a) = self.actuator_of[i] {
                    let v = self.io.actuator_inputs(inputs);
                    self.act_state[a] = v.state;
                    self.act_temperature[a] = v.temperature;
                }
            }
        }
    }

    /// After all inputs are read at `now`: joint state, e-stop from the Medulla.
    pub fn after_read(&mut self, now: f64) {
        self.map
            .joint_state(&self.act_state, &mut self.readings.joints);
        if self.readings.medulla.estop {
            self.gate.estop(now);
        }
    }

    /// Offers the controller's joint command received at `now`; false if refused.
    pub fn command(&mut self, now: f64, c: &JointCommand) -> bool {
        self.map.actuator_commands(c, &mut self.act_cmd);
        self.gate.command(now, &self.act_cmd)
    }

    /// Decides this cycle's outputs at `now`; `bus_ok` false latches a bus fault.
    pub fn decide(&mut self, now: f64, bus_ok: bool) -> Mode {
        if !bus_ok {
            self.gate.bus_fault();
        }
        self.mode = self.gate.output(now, &self.act_state, &mut self.out);
        self.mode
    }

    /// Encode SubDevice `i`'s outputs for the decided mode.
    pub fn write(&self, i: usize, outputs: &mut [u8]) {
        let Some(a) = self.actuator_of[i] else {
            self.io.put_control_word(i, outputs, CW_ENABLE);
            return;
        };
        let (mode, cw) = match self.mode {
            Mode::Running => (MODE_IMPEDANCE, CW_ENABLE),
            Mode::Damping | Mode::Fault => (MODE_DAMPING, CW_ENABLE),
            Mode::Off => (MODE_OFF, 0),
        };
        let o = ActuatorOutputs {
            control_word: cw,
            mode,
            cmd: self.out[a],
            current_limit: self.current_limit,
        };
        self.io.put_actuator_outputs(outputs, &o);
    }
}
