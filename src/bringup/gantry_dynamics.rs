//! What the model says the actuators must give while the robot hangs on the gantry
//! (docs/bringup.md, "Steps": `joint_test` and `gravity_hold`): with the torso held upright at
//! the origin, the joints as measured and at rest, and a joint acceleration `q̈`,
//! `τ = M(q) q̈ + g(q)` by RNEA (Featherstone 2008 Table 5.1, the base's acceleration zero);
//! each rolling knee's whole torque on its distal joint, the proximal one passive
//! (docs/draco3.md, "Model"); then through the actuation map to the boards. Every buffer is
//! allocated once.

use hw_bridge::{ActuationMap, ActuatorCommand, ActuatorState, JointCommand, JointState};
use model::{JointId, RollingKnee};

/// The gantry's inverse dynamics, joint side and board side.
pub struct GantryDynamics {
    model: model::Model,
    data: model::Data,
    knees: [RollingKnee<JointId>; 2],
    q: Vec<f64>,
    v: Vec<f64>,
    a: Vec<f64>,
    act_accel: Vec<ActuatorState>,
    joint_accel: JointState,
    /// The model's torques of the last call, joint side (model order; the knee folded onto
    /// its distal joint).
    pub joint: JointCommand,
    /// The same torques on the boards' side (ring order; only `tau` is set).
    pub actuators: Vec<ActuatorCommand>,
}

impl GantryDynamics {
    /// The dynamics of `model` behind `map`.
    pub fn new(model: &model::Model, map: &ActuationMap) -> anyhow::Result<Self> {
        let parts = model::Parts::resolve(model)?;
        let n = model.njoints();
        Ok(GantryDynamics {
            data: model::Data::new(model),
            knees: parts.knees,
            q: model.neutral(),
            v: vec![0.0; model.nv],
            a: vec![0.0; model.nv],
            act_accel: vec![ActuatorState::default(); map.len()],
            joint_accel: JointState {
                q: vec![0.0; n],
                qd: vec![0.0; n],
                tau: vec![0.0; n],
            },
            joint: JointCommand::zeros(n),
            actuators: vec![ActuatorCommand::default(); map.len()],
            model: model.clone(),
        })
    }

    /// Whether joint `j` (model order) is a rolling knee's passive proximal joint.
    pub fn is_passive(&self, j: usize) -> bool {
        self.knees.iter().any(|k| k.proximal.index() == j)
    }

    /// The torques for the measured joint positions `q` (model order), at rest but for
    /// `moving`: an actuator (ring order) and its acceleration (rad/s², board side).
    pub fn torques(&mut self, map: &ActuationMap, q: &[f64], moving: Option<(usize, f64)>) {
        let (qo, vo) = (self.model.q_offset(), self.model.v_offset());
        self.q[qo..].copy_from_slice(q);
        self.a.fill(0.0);
        if let Some((k, qdd)) = moving {
            // the velocity map is linear: the actuators' accelerations go through it as rates
            self.act_accel.fill(ActuatorState::default());
            self.act_accel[k].qd = qdd;
            map.joint_state(&self.act_accel, &mut self.joint_accel);
            self.a[vo..].copy_from_slice(&self.joint_accel.qd);
        }
        let tau = model::rnea(&self.model, &mut self.data, &self.q, &self.v, &self.a);
        let tj = &tau.as_slice()[vo..];
        self.joint.tau.copy_from_slice(tj);
        for knee in &self.knees {
            let (p, d) = (knee.proximal.index(), knee.distal.index());
            self.joint.tau[d] = tj[p] + tj[d];
            self.joint.tau[p] = 0.0;
        }
        map.actuator_commands(&self.joint, &mut self.actuators);
    }
}
