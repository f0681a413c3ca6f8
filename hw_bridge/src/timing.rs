//! Cycle pacing and timing statistics of the bus loop: absolute-deadline sleeping (no drift),
//! per-cycle start jitter and exchange time, reported as p50 / p99 / max; optional real-time
//! scheduling (SCHED_FIFO, sched(7)) and CPU pinning (sched_setaffinity(2)).

use std::time::{Duration, Instant};

/// Paces a loop at a fixed period on absolute deadlines.
pub struct Pacer {
    period: Duration,
    next: Instant,
}

impl Pacer {
    /// A pacer whose first deadline is one period from now.
    pub fn new(period: Duration) -> Self {
        Pacer {
            period,
            next: Instant::now() + period,
        }
    }

    /// Moves the next deadline to `d` from now (to follow a distributed clock's SYNC0).
    pub fn align(&mut self, d: Duration) {
        self.next = Instant::now() + d;
    }

    /// Time left to the next deadline (zero once it has passed).
    pub fn until_deadline(&self) -> Duration {
        self.next.saturating_duration_since(Instant::now())
    }

    /// Sleeps until the next deadline (the last ~50 µs spinning) and returns how late the wake
    /// is. A deadline already missed by more than a period is skipped, not caught up.
    pub fn wait(&mut self) -> Duration {
        let deadline = self.next;
        let spin = Duration::from_micros(50);
        let now = Instant::now();
        if deadline > now + spin {
            std::thread::sleep(deadline - now - spin);
        }
        while Instant::now() < deadline {
            std::hint::spin_loop();
        }
        let woke = Instant::now();
        self.next += self.period;
        if woke > self.next {
            self.next = woke + self.period;
        }
        woke - deadline
    }
}

/// A fixed-capacity sample of durations in µs (no allocation once built).
#[derive(Debug, Clone)]
pub struct Samples {
    v: Vec<f64>,
    scratch: Vec<f64>,
    cap: usize,
}

/// p50 / p99 / max of a sample [µs].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
    /// Number of samples.
    pub n: usize,
}

impl Samples {
    /// Room for `cap` samples; later ones are dropped until [`Samples::clear`].
    pub fn with_capacity(cap: usize) -> Self {
        Samples {
            v: Vec::with_capacity(cap),
            scratch: Vec::with_capacity(cap),
            cap,
        }
    }

    /// Adds one sample.
    pub fn push(&mut self, d: Duration) {
        if self.v.len() < self.cap {
            self.v.push(d.as_secs_f64() * 1e6);
        }
    }

    /// Forgets the samples.
    pub fn clear(&mut self) {
        self.v.clear();
    }

    /// The percentiles so far.
    pub fn percentiles(&mut self) -> Percentiles {
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.v);
        let s = &mut self.scratch;
        if s.is_empty() {
            return Percentiles::default();
        }
        s.sort_by(f64::total_cmp);
        let at = |q: f64| s[((s.len() - 1) as f64 * q).round() as usize];
        Percentiles {
            p50: at(0.5),
            p99: at(0.99),
            max: *s.last().unwrap(),
            n: s.len(),
        }
    }
}

/// Waits up to `timeout` for `fd` to become readable (ppoll(2)); whether it did.
pub fn wait_readable(fd: i32, timeout: Duration) -> std::io::Result<bool> {
    let mut p = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: ppoll(2) on one valid pollfd with a valid timespec and no signal mask.
    let r = unsafe { libc::ppoll(&mut p, 1, &ts, std::ptr::null()) };
    match r {
        r if r > 0 => Ok(true),
        0 => Ok(false),
        _ => {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                Ok(false)
            } else {
                Err(e)
            }
        }
    }
}

/// Puts the calling thread in SCHED_FIFO at `priority` (1–99; needs CAP_SYS_NICE).
pub fn set_fifo(priority: i32) -> std::io::Result<()> {
    let p = libc::sched_param {
        sched_priority: priority,
    };
    // SAFETY: sched_setscheduler(2) on the calling thread with a valid sched_param.
    let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Puts the calling thread back in the default time-sharing policy, SCHED_OTHER (sched(7)).
pub fn set_time_sharing() -> std::io::Result<()> {
    let p = libc::sched_param { sched_priority: 0 };
    // SAFETY: sched_setscheduler(2) on the calling thread with a valid sched_param.
    let r = unsafe { libc::sched_setscheduler(0, libc::SCHED_OTHER, &p) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

/// Pins the calling thread to CPU `cpu`.
pub fn pin_cpu(cpu: usize) -> std::io::Result<()> {
    // SAFETY: a zeroed cpu_set_t with one bit set, passed to sched_setaffinity(2).
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    }
}

/// The CPUs the calling thread may run on (sched_getaffinity(2)), in order.
pub fn allowed_cpus() -> std::io::Result<Vec<usize>> {
    // SAFETY: a zeroed cpu_set_t filled by sched_getaffinity(2), then read bit by bit.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok((0..libc::CPU_SETSIZE as usize)
            .filter(|&c| libc::CPU_ISSET(c, &set))
            .collect())
    }
}
