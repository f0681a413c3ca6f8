//! The weights of a hand reach (docs/ihwbc.md "Reaching"): a hand's position task ramps from
//! its off level (`hand_pos.weight_swing`) to its reaching level (`hand_pos.weight_contact`)
//! over a transition time, and back when the reach ends (PnC's `TaskHierarchyManager` ramps,
//! as the feet's in `transitions.rs`); with it, the reaching arm's rows of the upper-body
//! posture task ramp down to [`ARM_REACH_FRACTION`] of their weight, so the posture task
//! keeps the arm's redundancy (the wrist, the elbow's swivel) without holding the hand back.

use super::{TaskId, Wbc};
use crate::config::WbcConfig;
use crate::managers::{Ramp, WeightManager};

/// The hands' position-task rows (left, right).
const HAND_TASKS: [TaskId; 2] = [TaskId::LHandPos, TaskId::RHandPos];

/// The reaching arm's share of its posture weight.
pub const ARM_REACH_FRACTION: f64 = 0.01;

/// The name prefix of each side's joints (left, right).
const SIDE_PREFIX: [&str; 2] = ["l_", "r_"];

/// The ramps of a reach.
#[derive(Clone, Debug)]
pub(super) struct ReachWeights {
    /// Each hand's position weight (the "contact" level is the reaching one).
    hand: [WeightManager; 2],
    /// Each arm's rows in the upper-body posture task.
    arm_rows: [Vec<usize>; 2],
}

impl ReachWeights {
    /// Both hands off.
    pub(super) fn new(c: &WbcConfig) -> Self {
        let h = &c.hand_pos;
        let mut hand = WeightManager::new(h.weight_contact, h.weight_swing);
        hand.ramp = Ramp::hold(0.0);
        let rows = |side: usize| {
            let joints = c.upper_body.joints.iter();
            joints
                .enumerate()
                .filter(|(_, n)| n.starts_with(SIDE_PREFIX[side]))
                .map(|(i, _)| i)
                .collect()
        };
        ReachWeights {
            hand: [hand.clone(), hand],
            arm_rows: [rows(0), rows(1)],
        }
    }

    /// No reach: both hands off, at once.
    pub(super) fn reset(&mut self) {
        for h in &mut self.hand {
            h.ramp = Ramp::hold(0.0);
        }
    }
}

impl Wbc {
    /// Hand `k`'s position task ramps to its reaching weight from `t` over `duration`.
    pub fn raise_hand(&mut self, k: usize, t: f64, duration: f64) {
        self.reach.hand[k].to_contact(t, duration, t);
    }

    /// Hand `k`'s position task ramps off from `t` over `duration`.
    pub fn lower_hand(&mut self, k: usize, t: f64, duration: f64) {
        self.reach.hand[k].to_swing(t, duration, t);
    }

    /// Samples the reach's ramps at `t` into the hands' weights and the reaching arms'
    /// posture rows (after the contact transitions have set the posture task's).
    pub(super) fn apply_reach_weights(&mut self, t: f64) {
        let r = &self.reach;
        for (k, task) in HAND_TASKS.into_iter().enumerate() {
            self.rows[task as usize]
                .w
                .copy_from_slice(&r.hand[k].weights(t));
            let s = r.hand[k].ramp.at(t);
            if s > 0.0 {
                // the geometric blend of the weights, from 1 to the fraction
                let factor = ARM_REACH_FRACTION.powf(s);
                let posture = &mut self.rows[TaskId::UpperBody as usize].w;
                for &i in &r.arm_rows[k] {
                    posture[i] *= factor;
                }
            }
        }
    }
}
