//! Saturation measured from the simulator's truth, never hidden (README, "Scenarios"): the
//! torque each actuator was asked for before the plant's effort clamp against its limit, and
//! each joint's position against its range.

use lcmtypes::draco::sim_truth_t;
use serde_json::{json, Map, Value};

/// A joint beyond its range by more than this counts as at its limit [rad] (Bullet's limit
/// constraint lets a joint in contact with its stop sink in by about this much).
pub const RANGE_TOLERANCE: f64 = 1e-3;

/// Worst value of a per-joint quantity over a run and the joint it occurred at.
#[derive(Debug, Clone, Copy, Default)]
struct Worst {
    value: f64,
    joint: Option<usize>,
}

impl Worst {
    fn take(&mut self, value: f64, joint: usize) {
        if value > self.value {
            *self = Worst {
                value,
                joint: Some(joint),
            };
        }
    }
}

/// Torque and position saturation over a run.
pub struct Saturation {
    names: Vec<String>,
    effort: Vec<f64>,
    range: Vec<(f64, f64)>,
    tau_ratio: Worst,
    clamped_samples: u64,
    range_excess: Worst,
    range_samples: u64,
    /// Controller ticks per `wbc_t.limit_mode`.
    limit_modes: [u64; 4],
}

impl Saturation {
    /// For the robot `model` (the plant's effort limits, the URDF's ranges).
    pub fn new(model: &model::Model) -> Self {
        Saturation {
            names: model.joint_names.clone(),
            effort: model::actuation::effort_limits(model),
            range: model.limits.iter().map(|l| (l.lower, l.upper)).collect(),
            tau_ratio: Worst::default(),
            clamped_samples: 0,
            range_excess: Worst::default(),
            range_samples: 0,
            limit_modes: [0; 4],
        }
    }

    /// One controller tick's `wbc_t.limit_mode` (what the QP's limits did).
    pub fn on_limit_mode(&mut self, mode: i8) {
        if let Some(n) = usize::try_from(mode)
            .ok()
            .and_then(|m| self.limit_modes.get_mut(m))
        {
            *n += 1;
        }
    }

    /// One truth sample.
    pub fn on_truth(&mut self, s: &sim_truth_t) {
        let mut clamped = false;
        let mut beyond = false;
        for (j, (&tau, &effort)) in s.tau_demand.iter().zip(&self.effort).enumerate() {
            let ratio = tau.abs() / effort;
            clamped |= ratio > 1.0;
            self.tau_ratio.take(ratio, j);
            let (lo, hi) = self.range[j];
            let excess = (lo - s.q[j]).max(s.q[j] - hi);
            beyond |= excess > RANGE_TOLERANCE;
            self.range_excess.take(excess, j);
        }
        self.clamped_samples += clamped as u64;
        self.range_samples += beyond as u64;
    }

    /// `tau_ratio_max` (max over joints and samples of |τ| / limit) with `tau_ratio_joint`,
    /// `tau_clamped_samples`; `q_range_excess_max_rad` with `q_range_joint`,
    /// `q_range_samples` (samples with a joint beyond its range); `limit_ticks`, the
    /// controller's ticks by what its limits did (docs/ihwbc.md, "Limits").
    pub fn summary(&self, m: &mut Map<String, Value>) {
        let name = |w: &Worst| w.joint.map(|j| self.names[j].clone());
        m.insert("tau_ratio_max".into(), json!(self.tau_ratio.value));
        m.insert("tau_ratio_joint".into(), json!(name(&self.tau_ratio)));
        m.insert("tau_clamped_samples".into(), json!(self.clamped_samples));
        m.insert(
            "q_range_excess_max_rad".into(),
            json!(self.range_excess.value),
        );
        m.insert("q_range_joint".into(), json!(name(&self.range_excess)));
        m.insert("q_range_samples".into(), json!(self.range_samples));
        let [within, bounded, dropped, infeasible] = self.limit_modes;
        m.insert(
            "limit_ticks".into(),
            json!({"within": within, "bounded": bounded, "accel_dropped": dropped,
                "infeasible": infeasible}),
        );
    }
}
