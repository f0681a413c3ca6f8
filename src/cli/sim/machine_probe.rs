//! A real-time run's witness of the machine itself (docs/architecture.md, "Lockstep and real
//! time"): on each CPU the run may use, a thread pinned there one SCHED_FIFO priority above
//! the whole stack that asks to wake every period and measures how late it woke, in the manner
//! of cyclictest (one thread per CPU, as its `-S`). No process of the stack can delay it, so a
//! wake later than the bridge's watchdog is a stall of that CPU (its kernel or, on a virtual
//! machine, the host descheduling that virtual CPU), not of the stack, and a watchdog trip in
//! that run is the machine's. One probe is not enough: a virtual CPU can stall while the other
//! runs on.

use hw_bridge::timing::{allowed_cpus, pin_cpu, set_fifo, Samples};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// One wake later than the threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stall {
    /// The CPU whose probe woke late.
    pub cpu: usize,
    /// When, from the probe's start [s].
    pub at_s: f64,
    /// How late the wake was [ms].
    pub late_ms: f64,
}

/// What the probe on one CPU saw.
#[derive(Debug)]
pub struct ProbeReport {
    cpu: usize,
    late: Samples,
    /// Wakes later than the threshold, in order (at most [`MAX_STALLS`] kept).
    pub stalls: Vec<Stall>,
    /// Wakes later than the threshold, all of them.
    pub stall_count: u64,
    /// Wakes later than half the threshold, in order (at most [`MAX_HICCUPS`] kept): a CPU lost
    /// for that long leaves the stack one CPU for work that needs about one.
    pub hiccups: Vec<Stall>,
    threshold: Duration,
}

/// Stalls kept for the summary.
pub const MAX_STALLS: usize = 16;

/// Hiccups kept per CPU for the summary.
pub const MAX_HICCUPS: usize = 64;

/// The running probe: one thread per CPU.
pub struct MachineProbe {
    /// The origin of every stall's `at_s`, shared by the CPUs' threads.
    pub started: Instant,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<std::io::Result<ProbeReport>>>,
}

impl MachineProbe {
    /// Starts one probe thread per CPU this thread may run on, each pinned there at
    /// SCHED_FIFO `priority`, waking every `period` for at most `wakes` wakes (its buffers
    /// are sized for them), counting a wake later than `threshold` as a stall.
    pub fn start(
        priority: i32,
        period: Duration,
        wakes: usize,
        threshold: Duration,
    ) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let started = Instant::now();
        let threads = allowed_cpus()?
            .into_iter()
            .map(|cpu| {
                let flag = stop.clone();
                std::thread::Builder::new()
                    .name(format!("machine-probe-{cpu}"))
                    .spawn(move || {
                        pin_cpu(cpu)?;
                        set_fifo(priority)?;
                        let report = ProbeReport {
                            cpu,
                            late: Samples::with_capacity(wakes),
                            stalls: Vec::with_capacity(MAX_STALLS),
                            stall_count: 0,
                            hiccups: Vec::with_capacity(MAX_HICCUPS),
                            threshold,
                        };
                        Ok(report.watch(started, period, &flag))
                    })
            })
            .collect::<std::io::Result<_>>()?;
        Ok(MachineProbe {
            started,
            stop,
            threads,
        })
    }

    /// Stops the probe and returns what it saw on each CPU.
    pub fn finish(self) -> anyhow::Result<MachineReport> {
        self.stop.store(true, Ordering::Relaxed);
        let cpus = self
            .threads
            .into_iter()
            .map(|t| {
                t.join()
                    .map_err(|_| anyhow::anyhow!("the machine probe panicked"))?
                    .map_err(|e| anyhow::anyhow!("machine probe pinned at SCHED_FIFO: {e}"))
            })
            .collect::<anyhow::Result<_>>()?;
        Ok(MachineReport { cpus })
    }
}

/// What the probes saw, CPU by CPU.
#[derive(Debug)]
pub struct MachineReport {
    cpus: Vec<ProbeReport>,
}

impl MachineReport {
    /// Stalls on every CPU.
    pub fn stall_count(&self) -> u64 {
        self.cpus.iter().map(|c| c.stall_count).sum()
    }

    /// The first stalls over all CPUs, in time order (at most [`MAX_STALLS`]).
    pub fn first_stalls(&self) -> Vec<Stall> {
        let mut all = self.in_time_order(|c| &c.stalls);
        all.truncate(MAX_STALLS);
        all
    }

    /// The first hiccups (wakes later than half the threshold) over all CPUs, in time order.
    pub fn first_hiccups(&self) -> Vec<Stall> {
        self.in_time_order(|c| &c.hiccups)
    }

    /// One list of every CPU's report, merged in time order.
    fn in_time_order(&self, list: impl Fn(&ProbeReport) -> &Vec<Stall>) -> Vec<Stall> {
        let mut all: Vec<Stall> = self.cpus.iter().flat_map(|c| list(c).clone()).collect();
        all.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        all
    }

    /// The summary's `machine`: stalls past the threshold over all CPUs (count, and the first
    /// [`MAX_STALLS`] with their CPU, time and lateness), the hiccups past half of it (the
    /// first [`MAX_HICCUPS`] of each CPU), the latest wake, and each CPU's wake lateness
    /// p50/p99/max [µs].
    pub fn summary(&mut self) -> serde_json::Value {
        let threshold_ms = self
            .cpus
            .first()
            .map_or(0.0, |c| c.threshold.as_secs_f64() * 1e3);
        let first = self.first_stalls();
        let hiccups = self.first_hiccups();
        let listed = |v: &[Stall]| -> Vec<serde_json::Value> {
            v.iter()
                .map(|s| serde_json::json!({"cpu": s.cpu, "at_s": s.at_s, "late_ms": s.late_ms}))
                .collect()
        };
        let cpus: Vec<serde_json::Value> = self.cpus.iter_mut().map(ProbeReport::summary).collect();
        let max = cpus
            .iter()
            .filter_map(|c| c["wake_late_us"]["max"].as_f64())
            .fold(0.0, f64::max);
        serde_json::json!({
            "stall_threshold_ms": threshold_ms,
            "stalls": self.stall_count(),
            "first_stalls": listed(&first),
            "first_hiccups": listed(&hiccups),
            "wake_late_max_us": max,
            "cpus": cpus,
        })
    }
}

impl ProbeReport {
    /// Wakes every `period` from `t0` until `stop`, recording each wake's lateness and its
    /// time from `t0`.
    fn watch(mut self, t0: Instant, period: Duration, stop: &AtomicBool) -> Self {
        let mut next = t0;
        while !stop.load(Ordering::Relaxed) {
            // sleeping only (no spin): the probe must not take CPU from the stack
            next += period;
            std::thread::sleep(next.saturating_duration_since(Instant::now()));
            let woke = Instant::now();
            self.see((woke - t0).as_secs_f64(), woke - next);
            // a stall is one late wake, not a burst of catching up
            next = next.max(woke - period);
        }
        self
    }

    fn see(&mut self, at_s: f64, late: Duration) {
        self.late.push(late);
        let wake = Stall {
            cpu: self.cpu,
            at_s,
            late_ms: late.as_secs_f64() * 1e3,
        };
        if late > self.threshold / 2 && self.hiccups.len() < MAX_HICCUPS {
            self.hiccups.push(wake);
        }
        if late > self.threshold {
            self.stall_count += 1;
            if self.stalls.len() < MAX_STALLS {
                self.stalls.push(wake);
            }
        }
    }

    /// One CPU's wakes: its lateness p50/p99/max [µs] and its stalls.
    fn summary(&mut self) -> serde_json::Value {
        let p = self.late.percentiles();
        serde_json::json!({
            "cpu": self.cpu,
            "wakes": p.n,
            "wake_late_us": {"p50": p.p50, "p99": p.p99, "max": p.max},
            "stalls": self.stall_count,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cpu(cpu: usize) -> ProbeReport {
        ProbeReport {
            cpu,
            late: Samples::with_capacity(8),
            stalls: Vec::new(),
            stall_count: 0,
            hiccups: Vec::new(),
            threshold: Duration::from_millis(5),
        }
    }

    #[test]
    fn a_wake_past_the_threshold_is_a_stall_with_its_cpu_and_time() {
        let (mut c0, mut c1) = (cpu(0), cpu(1));
        c0.see(0.001, Duration::from_micros(20));
        c0.see(0.060, Duration::from_micros(52_000));
        // the other CPU stalls first, and by less
        c1.see(0.002, Duration::from_micros(5000));
        c1.see(0.030, Duration::from_micros(6000));
        let mut r = MachineReport { cpus: vec![c0, c1] };
        let s = r.summary();
        assert_eq!(s["stalls"], 2, "{s}");
        assert_eq!(s["first_stalls"][0]["cpu"], 1);
        assert_eq!(s["first_stalls"][0]["late_ms"], 6.0);
        assert_eq!(s["first_stalls"][1]["cpu"], 0);
        assert_eq!(s["first_stalls"][1]["at_s"], 0.06);
        assert_eq!(s["wake_late_max_us"], 52_000.0);
        assert_eq!(s["cpus"][1]["wakes"], 2);
        assert_eq!(s["cpus"][1]["stalls"], 1);
        // past half the threshold: CPU 1's 5 ms wake, which is no stall, is a hiccup
        assert_eq!(s["first_hiccups"].as_array().unwrap().len(), 3, "{s}");
        assert_eq!(s["first_hiccups"][0]["late_ms"], 5.0);
    }

    #[test]
    fn there_is_a_probe_on_every_cpu_the_run_may_use() {
        let cpus = allowed_cpus().unwrap();
        assert!(!cpus.is_empty());
        let p = MachineProbe::start(1, Duration::from_millis(1), 100, Duration::from_millis(5))
            .unwrap();
        std::thread::sleep(Duration::from_millis(20));
        match p.finish() {
            Ok(mut r) => {
                let s = r.summary();
                let seen: Vec<u64> = s["cpus"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|c| c["cpu"].as_u64().unwrap())
                    .collect();
                let want: Vec<u64> = cpus.iter().map(|&c| c as u64).collect();
                assert_eq!(seen, want, "{s}");
                assert!(s["cpus"][0]["wakes"].as_u64().unwrap() >= 5, "{s}");
            }
            // without the capability to run at SCHED_FIFO the probe says so
            Err(e) => assert!(e.to_string().contains("SCHED_FIFO"), "{e}"),
        }
    }
}
