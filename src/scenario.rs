//! Simulation scenarios: what `draco sim` asks of the robot (through DRACO_USER_CMD and
//! DRACO_SIM_CTRL) and the metrics it computes from DRACO_SIM_TRUTH (simulator truth only).

use lcmtypes::draco::{sim_ctrl_t, user_cmd_t};

mod monitor;
mod push;
pub mod soak;

pub(crate) use monitor::Extent;
pub use monitor::{Monitor, ONE_LEG_HEIGHT};
pub use push::{ImpulseLevels, LevelPush, PushAxis, PushDrive, PushRamp};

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
    /// Lateral 0.1 s pushes of 2, 3, ... 20 N s, every 3 s, while survived (--push-axis for
    /// another direction; --no-capture-step for the ankle alone).
    PushImpulse,
    /// Forward 0.1 s pushes of 10, 12, ... 20 N s, every 3 s, while survived, caught by
    /// capture steps (--push-axis for another direction).
    PushStep,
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
    /// The left hand to --reach-target X,Y,Z (stance frame) in 3 s, held 2.5 s, back
    /// (the paper's hand-reach study, one target; `draco reach` runs its grid).
    Reach,
    /// Balance, sway, squat, one leg, a 40 N push, a 1.2 m walk.
    Demo,
    /// Back and forth for the whole `--duration` (default 30 min): 10 steps of 0.25 m, a half
    /// turn, 10 steps back, a half turn, 10 steps in place, again.
    Soak,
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
            ScenarioKind::PushStep => "push_step",
            ScenarioKind::GravcompOsc => "gravcomp_osc",
            ScenarioKind::StepInPlace => "step_in_place",
            ScenarioKind::WalkForward => "walk_forward",
            ScenarioKind::Turn => "turn",
            ScenarioKind::Strafe => "strafe",
            ScenarioKind::Walk => "walk",
            ScenarioKind::Reach => "reach",
            ScenarioKind::Demo => "demo",
            ScenarioKind::Soak => "soak",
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
    /// The reach's hand and target, in the reach scenario.
    pub reach: Option<ReachSpec>,
}

/// A hand reach: which hand, and its target in the stance frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachSpec {
    /// 0 left, 1 right.
    pub hand: usize,
    /// x forward, y left of the soles' midpoint, z above their ground (m).
    pub target: [f64; 3],
}

/// The reach scenario's target when none is given: ahead, left, at the hand's height.
pub const REACH_DEFAULT_TARGET: [f64; 3] = [0.4, 0.3, 0.8];

/// How long the reach's hand takes to its target, and back (s).
pub const REACH_MOVE_S: f64 = 3.0;

/// How long the reach holds its target (s): the settling of
/// [`crate::reach_monitor::REACH_SETTLE_S`], then the hold whose errors count (at least
/// [`REACH_HELD_MIN_S`] of it: a hand whose reference waited for it may arrive late).
pub const REACH_HOLD_S: f64 = 2.5;

/// The least hold a reached target needs (s): the hand arrived within 0.5 s of the move's end.
pub const REACH_HELD_MIN_S: f64 = 1.5;

/// Simulated time a reach takes to the end of its hold (s): the prefix, the move, the hold.
pub const REACH_MAP_S: f64 = T_BALANCE + REACH_MOVE_S + REACH_HOLD_S;

/// The reach from `t`: the hand to the target over [`REACH_MOVE_S`], held [`REACH_HOLD_S`],
/// a stop bringing it back; returns when the robot has settled in Balance again.
fn reach(t: f64, r: &ReachSpec, ev: &mut Events) -> f64 {
    let mut c = user(user_cmd_t::REACH);
    c.side = r.hand as i8;
    c.axis = r.target;
    c.duration = REACH_MOVE_S;
    ev.push((t, Action::User(c)));
    let t = t + REACH_MOVE_S + REACH_HOLD_S;
    ev.push((t, Action::User(user(user_cmd_t::STOP))));
    t + REACH_MOVE_S + 2.0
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
    /// Swing height (m); `None` takes the robot's.
    pub swing_height: Option<f64>,
    /// Step time (s); `None` takes the robot's.
    pub step_time: Option<f64>,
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
    // the planner reads a walk's swing height from `height` (0: the robot's)
    c.height = w.swing_height.unwrap_or(0.0);
    // and its step time from `duration` (0: the robot's)
    c.duration = w.step_time.unwrap_or(0.0);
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
    let w = if c.duration > 0.0 {
        cfg.walking.with_step_time(c.duration)
    } else {
        cfg.walking
    };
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

/// The gantry scenario: the base stays fixed throughout (paper §4.1.4), gravity compensation,
/// then the right foot's sinusoid.
fn gantry_scenario(duration: Option<f64>) -> Scenario {
    let mut osc = user(user_cmd_t::FOOT_OSC);
    osc.side = 1;
    osc.amplitude = 0.05;
    osc.frequency = 1.0;
    let events = vec![
        (0.0, Action::User(user(user_cmd_t::INITIALIZE))),
        (2.5, Action::User(user(user_cmd_t::GRAVCOMP))),
        (4.0, Action::User(osc)),
        (9.0, Action::User(user(user_cmd_t::GRAVCOMP))),
    ];
    Scenario {
        kind: ScenarioKind::GravcompOsc,
        events,
        duration: duration.unwrap_or(10.0),
        drop_height: 0.15,
        reach: None,
    }
}

/// Timed requests of a scenario.
type Events = Vec<(f64, Action)>;

/// CoM sway 0.05 m at 0.2 Hz for 15 s from `t`, then stop; returns when it has settled.
fn sway(t: f64, ev: &mut Events) -> f64 {
    let mut c = user(user_cmd_t::SWAY);
    c.axis = [0.0, 1.0, 0.0];
    c.amplitude = 0.05;
    c.frequency = 0.2;
    ev.push((t, Action::User(c)));
    ev.push((t + 15.0, Action::User(user(user_cmd_t::STOP))));
    t + 17.0
}

/// Squats of 0.08, 0.16 and 0.40 m range at 0.25 Hz, 4 s each, from `t`.
fn squat(t: f64, ev: &mut Events) -> f64 {
    let mut t = t;
    for amp in [0.04, 0.08, 0.20] {
        let mut c = user(user_cmd_t::SQUAT);
        c.amplitude = amp;
        c.frequency = 0.25;
        ev.push((t, Action::User(c)));
        t += 4.0;
        ev.push((t, Action::User(user(user_cmd_t::STOP))));
        t += 1.5;
    }
    t
}

/// The right foot up [`ONE_LEG_HEIGHT`] for 10 s, from `t`.
fn one_leg(t: f64, ev: &mut Events) -> f64 {
    let mut c = user(user_cmd_t::ONE_LEG);
    c.side = 1;
    c.height = ONE_LEG_HEIGHT;
    c.duration = 10.0;
    ev.push((t, Action::User(c)));
    t + 19.0
}

/// The demo from `t`: sway, squat, one leg, a 40 N push, then a short walk (6 steps of
/// 0.2 m and one squaring the feet).
fn demo(t: f64, ev: &mut Events) -> f64 {
    let t = sway(t + 3.0, ev);
    let t = squat(t, ev);
    let t = one_leg(t, ev);
    let mut p = sim(sim_ctrl_t::PUSH);
    p.force = [0.0, 40.0, 0.0];
    p.duration = 0.5;
    ev.push((t, Action::Sim(p)));
    let t = t + 4.0;
    let mut w = user(user_cmd_t::WALK);
    w.n_steps = 7;
    w.step_length = 0.2;
    ev.push((t, Action::User(w)));
    t + 12.0
}

/// The soak's default duration (s of simulated time).
pub const SOAK_DEFAULT_S: f64 = 1800.0;

/// The soak from `t` until `end`: walk 10 steps, turn half round, walk back, turn, step in
/// place, over and over; each request once the last is done (its `walk_duration`). Returns
/// `end`.
fn soak_sequence(mut t: f64, end: f64, walk: &WalkSpec, ev: &mut Events) -> anyhow::Result<f64> {
    let mut forward = user(user_cmd_t::WALK);
    (forward.n_steps, forward.step_length) = (10, 0.25);
    let mut turn = user(user_cmd_t::WALK);
    turn.turn = std::f64::consts::PI;
    let mut in_place = user(user_cmd_t::STEP);
    in_place.n_steps = 10;
    let cycle = [&forward, &turn, &forward, &turn, &in_place];
    for c in cycle.iter().cycle() {
        let d = walk_duration(c, walk)?;
        if t + d > end {
            break;
        }
        ev.push((t, Action::User((*c).clone())));
        t += d;
    }
    Ok(end)
}

/// Builds scenario `kind`.
pub fn build(
    kind: ScenarioKind,
    duration: Option<f64>,
    pushes: &[PushSpec],
    walk: &WalkSpec,
    reach_target: Option<[f64; 3]>,
) -> anyhow::Result<Scenario> {
    if kind == ScenarioKind::GravcompOsc {
        return Ok(gantry_scenario(duration));
    }
    let mut ev: Events = vec![
        (0.0, Action::User(user(user_cmd_t::INITIALIZE))),
        (2.5, Action::User(user(user_cmd_t::STAND))),
        (2.8, Action::Sim(sim(sim_ctrl_t::GANTRY_RELEASE))),
    ];
    let tb = T_BALANCE;
    let reach_spec = (kind == ScenarioKind::Reach).then(|| ReachSpec {
        hand: 0,
        target: reach_target.unwrap_or(REACH_DEFAULT_TARGET),
    });
    let end = match walk_request(kind, walk) {
        _ if kind == ScenarioKind::Reach => reach(
            tb,
            reach_spec.as_ref().expect("the reach scenario"),
            &mut ev,
        ),
        _ if kind == ScenarioKind::Soak => {
            soak_sequence(tb, duration.unwrap_or(SOAK_DEFAULT_S), walk, &mut ev)?
        }
        Some(c) => {
            let d = walk_duration(&c, walk)?;
            ev.push((tb, Action::User(c)));
            if let Some(d) = walk.stop_after {
                ev.push((tb + d, Action::User(user(user_cmd_t::STOP))));
            }
            tb + d
        }
        None => standing_sequence(kind, tb, &mut ev),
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
        reach: reach_spec,
    })
}

/// The requests of a scenario that does not walk, from `tb`; returns its end.
fn standing_sequence(kind: ScenarioKind, tb: f64, ev: &mut Events) -> f64 {
    match kind {
        ScenarioKind::Balance => tb + 20.0,
        ScenarioKind::Sway => sway(tb, ev),
        ScenarioKind::Squat => squat(tb, ev),
        ScenarioKind::OneLeg => one_leg(tb, ev),
        // lateral, then forward pushes raised in 5 N levels by the driver (see PushDrive)
        ScenarioKind::PushConst => tb + 80.0,
        ScenarioKind::PushImpulse => tb + 3.0 * 20.0,
        ScenarioKind::PushStep => tb + 3.0 * (ImpulseLevels::STEPPING.count() + 1) as f64,
        ScenarioKind::Demo => demo(tb, ev),
        ScenarioKind::Soak => unreachable!("the soak is built by soak_sequence"),
        ScenarioKind::Reach => unreachable!("the reach is built by reach"),
        ScenarioKind::GravcompOsc
        | ScenarioKind::StepInPlace
        | ScenarioKind::WalkForward
        | ScenarioKind::Turn
        | ScenarioKind::Strafe
        | ScenarioKind::Walk => unreachable!("{kind:?} is built elsewhere"),
    }
}

/// Roll and pitch (rad) of a quaternion `[w, x, y, z]`.
fn roll_pitch(q: &[f64; 4]) -> (f64, f64) {
    let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
        q[0], q[1], q[2], q[3],
    ));
    let (roll, pitch, _) = r.euler_angles();
    (roll, pitch)
}
