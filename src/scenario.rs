//! Simulation scenarios: what `draco sim` asks of the robot (through DRACO_USER_CMD and
//! DRACO_SIM_CTRL) and the metrics it computes from DRACO_SIM_TRUTH (simulator truth only).

use crate::nodes::base_msg::{self, QuatInput};
use ctrl::controller::StateId;
use lcmtypes::draco::{sim_ctrl_t, sim_truth_t, user_cmd_t, wbc_t};
use serde_json::{json, Map, Value};

/// One request to send.
#[derive(Clone, Debug)]
pub enum Action {
    /// A behaviour request.
    User(user_cmd_t),
    /// A simulator request.
    Sim(sim_ctrl_t),
}

fn user(behavior: i8) -> user_cmd_t {
    user_cmd_t {
        behavior,
        ..Default::default()
    }
}

fn sim(action: i8) -> sim_ctrl_t {
    sim_ctrl_t {
        action,
        ..Default::default()
    }
}

/// A push from `--push T,FX,FY,FZ,DURATION`.
#[derive(Clone, Copy, Debug)]
pub struct PushSpec {
    /// Start time (s).
    pub t: f64,
    /// World force (N).
    pub force: [f64; 3],
    /// Duration (s).
    pub duration: f64,
}

/// Time the common prefix ends: Initialize on the gantry (0–2.5 s), Standup with the WBC on
/// (2.5–3.5 s; the gantry releases at 2.8 s, once the WBC's first-tick smoothing is over),
/// settle in Balance (3.5–5 s).
pub const T_BALANCE: f64 = 5.0;

/// The scenarios `draco sim --scenario` runs (each starts with Initialize on the gantry,
/// Standup and Balance; the README's scenario table gives their summary keys).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
#[value(rename_all = "snake_case")]
pub enum ScenarioKind {
    /// 20 s of double-support balance.
    Balance,
    /// CoM sway 0.05 m at 0.2 Hz, 3 periods.
    Sway,
    /// Base-height cycles of 0.08, 0.16, 0.26 m range.
    Squat,
    /// CoM over the left foot, right foot up 0.10 m, hold 10 s, land, back.
    OneLeg,
    /// Lateral push at the torso CoM raised in 5 N levels, 2 s each, while held.
    PushConst,
    /// Lateral 0.1 s pushes of 2, 3, ... 20 N s, every 3 s, while survived.
    PushImpulse,
    /// Base fixed on the gantry, gravity compensation, right foot sinusoid 0.05 m at 1 Hz.
    GravcompOsc,
    /// 20 steps in place (paper §4.2.4).
    StepInPlace,
    /// 21 footsteps of 0.25 m: 5 m.
    WalkForward,
    /// 90° in place.
    Turn,
    /// 0.5 m to the left.
    Strafe,
    /// Any plan: --steps N --step-length L [--turn RAD] [--strafe M].
    Walk,
    /// Balance, sway, squat, one leg, a 40 N push, a 1.2 m walk.
    Demo,
}

impl ScenarioKind {
    /// The name on the command line and in summaries.
    pub fn name(self) -> &'static str {
        match self {
            ScenarioKind::Balance => "balance",
            ScenarioKind::Sway => "sway",
            ScenarioKind::Squat => "squat",
            ScenarioKind::OneLeg => "one_leg",
            ScenarioKind::PushConst => "push_const",
            ScenarioKind::PushImpulse => "push_impulse",
            ScenarioKind::GravcompOsc => "gravcomp_osc",
            ScenarioKind::StepInPlace => "step_in_place",
            ScenarioKind::WalkForward => "walk_forward",
            ScenarioKind::Turn => "turn",
            ScenarioKind::Strafe => "strafe",
            ScenarioKind::Walk => "walk",
            ScenarioKind::Demo => "demo",
        }
    }
}

/// A scenario: timed actions, a duration, and its metric windows.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Which scenario.
    pub kind: ScenarioKind,
    /// (time, action), sorted.
    pub events: Vec<(f64, Action)>,
    /// Simulated duration (s).
    pub duration: f64,
    /// Initial height of the soles above the ground (m).
    pub drop_height: f64,
}

/// A walk for `--scenario walk` (and the overrides of the walking scenarios).
#[derive(Clone, Debug, Default)]
pub struct WalkSpec {
    /// The walking configuration (default robots/draco3/wbc.toml).
    pub config: Option<std::path::PathBuf>,
    /// Number of footsteps.
    pub steps: Option<usize>,
    /// Step length (m).
    pub step_length: Option<f64>,
    /// Total turn (rad).
    pub turn: Option<f64>,
    /// Total strafe (m).
    pub strafe: Option<f64>,
    /// Send STOP this long after the walk request (s).
    pub stop_after: Option<f64>,
}

/// The walking scenarios' request: (behaviour, steps, length, turn, strafe).
fn walk_request(kind: ScenarioKind, w: &WalkSpec) -> Option<user_cmd_t> {
    let (behavior, n, len, turn, strafe) = match kind {
        ScenarioKind::StepInPlace => (user_cmd_t::STEP, 20, 0.0, 0.0, 0.0),
        // 5 m in 0.25 m steps: 20 progressing steps and one squaring the feet
        ScenarioKind::WalkForward => (user_cmd_t::WALK, 21, 0.25, 0.0, 0.0),
        ScenarioKind::Turn => (user_cmd_t::WALK, 0, 0.0, std::f64::consts::FRAC_PI_2, 0.0),
        ScenarioKind::Strafe => (user_cmd_t::WALK, 0, 0.0, 0.0, 0.5),
        ScenarioKind::Walk => (user_cmd_t::WALK, 10, 0.2, 0.0, 0.0),
        _ => return None,
    };
    let mut c = user(behavior);
    c.n_steps = w.steps.unwrap_or(n) as i32;
    c.step_length = w.step_length.unwrap_or(len);
    c.turn = w.turn.unwrap_or(turn);
    c.strafe = w.strafe.unwrap_or(strafe);
    Some(c)
}

/// Simulated time a walk request takes: the initial transfer, a double and a single support
/// per footstep (as many as asked, or the fewest the limits allow), the final transfer and 4 s.
fn walk_duration(c: &user_cmd_t, walk: &WalkSpec) -> anyhow::Result<f64> {
    let cfg = match &walk.config {
        Some(p) => ctrl::config::WbcConfig::load(p)?,
        None => ctrl::config::WbcConfig::draco3(crate::robot::dir()?)?,
    };
    let w = cfg.walking;
    let n = if c.n_steps > 0 {
        c.n_steps as usize
    } else {
        let req = planner::WalkRequest {
            turn: c.turn,
            strafe: c.strafe,
            ..planner::WalkRequest::in_place(0)
        };
        let h = cfg.step_limits.nominal_width / 2.0;
        let feet =
            [h, -h].map(|y| planner::SolePose::flat(nalgebra::Vector3::new(0.0, y, 0.0), 0.0));
        planner::generate(&feet, &req, &cfg.step_limits)
            .map(|s| s.len())
            .unwrap_or(1)
    };
    Ok(w.t_transfer + n as f64 * (w.t_ds + w.t_ss) + w.t_ds + 4.0)
}

/// Builds scenario `kind`.
pub fn build(
    kind: ScenarioKind,
    duration: Option<f64>,
    pushes: &[PushSpec],
    walk: &WalkSpec,
) -> anyhow::Result<Scenario> {
    if kind == ScenarioKind::GravcompOsc {
        // base fixed on the gantry throughout (paper §4.1.4)
        let mut osc = user(user_cmd_t::FOOT_OSC);
        osc.side = 1;
        osc.amplitude = 0.05;
        osc.frequency = 1.0;
        let ev = vec![
            (0.0, Action::User(user(user_cmd_t::INITIALIZE))),
            (2.5, Action::User(user(user_cmd_t::GRAVCOMP))),
            (4.0, Action::User(osc)),
            (9.0, Action::User(user(user_cmd_t::GRAVCOMP))),
        ];
        return Ok(Scenario {
            kind,
            events: ev,
            duration: duration.unwrap_or(10.0),
            drop_height: 0.15,
        });
    }
    let mut ev: Vec<(f64, Action)> = vec![
        (0.0, Action::User(user(user_cmd_t::INITIALIZE))),
        (2.5, Action::User(user(user_cmd_t::STAND))),
        (2.8, Action::Sim(sim(sim_ctrl_t::GANTRY_RELEASE))),
    ];
    let tb = T_BALANCE;
    let sway = |t: f64, ev: &mut Vec<(f64, Action)>| {
        let mut c = user(user_cmd_t::SWAY);
        c.axis = [0.0, 1.0, 0.0];
        c.amplitude = 0.05;
        c.frequency = 0.2;
        ev.push((t, Action::User(c)));
        ev.push((t + 15.0, Action::User(user(user_cmd_t::STOP))));
        t + 17.0
    };
    let squat = |t: f64, ev: &mut Vec<(f64, Action)>| {
        let mut t = t;
        for amp in [0.04, 0.08, 0.13] {
            let mut c = user(user_cmd_t::SQUAT);
            c.amplitude = amp;
            c.frequency = 0.25;
            ev.push((t, Action::User(c)));
            t += 4.0;
            ev.push((t, Action::User(user(user_cmd_t::STOP))));
            t += 1.5;
        }
        t
    };
    let one_leg = |t: f64, ev: &mut Vec<(f64, Action)>| {
        let mut c = user(user_cmd_t::ONE_LEG);
        c.side = 1;
        c.height = ONE_LEG_HEIGHT;
        c.duration = 10.0;
        ev.push((t, Action::User(c)));
        t + 19.0
    };
    let walking = walk_request(kind, walk);
    let end = match kind {
        _ if walking.is_some() => {
            let c = walking.expect("walking scenario");
            let d = walk_duration(&c, walk)?;
            ev.push((tb, Action::User(c)));
            if let Some(d) = walk.stop_after {
                ev.push((tb + d, Action::User(user(user_cmd_t::STOP))));
            }
            tb + d
        }
        ScenarioKind::Balance => tb + 20.0,
        ScenarioKind::Sway => sway(tb, &mut ev),
        ScenarioKind::Squat => squat(tb, &mut ev),
        ScenarioKind::OneLeg => one_leg(tb, &mut ev),
        // lateral pushes raised in 5 N levels by the driver (see PushRamp)
        ScenarioKind::PushConst => tb + 60.0,
        ScenarioKind::PushImpulse => tb + 3.0 * 20.0,
        ScenarioKind::Demo => {
            let t = tb + 3.0;
            let t = sway(t, &mut ev);
            let t = squat(t, &mut ev);
            let t = one_leg(t, &mut ev);
            let mut p = sim(sim_ctrl_t::PUSH);
            p.force = [0.0, 40.0, 0.0];
            p.duration = 0.5;
            ev.push((t, Action::Sim(p)));
            // then a short walk: 6 steps of 0.2 m and one squaring the feet
            let t = t + 4.0;
            let mut w = user(user_cmd_t::WALK);
            w.n_steps = 7;
            w.step_length = 0.2;
            ev.push((t, Action::User(w)));
            t + 12.0
        }
        ScenarioKind::GravcompOsc
        | ScenarioKind::StepInPlace
        | ScenarioKind::WalkForward
        | ScenarioKind::Turn
        | ScenarioKind::Strafe
        | ScenarioKind::Walk => unreachable!("built above"),
    };
    for p in pushes {
        let mut s = sim(sim_ctrl_t::PUSH);
        s.force = p.force;
        s.duration = p.duration;
        ev.push((p.t, Action::Sim(s)));
    }
    ev.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok(Scenario {
        kind,
        events: ev,
        duration: duration.unwrap_or(end),
        drop_height: 0.005,
    })
}

/// The push drivers, closed on simulator truth.
///
/// * `push_const`: a lateral (+y) force at the torso CoM raised in 5 N levels held 2 s each. A
///   level is held if both soles keep >= 15 N (mean over 20 ms) and the torso tilts <= 0.05 rad; the ramp stops at
///   the first level not held, and the run goes on to end standing.
/// * `push_impulse`: lateral 0.1 s pushes of 2, 3, 4 … 20 N·s, one every 3 s (after the robot
///   has settled). An impulse is survived if the robot is standing 3 s later (torso below
///   0.1 rad); the ramp stops after the first impulse that tipped the torso past 0.08 rad, so
///   the next, larger one is never tried from a marginal state.
#[derive(Clone, Debug, Default)]
pub struct PushRamp {
    /// `true` for push_impulse.
    pub impulse: bool,
    /// Current level (N for push_const, N·s for push_impulse), 0 before the first.
    pub level: f64,
    /// Start of the current level (s).
    pub t_level: f64,
    /// Largest level held / survived so far.
    pub max_held: f64,
    /// The ramp has ended.
    pub done: bool,
    /// The current level is holding.
    pub ok: bool,
    /// The current impulse was marginal (torso past 0.08 rad).
    pub unloaded: bool,
    /// Sole forces over the last 20 ms (Bullet's per-step contact force chatters).
    pub fz_window: std::collections::VecDeque<[f64; 2]>,
}

impl PushRamp {
    /// Push duration of each impulse (s).
    pub const IMPULSE_DURATION: f64 = 0.1;
    /// Largest impulse tried (N·s).
    pub const IMPULSE_CAP: f64 = 20.0;

    fn period(&self) -> f64 {
        if self.impulse {
            3.0
        } else {
            2.0
        }
    }

    /// Duration of the push to start for a new level.
    pub fn push_duration(&self) -> f64 {
        if self.impulse {
            Self::IMPULSE_DURATION
        } else {
            self.period()
        }
    }

    /// Feeds one truth sample; returns the lateral force (N) to apply now when a level begins.
    pub fn on_truth(&mut self, s: &sim_truth_t) -> Option<f64> {
        let t = s.utime as f64 * 1e-6;
        if self.done || t < T_BALANCE + 1.0 {
            return None;
        }
        let (roll, pitch) = roll_pitch(&s.base_quat);
        let tilt = roll.abs().max(pitch.abs());
        // a sole lifts when its mean force over 20 ms falls below 15 N
        self.fz_window
            .push_back([s.lfoot_wrench[5], s.rfoot_wrench[5]]);
        if self.fz_window.len() > 20 {
            self.fz_window.pop_front();
        }
        let n = self.fz_window.len() as f64;
        let mean = |k: usize| self.fz_window.iter().map(|f| f[k]).sum::<f64>() / n;
        let unloaded = mean(0) < 15.0 || mean(1) < 15.0;
        if self.level > 0.0 {
            if self.impulse {
                // marginal: the torso tipped past 0.08 rad while recovering
                self.unloaded |= tilt > 0.08;
                self.ok = tilt <= 0.1 && s.base_pos[2] > 0.5;
            } else if unloaded || tilt > 0.05 {
                self.ok = false;
            }
        }
        if self.level == 0.0 || t - self.t_level >= self.period() {
            if self.level > 0.0 {
                if self.ok {
                    self.max_held = self.level;
                }
                if !self.ok || self.unloaded {
                    self.done = true;
                    return None;
                }
            }
            if self.impulse && self.level >= Self::IMPULSE_CAP {
                self.done = true;
                return None;
            }
            self.level += if self.impulse { 1.0 } else { 5.0 };
            if self.impulse && self.level < 2.0 {
                self.level = 2.0;
            }
            self.t_level = t;
            self.ok = true;
            self.unloaded = false;
            return Some(if self.impulse {
                self.level / Self::IMPULSE_DURATION
            } else {
                self.level
            });
        }
        None
    }
}

/// How high `one_leg` (and `demo`) lifts the right sole above where it rested [m].
pub const ONE_LEG_HEIGHT: f64 = 0.10;

/// The swing sole's height above its rest during the one-leg hold, over the whole hold.
#[derive(Debug, Clone, Copy)]
struct Hold {
    t0: f64,
    t_last: f64,
    z_min: f64,
    z_max: f64,
}

/// Metrics accumulated from DRACO_SIM_TRUTH (and the WBC's references for tracking errors).
pub struct Monitor {
    model: model::Model,
    data: model::Data,
    q: Vec<f64>,
    kind: ScenarioKind,
    /// Whether the robot fell (torso below 0.45 m or tilted more than 0.6 rad after release).
    pub fell: bool,
    /// Largest rolling-knee gap |q_jp - q_jd| (rad).
    pub knee_gap_max: f64,
    /// Last simulated time (s).
    pub t: f64,
    com_at_balance: Option<[f64; 3]>,
    last_com: [f64; 3],
    sway_y: (f64, f64),
    torso_rp_max: f64,
    base_z: (f64, f64),
    z_err_sq: (f64, usize),
    lift_max: f64,
    hold: Option<Hold>,
    /// Walking has begun (the one-leg metrics stop there).
    walked: bool,
    rfoot_rest_z: Option<f64>,
    com_err_max: f64,
    last_wbc: Option<wbc_t>,
    steps: u64,
    trace: bool,
    /// Truth samples between two trace lines (`DRACO_SIM_TRACE=N`, default 100).
    trace_every: u64,
    /// Estimator-frame to simulator-frame offset (x, y), fixed when Balance starts (truth base
    /// minus estimated base): the controller's references in simulator coordinates.
    origin: Option<[f64; 2]>,
    est_base: Option<[f64; 3]>,
    osc_start: Option<(f64, [f64; 3])>,
    foot_err_max: f64,
    walk: crate::walk_monitor::WalkMonitor,
    saturation: crate::saturation::Saturation,
}

fn roll_pitch(q: &[f64; 4]) -> (f64, f64) {
    let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[0], q[1], q[2], q[3],
    ));
    let (roll, pitch, _) = r.euler_angles();
    (roll, pitch)
}

impl Monitor {
    /// For scenario `kind`.
    pub fn new(kind: ScenarioKind) -> anyhow::Result<Self> {
        let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
        Ok(Monitor {
            saturation: crate::saturation::Saturation::new(&model),
            data: model::Data::new(&model),
            q: model.neutral(),
            model,
            kind,
            fell: false,
            knee_gap_max: 0.0,
            t: 0.0,
            com_at_balance: None,
            last_com: [0.0; 3],
            sway_y: (f64::INFINITY, f64::NEG_INFINITY),
            torso_rp_max: 0.0,
            base_z: (f64::INFINITY, f64::NEG_INFINITY),
            z_err_sq: (0.0, 0),
            lift_max: 0.0,
            hold: None,
            walked: false,
            rfoot_rest_z: None,
            com_err_max: 0.0,
            last_wbc: None,
            steps: 0,
            trace: std::env::var_os("DRACO_SIM_TRACE").is_some(),
            trace_every: std::env::var("DRACO_SIM_TRACE")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(100),
            origin: None,
            est_base: None,
            osc_start: None,
            foot_err_max: 0.0,
            walk: crate::walk_monitor::WalkMonitor::new(
                std::env::var_os("DRACO_WALK_TRACE").is_some(),
            ),
        })
    }

    /// Latest estimate (to relate the estimator's frame to the simulator's).
    pub fn on_state(&mut self, st: &lcmtypes::draco::state_t) {
        self.est_base = Some(st.base_pos);
    }

    /// A DRACO_PLAN.
    pub fn on_plan(&mut self, p: &lcmtypes::draco::plan_t) {
        self.walk.on_plan(p);
    }

    /// Latest WBC telemetry (references for tracking errors).
    /// The controller's state of the last DRACO_WBC, if it names one.
    fn controller_state(&self) -> Option<StateId> {
        self.last_wbc
            .as_ref()
            .and_then(|w| StateId::try_from(w.state).ok())
    }

    pub fn on_wbc(&mut self, w: wbc_t) {
        self.saturation.on_limit_mode(w.limit_mode);
        self.last_wbc = Some(w);
    }

    /// One truth sample.
    pub fn on_truth(&mut self, s: &sim_truth_t) {
        let t = s.utime as f64 * 1e-6;
        self.t = t;
        self.steps += 1;
        self.saturation.on_truth(s);
        for k in 0..2 {
            let (p, d) = (
                self.model
                    .joint_id(["l_knee_fe_jp", "r_knee_fe_jp"][k])
                    .unwrap(),
                self.model
                    .joint_id(["l_knee_fe_jd", "r_knee_fe_jd"][k])
                    .unwrap(),
            );
            self.knee_gap_max = self.knee_gap_max.max((s.q[p] - s.q[d]).abs());
        }
        let (roll, pitch) = roll_pitch(&s.base_quat);
        if self.trace && self.steps.is_multiple_of(self.trace_every) {
            let st = format!("{:?}", self.controller_state());
            eprintln!(
                "t {t:6.3} {st:<22} base z {:.3} rp {:+.3} {:+.3} com {:+.3} {:+.3} {:.3} Fz {:6.1} {:6.1}",
                s.base_pos[2], roll, pitch, s.com_pos[0], s.com_pos[1], s.com_pos[2], s.lfoot_wrench[5], s.rfoot_wrench[5]
            );
        }
        if self.kind != ScenarioKind::GravcompOsc
            && t > 2.6
            && (s.base_pos[2] < 0.45 || roll.abs() > 0.6 || pitch.abs() > 0.6)
        {
            self.fell = true;
        }
        self.last_com = s.com_pos;
        if t >= T_BALANCE && self.com_at_balance.is_none() {
            self.com_at_balance = Some(s.com_pos);
        }
        let state = self.controller_state();
        if t >= T_BALANCE {
            self.torso_rp_max = self.torso_rp_max.max(roll.abs()).max(pitch.abs());
        }
        if state == Some(StateId::Sway) {
            self.sway_y = (
                self.sway_y.0.min(s.com_pos[1]),
                self.sway_y.1.max(s.com_pos[1]),
            );
        }
        // torso_com_link height and the right sole, from the true configuration
        base_msg::set_q(
            &s.base_pos,
            &s.base_quat,
            &s.q,
            QuatInput::AsSent,
            &mut self.q,
        );
        model::forward_kinematics(&self.model, &mut self.data, &self.q);
        let fz = |m: &Monitor, n: &str| {
            model::frame_placement(&m.model, &m.data, m.model.frame_id(n).unwrap())
                .translation
                .z
        };
        let base_z = fz(self, "torso_com_link");
        let rz = fz(self, "r_foot_contact");
        if self.origin.is_none() && t >= T_BALANCE {
            if let Some(eb) = self.est_base {
                self.origin = Some([s.base_pos[0] - eb[0], s.base_pos[1] - eb[1]]);
            }
        }
        let [ox, oy] = self.origin.unwrap_or([0.0, 0.0]);
        {
            let sole = |m: &Monitor, n: &str| {
                model::frame_placement(&m.model, &m.data, m.model.frame_id(n).unwrap()).translation
            };
            let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                s.base_quat[0],
                s.base_quat[1],
                s.base_quat[2],
                s.base_quat[3],
            ));
            let pose = crate::walk_monitor::TruthPose {
                soles: [sole(self, "l_foot_contact"), sole(self, "r_foot_contact")],
                rpy: r.euler_angles(),
            };
            self.walk.on_truth(s, &pose, [ox, oy], state);
        }
        if let Some(w) = &self.last_wbc {
            if state == Some(StateId::Squat) {
                self.base_z = (self.base_z.0.min(base_z), self.base_z.1.max(base_z));
                let e = base_z - w.base_height_des;
                self.z_err_sq = (self.z_err_sq.0 + e * e, self.z_err_sq.1 + 1);
            }
            if state.is_some() {
                let ex = s.com_pos[0] - (w.com_des[0] + ox);
                let ey = s.com_pos[1] - (w.com_des[1] + oy);
                self.walked |= state == Some(StateId::Swing);
                let one_leg = state.is_some_and(StateId::in_one_leg_sequence);
                if one_leg && !self.walked && self.origin.is_some() {
                    self.com_err_max = self.com_err_max.max(ex.hypot(ey));
                }
                if self.trace && self.steps.is_multiple_of(self.trace_every) {
                    let (tr, tp) = roll_pitch(&w.torso_quat_act);
                    eprintln!(
                        "  com err {ex:+.4} {ey:+.4} des {:+.4} {:+.4} origin {ox:+.4} {oy:+.4} wbc torso rp {tr:+.4} {tp:+.4} task err {:.4}",
                        w.com_des[0], w.com_des[1], w.task_errors.get(1).copied().unwrap_or(0.0)
                    );
                }
            }
        }
        if state == Some(StateId::FootOsc) {
            let p = model::frame_placement(
                &self.model,
                &self.data,
                self.model.frame_id("r_foot_contact").unwrap(),
            )
            .translation;
            let (t0, p0) = *self.osc_start.get_or_insert((t, [p.x, p.y, p.z]));
            // the controller's reference: 0.05 sin(2π t), faded in by a minimum-jerk envelope over 1 s
            let env = ctrl::curves::min_jerk(0.0, 1.0, 1.0, t - t0).pos;
            let z = p0[2] + env * 0.05 * (std::f64::consts::TAU * 1.0 * (t - t0)).sin();
            let e = ((p.x - p0[0]).powi(2) + (p.y - p0[1]).powi(2) + (p.z - z).powi(2)).sqrt();
            if t - t0 > 0.002 {
                self.foot_err_max = self.foot_err_max.max(e);
            }
            if self.trace && self.steps.is_multiple_of(50) {
                eprintln!(
                    "  osc t {:.2} foot {:+.4} {:+.4} {:+.4} ref z {:+.4}",
                    t - t0,
                    p.x - p0[0],
                    p.y - p0[1],
                    p.z - p0[2],
                    z - p0[2]
                );
            }
        }
        if t >= T_BALANCE && self.rfoot_rest_z.is_none() {
            self.rfoot_rest_z = Some(rz);
        }
        if let Some(z0) = self.rfoot_rest_z {
            self.lift_max = self.lift_max.max(rz - z0);
            if state == Some(StateId::HoldFoot) && !self.walked {
                let h = self.hold.get_or_insert(Hold {
                    t0: t,
                    t_last: t,
                    z_min: f64::INFINITY,
                    z_max: f64::NEG_INFINITY,
                });
                h.t_last = t;
                h.z_min = h.z_min.min(rz - z0);
                h.z_max = h.z_max.max(rz - z0);
            }
        }
    }

    /// The JSON summary.
    pub fn summary(&self, rtf: f64, extra: Map<String, Value>) -> Value {
        let mut m = Map::new();
        m.insert("scenario".into(), json!(self.kind.name()));
        m.insert("fell".into(), json!(self.fell));
        m.insert("rtf".into(), json!(rtf));
        m.insert("sim_time_s".into(), json!(self.t));
        m.insert("knee_gap_max_rad".into(), json!(self.knee_gap_max));
        if let Some(c0) = self.com_at_balance {
            let d =
                ((self.last_com[0] - c0[0]).powi(2) + (self.last_com[1] - c0[1]).powi(2)).sqrt();
            if self.kind == ScenarioKind::Balance {
                m.insert("com_drift_m".into(), json!(d));
            }
        }
        if self.sway_y.1 > self.sway_y.0 {
            m.insert(
                "sway_amp_err_m".into(),
                json!(((self.sway_y.1 - self.sway_y.0) / 2.0 - 0.05).abs()),
            );
        }
        if matches!(self.kind, ScenarioKind::Sway | ScenarioKind::Demo) {
            m.insert("torso_rp_max_rad".into(), json!(self.torso_rp_max));
        }
        if self.z_err_sq.1 > 0 {
            m.insert("squat_range_m".into(), json!(self.base_z.1 - self.base_z.0));
            m.insert(
                "base_z_rms_err_m".into(),
                json!((self.z_err_sq.0 / self.z_err_sq.1 as f64).sqrt()),
            );
        }
        if matches!(self.kind, ScenarioKind::OneLeg | ScenarioKind::Demo) {
            m.insert("lift_height_m".into(), json!(self.lift_max));
            m.insert("com_err_max_m".into(), json!(self.com_err_max));
            if let Some(h) = self.hold {
                m.insert("hold_duration_s".into(), json!(h.t_last - h.t0));
                m.insert("hold_height_min_m".into(), json!(h.z_min));
                m.insert("hold_height_max_m".into(), json!(h.z_max));
            }
        }
        if self.kind == ScenarioKind::GravcompOsc {
            m.insert("foot_err_max_m".into(), json!(self.foot_err_max));
        }
        self.walk.summary(&mut m);
        self.saturation.summary(&mut m);
        for (k, v) in extra {
            m.insert(k, v);
        }
        Value::Object(m)
    }
}
