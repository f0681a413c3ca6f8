//! Hand-reach metrics from simulator truth (issue 19 §3, the paper's Fig. 7C protocol in our
//! words in docs/ihwbc.md "Reaching"): the reaching hand against its target on each axis over
//! the whole hold, the knee angles and the base height it took, and the torque of the
//! most-loaded actuator. The target is in the stance frame (x forward, y left of the soles'
//! midpoint, z above their ground), placed in the world from the true soles when the reach
//! starts, as the controller places it from its estimate.

use crate::scenario::Extent;
use ctrl::controller::StateId;
use lcmtypes::draco::sim_truth_t;
use model::description::RollingKnee;
use nalgebra::{Rotation3, Vector3};
use serde_json::{json, Map, Value};

/// How long after the hand arrives the hold's errors start to count (s): the arrival's
/// transient, the time the hand's feedback takes to settle on the target.
pub const REACH_SETTLE_S: f64 = 0.5;

/// The soles and hands of one truth sample (world).
pub struct ReachFrames {
    /// Sole positions (left, right).
    pub soles: [Vector3<f64>; 2],
    /// The soles' mean heading (rad).
    pub heading: f64,
    /// Hand positions (left, right).
    pub hands: [Vector3<f64>; 2],
    /// Height of the base-height task's frame.
    pub base_z: f64,
}

/// The hold's metrics.
pub struct ReachMonitor {
    hand: usize,
    target: [f64; 3],
    knees: [RollingKnee<model::JointId>; 2],
    names: Vec<String>,
    effort: Vec<f64>,
    /// The target in the world, once the reach has started.
    world_target: Option<Vector3<f64>>,
    /// When the hand arrived (the first HandHold sample).
    arrived: Option<f64>,
    /// The hold's first and last counted samples.
    held: Option<[f64; 2]>,
    err_max: Vector3<f64>,
    knee: Extent,
    base_z: Extent,
    tau_ratio_max: f64,
    tau_joint: Option<usize>,
    knee_tau_max: f64,
    /// The reach returned (a HandReturn sample) and Balance followed.
    returning: bool,
    back_in_balance: bool,
}

impl ReachMonitor {
    /// For hand `hand` (0 left, 1 right) reaching `target` (stance frame, m).
    pub fn new(model: &model::Model, parts: &model::Parts, hand: usize, target: [f64; 3]) -> Self {
        ReachMonitor {
            hand,
            target,
            knees: parts.knees,
            names: model.joint_names.clone(),
            effort: model::actuation::effort_limits(model),
            world_target: None,
            arrived: None,
            held: None,
            err_max: Vector3::zeros(),
            knee: Extent::default(),
            base_z: Extent::default(),
            tau_ratio_max: 0.0,
            tau_joint: None,
            knee_tau_max: 0.0,
            returning: false,
            back_in_balance: false,
        }
    }

    /// One truth sample in controller state `state`.
    pub fn on_truth(&mut self, t: f64, state: Option<StateId>, f: &ReachFrames, s: &sim_truth_t) {
        if state == Some(StateId::HandReach) && self.world_target.is_none() {
            let origin = (f.soles[0] + f.soles[1]) / 2.0;
            let yaw = Rotation3::from_axis_angle(&Vector3::z_axis(), f.heading);
            self.world_target = Some(origin + yaw * Vector3::from(self.target));
        }
        self.returning |= state == Some(StateId::HandReturn);
        self.back_in_balance |= self.returning && state == Some(StateId::Balance);
        if state != Some(StateId::HandHold) {
            return;
        }
        let arrived = *self.arrived.get_or_insert(t);
        let Some(target) = self.world_target else {
            return;
        };
        if t < arrived + REACH_SETTLE_S {
            return;
        }
        let held = self.held.get_or_insert([t, t]);
        held[1] = t;
        let e = f.hands[self.hand] - target;
        self.err_max = self.err_max.sup(&e.abs());
        for k in &self.knees {
            self.knee.add(s.q[k.proximal] + s.q[k.distal]);
            // the distal joint carries twice the torque on the total knee angle
            // (`model::actuation::effort_limits`)
            let on_knee = s.tau_demand[k.distal].abs() / 2.0;
            self.knee_tau_max = self.knee_tau_max.max(on_knee);
        }
        self.base_z.add(f.base_z);
        for (j, (tau, effort)) in s.tau_demand.iter().zip(&self.effort).enumerate() {
            let r = tau.abs() / effort;
            if r > self.tau_ratio_max {
                (self.tau_ratio_max, self.tau_joint) = (r, Some(j));
            }
        }
    }

    /// `reach_target_m` (stance frame), `reach_returned` (the hand came back and Balance
    /// followed) and `reach_hold_s` (0 when the hand never arrived) always; once the hold has counted a sample: `reach_err_{x,y,z}_m` (largest |hand − target| per axis over the
    /// hold), `reach_knee_deg` (both knees' `q_jp + q_jd`, min and max), `reach_base_z_m`,
    /// `reach_tau_ratio_max` with `reach_tau_joint` (the most-loaded actuator's |τ| over its
    /// limit) and `reach_knee_tau_nm` (the knees' largest |τ| on the total knee angle).
    pub fn summary(&self, m: &mut Map<String, Value>) {
        m.insert("reach_target_m".into(), json!(self.target));
        m.insert("reach_returned".into(), json!(self.back_in_balance));
        // a hand that never arrived held nothing
        let Some([t0, t1]) = self.held else {
            m.insert("reach_hold_s".into(), json!(0.0));
            return;
        };
        m.insert("reach_hold_s".into(), json!(t1 - t0));
        for (axis, e) in ["x", "y", "z"].iter().zip(self.err_max.iter()) {
            m.insert(format!("reach_err_{axis}_m"), json!(e));
        }
        let deg = self.knee.value().map(|r| r.map(f64::to_degrees));
        m.insert("reach_knee_deg".into(), json!(deg));
        m.insert("reach_base_z_m".into(), json!(self.base_z.value()));
        m.insert("reach_tau_ratio_max".into(), json!(self.tau_ratio_max));
        let joint = self.tau_joint.map(|j| self.names[j].clone());
        m.insert("reach_tau_joint".into(), json!(joint));
        m.insert("reach_knee_tau_nm".into(), json!(self.knee_tau_max));
    }
}
