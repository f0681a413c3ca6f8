//! The EtherCAT hardware bridge of DRACO 3.
//!
//! * [`bus`]: the bus description (`robots/draco3/ethercat.toml`): SubDevices in ring order,
//!   what each board drives, process-data layouts ([`pdo`]) and parameter addresses
//!   ([`params`]).
//! * [`mapping`]: model joints (27) ⇄ actuators (25), the rolling knee as one actuator of the
//!   total knee angle (Bang et al. 2023 §2; docs/draco3.md, Model) and optional motor-side transmissions
//!   (§3.4).
//! * [`safety`]: what the bridge enforces whatever the controller sends: arming with a gain
//!   ramp, clamps, refusal of non-finite commands, the command watchdog, e-stop and bus faults.
//! * [`master`]: the ethercrab master: bring-up to OP with parameter download, cyclic
//!   exchange; [`io`] reads and writes each board's process data.
//! * The software SubDevices for tests and HIL: [`esc`] (registers, AL state machine, SII,
//!   SyncManagers, FMMUs), [`coe`] (SDO server), [`sii`] (EEPROM image), [`ring`] (frames
//!   through a line of them), [`softbus`] (the DRACO 3 bus) and [`transport`] (in process
//!   behind `PduTx`/`PduRx`, or raw frames on an interface).

pub mod bridge;
pub mod bus;
pub mod coe;
pub mod esc;
pub mod io;
pub mod mapping;
pub mod master;
pub mod params;
pub mod pdo;
pub mod ring;
pub mod safety;
pub mod sii;
pub mod softbus;
pub mod timing;
pub mod transport;

pub use bus::{Board, BusConfig, SubDeviceSpec};
pub use mapping::{ActuationMap, ActuatorCommand, ActuatorState, JointCommand, JointState};
pub use safety::{Mode, SafetyConfig, SafetyGate, SafetyStats};
