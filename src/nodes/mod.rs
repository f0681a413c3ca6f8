//! The stack's nodes as thin LCM adapters around the algorithm crates. Each node subscribes
//! into an inbox on [`Node::attach`] and does its work in [`Node::poll`], so the same node runs
//! alone in its own process (`draco node NAME`) or with the others on one `memq://` bus in one
//! thread (`draco sim --in-process`).

pub mod ctrl;
pub mod estimator;
pub mod hw;
pub mod plan_msg;
pub mod planner;
pub mod recorder;
pub mod sim;
pub mod viz;

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

/// A node of the stack.
pub trait Node {
    /// Subscribes to the node's input channels.
    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()>;
    /// Processes what arrived; returns false when the node has finished.
    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<bool>;
}

/// A queue a subscription handler fills and a node drains.
pub type Inbox<T> = Rc<RefCell<VecDeque<T>>>;

/// Subscribes `channel` into a fresh inbox (bounded: the oldest messages are dropped past `cap`).
pub fn inbox<T: lcmtypes::Message + 'static>(
    lcm: &mut lcm::Lcm,
    channel: &str,
    cap: usize,
) -> anyhow::Result<Inbox<T>> {
    let q: Inbox<T> = Rc::new(RefCell::new(VecDeque::new()));
    let w = q.clone();
    lcm.subscribe::<T, _>(channel, cap, move |_, m| {
        let mut b = w.borrow_mut();
        if b.len() >= cap {
            b.pop_front();
        }
        b.push_back(m);
    })
    .map_err(|e| anyhow::anyhow!("subscribing {channel}: {e}"))?;
    Ok(q)
}

/// Runs one node in this process until it finishes or `stop` is set.
pub fn run_alone(
    node: &mut dyn Node,
    url: Option<&str>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    let mut lcm = lcm::Lcm::new(url).map_err(|e| anyhow::anyhow!("{e}"))?;
    node.attach(&mut lcm)?;
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        lcm.handle_timeout(1).map_err(|e| anyhow::anyhow!("{e}"))?;
        lcm.handle_pending().map_err(|e| anyhow::anyhow!("{e}"))?;
        if !node.poll(&mut lcm)? {
            break;
        }
    }
    Ok(())
}

/// Microseconds from seconds.
pub fn utime(t: f64) -> i64 {
    (t * 1e6).round() as i64
}
