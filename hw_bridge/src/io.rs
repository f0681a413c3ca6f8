//! Typed access to each board's process data, both sides: what the master writes and reads,
//! and what the board (real firmware, or the software SubDevice's) reads and writes. Field
//! positions are resolved once from the bus description ([`crate::pdo`]).

use crate::bus::{Board, BusConfig};
use crate::mapping::{ActuatorCommand, ActuatorState};
use crate::pdo::{ActuatorFields, MedullaFields, Pdo, SensillumFields};

/// What an actuator board is told, beyond the impedance set points.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorOutputs {
    /// Control word (`pdo::CW_*`).
    pub control_word: u16,
    /// Mode (`pdo::MODE_*`).
    pub mode: u8,
    /// Set points and gains.
    pub cmd: ActuatorCommand,
    /// Motor current limit [A].
    pub current_limit: f64,
}

/// What an actuator board reports.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ActuatorInputs {
    /// Status word (bit 0 enabled, bit 3 fault).
    pub status_word: u16,
    /// Latched fault bits.
    pub fault_bits: u16,
    /// Position, velocity, torque.
    pub state: ActuatorState,
    /// Motor current [A].
    pub motor_current: f64,
    /// Temperature [°C].
    pub temperature: f64,
}

/// What the Sensillum reports: foot normal forces and the torso IMU.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SensillumInputs {
    /// Status word.
    pub status_word: u16,
    /// Left, right normal force [N].
    pub force_z: [f64; 2],
    /// Orientation (w, x, y, z).
    pub imu_quat: [f64; 4],
    /// Angular velocity [rad/s].
    pub imu_gyro: [f64; 3],
    /// Specific force [m/s²].
    pub imu_accel: [f64; 3],
}

/// What the Medulla reports.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MedullaInputs {
    /// Status word.
    pub status_word: u16,
    /// E-stop pressed.
    pub estop: bool,
    /// Bus voltage [V].
    pub bus_voltage: f64,
}

/// The resolved layouts of a bus.
#[derive(Debug, Clone)]
pub struct BusIo {
    /// Board kind of each SubDevice, ring order.
    pub boards: Vec<Board>,
    /// Actuator board layouts.
    pub actuator: Pdo,
    /// Medulla layouts.
    pub medulla: Pdo,
    /// Sensillum layouts.
    pub sensillum: Pdo,
    af: ActuatorFields,
    mf: MedullaFields,
    sf: SensillumFields,
}

impl BusIo {
    /// Resolves `bus`'s layouts for a model with `joint_names`.
    pub fn new(bus: &BusConfig, joint_names: &[String]) -> Result<Self, crate::bus::BusError> {
        let boards = bus.boards(joint_names)?;
        let (a, m, s) = (
            Pdo::from(&bus.pdo.actuator),
            Pdo::from(&bus.pdo.medulla),
            Pdo::from(&bus.pdo.sensillum),
        );
        Ok(BusIo {
            boards,
            af: ActuatorFields::resolve(&a)?,
            mf: MedullaFields::resolve(&m)?,
            sf: SensillumFields::resolve(&s)?,
            actuator: a,
            medulla: m,
            sensillum: s,
        })
    }

    /// The layouts of SubDevice `i`.
    pub fn pdo(&self, i: usize) -> &Pdo {
        match self.boards[i] {
            Board::Medulla => &self.medulla,
            Board::Sensillum => &self.sensillum,
            _ => &self.actuator,
        }
    }

    /// Master side: encode an actuator's outputs.
    pub fn put_actuator_outputs(&self, buf: &mut [u8], o: &ActuatorOutputs) {
        let (l, f) = (&self.actuator.outputs, &self.af);
        l.set(buf, f.control_word, o.control_word as f64);
        l.set(buf, f.mode, o.mode as f64);
        l.set(buf, f.q_des, o.cmd.q);
        l.set(buf, f.qd_des, o.cmd.qd);
        l.set(buf, f.tau_ff, o.cmd.tau);
        l.set(buf, f.kp, o.cmd.kp);
        l.set(buf, f.kd, o.cmd.kd);
        l.set(buf, f.current_limit, o.current_limit);
    }

    /// Board side: decode an actuator's outputs.
    pub fn actuator_outputs(&self, buf: &[u8]) -> ActuatorOutputs {
        let (l, f) = (&self.actuator.outputs, &self.af);
        ActuatorOutputs {
            control_word: l.get(buf, f.control_word) as u16,
            mode: l.get(buf, f.mode) as u8,
            cmd: ActuatorCommand {
                q: l.get(buf, f.q_des),
                qd: l.get(buf, f.qd_des),
                tau: l.get(buf, f.tau_ff),
                kp: l.get(buf, f.kp),
                kd: l.get(buf, f.kd),
            },
            current_limit: l.get(buf, f.current_limit),
        }
    }

    /// Board side: encode an actuator's inputs.
    pub fn put_actuator_inputs(&self, buf: &mut [u8], v: &ActuatorInputs) {
        let (l, f) = (&self.actuator.inputs, &self.af);
        l.set(buf, f.status_word, v.status_word as f64);
        l.set(buf, f.fault_bits, v.fault_bits as f64);
        l.set(buf, f.q, v.state.q);
        l.set(buf, f.qd, v.state.qd);
        l.set(buf, f.tau, v.state.tau);
        l.set(buf, f.motor_current, v.motor_current);
        l.set(buf, f.temperature, v.temperature);
    }

    /// Master side: decode an actuator's inputs.
    pub fn actuator_inputs(&self, buf: &[u8]) -> ActuatorInputs {
        let (l, f) = (&self.actuator.inputs, &self.af);
        ActuatorInputs {
            status_word: l.get(buf, f.status_word) as u16,
            fault_bits: l.get(buf, f.fault_bits) as u16,
            state: ActuatorState {
                q: l.get(buf, f.q),
                qd: l.get(buf, f.qd),
                tau: l.get(buf, f.tau),
            },
            motor_current: l.get(buf, f.motor_current),
            temperature: l.get(buf, f.temperature),
        }
    }

    /// Board side: encode the Sensillum's inputs.
    pub fn put_sensillum_inputs(&self, buf: &mut [u8], v: &SensillumInputs) {
        let (l, f) = (&self.sensillum.inputs, &self.sf);
        l.set(buf, f.status_word, v.status_word as f64);
        let pairs = f
            .force_z
            .iter()
            .zip(&v.force_z)
            .chain(f.imu_quat.iter().zip(&v.imu_quat))
            .chain(f.imu_gyro.iter().zip(&v.imu_gyro))
            .chain(f.imu_accel.iter().zip(&v.imu_accel));
        for (i, x) in pairs {
            l.set(buf, *i, *x);
        }
    }

    /// Master side: decode the Sensillum's inputs.
    pub fn sensillum_inputs(&self, buf: &[u8]) -> SensillumInputs {
        let (l, f) = (&self.sensillum.inputs, &self.sf);
        let g = |i: usize| l.get(buf, i);
        SensillumInputs {
            status_word: g(f.status_word) as u16,
            force_z: f.force_z.map(g),
            imu_quat: f.imu_quat.map(g),
            imu_gyro: f.imu_gyro.map(g),
            imu_accel: f.imu_accel.map(g),
        }
    }

    /// Board side: encode the Medulla's inputs.
    pub fn put_medulla_inputs(&self, buf: &mut [u8], v: &MedullaInputs) {
        let (l, f) = (&self.medulla.inputs, &self.mf);
        l.set(buf, f.status_word, v.status_word as f64);
        l.set(buf, f.estop, v.estop as u8 as f64);
        l.set(buf, f.bus_voltage, v.bus_voltage);
    }

    /// Master side: decode the Medulla's inputs.
    pub fn medulla_inputs(&self, buf: &[u8]) -> MedullaInputs {
        let (l, f) = (&self.medulla.inputs, &self.mf);
        MedullaInputs {
            status_word: l.get(buf, f.status_word) as u16,
            estop: l.get(buf, f.estop) != 0.0,
            bus_voltage: l.get(buf, f.bus_voltage),
        }
    }

    /// Master side: a board's control word (Medulla and Sensillum outputs).
    pub fn put_control_word(&self, i: usize, buf: &mut [u8], cw: u16) {
        match self.boards[i] {
            Board::Medulla => self
                .medulla
                .outputs
                .set(buf, self.mf.control_word, cw as f64),
            Board::Sensillum => self
                .sensillum
                .outputs
                .set(buf, self.sf.control_word, cw as f64),
            _ => self
                .actuator
                .outputs
                .set(buf, self.af.control_word, cw as f64),
        }
    }
}
