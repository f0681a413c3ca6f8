//! Walking states of the controller (PnC `ContactTransitionStart`, `ContactTransitionEnd`,
//! `SwingControl`, docs/draco3.md "Controller"): the DCM plan is sampled every tick for the ICP task;
//! before each lift-off the swing foot's normal-force limit and task weights ramp down over
//! `(1 − α) t_ds`; in swing the foot follows its quintic curve; at touchdown (on time, or early
//! once half the swing is over and the sole feels `early_touchdown_force`) the foot becomes a
//! contact again and ramps up over `α t_ds`.

use super::{Controller, StateId};
use crate::managers::Ramp;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use planner::{Plan, Side, SolePose, SwingTrajectory};

/// The walk in progress.
pub(super) struct Walk {
    /// Whether a plan is being walked.
    pub active: bool,
    plan: Plan,
    t0: f64,
    /// A replan that arrived outside a double support (and its time 0), swapped in at the next
    /// touchdown.
    pending: Plan,
    pending_t0: Option<f64>,
    /// Step of the current plan being unloaded or swung.
    step: usize,
    swing: Option<SwingTrajectory>,
    /// Sole normal forces (N), left and right.
    pub foot_force: [f64; 2],
    /// The foot the estimator should anchor on.
    pub stance: Option<Side>,
}

/// An empty plan with room for 127 footsteps.
fn reserved_plan() -> Plan {
    Plan {
        b: 0.3,
        segments: Vec::with_capacity(256),
        steps: Vec::with_capacity(128),
        com_start: Vec::with_capacity(256),
    }
}

impl Walk {
    pub(super) fn new() -> Self {
        Walk {
            active: false,
            plan: reserved_plan(),
            t0: 0.0,
            pending: reserved_plan(),
            pending_t0: None,
            step: 0,
            swing: None,
            foot_force: [0.0; 2],
            stance: None,
        }
    }
}

fn pose_of(p: &model::Se3) -> SolePose {
    SolePose {
        position: p.translation,
        orientation: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            p.rotation,
        )),
    }
}

impl Controller {
    /// Hands the controller a DCM plan whose time 0 is robot time `t0`. From Balance it starts
    /// the walk; while walking it replaces the plan (at once in double support, else at the
    /// next touchdown). Copies into storage reserved at construction.
    pub fn set_plan(&mut self, plan: &Plan, t0: f64) {
        if self.walk.active {
            if self.state == StateId::ContactTransitionStart {
                self.walk.plan.clone_from(plan);
                self.walk.t0 = t0;
            } else {
                self.walk.pending.clone_from(plan);
                self.walk.pending_t0 = Some(t0);
            }
            return;
        }
        if self.state != StateId::Balance || plan.segments.is_empty() {
            return;
        }
        self.walk.plan.clone_from(plan);
        self.walk.t0 = t0;
        self.walk.active = true;
        self.walk.pending_t0 = None;
        self.enter(StateId::ContactTransitionStart);
    }

    /// Whether a walk is in progress.
    pub fn walking(&self) -> bool {
        self.walk.active
    }

    /// The sole normal forces (N) the early-touchdown check reads.
    pub fn set_foot_forces(&mut self, f: [f64; 2]) {
        self.walk.foot_force = f;
    }

    /// The stance foot the controller wants the estimator to anchor on (set at each
    /// unloading; `None` before the first).
    pub fn stance_request(&self) -> Option<Side> {
        self.walk.stance
    }

    fn sole(&self, k: usize) -> SolePose {
        pose_of(&self.wbc.data.o_m_f[self.wbc.contacts[k].frame])
    }

    fn touchdown(&mut self, k: usize) {
        let now = self.t;
        let load = self.timing.alpha_ds * self.timing.t_ds;
        self.wbc.in_contact[k] = true;
        self.foot_f[k].ramp = Ramp::hold(1e-3);
        self.foot_f[k].load(now, load);
        self.foot_w[k].to_contact(now, load, now);
        self.foot_ori_w[k].to_contact(now, load, now);
        // hold the sole where it landed
        let p = self.sole(k);
        self.wbc.foot_pos[k].pos_des = p.position;
        self.wbc.foot_pos[k].vel_des = Vector3::zeros();
        self.wbc.foot_pos[k].acc_des = Vector3::zeros();
        self.wbc.foot_ori[k].rot_des = p.orientation;
        self.wbc.foot_ori[k].ang_vel_des = Vector3::zeros();
        self.wbc.foot_ori[k].ang_acc_des = Vector3::zeros();
        self.walk.swing = None;
        if let Some(t0) = self.walk.pending_t0.take() {
            std::mem::swap(&mut self.walk.plan, &mut self.walk.pending);
            self.walk.t0 = t0;
        }
        self.enter(StateId::ContactTransitionStart);
    }

    /// References of the walking states at the current tick.
    pub(super) fn walk_references(&mut self) {
        let now = self.t;
        let tp = now - self.walk.t0;
        let unload = (1.0 - self.timing.alpha_ds) * self.timing.t_ds;
        match self.state {
            StateId::ContactTransitionStart => {
                let next = self
                    .walk
                    .plan
                    .steps
                    .iter()
                    .position(|s| s.t_liftoff > tp - 1e-9);
                match next {
                    None if tp >= self.walk.plan.duration() => {
                        self.walk.active = false;
                        self.com_from = self.wbc.com.com_des;
                        self.z_from = self.wbc.com.z_des;
                        self.enter(StateId::Balance);
                    }
                    Some(j) if tp >= self.walk.plan.steps[j].t_liftoff - unload => {
                        let s = self.walk.plan.steps[j];
                        let k = s.footstep.side.index();
                        let left = (s.t_liftoff - tp).max(1e-3);
                        self.foot_f[k].unload(now, left);
                        self.foot_w[k].to_swing(now, left, now);
                        self.foot_ori_w[k].to_swing(now, left, now);
                        self.walk.step = j;
                        self.walk.stance = Some(s.footstep.side.other());
                        self.enter(StateId::ContactTransitionEnd);
                    }
                    _ => {}
                }
            }
            StateId::ContactTransitionEnd => {
                let s = self.walk.plan.steps[self.walk.step];
                if tp >= s.t_liftoff {
                    let k = s.footstep.side.index();
                    self.wbc.in_contact[k] = false;
                    let start = SolePose {
                        position: self.wbc.foot_pos[k].pos_des,
                        orientation: self.wbc.foot_ori[k].rot_des,
                    };
                    let mut land = s.footstep.pose;
                    land.position.z -= self.timing.touchdown_depth;
                    self.walk.swing = Some(SwingTrajectory::new(
                        &start,
                        &land,
                        s.swing_height,
                        s.t_touchdown - s.t_liftoff,
                    ));
                    self.enter(StateId::Swing);
                }
            }
            StateId::Swing => {
                let j = self.walk.step;
                let s = self.walk.plan.steps[j];
                let k = s.footstep.side.index();
                let into = tp - s.t_liftoff;
                let dur = s.t_touchdown - s.t_liftoff;
                // touchdown once the sole feels the ground after half the swing, or when the
                // wait past the planned touchdown runs out (at the planned time when force
                // sensing is off)
                let f_min = self.timing.early_touchdown_force;
                let felt = f_min > 0.0 && self.walk.foot_force[k] > f_min;
                let wait = if f_min > 0.0 {
                    self.timing.late_touchdown_max
                } else {
                    0.0
                };
                let late = tp >= s.t_touchdown + wait;
                if (felt && into > 0.5 * dur) || late {
                    self.touchdown(k);
                } else if let Some(c) = &self.walk.swing {
                    let r = c.sample(into);
                    let (fp, fo) = (&mut self.wbc.foot_pos[k], &mut self.wbc.foot_ori[k]);
                    fp.pos_des = r.linear.pos;
                    fp.vel_des = r.linear.vel;
                    fp.acc_des = r.linear.acc;
                    fo.rot_des = r.orientation;
                    fo.ang_vel_des = r.angular_vel;
                    fo.ang_acc_des = r.angular_acc;
                    // late: keep lowering the sole until it feels the ground
                    let late = into - dur;
                    if late > 0.0 {
                        let v = self.timing.touchdown_search_speed;
                        fp.pos_des.z -= v * late;
                        fp.vel_des.z = -v;
                    }
                }
            }
            _ => {}
        }
        // the ICP task follows the plan's CoM (its ICP is the plan's DCM)
        let c = self.walk.plan.com(now - self.walk.t0);
        self.wbc.com.com_des = c.pos.xy();
        self.wbc.com.com_vel_des = c.vel.xy();
        self.wbc.com.com_acc_des = c.acc.xy();
        // torso heading between the feet's references
        let feet = [0, 1].map(|k| SolePose {
            position: self.wbc.foot_pos[k].pos_des,
            orientation: self.wbc.foot_ori[k].rot_des,
        });
        let yaw = planner::footstep::mid_frame(&feet[0], &feet[1]).yaw();
        self.wbc.torso_ori.rot_des = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
    }
}
