//! The controller's input check (docs/safety.md, "The controller's input check"): whether a
//! state estimate is one the controller acts on, and if not, what put it outside.

use super::{is_finite, Fault};
use crate::config::SafetyConfig;
use model::{JointId, Model};
use std::fmt;

/// What put a finite state outside the range `[safety]` accepts: the first joint found past
/// its bound (joints in the model's order, positions before rates), else the quaternion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Breach {
    /// The joint read `value` rad, more than the margin past
    /// its limits `[lower, upper]`.
    Position {
        joint: JointId,
        value: f64,
        lower: f64,
        upper: f64,
        margin: f64,
    },
    /// The joint moved at `value` rad/s, not below `bound` = `rate_factor` × its limit, for
    /// `samples` consecutive samples.
    Rate {
        joint: JointId,
        value: f64,
        bound: f64,
        samples: u32,
    },
    /// The base quaternion's norm.
    Quaternion { norm: f64 },
}

/// Why the check refused a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Refusal {
    NonFinite,
    OutOfRange(Breach),
}

impl Refusal {
    /// The fault the controller counts for it.
    pub(super) fn fault(self) -> Fault {
        match self {
            Refusal::NonFinite => Fault::NonFinite,
            Refusal::OutOfRange(_) => Fault::OutOfRange,
        }
    }

    /// What was out of range, for an `OutOfRange`.
    pub(super) fn breach(self) -> Option<Breach> {
        match self {
            Refusal::NonFinite => None,
            Refusal::OutOfRange(b) => Some(b),
        }
    }
}

/// Per joint, how many consecutive samples it has been past its rate bound (preallocated,
/// so the check allocates nothing).
pub(super) struct RateRuns {
    counts: Vec<u32>,
}

impl RateRuns {
    pub(super) fn new(m: &Model) -> Self {
        RateRuns {
            counts: vec![0; m.njoints()],
        }
    }
}

/// Checks `(q, v)` (the model's nq, nv) against `[safety]`: `None` when the controller may
/// act on it. A joint's rate breaches only in the `rate_samples`-th consecutive sample past
/// its bound; `runs` carries those counts from one sample to the next.
pub(super) fn check(
    m: &Model,
    s: &SafetyConfig,
    runs: &mut RateRuns,
    q: &[f64],
    v: &[f64],
) -> Option<Refusal> {
    if q.len() != m.nq || v.len() != m.nv || !is_finite(q) || !is_finite(v) {
        return Some(Refusal::NonFinite);
    }
    let (qj, vj) = (&q[m.q_offset()..], &v[m.v_offset()..]);
    let position = m
        .limits
        .iter()
        .zip(qj)
        .enumerate()
        .find_map(|(j, (l, &x))| {
            let inside = x > l.lower - s.joint_margin && x < l.upper + s.joint_margin;
            (!inside).then_some(Breach::Position {
                joint: JointId::new(j),
                value: x,
                lower: l.lower,
                upper: l.upper,
                margin: s.joint_margin,
            })
        });
    // every joint's run is counted, whatever breached first
    let mut rate = None;
    for (j, ((l, &x), run)) in m
        .limits
        .iter()
        .zip(vj)
        .zip(runs.counts.iter_mut())
        .enumerate()
    {
        let bound = s.rate_factor * l.velocity;
        *run = if x.abs() >= bound { *run + 1 } else { 0 };
        if rate.is_none() && *run >= s.rate_samples {
            rate = Some(Breach::Rate {
                joint: JointId::new(j),
                value: x,
                bound,
                samples: *run,
            });
        }
    }
    // the free-flyer quaternion, x y z w after the position
    let quaternion = || {
        let norm = q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
        ((norm - 1.0).abs() > s.quaternion_tolerance).then_some(Breach::Quaternion { norm })
    };
    position
        .or(rate)
        .or_else(quaternion)
        .map(Refusal::OutOfRange)
}

impl Breach {
    /// The breach in words, with the joint named from `joint_names` (the model's order).
    pub fn named<'a>(&'a self, joint_names: &'a [String]) -> NamedBreach<'a> {
        NamedBreach {
            breach: self,
            joint_names,
        }
    }
}

/// A [`Breach`] with its joint's name, for messages.
pub struct NamedBreach<'a> {
    breach: &'a Breach,
    joint_names: &'a [String],
}

impl fmt::Display for NamedBreach<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = |j: JointId| self.joint_names.get(j.index()).map_or("?", |n| n.as_str());
        match *self.breach {
            Breach::Position {
                joint,
                value,
                lower,
                upper,
                margin,
            } => write!(
                f,
                "{} at {value:.4} rad, more than {margin} rad outside [{lower:.4}, {upper:.4}]",
                name(joint)
            ),
            Breach::Rate {
                joint,
                value,
                bound,
                samples,
            } => write!(
                f,
                "{} at {value:.2} rad/s, not below the rate bound {bound:.2} rad/s for {samples} \
                 sample(s)",
                name(joint)
            ),
            Breach::Quaternion { norm } => {
                write!(f, "the base quaternion's norm {norm:.6} is off 1")
            }
        }
    }
}
