//! A real-time run's witness of the machine itself (docs/architecture.md, "Lockstep and real
//! time"): a thread one SCHED_FIFO priority above the whole stack that asks to wake every
//! period and measures how late it woke, in the manner of cyclictest. No process of the stack
//! can delay it, so a wake later than the bridge's watchdog is a stall of the machine (its
//! kernel or, on a virtual machine, its host), not of the stack, and a watchdog trip in that
//! run is the machine's.

use hw_bridge::timing::{set_fifo, Samples};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One wake later than the threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stall {
    /// When, from the probe's start [s].
    pub at_s: f64,
    /// How late the wake was [ms].
    pub late_ms: f64,
}

/// What the probe saw.
#[derive(Debug)]
pub struct ProbeReport {
    late: Samples,
    /// Wakes later than the threshold, in order (at most [`MAX_STALLS`] kept).
    pub stalls: Vec<Stall>,
    /// Wakes later than the threshold, all of them.
    pub stall_count: u64,
    threshold: Duration,
}

/// Stalls kept for the summary.
pub const MAX_STALLS: usize = 16;

/// The running probe.
pub struct MachineProbe {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<std::io::Result<ProbeReport>>,
}

impl MachineProbe {
    /// Starts the probe at SCHED_FIFO `priority`, waking every `period` for at most `wakes`
    /// wakes (its buffers are sized for them), counting a wake later than `threshold` as a
    /// stall.
    pub fn start(
        priority: i32,
        period: Duration,
        wakes: usize,
        threshold: Duration,
    ) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("machine-probe".into())
            .spawn(move || {
                set_fifo(priority)?;
                let mut r = ProbeReport {
                    late: Samples::with_capacity(wakes),
                    stalls: Vec::with_capacity(MAX_STALLS),
                    stall_count: 0,
                    threshold,
                };
                let t0 = Instant::now();
                let mut next = t0;
                while !flag.load(Ordering::Relaxed) {
                    // sleeping only (no spin): the probe must not take CPU from the stack
                    next += period;
                    std::thread::sleep(next.saturating_duration_since(Instant::now()));
                    let woke = Instant::now();
                    r.see((woke - t0).as_secs_f64(), woke - next);
                    // a stall is one late wake, not a burst of catching up
                    next = next.max(woke - period);
                }
                Ok(r)
            })?;
        Ok(MachineProbe { stop, thread })
    }

    /// Stops the probe and returns what it saw.
    pub fn finish(self) -> anyhow::Result<ProbeReport> {
        self.stop.store(true, Ordering::Relaxed);
        let r = self
            .thread
            .join()
            .map_err(|_| anyhow::anyhow!("the machine probe panicked"))?;
        r.map_err(|e| anyhow::anyhow!("machine probe at SCHED_FIFO: {e}"))
    }
}

impl ProbeReport {
    fn see(&mut self, at_s: f64, late: Duration) {
        self.late.push(late);
        if late > self.threshold {
            self.stall_count += 1;
            if self.stalls.len() < MAX_STALLS {
                self.stalls.push(Stall {
                    at_s,
                    late_ms: late.as_secs_f64() * 1e3,
                });
            }
        }
    }

    /// The summary's `machine`: the wake lateness p50/p99/max [µs], the threshold, the stalls
    /// past it (count, and the first [`MAX_STALLS`] with their time and lateness).
    pub fn summary(&mut self) -> serde_json::Value {
        let p = self.late.percentiles();
        serde_json::json!({
            "wakes": p.n,
            "wake_late_us": {"p50": p.p50, "p99": p.p99, "max": p.max},
            "stall_threshold_ms": self.threshold.as_secs_f64() * 1e3,
            "stalls": self.stall_count,
            "first_stalls": self.stalls.iter().map(|s| serde_json::json!({"at_s": s.at_s, "late_ms": s.late_ms})).collect::<Vec<_>>(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wake_past_the_threshold_is_a_stall_with_its_time() {
        let mut r = ProbeReport {
            late: Samples::with_capacity(8),
            stalls: Vec::new(),
            stall_count: 0,
            threshold: Duration::from_millis(5),
        };
        r.see(0.001, Duration::from_micros(20));
        r.see(0.002, Duration::from_micros(5000));
        r.see(0.060, Duration::from_micros(52_000));
        let s = r.summary();
        assert_eq!(s["stalls"], 1, "{s}");
        assert_eq!(s["first_stalls"][0]["at_s"], 0.06);
        assert_eq!(s["first_stalls"][0]["late_ms"], 52.0);
        assert_eq!(s["wake_late_us"]["max"], 52_000.0);
        assert_eq!(s["wakes"], 3);
    }
}
