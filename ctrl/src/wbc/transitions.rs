//! Contact transitions of the whole-body controller, with a transition time (as TSID's
//! `addRigidContact` / `removeRigidContact(name, transition_duration)`, and PnC's
//! `ReactionForceManager` and `TaskHierarchyManager`, docs/ihwbc.md "Contact transitions"):
//! a foot leaving the contact set first ramps its normal-force bound `rf_z_max` down and its
//! task weights from the contact to the swing level, so removing the contact never steps the QP;
//! a foot landing joins the contact set at once and ramps both back up. The upper body's
//! posture weight ramps with them, to its single-support level while a foot leaves and back
//! once both stand (the arms then yield to the swing leg's angular momentum first).

use super::{TaskId, Wbc};
use crate::config::WbcConfig;
use crate::managers::{ForceManager, Ramp, WeightManager};

/// The ramps of each foot (left, right): its position and orientation task weights and its
/// contact's normal-force bound.
#[derive(Clone, Debug)]
pub(super) struct ContactTransitions {
    position_weight: [WeightManager; 2],
    orientation_weight: [WeightManager; 2],
    normal_force: [ForceManager; 2],
    /// The upper-body posture weight (every entry the same).
    upper_body_weight: WeightManager,
}

/// The task rows of each foot: position, orientation.
const FOOT_TASKS: [[TaskId; 2]; 2] = [
    [TaskId::LFootPos, TaskId::LFootOri],
    [TaskId::RFootPos, TaskId::RFootOri],
];

impl ContactTransitions {
    /// Both feet in contact, fully loaded, at their contact weights.
    pub(super) fn new(c: &WbcConfig) -> Self {
        let pos = &c.foot_pos;
        let ori = &c.foot_ori;
        ContactTransitions {
            position_weight: [0, 1]
                .map(|_| WeightManager::new(pos.weight_contact, pos.weight_swing)),
            orientation_weight: [0, 1]
                .map(|_| WeightManager::new(ori.weight_contact, ori.weight_swing)),
            normal_force: [0, 1].map(|_| ForceManager::new(c.qp.rf_z_max, c.qp.rf_z_min)),
            upper_body_weight: WeightManager::new(
                [c.upper_body.weight; 3],
                [c.upper_body.weight_in_swing(); 3],
            ),
        }
    }
}

impl Wbc {
    /// Both feet join the contact set at their contact weights, their normal-force bounds
    /// ramping up from `qp.rf_z_min` over `duration` from `t` (the start of standing); no
    /// hand reaches.
    pub fn reset_contacts(&mut self, t: f64, duration: f64) {
        let s = &mut self.transitions;
        for k in 0..2 {
            s.normal_force[k].reload(t, duration);
            s.position_weight[k].ramp = Ramp::hold(1.0);
            s.orientation_weight[k].ramp = Ramp::hold(1.0);
        }
        s.upper_body_weight.ramp = Ramp::hold(1.0);
        self.reach.reset();
        self.in_contact = [true, true];
    }

    /// Foot `k` joins the contact set at `t`: its normal-force bound ramps up from
    /// `qp.rf_z_min` and its task weights to the contact level, over `duration`.
    pub fn add_contact(&mut self, k: usize, t: f64, duration: f64) {
        self.in_contact[k] = true;
        let s = &mut self.transitions;
        s.normal_force[k].reload(t, duration);
        s.position_weight[k].to_contact(t, duration, t);
        s.orientation_weight[k].to_contact(t, duration, t);
        if self.in_contact == [true, true] {
            s.upper_body_weight.to_contact(t, duration, t);
        }
    }

    /// Foot `k` starts leaving the contact set at `t`: its normal-force bound ramps down to
    /// `qp.rf_z_min` and its task weights to the swing level over `duration`; it stays in the
    /// set until [`Wbc::remove_contact`].
    pub fn release_contact(&mut self, k: usize, t: f64, duration: f64) {
        let s = &mut self.transitions;
        s.normal_force[k].unload(t, duration);
        s.position_weight[k].to_swing(t, duration, t);
        s.orientation_weight[k].to_swing(t, duration, t);
        s.upper_body_weight.to_swing(t, duration, t);
    }

    /// Foot `k` leaves the contact set (lift-off, after [`Wbc::release_contact`]).
    pub fn remove_contact(&mut self, k: usize) {
        self.in_contact[k] = false;
    }

    /// Sets which feet (left, right) are in the QP's contact set at once, with no transition
    /// (offline solves and tests; a behaviour uses the transitions above).
    pub fn set_contact_set(&mut self, in_contact: [bool; 2]) {
        self.in_contact = in_contact;
    }

    /// Whether foot `k` is being released ([`Wbc::release_contact`]): its normal-force bound
    /// ramps down, and it has not rejoined the contact set since.
    pub fn releasing(&self, k: usize) -> bool {
        self.transitions.normal_force[k].releasing()
    }

    /// Samples every transition at `t` into the feet's task weights and contact bounds.
    pub(super) fn apply_contact_transitions(&mut self, t: f64) {
        let s = &self.transitions;
        for (k, [pos, ori]) in FOOT_TASKS.into_iter().enumerate() {
            let wp = s.position_weight[k].weights(t);
            let wo = s.orientation_weight[k].weights(t);
            self.rows[pos as usize].w.copy_from_slice(&wp);
            self.rows[ori as usize].w.copy_from_slice(&wo);
            self.contacts[k].rf_z_max = s.normal_force[k].rf_z_max(t);
        }
        let [wu, ..] = s.upper_body_weight.weights(t);
        self.rows[TaskId::UpperBody as usize].w.fill(wu);
    }
}
