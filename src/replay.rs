//! Replay of a recorded run through one node (`draco replay`): the log's inputs of the node are
//! fed to it in their recorded order, in lockstep with the recording, and what the node
//! publishes is compared with what the log recorded on the node's output channels.
//!
//! Lockstep rule (docs/replay.md). In `draco sim --in-process` one loop iteration polls the
//! nodes in a fixed order — estimator, scenario driver and planner, ctrl, sim — with a bus
//! dispatch before each group, and the log holds the messages in the order they were
//! published. A node's poll therefore sees every message published before the first message
//! of its iteration from the slot after its last dispatch (`ReplayTarget::poll_slot`): the
//! replay polls it there and nowhere else, so each poll sees exactly the inputs the original
//! poll saw. A log of separate processes or of a robot has no such order; the same rule then
//! polls the node before each of its recorded outputs, which is the lockstep such a log allows.

use crate::nodes::{self, Node};
use lcmtypes::channels;
use lcmtypes::draco::wbc_t;
use lcmtypes::Message;
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// The node a replay drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ReplayTarget {
    /// The whole-body controller: DRACO_SENSORS, DRACO_STATE, DRACO_USER_CMD, DRACO_PLAN in;
    /// DRACO_COMMAND and DRACO_WBC out.
    Ctrl,
    /// The state estimator: DRACO_SENSORS and DRACO_WBC in; DRACO_STATE out.
    Estimator,
    /// The footstep planner: DRACO_USER_CMD, DRACO_STATE, DRACO_SENSORS in; DRACO_PLAN out.
    Planner,
}

/// Where a publisher polls in one in-process loop iteration (lower polls first).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum LoopSlot {
    Estimator,
    Driver,
    Planner,
    Ctrl,
    Sim,
}

/// The slot of the node that publishes `channel` in `draco sim --in-process`; none for
/// DRACO_REPLY, which two nodes publish and none reads, so it marks no place in the loop.
fn publisher_slot(channel: &str) -> Option<LoopSlot> {
    Some(match channel {
        channels::STATE => LoopSlot::Estimator,
        channels::USER_CMD | channels::SIM_CTRL => LoopSlot::Driver,
        channels::PLAN => LoopSlot::Planner,
        channels::COMMAND | channels::WBC => LoopSlot::Ctrl,
        channels::REPLY => return None,
        _ => LoopSlot::Sim,
    })
}

impl ReplayTarget {
    /// The channels the node subscribes to.
    pub fn inputs(self) -> &'static [&'static str] {
        match self {
            ReplayTarget::Ctrl => &[
                channels::SENSORS,
                channels::STATE,
                channels::USER_CMD,
                channels::PLAN,
            ],
            ReplayTarget::Estimator => &[channels::SENSORS, channels::WBC],
            ReplayTarget::Planner => &[channels::USER_CMD, channels::STATE, channels::SENSORS],
        }
    }

    /// The channels the node publishes.
    pub fn outputs(self) -> &'static [&'static str] {
        match self {
            ReplayTarget::Ctrl => &[channels::COMMAND, channels::WBC],
            ReplayTarget::Estimator => &[channels::STATE],
            ReplayTarget::Planner => &[channels::PLAN],
        }
    }

    /// The first slot whose messages the node's poll does not see: the loop dispatches the
    /// bus before the estimator, before the driver, before the ctrl and before the sim, and
    /// the planner polls right after the driver with no dispatch between them, so it sees the
    /// driver's messages one iteration late.
    fn poll_slot(self) -> LoopSlot {
        match self {
            ReplayTarget::Ctrl => LoopSlot::Ctrl,
            ReplayTarget::Estimator => LoopSlot::Estimator,
            ReplayTarget::Planner => LoopSlot::Driver,
        }
    }

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            ReplayTarget::Ctrl => "ctrl",
            ReplayTarget::Estimator => "estimator",
            ReplayTarget::Planner => "planner",
        }
    }
}

/// What the replayed node is built from (the run's own configuration files).
#[derive(Clone, Debug, Default)]
pub struct ReplayOptions {
    /// `wbc.toml` of the run (ctrl, planner); the project's by default.
    pub wbc_config: Option<PathBuf>,
    /// `estimator.toml` of the run; the project's by default.
    pub estimator_config: Option<PathBuf>,
    /// The estimator kind the run used, if it overrode the file's.
    pub estimator_kind: Option<estimator::Kind>,
}

/// Fields that carry wall time, not the node's decisions: set to zero on both sides before
/// the comparison (and listed in the report).
const WALL_TIME_FIELDS: &[(&str, &str)] = &[(channels::WBC, "tick_time_us")];

/// The bytes of a message with its wall-time fields zeroed.
fn comparable(channel: &str, data: &[u8]) -> Vec<u8> {
    if channel == channels::WBC {
        if let Ok(mut w) = wbc_t::decode(data) {
            w.tick_time_us = 0.0;
            if let Ok(b) = w.encode() {
                return b;
            }
        }
    }
    data.to_vec()
}

/// How one field differs over a channel's messages.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FieldDiff {
    /// Messages in which the field differs.
    pub messages: usize,
    /// Largest absolute difference of a numeric element (NaN for a non-numeric field).
    pub max_abs: f64,
}

/// The first replayed message that differs from the recording.
#[derive(Clone, Debug, PartialEq)]
pub struct FirstDifference {
    /// Index in the channel's message sequence.
    pub index: usize,
    /// `utime` of the recorded message, if it has one.
    pub recorded_utime: Option<i64>,
    /// Fields that differ in it.
    pub fields: Vec<String>,
}

/// One output channel of the replay.
#[derive(Clone, Debug, PartialEq)]
pub struct ChannelReport {
    pub channel: &'static str,
    /// Messages the log recorded on it.
    pub recorded: usize,
    /// Messages the replayed node published on it.
    pub replayed: usize,
    /// Pairs (in order) that are byte-identical (wall-time fields zeroed).
    pub identical: usize,
    pub first_difference: Option<FirstDifference>,
    /// Per field (array elements folded into the field), how it differs.
    pub fields: BTreeMap<String, FieldDiff>,
}

impl ChannelReport {
    /// Every recorded message reproduced byte for byte, and no extra one.
    pub fn exact(&self) -> bool {
        self.recorded == self.replayed && self.identical == self.recorded
    }
}

/// The outcome of a replay.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayReport {
    pub node: ReplayTarget,
    pub log: PathBuf,
    /// Log events read.
    pub events: usize,
    /// Input messages fed to the node.
    pub inputs: usize,
    /// Polls of the node.
    pub polls: usize,
    pub channels: Vec<ChannelReport>,
}

impl ReplayReport {
    /// Every output channel reproduced exactly.
    pub fn exact(&self) -> bool {
        self.channels.iter().all(ChannelReport::exact)
    }

    /// The report as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        let chans: Vec<_> = self
            .channels
            .iter()
            .map(|c| {
                let fields: serde_json::Map<_, _> = c
                    .fields
                    .iter()
                    .map(|(k, d)| {
                        let max = if d.max_abs.is_finite() {
                            serde_json::json!(d.max_abs)
                        } else {
                            serde_json::Value::Null
                        };
                        (
                            k.clone(),
                            serde_json::json!({"messages": d.messages, "max_abs": max}),
                        )
                    })
                    .collect();
                serde_json::json!({
                    "channel": c.channel,
                    "recorded": c.recorded,
                    "replayed": c.replayed,
                    "identical": c.identical,
                    "exact": c.exact(),
                    "first_difference": c.first_difference.as_ref().map(|f| serde_json::json!({
                        "index": f.index,
                        "recorded_utime": f.recorded_utime,
                        "fields": f.fields,
                    })),
                    "fields": fields,
                })
            })
            .collect();
        let ignored: Vec<String> = WALL_TIME_FIELDS
            .iter()
            .map(|(c, f)| format!("{c}.{f}"))
            .collect();
        serde_json::json!({
            "node": self.node.name(),
            "log": self.log.display().to_string(),
            "events": self.events,
            "inputs": self.inputs,
            "polls": self.polls,
            "exact": self.exact(),
            "wall_time_fields_ignored": ignored,
            "channels": chans,
        })
    }
}

/// Errors of a replay.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("cannot read {0}: {1}")]
    Log(PathBuf, lcm::log::LogError),
    #[error("building the {0} node: {1:#}")]
    Node(&'static str, anyhow::Error),
    #[error("memq bus: {0}")]
    Bus(lcm::LcmError),
    #[error("the {0} node failed at log event {1}: {2:#}")]
    Poll(&'static str, usize, anyhow::Error),
}

fn build_node(target: ReplayTarget, o: &ReplayOptions) -> anyhow::Result<Box<dyn Node>> {
    Ok(match target {
        ReplayTarget::Ctrl => Box::new(nodes::ctrl::CtrlNode::new(o.wbc_config.as_deref())?),
        ReplayTarget::Estimator => Box::new(nodes::estimator::EstimatorNode::new(
            o.estimator_config.as_deref(),
            o.estimator_kind,
        )?),
        ReplayTarget::Planner => {
            Box::new(nodes::planner::PlannerNode::new(o.wbc_config.as_deref())?)
        }
    })
}

/// Messages a node published, in order.
type Published = Rc<RefCell<Vec<(&'static str, Vec<u8>)>>>;

/// Replays `log` through `target` and compares its outputs with the recording.
pub fn replay(
    log: &Path,
    target: ReplayTarget,
    options: &ReplayOptions,
) -> Result<ReplayReport, ReplayError> {
    let name = target.name();
    let reader =
        lcm::log::LogReader::open(log).map_err(|e| ReplayError::Log(log.to_path_buf(), e))?;
    let mut node = build_node(target, options).map_err(|e| ReplayError::Node(name, e))?;
    let mut bus = lcm::Lcm::new(Some("memq://")).map_err(ReplayError::Bus)?;
    node.attach(&mut bus)
        .map_err(|e| ReplayError::Node(name, e))?;
    let published: Published = Rc::default();
    for &ch in target.outputs() {
        let sink = published.clone();
        bus.subscribe_raw(ch, 1 << 16, move |_, data| {
            sink.borrow_mut().push((ch, data.to_vec()));
            true
        })
        .map_err(ReplayError::Bus)?;
    }
    let mut recorded: BTreeMap<&'static str, Vec<Vec<u8>>> = BTreeMap::new();
    let (mut events, mut inputs, mut polls) = (0, 0, 0);
    let mut prev: Option<LoopSlot> = None;
    let poll = |node: &mut Box<dyn Node>, bus: &mut lcm::Lcm, at: usize| {
        bus.handle_pending().map_err(ReplayError::Bus)?;
        node.poll(bus).map_err(|e| ReplayError::Poll(name, at, e))?;
        bus.handle_pending().map_err(ReplayError::Bus)?;
        Ok::<(), ReplayError>(())
    };
    for ev in reader {
        events += 1;
        let Some(slot) = publisher_slot(&ev.channel) else {
            continue;
        };
        let new_iteration = prev.is_some_and(|p| p > slot);
        let crossed = prev.is_some_and(|p| p < target.poll_slot());
        if slot >= target.poll_slot() && (crossed || new_iteration) {
            poll(&mut node, &mut bus, events)?;
            polls += 1;
        }
        prev = Some(slot);
        if let Some(&ch) = target.outputs().iter().find(|c| **c == ev.channel) {
            recorded.entry(ch).or_default().push(ev.data);
        } else if target.inputs().contains(&ev.channel.as_str()) {
            bus.publish_raw(&ev.channel, &ev.data)
                .map_err(ReplayError::Bus)?;
            inputs += 1;
        }
    }
    poll(&mut node, &mut bus, events)?;
    polls += 1;
    let published = published.take();
    let channels = target
        .outputs()
        .iter()
        .map(|&ch| {
            let mine: Vec<&[u8]> = published
                .iter()
                .filter(|(c, _)| *c == ch)
                .map(|(_, d)| d.as_slice())
                .collect();
            compare(
                ch,
                recorded.get(ch).map_or(&[][..], |v| v.as_slice()),
                &mine,
            )
        })
        .collect();
    Ok(ReplayReport {
        node: target,
        log: log.to_path_buf(),
        events,
        inputs,
        polls,
        channels,
    })
}

/// Compares a channel's recorded and replayed message sequences, pair by pair in order.
fn compare(channel: &'static str, recorded: &[Vec<u8>], replayed: &[&[u8]]) -> ChannelReport {
    let mut r = ChannelReport {
        channel,
        recorded: recorded.len(),
        replayed: replayed.len(),
        identical: 0,
        first_difference: None,
        fields: BTreeMap::new(),
    };
    let decode = lcmtypes::channels::type_of_channel(channel)
        .and_then(lcmtypes::type_by_name)
        .map(|t| t.decode_json);
    for (i, (a, b)) in recorded.iter().zip(replayed).enumerate() {
        if comparable(channel, a) == comparable(channel, b) {
            r.identical += 1;
            continue;
        }
        let json = |d: &[u8]| {
            decode
                .and_then(|f| f(d).ok())
                .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        };
        let mut diffs = BTreeMap::new();
        let recorded_json = json(a);
        match (&recorded_json, json(b)) {
            (Some(x), Some(y)) => field_diffs("", x, &y, &mut diffs),
            _ => {
                diffs.insert("(undecodable)".to_string(), f64::NAN);
            }
        }
        for (f, _) in WALL_TIME_FIELDS.iter().filter(|(c, _)| *c == channel) {
            diffs.remove(*f);
        }
        if r.first_difference.is_none() {
            r.first_difference = Some(FirstDifference {
                index: i,
                recorded_utime: recorded_json
                    .as_ref()
                    .and_then(|v| v.get("utime").and_then(|u| u.as_i64())),
                fields: diffs.keys().cloned().collect(),
            });
        }
        for (f, d) in diffs {
            let e = r.fields.entry(f).or_default();
            e.messages += 1;
            e.max_abs = if d.is_nan() || e.max_abs.is_nan() {
                f64::NAN
            } else {
                e.max_abs.max(d)
            };
        }
    }
    r
}

/// Largest absolute difference per field path between two JSON views of a message (array
/// elements folded into their field; NaN for a differing non-numeric value).
fn field_diffs(
    path: &str,
    a: &serde_json::Value,
    b: &serde_json::Value,
    out: &mut BTreeMap<String, f64>,
) {
    use serde_json::Value;
    let mut note = |d: f64| {
        let e = out.entry(path.to_string()).or_insert(0.0);
        *e = if d.is_nan() || e.is_nan() {
            f64::NAN
        } else {
            e.max(d)
        };
    };
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, va) in x {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match y.get(k) {
                    Some(vb) => field_diffs(&p, va, vb, out),
                    None => {
                        out.insert(p, f64::NAN);
                    }
                }
            }
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (va, vb) in x.iter().zip(y) {
                field_diffs(path, va, vb, out);
            }
        }
        (Value::Number(x), Value::Number(y)) => {
            let d = (x.as_f64().unwrap_or(f64::NAN) - y.as_f64().unwrap_or(f64::NAN)).abs();
            if d != 0.0 {
                note(d);
            }
        }
        (x, y) if x == y => {}
        _ => note(f64::NAN),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn field_diffs_fold_arrays_and_nest_objects() {
        let a = json!({"utime": 5, "q": [0.0, 1.0, 2.0], "s": {"x": 1.5}, "name": "a"});
        let b = json!({"utime": 5, "q": [0.0, 1.25, 1.0], "s": {"x": 1.0}, "name": "b"});
        let mut d = BTreeMap::new();
        field_diffs("", &a, &b, &mut d);
        assert_eq!(d.len(), 3, "{d:?}");
        assert_eq!(d["q"], 1.0);
        assert_eq!(d["s.x"], 0.5);
        assert!(d["name"].is_nan());
    }

    #[test]
    fn publisher_slots_follow_the_in_process_loop() {
        assert!(publisher_slot(channels::STATE) < publisher_slot(channels::USER_CMD));
        assert!(publisher_slot(channels::PLAN) < publisher_slot(channels::COMMAND));
        assert!(publisher_slot(channels::COMMAND) < publisher_slot(channels::SENSORS));
        assert_eq!(publisher_slot(channels::WBC), Some(LoopSlot::Ctrl));
        assert_eq!(publisher_slot(channels::REPLY), None);
    }

    #[test]
    fn compare_counts_identical_pairs_and_length_mismatch() {
        let a = vec![vec![1u8, 2], vec![3u8]];
        let r = compare(channels::COMMAND, &a, &[&[1u8, 2][..]]);
        assert_eq!((r.recorded, r.replayed, r.identical), (2, 1, 1));
        assert!(!r.exact());
        assert!(r.first_difference.is_none());
    }
}
