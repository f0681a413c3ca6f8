//! The `draco` library: the stack's nodes (thin LCM adapters around the algorithm crates),
//! the scenarios and their monitors, log replay, the run's robot directory and the CLI's
//! subcommands, so that tests and other programs build the in-process stack without spawning
//! the binary.

pub mod bringup;
pub mod checks;
pub mod cli;
pub mod nodes;
pub mod reach_monitor;
pub mod replay;
pub mod robot;
pub mod saturation;
pub mod scenario;
pub mod walk_monitor;

unsafe extern "C" {
    /// C `signal(2)`; `handler` is a function pointer, or 0 for `SIG_DFL`.
    #[link_name = "signal"]
    pub fn c_signal(sig: i32, handler: usize) -> usize;
    /// C `kill(2)`.
    #[link_name = "kill"]
    pub fn c_kill(pid: i32, sig: i32) -> i32;
}
