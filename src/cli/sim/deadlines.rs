//! The deadlines of a real-time run as an observer on the bus sees them (docs/architecture.md,
//! "Lockstep and real time"): the bridge's sample period from DRACO_SENSORS stamps, and whether
//! the controller's DRACO_COMMAND answering each sample arrived before the bridge's next one.
//! A sample answered after its successor, or never, is a missed deadline. Samples the
//! observer itself did not receive (a gap in the sequence numbers) are counted as lost, and
//! neither the period nor the deadline across a gap is judged. It also keeps the bridges'
//! DRACO_BRIDGE_STATUS: a watchdog trip in a real-time run is a run that went to damping.

use lcmtypes::channels;
use lcmtypes::draco::{bridge_status_t, command_t, sensors_t};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::rc::Rc;
use std::time::Instant;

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
    /// Samples the observer did not receive: gaps in the sequence numbers.
    lost: u64,
    /// The sample waiting for its answer.
    waiting: Option<i64>,
    /// The last sample seen: sequence number and stamp.
    last: Option<(i64, i64)>,
    periods: Vec<Period>,
}

/// One sample period: the sample that ended it and its length.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Period {
    seq: i64,
    us: f64,
}

impl Tally {
    fn see(&mut self, s: Seen) {
        match s {
            Seen::Sample { seq, utime } => {
                self.samples += 1;
                match self.last {
                    Some((last_seq, last_utime)) if seq == last_seq + 1 => {
                        self.missed += self.waiting.is_some() as u64;
                        self.periods.push(Period {
                            seq,
                            us: (utime - last_utime) as f64,
                        });
                    }
                    Some((last_seq, _)) if seq > last_seq => {
                        self.lost += (seq - last_seq - 1) as u64
                    }
                    _ => {}
                }
                self.waiting = Some(seq);
                self.last = Some((seq, utime));
            }
            Seen::Answer { seq } => {
                if self.waiting == Some(seq) {
                    self.waiting = None;
                }
            }
        }
    }
}

/// What the bridges said of themselves: the last status of each (by `bridge`) and the first
/// fault any of them reported.
#[derive(Debug, Default)]
struct Bridges {
    last: BTreeMap<String, bridge_status_t>,
    first_fault: Option<bridge_status_t>,
    /// When this observer received the first fault (a bridge publishes its status at once on
    /// a mode change, so within milliseconds of the fault).
    first_fault_seen: Option<Instant>,
}

impl Bridges {
    fn see(&mut self, m: bridge_status_t) {
        if m.faults != 0 && self.first_fault.is_none() {
            self.first_fault = Some(m.clone());
            self.first_fault_seen = Some(Instant::now());
        }
        self.last.insert(m.bridge.clone(), m);
    }

    /// Watchdog trips summed over the bridges (each status carries its running count).
    fn watchdog_trips(&self) -> i64 {
        self.last.values().map(|m| m.watchdog_trips).sum()
    }
}

/// How many of the sample periods longer than the watchdog the summary lists.
pub const LONG_PERIODS_LISTED: usize = 8;

/// The watcher, subscribed to DRACO_SENSORS, DRACO_COMMAND and DRACO_BRIDGE_STATUS.
pub struct Deadlines {
    tally: Rc<RefCell<Tally>>,
    bridges: Rc<RefCell<Bridges>>,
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
        let bridges = Rc::new(RefCell::new(Bridges::default()));
        let b = bridges.clone();
        lcm.subscribe::<bridge_status_t, _>(channels::BRIDGE_STATUS, 64, move |_, m| {
            b.borrow_mut().see(m)
        })
        .map_err(|e| anyhow::anyhow!("subscribing {}: {e}", channels::BRIDGE_STATUS))?;
        Ok(Deadlines { tally, bridges })
    }

    /// The summary's `bridge_watchdog_trips` (checked: src/checks.rs) and `bridge_first_fault`
    /// (which bridge, its fault text, how many cycles it had run, and `seen_at_s`: when this
    /// observer received it, in seconds from `origin`), into `extra`.
    pub fn bridge_summary(
        &self,
        origin: Instant,
        extra: &mut serde_json::Map<String, serde_json::Value>,
    ) {
        let b = self.bridges.borrow();
        let seen_at_s = b
            .first_fault_seen
            .map(|t| t.saturating_duration_since(origin).as_secs_f64());
        extra.insert(
            "bridge_watchdog_trips".into(),
            serde_json::json!(b.watchdog_trips()),
        );
        let first = b.first_fault.as_ref().map(|m| {
            serde_json::json!({"bridge": m.bridge, "faults": m.faults, "text": m.fault_text, "cycles": m.cycles, "seen_at_s": seen_at_s})
        });
        extra.insert("bridge_first_fault".into(), serde_json::json!(first));
    }

    /// The summary's `deadlines`: samples seen, deadlines missed (and their share), samples
    /// the observer lost, the sample period's p50/p99/max, the periods longer than 1.5
    /// cycles of `period_us`, and the first [`LONG_PERIODS_LISTED`] longer than the bridge's
    /// watchdog `watchdog_us` with the sample that ended each: a trip on the cycle of that
    /// sample was the bridge's own late cycle, which no answer could have prevented.
    pub fn summary(&self, period_us: f64, watchdog_us: f64) -> serde_json::Value {
        let t = self.tally.borrow();
        let over_watchdog: Vec<_> = t
            .periods
            .iter()
            .filter(|p| p.us > watchdog_us)
            .take(LONG_PERIODS_LISTED)
            .map(|p| serde_json::json!({"seq": p.seq, "period_us": p.us}))
            .collect();
        let mut p: Vec<f64> = t.periods.iter().map(|p| p.us).collect();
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
            "observer_lost": t.lost,
            "period_us": {"p50": at(0.5), "p99": at(0.99), "max": p.last().copied().unwrap_or(f64::NAN)},
            "periods_over_1_5_cycles": long,
            "periods_over_watchdog": over_watchdog,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Sample `seq`, stamped `seq` ms.
    fn sample(seq: i64) -> Seen {
        Seen::Sample {
            seq,
            utime: seq * 1000,
        }
    }

    #[test]
    fn an_answer_after_the_next_sample_is_a_miss() {
        let mut t = Tally::default();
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
        let us: Vec<f64> = t.periods.iter().map(|p| p.us).collect();
        assert_eq!(us, [1000.0, 1000.0, 1000.0]);
    }

    #[test]
    fn the_summary_names_the_sample_ending_each_period_over_the_watchdog() {
        let mut t = Tally::default();
        for s in [sample(1), sample(2), sample(3)] {
            t.see(s);
        }
        // a period of 3 ms (long, under the watchdog), then one of 17 ms
        for (seq, utime) in [(4, 6_000), (5, 23_000), (6, 24_000)] {
            t.see(Seen::Sample { seq, utime });
        }
        let d = Deadlines {
            tally: Rc::new(RefCell::new(t)),
            bridges: Rc::default(),
        };
        let v = d.summary(1000.0, 5000.0);
        assert_eq!(v["periods_over_1_5_cycles"], 2);
        assert_eq!(
            v["periods_over_watchdog"],
            serde_json::json!([{"seq": 5, "period_us": 17000.0}])
        );
    }

    #[test]
    fn samples_the_observer_lost_are_neither_a_long_period_nor_a_miss() {
        let mut t = Tally::default();
        // 2's answer and 3..=121 never reached the observer
        for s in [sample(1), Seen::Answer { seq: 1 }, sample(2), sample(122)] {
            t.see(s);
        }
        assert_eq!((t.samples, t.missed, t.lost), (3, 0, 119));
        assert_eq!(t.periods, [Period { seq: 2, us: 1000.0 }]);
        // and a late answer after a gap still counts once contiguous again
        for s in [sample(123), Seen::Answer { seq: 123 }, sample(124)] {
            t.see(s);
        }
        assert_eq!((t.missed, t.lost), (1, 119));
    }

    #[test]
    fn the_first_fault_and_the_trips_of_every_bridge_are_kept() {
        let status = |bridge: &str, faults, watchdog_trips| bridge_status_t {
            utime: 0,
            bridge: bridge.into(),
            mode: bridge_status_t::MODE_RUNNING,
            faults,
            fault_text: String::new(),
            cycles: 0,
            watchdog_trips,
            lockstep_timeouts: 0,
            commands_rejected: 0,
            commands_clamped: 0,
            decode_failures: 0,
            loop_p50_us: 0.0,
            loop_p99_us: 0.0,
            loop_max_us: 0.0,
        };
        let mut b = Bridges::default();
        b.see(status("sim", 0, 0));
        b.see(status("hw", bridge_status_t::FAULT_WATCHDOG, 1));
        b.see(status("hw", bridge_status_t::FAULT_WATCHDOG | 4, 2));
        b.see(status("sim", 0, 0));
        assert_eq!(b.watchdog_trips(), 2);
        let first = b.first_fault.unwrap();
        assert_eq!((first.bridge.as_str(), first.watchdog_trips), ("hw", 1));
    }
}
