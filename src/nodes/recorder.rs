//! Recorder: a run's `.lcmlog` writer and rerun logger on a thread of their own, fed every
//! bus message in bus order through a bounded queue. The loop that dispatches the bus only
//! copies each message into a recycled buffer; when the recorder falls behind, the queue
//! fills and the loop waits for it, so a recording never loses a message to speed.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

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
    log: Option<lcm::log::LogWriter>,
    viz: Option<viz::Logger>,
    report: RecordReport,
}

impl Sinks {
    /// Records every message until the bus side hangs up; a rerun error ends it at once.
    fn run(mut self, rx: Receiver<Msg>, free: SyncSender<Msg>) -> anyhow::Result<RecordReport> {
        for m in rx {
            if let Some(w) = &mut self.log {
                if let Err(e) = w.write(m.recv_utime, &m.channel, &m.data) {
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

/// The bus side of the recorder.
pub struct Recorder {
    tx: Option<SyncSender<Msg>>,
    free: Receiver<Msg>,
    thread: Option<JoinHandle<anyhow::Result<RecordReport>>>,
}

impl Recorder {
    /// A recorder writing `log` (an `.lcmlog`) and/or logging to `viz` (a rerun recording);
    /// `None` for both when there is nothing to record.
    pub fn start(
        log: Option<lcm::log::LogWriter>,
        viz: Option<viz::Logger>,
    ) -> anyhow::Result<Option<Recorder>> {
        if log.is_none() && viz.is_none() {
            return Ok(None);
        }
        let (tx, rx) = sync_channel::<Msg>(QUEUE);
        let (free_tx, free) = sync_channel::<Msg>(QUEUE);
        let sinks = Sinks {
            log,
            viz,
            report: RecordReport::default(),
        };
        let thread = std::thread::Builder::new()
            .name("recorder".into())
            .spawn(move || sinks.run(rx, free_tx))?;
        Ok(Some(Recorder {
            tx: Some(tx),
            free,
            thread: Some(thread),
        }))
    }

    /// Takes every message on the bus from now on. The subscription fails the run (at the next
    /// [`Recorder::poll`]) only if the recorder thread has stopped.
    pub fn attach(
        this: &std::rc::Rc<std::cell::RefCell<Self>>,
        lcm: &mut lcm::Lcm,
    ) -> anyhow::Result<()> {
        let r = this.clone();
        lcm.subscribe_raw(".*", 1024, move |info, data| {
            r.borrow_mut().push(info.recv_utime, info.channel, data);
            true
        })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(())
    }

    fn push(&mut self, recv_utime: i64, channel: &str, data: &[u8]) {
        let Some(tx) = &self.tx else { return };
        let mut m = self.free.try_recv().unwrap_or_default();
        m.recv_utime = recv_utime;
        m.channel.clear();
        m.channel.push_str(channel);
        m.data.clear();
        m.data.extend_from_slice(data);
        if tx.send(m).is_err() {
            self.tx = None; // the thread ended on an error: poll() reports it
        }
    }

    /// Err once the recorder thread has stopped on an error (the rerun sink failed).
    pub fn poll(&mut self) -> anyhow::Result<()> {
        if self.tx.is_none() {
            return self.finish().map(|_| ());
        }
        Ok(())
    }

    /// Records what is queued, flushes the sinks and says what was recorded.
    pub fn finish(&mut self) -> anyhow::Result<RecordReport> {
        self.tx = None;
        match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| anyhow::anyhow!("the recorder thread panicked"))?,
            None => anyhow::bail!("the recorder has already finished"),
        }
    }
}
