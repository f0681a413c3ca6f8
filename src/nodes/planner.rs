//! `draco node planner`: DRACO_USER_CMD (STEP, WALK, STOP) + DRACO_STATE + DRACO_SENSORS ->
//! footsteps and the DCM plan -> DRACO_PLAN. At each touchdown (the swing sole's contact flag
//! in DRACO_STATE coming back after half the swing, once it had gone) it replans the
//! remaining footsteps from the measured DCM and the measured soles; after a STOP, none (the
//! robot comes to rest there).
//! While the controller balances (DRACO_WBC's state) or rests at the end of a plan, an ICP
//! that leaves the support polygon starts a capture step (`planner::capture_step`).

use super::base_msg::{self, QuatInput};
use super::plan_msg::to_msg;
use super::{dropped, inbox, ordered_inbox, Inbox, Node, OrderedInbox};
use ::planner::{
    CaptureConfig, DcmConfig, FootholdConfig, Footprint, Footstep, Plan, PlanStart, Side, SolePose,
    StepLimits, Terrain, WalkRequest,
};
use ctrl::config::WbcConfig;
use ctrl::controller::StateId;
use lcmtypes::channels;
use lcmtypes::draco::{sensors_t, state_t, user_cmd_t, wbc_t};
use model::description::FEET;
use nalgebra::{Rotation3, UnitQuaternion, Vector2, Vector3};

struct Active {
    plan: Plan,
    t0: f64,
    /// Footsteps of `plan` not yet landed, in order.
    remaining: Vec<Footstep>,
    /// Whether the sole of the plan's first step has been seen off the ground since its
    /// lift-off: only then does its contact flag mean a touchdown.
    lifted: bool,
}

/// Why the planner refused a walk request.
#[derive(Debug, Clone, thiserror::Error)]
pub enum Refusal {
    /// A walk is in progress (send stop first).
    #[error("a walk is in progress")]
    Walking,
    /// No state estimate or joint reading has arrived.
    #[error("no DRACO_STATE / DRACO_SENSORS yet")]
    NoState,
    /// The footsteps cannot be planned within the step limits.
    #[error("{0}")]
    Footsteps(::planner::FootstepError),
    /// The requested swing height is not in (0, step_limits.max_swing_height].
    #[error("swing height {value:.3} m outside (0, {max:.3}]")]
    SwingHeight {
        /// What was asked (m).
        value: f64,
        /// The limit (m).
        max: f64,
    },
    /// A footstep has no foothold on the terrain.
    #[error("{0}")]
    Terrain(::planner::TerrainError),
    /// The requested step time is below step_limits.min_step_time (or not finite).
    #[error("step time {value:.3} s below the {min:.3} s the robot can step in")]
    StepTime {
        /// What was asked (s).
        value: f64,
        /// The limit (s).
        min: f64,
    },
}

/// The planner node.
pub struct PlannerNode {
    model: model::Model,
    data: model::Data,
    q: Vec<f64>,
    feet: [model::FrameId; 2],
    cfg: DcmConfig,
    limits: StepLimits,
    capture: CaptureConfig,
    foot: Footprint,
    cmds: Option<Inbox<user_cmd_t>>,
    wbc: Option<Inbox<wbc_t>>,
    /// The controller's state, from its last DRACO_WBC.
    ctrl_state: Option<StateId>,
    states: Option<OrderedInbox<state_t>>,
    sensors: Option<OrderedInbox<sensors_t>>,
    joints: Option<([f64; 27], [f64; 27])>,
    v: Vec<f64>,
    last_state: Option<state_t>,
    last_cmd_id: i64,
    next_id: i64,
    active: Option<Active>,
    /// A STOP waits for the next touchdown.
    stopping: bool,
    /// The walk's plan configuration: `walking` with the request's swing height and step time.
    walk_cfg: DcmConfig,
    /// Footsteps of the walk's first plan.
    walk_len: usize,
    /// Requests refused (limits, missing state), with the last reason.
    pub refused: super::Refusals<Refusal>,
    /// Plans published.
    pub published: u64,
    /// Capture steps started.
    pub capture_steps: u64,
    /// The capture step decided and not yet lifted off.
    capturing: Option<Capturing>,
    /// The sole of the last capture step (while its plan lasts).
    last_capture: Option<Side>,
    /// The known terrain, and where its frame is: the mid-foot of the first walk's stance.
    terrain: Terrain,
    terrain_origin: Option<SolePose>,
    footholds: FootholdConfig,
    /// On terrain, the VRP height of the walk in progress (its first plan's).
    walk_dz: Option<f64>,
}

/// A capture step before its lift-off, moved as the ICP moves.
#[derive(Clone, Copy, Debug)]
struct Capturing {
    /// The swing sole.
    side: Side,
    /// Robot time of the lift-off (s).
    lift_off: f64,
    /// Where it lands now.
    landing: Vector3<f64>,
}

/// A retarget smaller than this (m) is not published.
const RETARGET_MIN: f64 = 0.01;
/// No retarget this close to the lift-off (s): the sole is all but unloaded.
const RETARGET_BEFORE_LIFT_OFF: f64 = 0.01;

impl PlannerNode {
    /// With the DRACO 3 model and the walking sections of `robots/draco3/wbc.toml` (or
    /// `config`); capture steps as its `[capture]` says.
    pub fn new(config: Option<&std::path::Path>) -> anyhow::Result<Self> {
        let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
        let cfg = match config {
            Some(p) => WbcConfig::load(p)?,
            None => WbcConfig::draco3(crate::robot::dir()?)?,
        };
        let f = |n: &str| {
            model
                .frame_id(n)
                .ok_or_else(|| anyhow::anyhow!("no frame {n}"))
        };
        let nv = model.nv;
        Ok(PlannerNode {
            data: model::Data::new(&model),
            q: model.neutral(),
            feet: [f(FEET[0])?, f(FEET[1])?],
            model,
            cfg: cfg.walking,
            limits: cfg.step_limits,
            capture: cfg.capture,
            foot: Footprint {
                half_length: cfg.qp.foot_half_length,
                half_width: cfg.qp.foot_half_width,
            },
            cmds: None,
            wbc: None,
            ctrl_state: None,
            states: None,
            sensors: None,
            joints: None,
            v: vec![0.0; nv],
            last_state: None,
            last_cmd_id: -1,
            next_id: 0,
            active: None,
            stopping: false,
            walk_cfg: cfg.walking,
            walk_len: 0,
            refused: Default::default(),
            published: 0,
            capture_steps: 0,
            capturing: None,
            last_capture: None,
            terrain: Terrain::flat(),
            terrain_origin: None,
            footholds: cfg.footholds,
            walk_dz: None,
        })
    }

    /// Walks on `terrain` (docs/draco3.md "Terrain"): its frame at the mid-foot of the stance
    /// the first walk starts from.
    pub fn with_terrain(mut self, terrain: Terrain) -> Self {
        self.terrain = terrain;
        self
    }

    /// The footholds of `steps` on the terrain from the stance `feet`, each step checked again
    /// against the step limits.
    fn on_terrain(
        &mut self,
        feet: &[SolePose; 2],
        mut steps: Vec<Footstep>,
    ) -> Result<Vec<Footstep>, Refusal> {
        if self.terrain.is_flat() {
            return Ok(steps);
        }
        let origin = *self
            .terrain_origin
            .get_or_insert_with(|| ::planner::footstep::mid_frame(&feet[0], &feet[1]));
        ::planner::terrain::place_footsteps(&self.terrain, &origin, &mut steps, &self.footholds)
            .map_err(Refusal::Terrain)?;
        let mut cur = *feet;
        for (k, step) in steps.iter().enumerate() {
            let stance = &cur[step.side.other().index()];
            ::planner::footstep::check_step(stance, step, &self.limits, k)
                .map_err(Refusal::Footsteps)?;
            cur[step.side.index()] = step.pose;
        }
        Ok(steps)
    }

    /// Takes no capture step, whatever the configuration says (`--no-capture-step`).
    pub fn without_capture(mut self) -> Self {
        self.capture.enabled = false;
        self
    }

    /// The soles, and the CoM with its velocity, from the estimated base state and the encoders
    /// (unfiltered, as the controller's ICP task sees them).
    fn kinematics(
        &mut self,
        st: &state_t,
        (q, qd): &([f64; 27], [f64; 27]),
    ) -> ([SolePose; 2], Vector3<f64>, Vector3<f64>) {
        base_msg::set_q_v(
            &st.into(),
            (q, qd),
            QuatInput::AsSent,
            &mut self.q,
            &mut self.v,
        );
        let com = model::center_of_mass(&self.model, &mut self.data, &self.q, &self.v);
        let vcom = self.data.vcom;
        let soles = self.feet.map(|f| {
            let p = model::frame_placement(&self.model, &self.data, f);
            SolePose {
                position: p.translation,
                orientation: UnitQuaternion::from_rotation_matrix(
                    &Rotation3::from_matrix_unchecked(p.rotation),
                ),
            }
        });
        (soles, com, vcom)
    }

    fn refuse(&mut self, why: Refusal) {
        eprintln!("planner: request refused: {why}");
        self.refused.record(why);
    }

    /// Plans `steps` from the state `st` with a first double support of `transfer` seconds.
    #[allow(clippy::too_many_arguments)]
    fn make_plan(
        &mut self,
        st: &state_t,
        (feet, com, vcom): ([SolePose; 2], Vector3<f64>, Vector3<f64>),
        steps: Vec<Footstep>,
        dcm_vel: Vector3<f64>,
        transfer: f64,
        lcm: &mut lcm::Lcm,
    ) -> anyhow::Result<()> {
        let sole_z = (feet[0].position.z + feet[1].position.z) / 2.0;
        let dz = com.z - sole_z;
        // the measured DCM ξ = x + b ẋ
        let dcm = com + (dz / self.cfg.gravity).sqrt() * vcom;
        let mut start = PlanStart {
            com,
            dcm: Vector3::new(dcm.x, dcm.y, com.z),
            dcm_vel: Vector3::new(dcm_vel.x, dcm_vel.y, 0.0),
            feet,
            transfer,
            dz_vrp: dz,
        };
        let on_terrain = !self.terrain.is_flat();
        if on_terrain {
            // the walk keeps its VRP height: the soles may stand on two levels
            start.dz_vrp = *self.walk_dz.get_or_insert(start.dz_vrp);
        }
        let mut plan = ::planner::plan(&self.walk_cfg, &start, &steps);
        if on_terrain {
            ::planner::terrain::raise_swings(&mut plan.steps, &feet);
        }
        let t0 = st.utime as f64 * 1e-6;
        let msg = to_msg(&plan, t0, self.next_id, st.utime);
        self.next_id += 1;
        lcm.publish(channels::PLAN, &msg)?;
        self.published += 1;
        self.active = Some(Active {
            plan,
            t0,
            remaining: steps,
            lifted: false,
        });
        Ok(())
    }

    /// Answers `c` on DRACO_REPLY if it was one of the planner's requests (step, walk, stop):
    /// refused if a refusal was recorded since there were `refused_before`.
    fn reply(&self, c: &user_cmd_t, refused_before: u64, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let request = match c.behavior {
            user_cmd_t::STEP => "step",
            user_cmd_t::WALK => "walk",
            user_cmd_t::STOP => "stop",
            _ => return Ok(()),
        };
        let refusal = (self.refused.count != refused_before)
            .then_some(self.refused.last.as_ref())
            .flatten()
            .map(|r| r as &dyn std::fmt::Display);
        let utime = self.last_state.as_ref().map_or(0, |s| s.utime);
        let reply = super::reply_msg::planner_reply(c, request, refusal, utime);
        Ok(lcm.publish(channels::REPLY, &reply)?)
    }

    fn on_cmd(&mut self, c: &user_cmd_t, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let req = match c.behavior {
            user_cmd_t::STEP => WalkRequest::in_place(c.n_steps.max(0) as usize),
            user_cmd_t::WALK => WalkRequest {
                n_steps: c.n_steps.max(0) as usize,
                step_length: c.step_length,
                step_width: c.step_width,
                turn: c.turn,
                strafe: c.strafe,
                first_swing: None,
            },
            user_cmd_t::STOP => return self.stop(lcm),
            _ => return Ok(()),
        };
        if self.active.is_some() {
            self.refuse(Refusal::Walking);
            return Ok(());
        }
        let (Some(st), Some(j)) = (self.last_state.clone(), self.joints) else {
            self.refuse(Refusal::NoState);
            return Ok(());
        };
        let walk_cfg = match walk_config(&self.cfg, &self.limits, c) {
            Ok(w) => w,
            Err(r) => {
                self.refuse(r);
                return Ok(());
            }
        };
        let k = self.kinematics(&st, &j);
        let steps = ::planner::generate(&k.0, &req, &self.limits).map_err(Refusal::Footsteps);
        match steps.and_then(|s| self.on_terrain(&k.0, s)) {
            Ok(steps) => {
                self.walk_cfg = walk_cfg;
                self.walk_dz = None;
                self.walk_len = steps.len();
                self.stopping = false;
                self.last_capture = None;
                let transfer = walk_cfg.t_transfer + walk_cfg.t_ds;
                self.make_plan(&st, k, steps, Vector3::zeros(), transfer, lcm)
            }
            Err(r) => {
                self.refuse(r);
                Ok(())
            }
        }
    }

    /// STOP: before the first sole starts unloading, a plan with no step at once; later, the
    /// walk ends at the next touchdown (the sole in the air lands where it was going).
    fn stop(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let (Some(a), Some(st), Some(j)) = (&self.active, self.last_state.clone(), self.joints)
        else {
            return Ok(());
        };
        let tp = st.utime as f64 * 1e-6 - a.t0;
        let unload = (1.0 - self.walk_cfg.alpha_ds) * self.walk_cfg.t_ds;
        let before_first = a.plan.steps.first().is_some_and(|s| {
            a.remaining.len() == self.walk_len && tp < s.t_liftoff - unload - 0.05
        });
        if before_first {
            let (_, dcm_vel) = a.plan.dcm(tp);
            let k = self.kinematics(&st, &j);
            let t_ds = self.walk_cfg.t_ds;
            return self.make_plan(&st, k, Vec::new(), dcm_vel, t_ds, lcm);
        }
        self.stopping = !a.plan.steps.is_empty();
        Ok(())
    }

    fn on_state(&mut self, st: &state_t, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let Some(a) = &mut self.active else {
            return Ok(());
        };
        let tp = st.utime as f64 * 1e-6 - a.t0;
        // a plan is over at its end, or when its next sole never left the ground by then
        let Some(s) = a.plan.steps.first().filter(|_| tp <= a.plan.duration()) else {
            if tp > a.plan.duration() {
                self.active = None;
                self.last_capture = None;
            }
            return Ok(());
        };
        let k = s.footstep.side.index();
        a.lifted |= tp >= s.t_liftoff && !st.contact[k];
        let half = s.t_liftoff + 0.5 * (s.t_touchdown - s.t_liftoff);
        if tp < half || !a.lifted || !st.contact[k] {
            return Ok(());
        }
        // touchdown of the first remaining footstep: replan the rest from here
        let (_, dcm_vel) = a.plan.dcm(tp);
        // a stop request ends the walk at this touchdown
        let rest = if self.stopping {
            Vec::new()
        } else {
            a.remaining[1..].to_vec()
        };
        self.stopping = false;
        let Some(j) = self.joints else {
            return Ok(());
        };
        let k = self.kinematics(st, &j);
        let t_ds = self.walk_cfg.t_ds;
        self.make_plan(st, k, rest, dcm_vel, t_ds, lcm)
    }
}

impl PlannerNode {
    /// Whether a capture step may start now: on flat ground, the controller balances, or rests
    /// at the end of a plan with no footstep left (a second capture step after the first).
    fn may_catch(&self) -> bool {
        let resting = self.active.as_ref().is_none_or(|a| a.plan.steps.is_empty());
        let balancing = matches!(
            self.ctrl_state,
            Some(StateId::Balance | StateId::ContactTransitionStart)
        );
        // a capture step's landing knows no terrain (docs/draco3.md "Terrain")
        self.capture.enabled && self.terrain.is_flat() && resting && balancing
    }

    /// The measured ICP and ω: `ξ = x + ẋ/ω`, `ω = √(g/Δz)` with `Δz` the CoM's height above
    /// the soles.
    fn icp(
        &self,
        (feet, com, vcom): &([SolePose; 2], Vector3<f64>, Vector3<f64>),
    ) -> (Vector2<f64>, f64) {
        let dz = com.z - (feet[0].position.z + feet[1].position.z) / 2.0;
        let omega = (self.cfg.gravity / dz).sqrt();
        ((com + vcom / omega).xy(), omega)
    }

    /// A capture step from the state `st` when its ICP has left the support polygon, and
    /// until its lift-off, the step moved as the ICP moves (docs/draco3.md "Push recovery by
    /// stepping").
    fn catch(&mut self, st: &state_t, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let now = st.utime as f64 * 1e-6;
        self.capturing = self
            .capturing
            .filter(|c| now < c.lift_off - RETARGET_BEFORE_LIFT_OFF && self.active.is_some());
        let Some(j) = self.joints else {
            return Ok(());
        };
        if let Some(c) = self.capturing {
            return self.retarget(st, &j, c, lcm);
        }
        if !self.may_catch() {
            return Ok(());
        }
        let k = self.kinematics(st, &j);
        let (icp, omega) = self.icp(&k);
        let c = self.capture;
        // a sole that has just caught the robot stays down: the next step is the other's
        let sides: &[Side] = match self.last_capture {
            Some(landed) => &[landed.other()],
            None => &Side::BOTH,
        };
        let Some(step) =
            ::planner::capture_step(&k.0, sides, icp, omega, &self.foot, &c, &self.limits)
        else {
            return Ok(());
        };
        let u = step.footstep.pose.position;
        eprintln!(
            "planner: t {now:.3} s: capture step, {:?} sole to ({:.3}, {:.3}) for an ICP at \
             ({:.3}, {:.3}) predicted at ({:.3}, {:.3})",
            step.footstep.side, u.x, u.y, icp.x, icp.y, step.predicted_icp.x, step.predicted_icp.y
        );
        self.walk_cfg = DcmConfig {
            t_transfer: 0.0,
            t_ds: c.t_ds,
            t_ss: c.t_ss,
            swing_height: c.swing_height,
            ..self.cfg
        };
        self.walk_len = 1;
        self.stopping = false;
        self.capture_steps += 1;
        self.last_capture = Some(step.footstep.side);
        self.capturing = Some(Capturing {
            side: step.footstep.side,
            lift_off: now + c.transfer,
            landing: u,
        });
        self.make_plan(
            st,
            k,
            vec![step.footstep],
            Vector3::zeros(),
            c.transfer,
            lcm,
        )
    }

    /// Moves the capture step `c` to where the ICP now says, when that is more than
    /// [`RETARGET_MIN`] from where it was going; the lift-off time stays.
    fn retarget(
        &mut self,
        st: &state_t,
        j: &([f64; 27], [f64; 27]),
        c: Capturing,
        lcm: &mut lcm::Lcm,
    ) -> anyhow::Result<()> {
        let k = self.kinematics(st, j);
        let (icp, omega) = self.icp(&k);
        let to_lift_off = c.lift_off - st.utime as f64 * 1e-6;
        let cfg = self.capture;
        let step = ::planner::retarget(
            &k.0,
            c.side,
            icp,
            omega,
            &self.foot,
            &cfg,
            &self.limits,
            to_lift_off,
        );
        let Some(step) =
            step.filter(|s| (s.footstep.pose.position - c.landing).norm() > RETARGET_MIN)
        else {
            return Ok(());
        };
        self.capturing = Some(Capturing {
            landing: step.footstep.pose.position,
            ..c
        });
        self.make_plan(
            st,
            k,
            vec![step.footstep],
            Vector3::zeros(),
            to_lift_off,
            lcm,
        )
    }
}

/// A walk's plan configuration: `walking` with the request's swing height (`height` when set,
/// in (0, `step_limits.max_swing_height`]) and step time (`duration` when set, at least
/// `step_limits.min_step_time`, split as `walking` splits double and single support).
pub fn walk_config(
    walking: &DcmConfig,
    limits: &StepLimits,
    c: &user_cmd_t,
) -> Result<DcmConfig, Refusal> {
    let (h, max) = (c.height, limits.max_swing_height);
    let swing_height = if h == 0.0 {
        walking.swing_height
    } else if h > 0.0 && h <= max {
        h
    } else {
        return Err(Refusal::SwingHeight { value: h, max });
    };
    let cfg = DcmConfig {
        swing_height,
        ..*walking
    };
    let (t, min) = (c.duration, limits.min_step_time);
    if t == 0.0 {
        Ok(cfg)
    } else if t >= min && t.is_finite() {
        Ok(cfg.with_step_time(t))
    } else {
        Err(Refusal::StepTime { value: t, min })
    }
}

impl Node for PlannerNode {
    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![
            ("plans published", self.published),
            ("capture steps", self.capture_steps),
            ("requests refused", self.refused.count),
            ("samples dropped (out of order)", dropped(&self.sensors)),
            ("states dropped (out of order)", dropped(&self.states)),
        ]
    }

    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        self.cmds = Some(inbox(lcm, channels::USER_CMD, 16)?);
        self.states = Some(ordered_inbox(lcm, channels::STATE, 64)?);
        self.sensors = Some(ordered_inbox(lcm, channels::SENSORS, 64)?);
        self.wbc = Some(inbox(lcm, channels::WBC, 4)?);
        Ok(())
    }

    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<bool> {
        let sens = self.sensors.as_ref().expect("attached").queue();
        while let Some(s) = sens.borrow_mut().pop_front() {
            self.joints = Some((s.q, s.qd));
        }
        let wbc = self.wbc.as_ref().expect("attached").clone();
        while let Some(w) = wbc.borrow_mut().pop_front() {
            self.ctrl_state = StateId::try_from(w.state).ok();
        }
        let states = self.states.as_ref().expect("attached").queue();
        while let Some(st) = states.borrow_mut().pop_front() {
            self.on_state(&st, lcm)?;
            self.catch(&st, lcm)?;
            self.last_state = Some(st);
        }
        let cmds = self.cmds.as_ref().expect("attached").clone();
        while let Some(c) = cmds.borrow_mut().pop_front() {
            if c.cmd_id != self.last_cmd_id {
                self.last_cmd_id = c.cmd_id;
                let refused = self.refused.count;
                self.on_cmd(&c, lcm)?;
                self.reply(&c, refused, lcm)?;
            }
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(height: f64, step_time: f64) -> user_cmd_t {
        user_cmd_t {
            behavior: user_cmd_t::WALK,
            height,
            duration: step_time,
            ..Default::default()
        }
    }

    #[test]
    fn a_request_sets_the_swing_height_and_the_step_time() {
        let (w, l) = (DcmConfig::default(), StepLimits::default());
        assert_eq!(walk_config(&w, &l, &request(0.0, 0.0)).unwrap(), w);
        let c = walk_config(&w, &l, &request(0.12, 0.8)).unwrap();
        assert_eq!(c.swing_height, 0.12);
        assert!((c.t_ds + c.t_ss - 0.8).abs() < 1e-12);
        assert!((c.t_ds / c.t_ss - w.t_ds / w.t_ss).abs() < 1e-12);
        assert_eq!((c.t_transfer, c.alpha_ds), (w.t_transfer, w.alpha_ds));
    }

    #[test]
    fn heights_and_step_times_outside_the_limits_are_refused() {
        let (w, l) = (DcmConfig::default(), StepLimits::default());
        for (h, t) in [
            (-0.1, 0.0),
            (l.max_swing_height + 0.01, 0.0),
            (f64::NAN, 0.0),
        ] {
            assert!(matches!(
                walk_config(&w, &l, &request(h, t)),
                Err(Refusal::SwingHeight { .. })
            ));
        }
        for t in [l.min_step_time - 0.01, -1.0, f64::NAN, f64::INFINITY] {
            assert!(
                matches!(
                    walk_config(&w, &l, &request(0.0, t)),
                    Err(Refusal::StepTime { .. })
                ),
                "{t}"
            );
        }
        assert!(walk_config(&w, &l, &request(0.0, l.min_step_time)).is_ok());
    }
}
