//! Recorder: a run's `.lcmlog` writer and rerun logger on a thread of their own, fed every
//! bus message in bus order through a bounded queue. The loop that dispatches the bus only
//! copies each message into a recycled buffer; when the recorder falls behind, the queue
//! fills and the loop waits for it, so a recording never loses a message to speed.
//!
//! A simulated run's events are stamped with the simulation's clock ([`Stamps::Simulated`]),
//! as a logger on a real-time bus would see them, so that playing the log back at speed 1 is
//! real time whatever the run's real-time factor was.

use lcmtypes::draco::sensors_t;
use lcmtypes::Message;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};

/// How a recording stamps its events.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stamps {
    /// When the bus delivered each message (lcm-logger's stamps).
    Received,
    /// The simulation's clock: the wall time of the first message plus the simulated time of
    /// the latest DRACO_SENSORS sample (its `utime`).
    Simulated,
}

/// The stamp of each event, in bus order.
struct Clock {
    stamps: Stamps,
    /// Wall time of the first message (µs).
    t0: Option<i64>,
    /// Simulated time of the latest sensor sample (µs).
    sim_utime: i64,
}

impl Clock {
    fn stamp(&mut self, m: &Msg) -> i64 {
        let t0 = *self.t0.get_or_insert(m.recv_utime);
        if self.stamps == Stamps::Received {
            return m.recv_utime;
        }
        if m.channel == lcmtypes::channels::SENSORS {
            if let Ok(s) = sensors_t::decode(&m.data) {
                self.sim_utime = s.utime;
            }
        }
        t0 + self.sim_utime
    }
}

/// Messages queued between the bus and the recorder thread (about 0.5 s of the 1 kHz
/// streams; beyond that the bus waits).
const QUEUE: usize = 4096;

/// One bus message, owned (its buffers are recycled once recorded).
#[derive(Default)]
struct Msg {
    recv_utime: i64,
    channel: String,
    data: Vec<u8>,
}

/// What the recorder thread did, returned when it is joined.
#[derive(Default)]
pub struct RecordReport {
    /// Messages the `.lcmlog` writer failed to write, and the first error.
    pub log_errors: (u64, Option<String>),
    /// The rerun logger's counts, if one was recording.
    pub viz: Option<viz::Stats>,
}

/// The thread side: the sinks and the counts.
struct Sinks {
    clock: Clock,
    log: Option<lcm::log::LogWriter>,
    viz: Option<viz::Logger>,
    report: RecordReport,
}

impl Sinks {
    /// Records every message until the bus side hangs up; a rerun error ends it at once.
    fn run(mut self, rx: Receiver<Msg>, free: SyncSender<Msg>) -> anyhow::Result<RecordReport> {
        for m in rx {
            let stamp = self.clock.stamp(&m);
            if let Some(w) = &mut self.log {
                if let Err(e) = w.write(stamp, &m.channel, &m.data) {
                    let er = &mut self.report.log_errors;
                    er.0 += 1;
                    er.1.get_or_insert_with(|| e.to_string());
                }
            }
            if let Some(v) = &mut self.viz {
                v.handle(&m.channel, &m.data)
                    .map_err(|e| e.context("rerun sink"))?;
            }
            let _ = free.try_send(m); // a full pool just lets the buffer go
        }
        if let Some(v) = &mut self.viz {
            v.flush().map_err(|e| e.context("rerun sink"))?;
            self.report.viz = Some(v.stats().clone());
        }
        Ok(self.report)
    }
}

/// The bus side of the recorder: its subscription (which owns the queue's sending end) and
/// the thread.
pub struct Recorder {
    sub: lcm::SubscriptionId,
    thread: Option<std::thread::JoinHandle<anyhow::Result<RecordReport>>>,
}

impl Recorder {
    /// Starts a recorder writing `log` (an `.lcmlog`, its events stamped by `stamps`) and/or
    /// logging to `viz` (a rerun recording) every message on `lcm` from now on; `None` when
    /// there is nothing to record.
    pub fn start(
        lcm: &mut lcm::Lcm,
        log: Option<lcm::log::LogWriter>,
        viz: Option<viz::Logger>,
        stamps: Stamps,
    ) -> anyhow::Result<Option<Recorder>> {
        if log.is_none() && viz.is_none() {
            return Ok(None);
        }
        let (tx, rx) = sync_channel::<Msg>(QUEUE);
        let (free_tx, free) = sync_channel::<Msg>(QUEUE);
        let sinks = Sinks {
            clock: Clock {
                stamps,
                t0: None,
                sim_utime: 0,
            },
            log,
            viz,
            report: RecordReport::default(),
        };
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || sinks.run(rx, free_tx))?;
        let sub = lcm.subscribe_raw(".*", 1024, move |info, data| {
            let mut m = free.try_recv().unwrap_or_default();
            m.recv_utime = info.recv_utime;
            m.channel.clear();
            m.channel.push_str(info.channel);
            m.data.clear();
            m.data.extend_from_slice(data);
            // a send fails only once the thread has ended on an error: poll() reports it
            let _ = tx.send(m);
            true
        })?;
        Ok(Some(Recorder {
            sub,
            thread: Some(thread),
        }))
    }

    /// Err once the recorder thread has stopped on an error (the rerun sink failed): with
    /// its subscription alive, that is the only way it ends.
    pub fn poll(&mut self) -> anyhow::Result<()> {
        if !self.thread.as_ref().is_some_and(|t| t.is_finished()) {
            return Ok(());
        }
        self.join()?;
        anyhow::bail!("the recorder thread ended early")
    }

    /// Unsubscribes (which closes the queue), records what is queued, flushes the sinks and
    /// says what was recorded.
    pub fn finish(mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<RecordReport> {
        lcm.unsubscribe(self.sub);
        self.join()
    }

    fn join(&mut self) -> anyhow::Result<RecordReport> {
        self.thread
            .take()
            .ok_or_else(|| anyhow::anyhow!("the recorder has already ended"))?
            .join()
            .map_err(|_| anyhow::anyhow!("the recorder thread panicked"))?
    }
}
