//! The robot a bring-up run drives, whatever the target (docs/bringup.md, "Targets"): what it
//! reads in one cycle ([`Reading`]) and what it is told ([`Robot`]). One [`Robot::read`] and one
//! [`Robot::act`] make a 1 ms cycle; every command passes the same safety gate
//! (`hw_bridge::safety`) before a board sees it.

use hw_bridge::{ActuationMap, ActuatorCommand, ActuatorState, JointState, Mode, SafetyGate};

/// What the bring-up sees in one cycle: the boards' readings mapped to the joints, the IMU
/// and the soles.
#[derive(Debug, Clone)]
pub struct Reading {
    /// Time (s).
    pub t: f64,
    /// Each actuator's reading of its joint-side absolute sensor (ring order, board side).
    pub actuators: Vec<ActuatorState>,
    /// Each actuator's motor encoder through its configured ratio (ring order, board side),
    /// what the board's impedance loop runs on; it agrees with the absolute sensor unless the
    /// ratio is wrong.
    pub motor: Vec<ActuatorState>,
    /// Each actuator's winding temperature (°C, ring order).
    pub temperature: Vec<f64>,
    /// The joints (model order), from the actuators.
    pub joints: JointState,
    /// IMU attitude (w, x, y, z).
    pub imu_quat: [f64; 4],
    /// Gyro (rad/s).
    pub imu_gyro: [f64; 3],
    /// Specific force (m/s²).
    pub imu_accel: [f64; 3],
    /// Sole forces (N).
    pub foot_force_z: [f64; 2],
    /// Each sole's force above the contact threshold (the sensor board's flag).
    pub foot_contact: [bool; 2],
}

impl Reading {
    /// A reading of nothing yet, for `actuators` actuators and `joints` joints (the IMU level).
    pub fn zero(actuators: usize, joints: usize) -> Self {
        Reading {
            t: 0.0,
            actuators: vec![ActuatorState::default(); actuators],
            motor: vec![ActuatorState::default(); actuators],
            temperature: vec![0.0; actuators],
            joints: JointState {
                q: vec![0.0; joints],
                qd: vec![0.0; joints],
                tau: vec![0.0; joints],
            },
            imu_quat: [1.0, 0.0, 0.0, 0.0],
            imu_gyro: [0.0; 3],
            imu_accel: [0.0; 3],
            foot_force_z: [0.0; 2],
            foot_contact: [false; 2],
        }
    }
}

impl Reading {
    /// Copies `other` into this reading of the same sizes (no allocation).
    pub fn copy_from(&mut self, other: &Reading) {
        self.t = other.t;
        self.actuators.copy_from_slice(&other.actuators);
        self.motor.copy_from_slice(&other.motor);
        self.temperature.copy_from_slice(&other.temperature);
        self.joints.q.copy_from_slice(&other.joints.q);
        self.joints.qd.copy_from_slice(&other.joints.qd);
        self.joints.tau.copy_from_slice(&other.joints.tau);
        self.imu_quat = other.imu_quat;
        self.imu_gyro = other.imu_gyro;
        self.imu_accel = other.imu_accel;
        self.foot_force_z = other.foot_force_z;
        self.foot_contact = other.foot_contact;
    }
}

/// The bus behind a robot, before OP (`hil`, `hw`): what the identity and parameter steps
/// check. The simulated robot has none.
pub type PreOpBus = hw_bridge::master::PreOpBus;

/// A robot a bring-up drives.
pub trait Robot {
    /// The model the robot is described by.
    fn model(&self) -> &model::Model;
    /// The actuation map (ring order of the actuators, their names and boards).
    fn map(&self) -> &ActuationMap;
    /// The gate (each actuator's limits and gain bounds, its counters).
    fn gate(&self) -> &SafetyGate;
    /// Whether there is a bus (identity, parameters, exchanges) behind the robot (by
    /// default none: a simulated robot).
    fn has_bus(&self) -> bool {
        false
    }
    /// The bus in PRE-OP, before the first cycle; `None` once cycling or without a bus.
    fn pre_op(&mut self) -> Option<&mut PreOpBus> {
        None
    }
    /// The exchanges' health so far (`None` without a bus).
    fn bus_health(&mut self) -> Option<BusHealth> {
        None
    }
    /// The sensors of this cycle (the first read takes a bus to OP).
    fn read(&mut self) -> anyhow::Result<&Reading>;
    /// Presses (or holds) the e-stop input.
    fn press_estop(&mut self);
    /// Arms the gate (after an e-stop: the explicit re-arm).
    fn arm(&mut self) -> bool;
    /// Offers `cmd` (ring order, board side) answering this cycle's reading, decides the
    /// outputs and sends them. Returns the outputs' mode (a refused command shows in the gate's
    /// counters).
    fn act(&mut self, cmd: Option<&[ActuatorCommand]>) -> anyhow::Result<Mode>;
    /// The outputs the gate decided this cycle (board side).
    fn outputs(&self) -> &[ActuatorCommand];
    /// Paces the cycles at the bus rate on the wall clock (`on`) or runs them as fast as the
    /// target answers (a simulated robot's lockstep, the default; it has no wall clock to
    /// keep by default).
    fn pace(&mut self, _on: bool) {}
    /// Works the gantry (in a rehearsal, its simulated winch; on the robot, the operator's).
    fn gantry(&mut self, g: Gantry) -> anyhow::Result<()>;
}

/// What the gantry does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gantry {
    /// Its anchor `lowered_m` below where it took hold, carrying at most `max_force_n`.
    Winch {
        /// How far the winch has paid out (m).
        lowered_m: f64,
        /// Most force it carries (N).
        max_force_n: f64,
    },
    /// Let go of the robot.
    Detached,
}

impl Gantry {
    /// Works the simulated gantry of `core` (a rehearsal's winch).
    pub fn work(self, core: &mut sim_bridge::SimCore) -> Result<(), sim_bridge::plant::PlantError> {
        match self {
            Gantry::Winch {
                lowered_m,
                max_force_n,
            } => core.set_gantry_winch(lowered_m, max_force_n),
            Gantry::Detached => core.set_gantry(false),
        }
    }
}

/// How the bus's exchanges went (a run on a bus).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BusHealth {
    /// Exchanges done.
    pub exchanges: u64,
    /// Exchanges whose reply was lost, late past the PDU timeout, or short of the working
    /// counter.
    pub lost: u64,
    /// Median round trip of an exchange (ms).
    pub round_trip_p50_ms: f64,
    /// 99th percentile of the round trip (ms).
    pub round_trip_p99_ms: f64,
    /// Longest round trip (ms).
    pub round_trip_max_ms: f64,
}
