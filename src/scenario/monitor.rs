//! The metrics of a scenario, from DRACO_SIM_TRUTH (simulator truth only) and, for tracking
//! errors, the WBC's references in DRACO_WBC.

use super::{roll_pitch, ScenarioKind, T_BALANCE};
use crate::nodes::base_msg::{self, QuatInput};
use ctrl::controller::StateId;
use lcmtypes::draco::{sim_truth_t, wbc_t};
use serde_json::{json, Map, Value};

/// The torso height under which the robot has fallen (m): it stands at 0.775 m and the 0.40 m
/// squat takes it to 0.375 m, so the bound sits below any squat and above a torso on the floor.
pub const FALL_HEIGHT: f64 = 0.30;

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

/// The frames of one truth sample the metrics read.
struct TrueFrames {
    /// Height of the torso's CoM frame (the base-height task's frame).
    base_z: f64,
    /// Sole positions, left and right.
    soles: [nalgebra::Vector3<f64>; 2],
    /// What the reach metrics read.
    reach: crate::reach_monitor::ReachFrames,
}

/// Metrics accumulated from DRACO_SIM_TRUTH (and the WBC's references for tracking errors).
pub struct Monitor {
    model: model::Model,
    parts: model::Parts,
    data: model::Data,
    q: Vec<f64>,
    kind: ScenarioKind,
    /// Whether the robot fell (torso below [`FALL_HEIGHT`] or tilted more than 0.6 rad after
    /// release).
    pub fell: bool,
    /// Largest rolling-knee gap |q_jp - q_jd| (rad).
    pub knee_gap_max: f64,
    /// Last simulated time (s).
    pub t: f64,
    com_at_balance: Option<[f64; 3]>,
    last_com: [f64; 3],
    sway_y: Extent,
    torso_rp_max: f64,
    /// The squat's base-height reference over its cycles.
    base_z_ref: Extent,
    /// The largest |base height − reference| while squatting.
    z_err_max: f64,
    z_err: RootMeanSquare,
    lift_max: f64,
    hold: Option<Hold>,
    /// Walking has begun (the one-leg metrics stop there).
    walked: bool,
    /// The rolling knees' angle `q_jp + q_jd` (rad, both knees) once walking has begun: the
    /// knee range used (Bang et al. 2023 report 11°–120° for 0.43 m steps).
    knee_walking: Extent,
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
    /// The sensor time of the controller's first FootOsc tick (DRACO_WBC `utime`): where the
    /// oscillation it tracks starts, a bus latency before the monitor sees its state.
    osc_t0: Option<f64>,
    /// The right sole's true position over the last samples, to find it at `osc_t0`.
    recent_rsole: std::collections::VecDeque<(f64, nalgebra::Vector3<f64>)>,
    /// The true soles (world) of the last sample.
    soles: [nalgebra::Vector3<f64>; 2],
    foot_err_max: f64,
    walk: crate::walk_monitor::WalkMonitor,
    saturation: crate::saturation::Saturation,
    /// The soak's series (only in the soak).
    soak: Option<super::soak::SoakTracker>,
    /// The reach's metrics (only in the reach).
    reach: Option<crate::reach_monitor::ReachMonitor>,
    /// The ground, world frame: heights are measured above it.
    ground: planner::Terrain,
}

impl Monitor {
    /// For scenario `kind`.
    pub fn new(kind: ScenarioKind) -> anyhow::Result<Self> {
        let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
        Ok(Monitor {
            parts: model::Parts::resolve(&model)?,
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
            sway_y: Extent::default(),
            torso_rp_max: 0.0,
            base_z_ref: Extent::default(),
            z_err_max: 0.0,
            z_err: RootMeanSquare::default(),
            lift_max: 0.0,
            hold: None,
            walked: false,
            knee_walking: Extent::default(),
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
            osc_t0: None,
            recent_rsole: Default::default(),
            soles: [nalgebra::Vector3::zeros(); 2],
            foot_err_max: 0.0,
            walk: crate::walk_monitor::WalkMonitor::new(
                std::env::var_os("DRACO_WALK_TRACE").is_some(),
            ),
            soak: (kind == ScenarioKind::Soak).then(Default::default),
            reach: None,
            ground: planner::Terrain::flat(),
        })
    }

    /// Measures heights above `ground` (world frame) instead of above z = 0.
    pub fn on_terrain(&mut self, ground: planner::Terrain) {
        self.walk.on_terrain(ground.clone());
        self.ground = ground;
    }

    /// Measures the reach `r` (the reach scenario).
    pub fn watch_reach(&mut self, r: &super::ReachSpec) {
        self.reach = Some(crate::reach_monitor::ReachMonitor::new(
            &self.model,
            &self.parts,
            r.hand,
            r.target,
        ));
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
        if self.osc_t0.is_none() && StateId::try_from(w.state) == Ok(StateId::FootOsc) {
            self.osc_t0 = Some(w.utime as f64 * 1e-6);
        }
        if let Some(s) = &mut self.soak {
            s.on_tick(w.tick_time_us);
        }
        self.last_wbc = Some(w);
    }

    /// The true soles (world) of the last truth sample.
    pub fn true_soles(&self) -> [nalgebra::Vector3<f64>; 2] {
        self.soles
    }

    /// One truth sample.
    pub fn on_truth(&mut self, s: &sim_truth_t) {
        let t = s.utime as f64 * 1e-6;
        self.t = t;
        self.steps += 1;
        self.saturation.on_truth(s);
        for k in self.parts.knees {
            self.knee_gap_max = self
                .knee_gap_max
                .max((s.q[k.proximal] - s.q[k.distal]).abs());
            if self.walked {
                self.knee_walking.add(s.q[k.proximal] + s.q[k.distal]);
            }
        }
        let (roll, pitch) = roll_pitch(&s.base_quat);
        if self.tracing() {
            let st = format!("{:?}", self.controller_state());
            eprintln!(
                "t {t:6.3} {st:<22} base z {:.3} rp {:+.3} {:+.3} com {:+.3} {:+.3} {:.3} Fz {:6.1} {:6.1}",
                s.base_pos[2], roll, pitch, s.com_pos[0], s.com_pos[1], s.com_pos[2], s.lfoot_wrench[5], s.rfoot_wrench[5]
            );
        }
        let state = self.controller_state();
        self.standing_metrics(s, roll, pitch, state);
        let frames = self.true_frames(s);
        if self.origin.is_none() && t >= T_BALANCE {
            if let Some(eb) = self.est_base {
                self.origin = Some([s.base_pos[0] - eb[0], s.base_pos[1] - eb[1]]);
            }
        }
        if let Some(soak) = &mut self.soak {
            let truth = [s.base_pos[0], s.base_pos[1]];
            soak.on_truth(t, truth, self.est_base, self.origin);
        }
        let origin = self.origin.unwrap_or([0.0, 0.0]);
        let r = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            s.base_quat[0],
            s.base_quat[1],
            s.base_quat[2],
            s.base_quat[3],
        ));
        self.soles = frames.soles;
        let pose = crate::walk_monitor::TruthPose {
            soles: frames.soles,
            rpy: r.euler_angles(),
        };
        self.walk.on_truth(s, &pose, origin, state);
        self.reference_errors(s, state, frames.base_z, origin);
        if self.kind == ScenarioKind::GravcompOsc && self.osc_start.is_none() {
            self.recent_rsole.push_back((t, frames.soles[1]));
            if self.recent_rsole.len() > 100 {
                self.recent_rsole.pop_front();
            }
        }
        if state == Some(StateId::FootOsc) {
            self.foot_osc(t, frames.soles[1]);
        }
        self.one_leg_hold(t, state, frames.soles[1].z);
        if let Some(r) = &mut self.reach {
            r.on_truth(t, state, &frames.reach, s);
        }
    }

    /// Whether this sample gets a trace line (`DRACO_SIM_TRACE`).
    fn tracing(&self) -> bool {
        self.trace && self.steps.is_multiple_of(self.trace_every)
    }

    /// The fall, the CoM drift, the torso's tilt and the sway's range.
    fn standing_metrics(&mut self, s: &sim_truth_t, roll: f64, pitch: f64, state: Option<StateId>) {
        let t = self.t;
        let [x, y, z] = s.base_pos;
        let height = z - self.ground.height_at(x, y);
        if self.kind != ScenarioKind::GravcompOsc
            && t > 2.6
            && (height < FALL_HEIGHT || roll.abs() > 0.6 || pitch.abs() > 0.6)
        {
            self.fell = true;
        }
        self.last_com = s.com_pos;
        if t >= T_BALANCE && self.com_at_balance.is_none() {
            self.com_at_balance = Some(s.com_pos);
        }
        if t >= T_BALANCE {
            self.torso_rp_max = self.torso_rp_max.max(roll.abs()).max(pitch.abs());
        }
        if state == Some(StateId::Sway) {
            self.sway_y.add(s.com_pos[1]);
        }
    }

    /// The torso's height and the soles, from the true configuration.
    fn true_frames(&mut self, s: &sim_truth_t) -> TrueFrames {
        base_msg::set_q(
            &s.base_pos,
            &s.base_quat,
            &s.q,
            QuatInput::AsSent,
            &mut self.q,
        );
        model::forward_kinematics(&self.model, &mut self.data, &self.q);
        let place = |f: model::FrameId| model::frame_placement(&self.model, &self.data, f);
        let at = |f: model::FrameId| place(f).translation;
        let soles = self.parts.feet.map(at);
        let heading: nalgebra::Vector3<f64> = self
            .parts
            .feet
            .iter()
            .map(|&f| place(f).rotation.column(0).into_owned())
            .sum();
        let base_z = at(self.parts.torso).z;
        TrueFrames {
            base_z,
            soles,
            reach: crate::reach_monitor::ReachFrames {
                soles,
                heading: heading.y.atan2(heading.x),
                hands: self.parts.hands.map(at),
                base_z,
            },
        }
    }

    /// Tracking of the WBC's references: the squat's base height and, over the one-leg
    /// sequence, the CoM (the references moved into the simulator's frame by `origin`).
    fn reference_errors(
        &mut self,
        s: &sim_truth_t,
        state: Option<StateId>,
        base_z: f64,
        [ox, oy]: [f64; 2],
    ) {
        let Some(w) = &self.last_wbc else { return };
        if state == Some(StateId::Squat) {
            self.base_z_ref.add(w.base_height_des);
            let e = base_z - w.base_height_des;
            self.z_err_max = self.z_err_max.max(e.abs());
            self.z_err.add(e);
        }
        if state.is_none() {
            return;
        }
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

    /// The right sole against the oscillation the controller tracks: `0.05 sin(2π (t − t0))`
    /// above where it was at `t0`, faded in by a minimum-jerk envelope over 1 s, `t0` the
    /// sensor time of the controller's first FootOsc tick (else the first sample seen in it).
    fn foot_osc(&mut self, t: f64, p: nalgebra::Vector3<f64>) {
        if self.osc_start.is_none() {
            let at_t0 = self.osc_t0.and_then(|t0| {
                self.recent_rsole
                    .iter()
                    .find(|(ts, _)| (ts - t0).abs() < 5e-4)
            });
            let (ts, p0) = at_t0.copied().unwrap_or((t, p));
            self.osc_start = Some((ts, [p0.x, p0.y, p0.z]));
            self.recent_rsole.clear();
        }
        let Some((t0, p0)) = self.osc_start else {
            return;
        };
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

    /// The right sole's lift above where it rested, and its height over the one-leg hold.
    fn one_leg_hold(&mut self, t: f64, state: Option<StateId>, rz: f64) {
        if t >= T_BALANCE && self.rfoot_rest_z.is_none() {
            self.rfoot_rest_z = Some(rz);
        }
        let Some(z0) = self.rfoot_rest_z else { return };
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
        if self.sway_y.max > self.sway_y.min {
            m.insert(
                "sway_amp_err_m".into(),
                json!((self.sway_y.width() / 2.0 - 0.05).abs()),
            );
        }
        if matches!(self.kind, ScenarioKind::Sway | ScenarioKind::Demo) {
            m.insert("torso_rp_max_rad".into(), json!(self.torso_rp_max));
        }
        if let Some(rms) = self.z_err.value() {
            // the range tracked: every height in it held within z_err_max of the reference
            let tracked = self.base_z_ref.width() - 2.0 * self.z_err_max;
            m.insert("squat_range_m".into(), json!(tracked));
            m.insert("squat_ref_range_m".into(), json!(self.base_z_ref.width()));
            m.insert("base_z_err_max_m".into(), json!(self.z_err_max));
            m.insert("base_z_rms_err_m".into(), json!(rms));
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
        if self.knee_walking.max >= self.knee_walking.min {
            let deg = [self.knee_walking.min, self.knee_walking.max].map(f64::to_degrees);
            m.insert("knee_range_deg".into(), json!(deg));
        }
        self.walk.summary(&mut m);
        self.saturation.summary(&mut m);
        if let Some(s) = &self.soak {
            s.summary(&mut m);
        }
        if let Some(r) = &self.reach {
            r.summary(&mut m);
        }
        for (k, v) in extra {
            m.insert(k, v);
        }
        Value::Object(m)
    }
}

/// The smallest and largest of a series (empty: `min > max`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Extent {
    pub(crate) min: f64,
    pub(crate) max: f64,
}

impl Default for Extent {
    fn default() -> Self {
        Extent {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }
}

impl Extent {
    pub(crate) fn add(&mut self, x: f64) {
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }

    /// `[min, max]`, none before the first sample.
    pub(crate) fn value(&self) -> Option<[f64; 2]> {
        (self.min <= self.max).then_some([self.min, self.max])
    }

    /// `max - min`.
    fn width(&self) -> f64 {
        self.max - self.min
    }
}

/// The root mean square of a series of errors.
#[derive(Clone, Copy, Debug, Default)]
struct RootMeanSquare {
    sum_sq: f64,
    n: usize,
}

impl RootMeanSquare {
    fn add(&mut self, e: f64) {
        self.sum_sq += e * e;
        self.n += 1;
    }

    /// `sqrt(Σ e² / n)`, none before the first error.
    fn value(&self) -> Option<f64> {
        (self.n > 0).then(|| (self.sum_sq / self.n as f64).sqrt())
    }
}
