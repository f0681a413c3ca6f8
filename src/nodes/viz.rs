//! Viz node: every channel on the bus into a rerun recording through [`viz::Logger`].

use super::Node;
use std::cell::RefCell;
use std::rc::Rc;

/// Messages LCM may buffer for the viz between two handle calls (1 kHz streams, 5 of them).
const QUEUE: usize = 20_000;

/// Adapter between the bus and a [`viz::Logger`].
pub struct VizNode {
    logger: Rc<RefCell<viz::Logger>>,
    error: Rc<RefCell<Option<anyhow::Error>>>,
}

impl VizNode {
    /// A node logging to `rec`.
    pub fn new(rec: viz::RecordingStream, opts: viz::LoggerOptions) -> anyhow::Result<Self> {
        Ok(VizNode {
            logger: Rc::new(RefCell::new(viz::Logger::new(rec, opts)?)),
            error: Rc::new(RefCell::new(None)),
        })
    }

    /// Counts so far.
    pub fn stats(&self) -> viz::Stats {
        self.logger.borrow().stats().clone()
    }

    /// Block until everything logged so far is written to the sink.
    pub fn flush(&self) -> anyhow::Result<()> {
        self.logger.borrow_mut().flush()
    }

    /// One line for the node's log (see [`summary`]).
    pub fn summary(&self) -> String {
        summary(&self.stats())
    }
}

/// One line for a log: messages per channel, decode failures, messages lost (seq gaps).
pub fn summary(s: &viz::Stats) -> String {
    let per: Vec<String> = s
        .per_channel
        .iter()
        .map(|(c, n)| format!("{c} {n}"))
        .collect();
    format!(
        "viz: {} messages ({}), {} decode failures, {} ignored, {} dropped (seq gaps)",
        s.received(),
        per.join(", "),
        s.decode_failures,
        s.ignored,
        s.seq_gaps
    )
}

impl Node for VizNode {
    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let (logger, error) = (self.logger.clone(), self.error.clone());
        lcm.subscribe_raw(".*", QUEUE, move |info, data| {
            if let Err(e) = logger.borrow_mut().handle(info.channel, data) {
                error.borrow_mut().get_or_insert(e);
            }
            true
        })?;
        Ok(())
    }

    fn poll(&mut self, _lcm: &mut lcm::Lcm) -> anyhow::Result<bool> {
        match self.error.borrow_mut().take() {
            Some(e) => Err(e.context("rerun sink")),
            None => Ok(true),
        }
    }
}

/// CPU time (user + system) this process has used [s], from `/proc/self/stat`.
pub fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return 0.0;
    };
    // fields after the parenthesised command: state is field 3, utime 14, stime 15
    let rest = s.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}
