//! Which samples of a stream a node takes (docs/safety.md, "Samples in order"): a sample is
//! taken only if its sequence number advances on the last one taken, by at most `max_gap`, and
//! its time does not go backwards. Anything else — a well-formed message with a forged or
//! garbage header (an all-0xff body reads as seq −1, utime −1), a replayed old sample, one far
//! ahead — is dropped and counted; it never reaches the estimator, the controller or a motor.
//! Damping then comes only from valid samples stopping (the bridge's watchdog), never from
//! one bad message.
//!
//! A stream that really restarts (a bridge relaunched, counting from 1 again) is taken up again
//! once `resync_after` consecutive dropped samples form a sequence of their own (each the
//! successor of the previous, time not going backwards): a lone bad message, or a flood of
//! copies of one, never does.

/// A sample's header as the stream orders it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    /// Sequence number.
    pub seq: i64,
    /// Sample time [µs].
    pub utime: i64,
}

/// A message that carries a [`Stamp`]: DRACO_SENSORS (the bridge's cycle), DRACO_STATE (the
/// sample it estimates from), DRACO_COMMAND (the sample it answers).
pub trait Stamped {
    /// The message's place in its stream.
    fn stamp(&self) -> Stamp;
}

macro_rules! stamped {
    ($($t:ty),*) => {$(
        impl Stamped for $t {
            fn stamp(&self) -> Stamp {
                Stamp { seq: self.seq, utime: self.utime }
            }
        }
    )*};
}
stamped!(
    lcmtypes::draco::sensors_t,
    lcmtypes::draco::state_t,
    lcmtypes::draco::command_t
);

/// Why a sample was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dropped {
    /// A negative sequence number or time (no stream of ours has one).
    Negative,
    /// The sequence number does not advance on the last sample taken.
    NotAdvancing,
    /// The sequence number jumps further ahead than `max_gap`.
    TooFarAhead,
    /// The time goes backwards.
    TimeBackwards,
    /// A command that answers no sample this bridge sent (or one too old to remember).
    Unsent,
    /// A command that answers a sample older than the watchdog.
    Stale,
}

/// The admission rule for one stream.
#[derive(Debug, Clone)]
pub struct SeqGuard {
    last: Option<Stamp>,
    chain: Option<(Stamp, u32)>,
    max_gap: i64,
    resync_after: u32,
    dropped: u64,
    resyncs: u64,
}

impl SeqGuard {
    /// Samples may skip up to `max_gap - 1` lost ones; a restarted stream is taken up after
    /// `resync_after` consecutive samples of its own.
    pub fn new(max_gap: i64, resync_after: u32) -> Self {
        SeqGuard {
            last: None,
            chain: None,
            max_gap,
            resync_after,
            dropped: 0,
            resyncs: 0,
        }
    }

    /// The rule the stack's 1 kHz streams use: up to 100 samples (0.1 s) lost between two
    /// taken; a restarted stream taken up after 10.
    pub fn stream() -> Self {
        Self::new(100, 10)
    }

    /// Whether `s` follows the last sample taken; `Err` says why not.
    fn follows(&self, s: Stamp) -> Result<(), Dropped> {
        if s.seq < 0 || s.utime < 0 {
            return Err(Dropped::Negative);
        }
        let Some(last) = self.last else {
            return Ok(());
        };
        if s.seq <= last.seq {
            Err(Dropped::NotAdvancing)
        } else if s.seq - last.seq > self.max_gap {
            Err(Dropped::TooFarAhead)
        } else if s.utime < last.utime {
            Err(Dropped::TimeBackwards)
        } else {
            Ok(())
        }
    }

    /// Takes `s` (returns `Ok`) or drops and counts it.
    pub fn admit(&mut self, s: Stamp) -> Result<(), Dropped> {
        let why = match self.follows(s) {
            Ok(()) => {
                self.take(s);
                return Ok(());
            }
            Err(why) => why,
        };
        let chained = match self.chain {
            Some((prev, n)) if s.seq == prev.seq + 1 && s.utime >= prev.utime => {
                n.saturating_add(1)
            }
            _ => 1,
        };
        if why != Dropped::Negative && chained >= self.resync_after {
            self.resyncs += 1;
            self.take(s);
            return Ok(());
        }
        self.chain = (why != Dropped::Negative).then_some((s, chained));
        self.dropped += 1;
        Err(why)
    }

    fn take(&mut self, s: Stamp) {
        self.last = Some(s);
        self.chain = None;
    }

    /// Samples dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Times a restarted stream was taken up.
    pub fn resyncs(&self) -> u64 {
        self.resyncs
    }
}

/// How many of its last samples a bridge remembers (0.064 s at 1 kHz, far beyond a watchdog).
const REMEMBERED: usize = 64;

/// Which DRACO_COMMAND messages a bridge takes: one answering a sample the bridge sent (same
/// seq and utime), no older than the watchdog, whose seq advances on the last command taken.
/// The watchdog then counts from the answered sample's time, not from the arrival.
#[derive(Debug, Clone)]
pub struct CommandOrder {
    sent: [Stamp; REMEMBERED],
    order: SeqGuard,
    dropped: u64,
}

impl Default for CommandOrder {
    fn default() -> Self {
        Self::new()
    }
}

impl CommandOrder {
    /// Nothing sent yet.
    pub fn new() -> Self {
        CommandOrder {
            sent: [Stamp { seq: -1, utime: -1 }; REMEMBERED],
            // commands never resynchronise: they answer this bridge's own samples
            order: SeqGuard::new(i64::MAX, u32::MAX),
            dropped: 0,
        }
    }

    /// The bridge published sample `s`.
    pub fn sent(&mut self, s: Stamp) {
        self.sent[s.seq.rem_euclid(REMEMBERED as i64) as usize] = s;
    }

    /// Takes command `c` at bridge time `now_us` with watchdog `watchdog_us`: `Ok` with the
    /// answered sample's time [µs], or dropped and counted.
    pub fn admit(&mut self, c: Stamp, now_us: i64, watchdog_us: i64) -> Result<i64, Dropped> {
        let r = self.check(c, now_us, watchdog_us);
        if r.is_err() {
            self.dropped += 1;
        }
        r
    }

    fn check(&mut self, c: Stamp, now_us: i64, watchdog_us: i64) -> Result<i64, Dropped> {
        if c.seq < 0 {
            return Err(Dropped::Negative);
        }
        if self.sent[c.seq.rem_euclid(REMEMBERED as i64) as usize] != c {
            return Err(Dropped::Unsent);
        }
        if now_us - c.utime > watchdog_us {
            return Err(Dropped::Stale);
        }
        self.order.admit(c)?;
        Ok(c.utime)
    }

    /// Commands dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(seq: i64, utime: i64) -> Stamp {
        Stamp { seq, utime }
    }

    #[test]
    fn a_stream_with_losses_is_taken_and_bad_headers_are_dropped() {
        let mut g = SeqGuard::new(100, 10);
        assert_eq!(g.admit(st(1, 1000)), Ok(()));
        assert_eq!(g.admit(st(2, 2000)), Ok(()));
        assert_eq!(g.admit(st(5, 5000)), Ok(()), "two lost in between");
        // all-0xff body: seq -1, utime -1
        assert_eq!(g.admit(st(-1, -1)), Err(Dropped::Negative));
        assert_eq!(g.admit(st(5, 5000)), Err(Dropped::NotAdvancing), "a repeat");
        assert_eq!(g.admit(st(3, 3000)), Err(Dropped::NotAdvancing), "a replay");
        assert_eq!(g.admit(st(6, 4000)), Err(Dropped::TimeBackwards));
        assert_eq!(g.admit(st(i64::MAX, 6000)), Err(Dropped::TooFarAhead));
        assert_eq!(g.admit(st(6, 6000)), Ok(()), "the genuine next one");
        assert_eq!(g.dropped(), 5);
        assert_eq!(
            g.admit(st(6, 6000)),
            Err(Dropped::NotAdvancing),
            "6 was taken"
        );
    }

    #[test]
    fn a_flood_of_one_message_never_resyncs_but_a_restarted_stream_does() {
        let mut g = SeqGuard::new(100, 10);
        for k in 1..=500 {
            g.admit(st(k, k * 1000)).unwrap();
        }
        for _ in 0..1000 {
            assert!(g.admit(st(3, 3000)).is_err());
            assert!(g.admit(st(-1, -1)).is_err());
        }
        assert_eq!(g.resyncs(), 0);
        // the bridge restarts: 1, 2, ... with its clock from 0
        for k in 1..10 {
            assert_eq!(g.admit(st(k, k * 1000)), Err(Dropped::NotAdvancing));
        }
        assert_eq!(
            g.admit(st(10, 10_000)),
            Ok(()),
            "the 10th of its own sequence"
        );
        assert_eq!(g.resyncs(), 1);
        assert_eq!(g.admit(st(11, 11_000)), Ok(()));
    }

    #[test]
    fn a_bridge_takes_commands_answering_its_own_fresh_samples_once() {
        let mut o = CommandOrder::new();
        for k in 1..=10 {
            o.sent(st(k, k * 1000));
        }
        assert_eq!(o.admit(st(9, 9000), 10_000, 5000), Ok(9000));
        assert_eq!(o.admit(st(10, 10_000), 10_000, 5000), Ok(10_000));
        assert_eq!(
            o.admit(st(10, 10_000), 10_000, 5000),
            Err(Dropped::NotAdvancing)
        );
        assert_eq!(
            o.admit(st(9, 9000), 10_000, 5000),
            Err(Dropped::NotAdvancing)
        );
        assert_eq!(o.admit(st(11, 11_000), 10_000, 5000), Err(Dropped::Unsent));
        assert_eq!(o.admit(st(10, 12_345), 10_000, 5000), Err(Dropped::Unsent));
        assert_eq!(o.admit(st(-1, -1), 10_000, 5000), Err(Dropped::Negative));
        o.sent(st(11, 11_000));
        assert_eq!(o.admit(st(11, 11_000), 16_001, 5000), Err(Dropped::Stale));
        assert_eq!(o.dropped(), 6);
    }
}
