//! The deadlines of a real-time run as an observer on the bus sees them (docs/architecture.md,
//! "Lockstep and real time"): the bridge's sample period from DRACO_SENSORS stamps, and whether
//! the controller's DRACO_COMMAND answering each sample arrived before the bridge's next one.
//! A sample answered after its successor, or never, is a missed deadline.

use lcmtypes::channels;
use lcmtypes::draco::{command_t, sensors_t};
use std::cell::RefCell;
use std::rc::Rc;

/// Which message, in the order they arrived.
#[derive(Debug, Clone, Copy)]
enum Seen {
    Sample { seq: i64, utime: i64 },
    Answer { seq: i64 },
}

/// Counts, per arrival order across the two channels.
#[derive(Debug, Default)]
struct Tally {
    samples: u64,
    /// Samples whose answer had not arrived when the next sample did.
    missed: u64,
    /// The sample waiting for its answer.
    waiting: Option<i64>,
    last_utime: Option<i64>,
    periods_us: Vec<f64>,
}

impl Tally {
    fn see(&mut self, s: Seen) {
        match s {
            Seen::Sample { seq, utime } => {
                self.samples += 1;
                self.missed += self.waiting.is_some() as u64;
                self.waiting = Some(seq);
                if let Some(u) = self.last_utime {
                    self.periods_us.push((utime - u) as f64);
                }
                self.last_utime = Some(utime);
            }
            Seen::Answer { seq } => {
                if self.waiting == Some(seq) {
                    self.waiting = None;
                }
            }
        }
    }
}

/// The watcher, subscribed to DRACO_SENSORS and DRACO_COMMAND.
pub struct Deadlines {
    tally: Rc<RefCell<Tally>>,
}

impl Deadlines {
    /// Subscribes on `lcm`.
    pub fn attach(lcm: &mut lcm::Lcm) -> anyhow::Result<Self> {
        let tally = Rc::new(RefCell::new(Tally::default()));
        let t = tally.clone();
        lcm.subscribe::<sensors_t, _>(channels::SENSORS, 4096, move |_, m| {
            t.borrow_mut().see(Seen::Sample {
                seq: m.seq,
                utime: m.utime,
            })
        })
        .map_err(|e| anyhow::anyhow!("subscribing {}: {e}", channels::SENSORS))?;
        let t = tally.clone();
        lcm.subscribe::<command_t, _>(channels::COMMAND, 4096, move |_, m| {
            t.borrow_mut().see(Seen::Answer { seq: m.seq })
        })
        .map_err(|e| anyhow::anyhow!("subscribing {}: {e}", channels::COMMAND))?;
        Ok(Deadlines { tally })
    }

    /// The summary's `deadlines`: samples seen, deadlines missed (and their share), the
    /// sample period's p50/p99/max and the periods longer than 1.5 cycles of `period_us`.
    pub fn summary(&self, period_us: f64) -> serde_json::Value {
        let t = self.tally.borrow();
        let mut p = t.periods_us.clone();
        p.sort_by(f64::total_cmp);
        let at = |q: f64| {
            p.get(((p.len().max(1) - 1) as f64 * q).round() as usize)
                .copied()
                .unwrap_or(f64::NAN)
        };
        let long = p.iter().filter(|d| **d > 1.5 * period_us).count();
        serde_json::json!({
            "samples": t.samples,
            "missed": t.missed,
            "missed_share": t.missed as f64 / t.samples.max(1) as f64,
            "period_us": {"p50": at(0.5), "p99": at(0.99), "max": p.last().copied().unwrap_or(f64::NAN)},
            "periods_over_1_5_cycles": long,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_answer_after_the_next_sample_is_a_miss() {
        let mut t = Tally::default();
        let sample = |seq| Seen::Sample {
            seq,
            utime: seq * 1000,
        };
        for s in [
            sample(1),
            Seen::Answer { seq: 1 },
            sample(2),
            sample(3), // 2 unanswered
            Seen::Answer { seq: 2 },
            Seen::Answer { seq: 3 },
            sample(4),
        ] {
            t.see(s);
        }
        assert_eq!((t.samples, t.missed), (4, 1));
        assert_eq!(t.periods_us, [1000.0, 1000.0, 1000.0]);
    }
}
