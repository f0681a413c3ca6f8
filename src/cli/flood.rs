//! `draco selftest bus-flood`: well-formed messages no node may act on, published on the
//! stack's stamped channels while it runs (docs/safety.md, "Samples in order"). Each kind
//! breaks one rule of the admission: an all-0xff body (reads as seq −1, utime −1 and NaN
//! values), a replay of a genuine message seen 50 before, a copy 1,000 seq ahead and a copy
//! of the next seq whose time goes back 1 s.

use crate::nodes::admission::{Stamp, Stamped};
use crate::nodes::{ordered_inbox, OrderedInbox};
use lcm::Lcm;
use lcmtypes::draco::{command_t, sensors_t, state_t};
use lcmtypes::{channels, Message};
use std::time::{Duration, Instant};

/// How far back a replay reaches [messages].
const REPLAY_AGE: usize = 50;

/// A copy of a message with another place in its stream.
trait Restamp {
    fn restamped(&self, s: Stamp) -> Self;
}

macro_rules! restamp {
    ($($t:ty),*) => {$(
        impl Restamp for $t {
            fn restamped(&self, s: Stamp) -> Self {
                let mut m = self.clone();
                (m.seq, m.utime) = (s.seq, s.utime);
                m
            }
        }
    )*};
}
restamp!(sensors_t, state_t, command_t);

/// The last genuine messages of a channel, oldest first: those the nodes' own admission takes
/// (so the flood never replays itself).
type History<T> = OrderedInbox<T>;

/// One message of each kind on `channel`; returns how many were published.
fn forge<T>(lcm: &mut Lcm, channel: &str, seen: &History<T>) -> anyhow::Result<u64>
where
    T: Message + Stamped + Restamp,
{
    let mut ff = T::FINGERPRINT.to_be_bytes().to_vec();
    ff.resize(8 + T::FIXED_BODY_SIZE.unwrap_or(T::MIN_BODY_SIZE), 0xff);
    lcm.publish_raw(channel, &ff)?;
    let q = seen.queue();
    let h = q.borrow();
    let (Some(old), Some(last)) = (h.front(), h.back()) else {
        return Ok(1);
    };
    let s = last.stamp();
    let ahead = Stamp {
        seq: s.seq + 1000,
        utime: s.utime + 1000,
    };
    let back = Stamp {
        seq: s.seq + 1,
        utime: s.utime - 1_000_000,
    };
    lcm.publish(channel, old)?;
    lcm.publish(channel, &last.restamped(ahead))?;
    lcm.publish(channel, &last.restamped(back))?;
    Ok(4)
}

/// Floods for `duration_s`, `rate` rounds per second; prints the count.
pub fn run(url: Option<&str>, rate: f64, duration_s: f64) -> anyhow::Result<()> {
    anyhow::ensure!(rate > 0.0 && rate.is_finite(), "--rate must be positive");
    let mut lcm = Lcm::new(url)?;
    let sensors = ordered_inbox::<sensors_t>(&mut lcm, channels::SENSORS, REPLAY_AGE)?;
    let states = ordered_inbox::<state_t>(&mut lcm, channels::STATE, REPLAY_AGE)?;
    let commands = ordered_inbox::<command_t>(&mut lcm, channels::COMMAND, REPLAY_AGE)?;
    let period = Duration::from_secs_f64(1.0 / rate);
    let end = Instant::now() + Duration::from_secs_f64(duration_s);
    let mut due = Instant::now();
    let mut sent = 0;
    while Instant::now() < end {
        lcm.handle_timeout(1)?;
        if Instant::now() < due {
            continue;
        }
        due += period;
        sent += forge(&mut lcm, channels::SENSORS, &sensors)?;
        sent += forge(&mut lcm, channels::STATE, &states)?;
        sent += forge(&mut lcm, channels::COMMAND, &commands)?;
    }
    println!("flooded {sent} messages");
    Ok(())
}
