//! Walking (PnC `ContactTransitionStart`, `ContactTransitionEnd`, `SwingControl`,
//! docs/draco3.md "Controller"): the DCM plan is sampled every tick for the ICP task; before
//! each lift-off the swing foot's normal-force bound and task weights ramp down over
//! `(1 − α) t_ds`; in swing the foot follows its quintic curve; at touchdown (on time, or early
//! once half the swing is over and the sole feels `early_touchdown_force`) the foot rejoins the
//! contact set and ramps up over `α t_ds`. The plan ends in Balance.

use super::balance::Balance;
use super::shared::Shared;
use super::state_id::StateId;
use super::{Behaviour, Transition};
use crate::wbc::Wbc;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use planner::{Plan, Side, SolePose, SwingTrajectory};

/// How far down from the stance sole toward a lower landing the base's level moves over a
/// swing: at 0.5 (the mid-foot) the leg reaching down straightened past its knee limit, at 1.0
/// the stance ankle reached its limit (docs/draco3.md "Terrain").
const DESCENT_SHARE: f64 = 0.7;

/// The shortest unloading before a lift-off (s), when a plan leaves less.
const MIN_UNLOADING: f64 = 1e-3;

/// The plans of a walk and what the walk reports, kept across walks in storage reserved at
/// construction.
pub(super) struct PlanStore {
    plan: Plan,
    t0: f64,
    /// A replan that arrived outside a double support (and its time 0), swapped in at the next
    /// touchdown.
    pending: Plan,
    pending_t0: Option<f64>,
    /// The swing curve of the step in progress.
    swing: Option<SwingTrajectory>,
    /// The level the base height stands on (m): the soles' mean height at the walk's first
    /// lift-off, then each swing's next level ([`PlanStore::change_level`]).
    level: Option<f64>,
    /// The base height's move to a new level in progress.
    height_ramp: Option<HeightRamp>,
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

impl PlanStore {
    pub(super) fn new() -> Self {
        PlanStore {
            plan: reserved_plan(),
            t0: 0.0,
            pending: reserved_plan(),
            pending_t0: None,
            swing: None,
            level: None,
            height_ramp: None,
            foot_force: [0.0; 2],
            stance: None,
        }
    }

    /// The walk's first plan, time 0 at robot time `t0`.
    pub(super) fn start(&mut self, plan: &Plan, t0: f64) {
        self.plan.clone_from(plan);
        self.t0 = t0;
        self.pending_t0 = None;
        self.level = None;
        self.height_ramp = None;
    }

    /// A replan: at once in double support, else at the next touchdown.
    pub(super) fn replan(&mut self, plan: &Plan, t0: f64, double_support: bool) {
        if double_support {
            self.plan.clone_from(plan);
            self.t0 = t0;
        } else {
            self.pending.clone_from(plan);
            self.pending_t0 = Some(t0);
        }
    }
}

/// A minimum-jerk move of the base-height reference.
#[derive(Clone, Copy, Debug, PartialEq)]
struct HeightRamp {
    from: f64,
    to: f64,
    t0: f64,
    duration: f64,
}

impl PlanStore {
    /// At a lift-off at robot time `t` (a swing of `duration`) of the sole `k` of `wbc` toward
    /// a landing at height `land`: the base height moves over the swing by as much as its next
    /// level differs from the level it stands on (docs/draco3.md "Terrain"): up a stair, the
    /// next double support's mid-foot (the stance's and the landing's mean); down one,
    /// [`DESCENT_SHARE`] of the way from the stance to the landing. A change under
    /// `LEVEL_CHANGE` leaves the reference alone.
    fn change_level(&mut self, wbc: &Wbc, k: usize, land: f64, t: f64, duration: f64) {
        let tasks = wbc.tasks();
        let z = [0, 1].map(|i| tasks.foot_pos[i].pos_des.z);
        let level = *self.level.get_or_insert((z[0] + z[1]) / 2.0);
        let stance = z[1 - k];
        let next = if land < stance {
            stance + DESCENT_SHARE * (land - stance)
        } else {
            (stance + land) / 2.0
        };
        if (next - level).abs() <= planner::swing::LEVEL_CHANGE {
            return;
        }
        let from = tasks.com.z_des;
        self.height_ramp = Some(HeightRamp {
            from,
            to: from + (next - level),
            t0: t,
            duration,
        });
        self.level = Some(next);
    }

    /// The base-height reference of a level change, at robot time `t`.
    fn follow_level(&self, t: f64, wbc: &mut Wbc) {
        if let Some(r) = &self.height_ramp {
            let s = planner::curves::min_jerk(r.from, r.to, r.duration, t - r.t0);
            wbc.tasks_mut().com.set_height_reference(s);
        }
    }
}

/// The phases of a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Phase {
    /// Both feet loaded, until the next unloading (or the plan's end).
    DoubleSupport,
    /// The swing foot unloads until its lift-off.
    Unloading,
    /// The swing foot follows its curve to its footstep.
    Swing,
}

/// A walk in progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Walking {
    phase: Phase,
    /// Step of the plan being unloaded or swung.
    step: usize,
}

fn pose_of(p: &model::Se3) -> SolePose {
    SolePose {
        position: p.translation,
        orientation: UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
            p.rotation,
        )),
    }
}

impl Walking {
    /// A walk starting in double support.
    pub fn new() -> Self {
        Walking {
            phase: Phase::DoubleSupport,
            step: 0,
        }
    }

    /// Whether `plan` takes over at once (else at the next touchdown): in double support, or
    /// while the sole it lifts first is the one unloading — a capture step moved before its
    /// lift-off (docs/draco3.md "Push recovery by stepping"); the walk then goes on with the
    /// new plan's first step.
    pub fn take_replan(&mut self, plan: &Plan, plans: &PlanStore) -> bool {
        match self.phase {
            Phase::DoubleSupport => true,
            Phase::Unloading => {
                let side = plans.plan.steps[self.step].footstep.side;
                let same = plan.steps.first().map(|s| s.footstep.side) == Some(side);
                if same {
                    self.step = 0;
                }
                same
            }
            Phase::Swing => false,
        }
    }

    /// The state id of the current phase.
    pub fn id(&self) -> StateId {
        match self.phase {
            Phase::DoubleSupport => StateId::ContactTransitionStart,
            Phase::Unloading => StateId::ContactTransitionEnd,
            Phase::Swing => StateId::Swing,
        }
    }

    fn to(self, phase: Phase) -> Transition {
        Transition::To(Behaviour::Walking(Walking { phase, ..self }))
    }

    /// The phase's references and the ICP task's, from the plan; the next phase once it ends.
    pub fn step(&mut self, s: &Shared, plans: &mut PlanStore, wbc: &mut Wbc) -> Transition {
        // the soles on the ground: where they landed and settled
        wbc.follow_contact_soles();
        let next = match self.phase {
            Phase::DoubleSupport => self.double_support(s, plans, wbc),
            Phase::Unloading => self.unloading(s, plans, wbc),
            Phase::Swing => self.swing(s, plans, wbc),
        };
        // the ICP task follows the plan's CoM (its ICP is the plan's DCM)
        let c = plans.plan.com(s.t - plans.t0);
        wbc.tasks_mut()
            .com
            .set_com_reference(c.pos.xy(), c.vel.xy(), c.acc.xy());
        plans.follow_level(s.t, wbc);
        // torso heading between the feet's references
        let feet = [0, 1].map(|k| SolePose {
            position: wbc.tasks().foot_pos[k].pos_des,
            orientation: wbc.tasks().foot_ori[k].rot_des,
        });
        let yaw = planner::footstep::mid_frame(&feet[0], &feet[1]).yaw();
        wbc.tasks_mut().torso_ori.rot_des = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        next
    }

    /// Waits for the next step's unloading time; Balance once the plan is over.
    fn double_support(&mut self, s: &Shared, plans: &mut PlanStore, wbc: &mut Wbc) -> Transition {
        let tp = s.t - plans.t0;
        let unload =
            |st: &planner::PlannedStep| (1.0 - s.walking.alpha_ds) * st.double_support(&s.walking);
        let next = plans
            .plan
            .steps
            .iter()
            .position(|st| st.t_liftoff > tp - 1e-9);
        match next {
            None if tp >= plans.plan.duration() => {
                Transition::To(Behaviour::Balance(Balance::from_references(wbc)))
            }
            Some(j) if tp >= plans.plan.steps[j].t_liftoff - unload(&plans.plan.steps[j]) => {
                let st = plans.plan.steps[j];
                let k = st.footstep.side.index();
                let left = (st.t_liftoff - tp).max(MIN_UNLOADING);
                wbc.release_contact(k, s.t, left);
                self.step = j;
                plans.stance = Some(st.footstep.side.other());
                self.to(Phase::Unloading)
            }
            _ => Transition::Stay,
        }
    }

    /// At lift-off the foot leaves the contact set and its swing curve starts where its
    /// references are, ending `stepping.touchdown_depth` below the footstep.
    fn unloading(&mut self, s: &Shared, plans: &mut PlanStore, wbc: &mut Wbc) -> Transition {
        let st = plans.plan.steps[self.step];
        if s.t - plans.t0 < st.t_liftoff {
            return Transition::Stay;
        }
        let k = st.footstep.side.index();
        let dur = st.t_touchdown - st.t_liftoff;
        plans.change_level(wbc, k, st.footstep.pose.position.z, s.t, dur);
        wbc.remove_contact(k);
        let start = SolePose {
            position: wbc.tasks().foot_pos[k].pos_des,
            orientation: wbc.tasks().foot_ori[k].rot_des,
        };
        let mut land = st.footstep.pose;
        land.position.z -= s.stepping.touchdown_depth;
        plans.swing = Some(SwingTrajectory::new(&start, &land, st.swing_height, dur));
        self.to(Phase::Swing)
    }

    /// The swing curve; touchdown once the sole feels the ground after half the swing, or
    /// when the wait past the planned touchdown runs out (at the planned time when force
    /// sensing is off). A late sole keeps descending until it feels the ground.
    fn swing(&mut self, s: &Shared, plans: &mut PlanStore, wbc: &mut Wbc) -> Transition {
        let tp = s.t - plans.t0;
        let st = plans.plan.steps[self.step];
        let k = st.footstep.side.index();
        let into = tp - st.t_liftoff;
        let dur = st.t_touchdown - st.t_liftoff;
        let b = s.stepping;
        let f_min = b.early_touchdown_force;
        let felt = f_min > 0.0 && plans.foot_force[k] > f_min;
        let wait = if f_min > 0.0 {
            b.late_touchdown_max
        } else {
            0.0
        };
        if (felt && into > 0.5 * dur) || tp >= st.t_touchdown + wait {
            return self.touchdown(k, s, plans, wbc);
        }
        if let Some(c) = &plans.swing {
            let r = c.sample(into);
            let (fp, fo) = {
                let t = wbc.tasks_mut();
                (&mut t.foot_pos[k], &mut t.foot_ori[k])
            };
            fp.set_reference(r.linear.pos, r.linear.vel, r.linear.acc);
            fo.set_reference(r.orientation, r.angular_vel, r.angular_acc);
            let late = into - dur;
            if late > 0.0 {
                let v = b.touchdown_search_speed;
                fp.pos_des.z -= v * late;
                fp.vel_des.z = -v;
            }
        }
        Transition::Stay
    }

    /// Foot `k` rejoins the contact set, its references held where the sole landed; a pending
    /// replan takes over.
    fn touchdown(
        &mut self,
        k: usize,
        s: &Shared,
        plans: &mut PlanStore,
        wbc: &mut Wbc,
    ) -> Transition {
        let load = s.walking.alpha_ds * plans.plan.steps[self.step].double_support(&s.walking);
        wbc.add_contact(k, s.t, load);
        let p = pose_of(&wbc.data().o_m_f[wbc.contact_frame(k)]);
        let (fp, fo) = {
            let t = wbc.tasks_mut();
            (&mut t.foot_pos[k], &mut t.foot_ori[k])
        };
        fp.set_reference(p.position, Vector3::zeros(), Vector3::zeros());
        fo.set_reference(p.orientation, Vector3::zeros(), Vector3::zeros());
        plans.swing = None;
        if let Some(t0) = plans.pending_t0.take() {
            std::mem::swap(&mut plans.plan, &mut plans.pending);
            plans.t0 = t0;
        }
        self.to(Phase::DoubleSupport)
    }
}
