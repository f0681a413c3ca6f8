//! The stack's nodes as thin LCM adapters around the algorithm crates. Each node subscribes
//! into an inbox on [`Node::attach`] and does its work in [`Node::poll`], so the same node runs
//! alone in its own process (`draco node NAME`) or with the others on one `memq://` bus in one
//! thread (`draco sim --in-process`).

pub mod admission;
pub mod base_msg;
pub mod command_msg;
pub mod ctrl;
pub mod estimator;
pub mod hw;
pub mod plan_msg;
pub mod planner;
pub mod recorder;
pub mod reply_msg;
pub mod sim;
pub mod viz;
pub mod wbc_msg;

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

/// A node of the stack.
pub trait Node {
    /// Subscribes to the node's input channels.
    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()>;
    /// Processes what arrived; returns false when the node has finished.
    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<bool>;
    /// The node's counters (name, value), printed when it stops.
    fn counters(&self) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
}

/// A queue a subscription handler fills and a node drains.
pub type Inbox<T> = Rc<RefCell<VecDeque<T>>>;

/// Subscribes `channel` into a fresh inbox (bounded: the oldest messages are dropped past `cap`).
pub fn inbox<T: lcmtypes::Message + 'static>(
    lcm: &mut lcm::Lcm,
    channel: &str,
    cap: usize,
) -> anyhow::Result<Inbox<T>> {
    subscribe_into(lcm, channel, cap, |_| true)
}

/// An inbox of a stamped stream that takes only samples in order (`admission.rs`): what is
/// out of order is dropped in the subscription, so it never reaches the node nor takes the
/// place of a genuine sample in the bounded queue.
pub struct OrderedInbox<T> {
    queue: Inbox<T>,
    dropped: Rc<std::cell::Cell<u64>>,
}

impl<T> OrderedInbox<T> {
    /// The queue the node drains.
    pub fn queue(&self) -> Inbox<T> {
        self.queue.clone()
    }

    /// Samples dropped as out of order so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.get()
    }
}

/// Subscribes the stamped stream `channel` into a fresh [`OrderedInbox`] (bounded by `cap`).
pub fn ordered_inbox<T: lcmtypes::Message + admission::Stamped + 'static>(
    lcm: &mut lcm::Lcm,
    channel: &str,
    cap: usize,
) -> anyhow::Result<OrderedInbox<T>> {
    let dropped = Rc::new(std::cell::Cell::new(0));
    let count = dropped.clone();
    let mut order = admission::SeqGuard::stream();
    let queue = subscribe_into(lcm, channel, cap, move |m: &T| {
        let taken = order.admit(m.stamp()).is_ok();
        count.set(order.dropped());
        taken
    })?;
    Ok(OrderedInbox { queue, dropped })
}

/// Samples an attached [`OrderedInbox`] dropped (0 before attaching), for a node's counters.
pub fn dropped<T>(inbox: &Option<OrderedInbox<T>>) -> u64 {
    inbox.as_ref().map_or(0, OrderedInbox::dropped)
}

/// The one subscription behind both inboxes: messages `admit` accepts are queued, the oldest
/// dropped past `cap`.
fn subscribe_into<T: lcmtypes::Message + 'static>(
    lcm: &mut lcm::Lcm,
    channel: &str,
    cap: usize,
    mut admit: impl FnMut(&T) -> bool + 'static,
) -> anyhow::Result<Inbox<T>> {
    let q: Inbox<T> = Rc::new(RefCell::new(VecDeque::new()));
    let w = q.clone();
    lcm.subscribe::<T, _>(channel, cap, move |_, m| {
        if !admit(&m) {
            return;
        }
        let mut b = w.borrow_mut();
        if b.len() >= cap {
            b.pop_front();
        }
        b.push_back(m);
    })
    .map_err(|e| anyhow::anyhow!("subscribing {channel}: {e}"))?;
    Ok(q)
}

/// Runs one node (`name`) in this process until it finishes or `stop` is set (SIGINT or
/// SIGTERM, which also interrupt a waiting `lcm_handle`: that is a stop, not an error), then
/// prints its counters.
pub fn run_alone(
    name: &str,
    node: &mut dyn Node,
    url: Option<&str>,
    stop: &std::sync::atomic::AtomicBool,
) -> anyhow::Result<()> {
    let stopped = || stop.load(std::sync::atomic::Ordering::Relaxed);
    let mut lcm = lcm::Lcm::new(url)?;
    node.attach(&mut lcm)?;
    while !stopped() {
        match lcm.handle_timeout(1).and_then(|_| lcm.handle_pending()) {
            Err(_) if stopped() => break,
            r => r?,
        };
        if !node.poll(&mut lcm)? {
            break;
        }
    }
    let counters: Vec<String> = node
        .counters()
        .iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect();
    // one write, so lines of nodes sharing a stderr pipe never interleave
    let line = format!("{name}: stopped; {}\n", counters.join(", "));
    let _ = std::io::Write::write_all(&mut std::io::stderr(), line.as_bytes());
    Ok(())
}

/// Requests or messages a node refused: how many, and why the last one was.
#[derive(Clone, Debug)]
pub struct Refusals<E> {
    /// How many.
    pub count: u64,
    /// The last one's reason.
    pub last: Option<E>,
}

impl<E> Default for Refusals<E> {
    fn default() -> Self {
        Refusals {
            count: 0,
            last: None,
        }
    }
}

impl<E> Refusals<E> {
    /// One more, for `why`.
    pub fn record(&mut self, why: E) {
        self.count += 1;
        self.last = Some(why);
    }
}

/// Microseconds from seconds.
pub fn utime(t: f64) -> i64 {
    (t * 1e6).round() as i64
}
