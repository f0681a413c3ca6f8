//! The EtherCAT hardware bridge of DRACO 3.
//!
//! * [`bus`]: the bus description (`robots/draco3/ethercat.toml`): SubDevices in ring order and
//!   what each actuator board drives.
//! * [`mapping`]: model joints (27) ⇄ actuators (25), the rolling knee as one actuator of the
//!   total knee angle (Bang et al. 2023 §2; facts §1.4) and optional motor-side transmissions
//!   (§3.4).
//! * [`safety`]: what the bridge enforces whatever the controller sends: arming with a gain
//!   ramp, clamps, refusal of non-finite commands, the command watchdog, e-stop and bus faults.
//!
//! The EtherCAT master (ethercrab) and the software SubDevices come in later work (issue 9).

pub mod bus;
pub mod mapping;
pub mod safety;

pub use bus::{Board, BusConfig, SubDeviceSpec};
pub use mapping::{ActuationMap, ActuatorCommand, ActuatorState, JointCommand, JointState};
pub use safety::{Mode, SafetyConfig, SafetyGate, SafetyStats};
