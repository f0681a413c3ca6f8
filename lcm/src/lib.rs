//! A safe, typed LCM bus over Debian's liblcm 1.3.1, and `.lcmlog` files.
//!
//! - [`Lcm`]: `lcm_create` with a URL (default `udpm://239.255.76.67:7667?ttl=0`, or
//!   `LCM_DEFAULT_URL`), [`Lcm::publish`] of any [`Message`], typed [`Lcm::subscribe`] with a
//!   queue capacity, [`Lcm::handle_timeout`], [`Lcm::fileno`] for polling, and a counter of
//!   messages that failed to decode (counted and dropped; the subscriber carries on). On udpm
//!   the receive socket carries a kernel-side filter keeping only the channels subscribed to
//!   (`filter.rs`, [`Lcm::filtered_channels`]).
//! - [`log`]: reader and writer of LCM log files (LCM "Log file format"), via `eventlog.h`.

pub mod ffi;
pub mod log;

mod bus;
mod filter;

pub use bus::{Lcm, LcmError, RecvInfo, SubscriptionId};
pub use lcmtypes::channels::DEFAULT_URL;
pub use lcmtypes::{DecodeError, Message};
