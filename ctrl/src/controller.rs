//! The DRACO 3 controller: a state machine (PnC `DracoControlArchitecture`) that sets the WBC's
//! references, weights and contacts, runs one [`Wbc`] tick and produces joint-impedance
//! commands. Invalid input (NaN, out-of-range state) or a failed QP sends the robot to damping.

use crate::config::WbcConfig;
use crate::curves::{half_cosine, min_jerk, sinusoid};
use crate::managers::{ForceManager, WeightManager};
use crate::wbc::{TaskId, Wbc};
use model::Model;
use nalgebra::{UnitQuaternion, Vector2, Vector3};

mod refusal;
mod walking;

pub use refusal::Refused;

/// Joint command mode (the values of `draco.command_t.MODE_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// No torque.
    Off = 0,
    /// Bridge-side damping.
    Damping = 1,
    /// Joint impedance `τ_ff + kp (q_des - q) + kd (q̇_des - q̇)`.
    JointImpedance = 2,
}

/// Per-joint commands for the 27 model joints.
#[derive(Clone, Debug)]
pub struct JointCommand {
    /// Whole-robot mode.
    pub mode: Mode,
    /// Position set-points (rad).
    pub q_des: Vec<f64>,
    /// Velocity set-points (rad/s).
    pub qd_des: Vec<f64>,
    /// Feed-forward torques (N m).
    pub tau_ff: Vec<f64>,
    /// Stiffness (N m/rad).
    pub kp: Vec<f64>,
    /// Damping (N m s/rad).
    pub kd: Vec<f64>,
    /// Rolling-knee internal forces (left, right).
    pub knee_int_force: [f64; 2],
}

/// A behaviour request (from `DRACO_USER_CMD`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// Joint-space move to the nominal posture (on the gantry).
    Initialize,
    /// Stand up to the base height on both feet (then balance).
    Stand,
    /// Hold the current stance.
    Balance,
    /// Sway the CoM along `axis` (world x, y) with `amplitude` (m) at `frequency` (Hz).
    Sway {
        /// Direction (world x, y).
        axis: [f64; 2],
        /// Amplitude (m).
        amplitude: f64,
        /// Frequency (Hz).
        frequency: f64,
    },
    /// Base-height cycles `z = h - A (1 - cos 2πft)` (down from the base height and back).
    Squat {
        /// Amplitude (m).
        amplitude: f64,
        /// Frequency (Hz).
        frequency: f64,
    },
    /// Balance on one leg: move the CoM over the stance foot, lift `swing` (0 left, 1 right)
    /// by `height`, hold `duration`, land and come back.
    OneLeg {
        /// Swing foot (0 left, 1 right).
        swing: usize,
        /// Lift height (m).
        height: f64,
        /// Hold duration (s).
        duration: f64,
    },
    /// End the current motion and balance.
    Stop,
    /// Joint damping.
    Damp,
    /// Emergency stop: damping.
    EStop,
    /// Base fixed (on the gantry): gravity compensation.
    GravComp,
    /// Base fixed: foot `foot` (0 left, 1 right) tracks `z0 + amplitude sin(2π frequency t)`,
    /// the amplitude faded in over the first period (minimum-jerk envelope).
    FootOsc {
        /// Foot (0 left, 1 right).
        foot: usize,
        /// Amplitude (m).
        amplitude: f64,
        /// Frequency (Hz).
        frequency: f64,
    },
}

/// State-machine states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateId {
    /// Before any request: no torque.
    Idle,
    /// Joint-space move to the nominal posture.
    Initialize,
    /// Stand-up transition (WBC on).
    Standup,
    /// Double-support balance.
    Balance,
    /// CoM sway.
    Sway,
    /// Base-height sinusoid.
    Squat,
    /// CoM moves over the stance foot.
    MoveComToFoot,
    /// Swing-foot unloading.
    ContactTransitionEnd,
    /// Swing foot rises.
    LiftFoot,
    /// Swing foot held up.
    HoldFoot,
    /// Swing foot lands.
    LandFoot,
    /// Swing-foot reloading (and, walking, the double support before the next unloading).
    ContactTransitionStart,
    /// Walking: the swing foot follows its curve to the next footstep.
    Swing,
    /// CoM back to the middle of the feet.
    MoveComToCenter,
    /// Joint damping (after a fault or on request).
    Damping,
    /// Base fixed: gravity compensation.
    GravComp,
    /// Base fixed: operational-space foot tracking.
    FootOsc,
}

impl StateId {
    /// Whether this state belongs to the one-leg sequence (CoM shift, unloading, lift, hold,
    /// landing, reloading, CoM return); walking reuses the two contact transitions.
    pub fn in_one_leg_sequence(self) -> bool {
        use StateId::*;
        matches!(
            self,
            MoveComToFoot
                | ContactTransitionEnd
                | LiftFoot
                | HoldFoot
                | LandFoot
                | ContactTransitionStart
                | MoveComToCenter
        )
    }

    /// Every state, in the order of their numeric ids.
    pub const ALL: [StateId; 17] = [
        StateId::Idle,
        StateId::Initialize,
        StateId::Standup,
        StateId::Balance,
        StateId::Sway,
        StateId::Squat,
        StateId::MoveComToFoot,
        StateId::ContactTransitionEnd,
        StateId::LiftFoot,
        StateId::HoldFoot,
        StateId::LandFoot,
        StateId::ContactTransitionStart,
        StateId::Swing,
        StateId::MoveComToCenter,
        StateId::Damping,
        StateId::GravComp,
        StateId::FootOsc,
    ];

    /// Numeric id for telemetry (`DRACO_WBC.state`).
    pub fn id(self) -> i8 {
        self as i8
    }
}

/// A numeric value on the wire that names no variant of an enum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{value} is not a {what}")]
pub struct UnknownValue {
    /// The enum's name.
    pub what: &'static str,
    /// The value received.
    pub value: i64,
}

impl TryFrom<i32> for StateId {
    type Error = UnknownValue;

    /// The state of a telemetry id ([`StateId::id`]).
    fn try_from(value: i32) -> Result<Self, UnknownValue> {
        StateId::ALL
            .into_iter()
            .find(|s| s.id() as i32 == value)
            .ok_or(UnknownValue {
                what: "controller state id",
                value: value.into(),
            })
    }
}

impl From<Mode> for i8 {
    /// The mode's wire value (`draco.command_t.MODE_*`).
    fn from(m: Mode) -> i8 {
        m as i8
    }
}

impl TryFrom<i8> for Mode {
    type Error = UnknownValue;

    /// The mode of a wire value (`draco.command_t.MODE_*`).
    fn try_from(value: i8) -> Result<Self, UnknownValue> {
        [Mode::Off, Mode::Damping, Mode::JointImpedance]
            .into_iter()
            .find(|m| *m as i8 == value)
            .ok_or(UnknownValue {
                what: "joint command mode",
                value: value.into(),
            })
    }
}

/// Why the controller went to damping.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// The state estimate had a NaN or infinite entry.
    NonFinite,
    /// The state was outside the model's range (joint limits ± 0.5 rad, or a non-unit quaternion).
    OutOfRange,
    /// The QP or the torque solve failed.
    Wbc,
}

/// The controller.
pub struct Controller {
    /// Tick machinery.
    pub wbc: Wbc,
    /// Current state.
    pub state: StateId,
    /// Time the current state was entered (s).
    pub t_enter: f64,
    /// Last fault, if any.
    pub fault: Option<Fault>,
    /// Faults counted since start.
    pub fault_count: u64,
    /// Output of the last tick.
    pub cmd: JointCommand,
    foot_w: [WeightManager; 2],
    foot_ori_w: [WeightManager; 2],
    foot_f: [ForceManager; 2],
    q_nominal: Vec<f64>,
    q_start: Vec<f64>,
    com_from: Vector2<f64>,
    com_to: Vector2<f64>,
    z_from: f64,
    swing: usize,
    lift_height: f64,
    hold: f64,
    foot_start: Vector3<f64>,
    sway: ([f64; 2], f64, f64),
    squat: (f64, f64),
    wbc_start: f64,
    q_start_pending: bool,
    wbc_start_pending: bool,
    t: f64,
    qj: Vec<f64>,
    timing: Timing,
    fixed: crate::fixed_base::FixedBase,
    osc: (usize, f64, f64),
    osc_pending: bool,
    osc_start: (Vector3<f64>, UnitQuaternion<f64>),
    kp_imp: Vec<f64>,
    kd_imp: Vec<f64>,
    v_fixed: Vec<f64>,
    q_fixed: Vec<f64>,
    walk: walking::Walk,
}

/// The behaviour timings and targets of [`crate::config::BehaviorConfig`], copied out so a
/// tick reads them without touching the heap.
#[derive(Clone, Copy, Debug)]
struct Timing {
    stand_dur: f64,
    base_height: f64,
    rf_z_max_time: f64,
    transition_dur: f64,
    com_move_dur: f64,
    foot_move_dur: f64,
    osc_kp: f64,
    osc_kd: f64,
    alpha_ds: f64,
    t_ds: f64,
    early_touchdown_force: f64,
    touchdown_depth: f64,
    late_touchdown_max: f64,
    touchdown_search_speed: f64,
}

fn is_finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

impl Controller {
    /// A controller for `model` (floating base) with `config`.
    pub fn new(model: Model, config: WbcConfig) -> Result<Self, crate::wbc::UnsupportedModel> {
        let n = model.njoints();
        let mut q_nominal = vec![0.0; n];
        for (name, v) in &config.behavior.ini_joint_pos {
            let j = model.joint_id(name).ok_or_else(|| {
                crate::wbc::UnsupportedModel::MissingJoint(format!("{name} (ini_joint_pos)"))
            })?;
            q_nominal[j] = *v;
        }
        let c = &config;
        let foot_w =
            [0, 1].map(|_| WeightManager::new(c.foot_pos.weight_contact, c.foot_pos.weight_swing));
        let foot_ori_w =
            [0, 1].map(|_| WeightManager::new(c.foot_ori.weight_contact, c.foot_ori.weight_swing));
        let foot_f = [0, 1].map(|_| ForceManager::new(c.qp.rf_z_max, 1e-3));
        let mut kp = vec![0.0; n];
        let mut kd = vec![0.0; n];
        for j in 0..n {
            (kp[j], kd[j]) = config.impedance_of(&model.joint_names[j]);
        }
        let b = &config.behavior;
        let timing = Timing {
            stand_dur: b.stand_dur,
            base_height: b.base_height,
            rf_z_max_time: b.rf_z_max_time,
            transition_dur: b.transition_dur,
            com_move_dur: b.com_move_dur,
            foot_move_dur: b.foot_move_dur,
            osc_kp: config.foot_pos.kp[2],
            osc_kd: config.foot_pos.kd[2],
            alpha_ds: config.walking.alpha_ds,
            t_ds: config.walking.t_ds,
            early_touchdown_force: config.stepping.early_touchdown_force,
            touchdown_depth: config.stepping.touchdown_depth,
            late_touchdown_max: config.stepping.late_touchdown_max,
            touchdown_search_speed: config.stepping.touchdown_search_speed,
        };
        let nv_total = model.nv;
        let wbc = Wbc::new(model, config)?;
        let fixed = crate::fixed_base::FixedBase::new(&wbc);
        let (kp_imp, kd_imp) = (kp.clone(), kd.clone());
        Ok(Controller {
            wbc,
            state: StateId::Idle,
            t_enter: 0.0,
            fault: None,
            fault_count: 0,
            cmd: JointCommand {
                mode: Mode::Off,
                q_des: vec![0.0; n],
                qd_des: vec![0.0; n],
                tau_ff: vec![0.0; n],
                kp,
                kd,
                knee_int_force: [0.0; 2],
            },
            foot_w,
            foot_ori_w,
            foot_f,
            q_nominal,
            q_start: vec![0.0; n],
            com_from: Vector2::zeros(),
            com_to: Vector2::zeros(),
            z_from: 0.0,
            swing: 1,
            lift_height: 0.05,
            hold: 1.0,
            foot_start: Vector3::zeros(),
            sway: ([0.0, 1.0], 0.0, 0.0),
            squat: (0.0, 0.0),
            wbc_start: 0.0,
            q_start_pending: false,
            wbc_start_pending: false,
            t: 0.0,
            qj: vec![0.0; n],
            timing,
            fixed,
            osc: (1, 0.0, 0.0),
            osc_pending: false,
            osc_start: (Vector3::zeros(), UnitQuaternion::identity()),
            kp_imp,
            kd_imp,
            v_fixed: vec![0.0; nv_total],
            q_fixed: vec![0.0; nv_total + 1],
            walk: walking::Walk::new(),
        })
    }

    fn enter(&mut self, s: StateId) {
        self.state = s;
        self.t_enter = self.t;
    }

    fn elapsed(&self) -> f64 {
        self.t - self.t_enter
    }

    fn feet_mid(&self) -> Vector2<f64> {
        let d = &self.wbc.data;
        let p = |k: usize| d.o_m_f[self.wbc.contacts[k].frame].translation;
        let m = (p(0) + p(1)) / 2.0;
        Vector2::new(m.x, m.y)
    }

    /// Handles a behaviour request at the current time; a request the current state does
    /// not admit leaves the state as it is and says why ([`Refused`]).
    pub fn request(&mut self, r: Request) -> Result<(), Refused> {
        let standing = matches!(
            self.state,
            StateId::Balance | StateId::Sway | StateId::Squat
        );
        match r {
            Request::Damp | Request::EStop => self.enter(StateId::Damping),
            Request::GravComp if !self.wbc_active() => self.enter(StateId::GravComp),
            Request::FootOsc {
                foot,
                amplitude,
                frequency,
            } if !self.wbc_active() => {
                self.osc = (foot.min(1), amplitude, frequency);
                self.osc_pending = true;
                self.enter(StateId::FootOsc);
            }
            Request::Initialize => {
                self.q_start.copy_from_slice(&self.cmd.q_des);
                self.enter(StateId::Initialize);
                self.q_start_pending = true;
            }
            Request::Stand
                if matches!(
                    self.state,
                    StateId::Initialize | StateId::Idle | StateId::Damping
                ) =>
            {
                self.enter(StateId::Standup);
                self.wbc_start_pending = true;
            }
            Request::Balance | Request::Stop if standing => {
                self.z_from = self.wbc.com.z_des;
                self.com_from = self.wbc.com.com_des;
                self.enter(StateId::Balance);
            }
            Request::Sway {
                axis,
                amplitude,
                frequency,
            } if standing => {
                self.sway = (axis, amplitude, frequency);
                self.com_from = self.wbc.com.com_des;
                self.enter(StateId::Sway);
            }
            Request::Squat {
                amplitude,
                frequency,
            } if standing => {
                self.squat = (amplitude, frequency);
                self.enter(StateId::Squat);
            }
            Request::OneLeg {
                swing,
                height,
                duration,
            } if self.state == StateId::Balance => {
                self.swing = swing.min(1);
                self.lift_height = height;
                self.hold = duration;
                self.com_from = self.wbc.com.com_des;
                let d = &self.wbc.data;
                let st = d.o_m_f[self.wbc.contacts[1 - self.swing].frame].translation;
                self.com_to = Vector2::new(st.x, st.y);
                self.enter(StateId::MoveComToFoot);
            }
            _ => return Err(Refused::of(&r, self.state)),
        }
        Ok(())
    }

    fn wbc_active(&self) -> bool {
        !matches!(
            self.state,
            StateId::Idle
                | StateId::Initialize
                | StateId::Damping
                | StateId::GravComp
                | StateId::FootOsc
        )
    }

    fn fixed_base_tick(&mut self, q_est: &[f64], v_est: &[f64]) {
        // the gantry holds the base: it stays at the origin with zero twist whatever the
        // (stance-less) kinematic estimate says; the orientation is the IMU's
        self.v_fixed.copy_from_slice(v_est);
        self.v_fixed[..6].fill(0.0);
        let v = std::mem::take(&mut self.v_fixed);
        self.q_fixed.copy_from_slice(q_est);
        self.q_fixed[..3].fill(0.0);
        let qf = std::mem::take(&mut self.q_fixed);
        let q = &qf[..];
        let r = if self.state == StateId::GravComp {
            self.fixed.gravity_compensation(&mut self.wbc, q, &v)
        } else {
            let (foot, amp, f) = self.osc;
            let frame = self.wbc.contacts[foot].frame;
            if self.osc_pending {
                model::forward_kinematics(&self.wbc.model, &mut self.wbc.data, q);
                let p = model::frame_placement(&self.wbc.model, &self.wbc.data, frame);
                self.osc_start = (
                    p.translation,
                    UnitQuaternion::from_rotation_matrix(
                        &nalgebra::Rotation3::from_matrix_unchecked(p.rotation),
                    ),
                );
                self.q_start.copy_from_slice(&self.qj);
                self.osc_pending = false;
            }
            // A sin(2πft), its amplitude faded in by a minimum-jerk envelope over the first period
            let e = self.elapsed();
            let (w, env) = (
                sinusoid(amp, f, e),
                min_jerk(0.0, 1.0, 1.0 / f.max(1e-9), e),
            );
            let s = crate::curves::Sample {
                pos: env.pos * w.pos,
                vel: env.vel * w.pos + env.pos * w.vel,
                acc: env.acc * w.pos + 2.0 * env.vel * w.vel + env.pos * w.acc,
            };
            let p0 = self.osc_start.0;
            let des = [
                p0 + Vector3::new(0.0, 0.0, s.pos),
                Vector3::new(0.0, 0.0, s.vel),
                Vector3::new(0.0, 0.0, s.acc),
            ];
            let rot = self.osc_start.1;
            let (kp, kd) = (self.timing.osc_kp, self.timing.osc_kd);
            self.fixed.foot_tracking(
                &mut self.wbc,
                q,
                &v,
                frame,
                &des,
                &rot,
                kp,
                kd,
                &self.q_start,
            )
        };
        self.v_fixed = v;
        self.q_fixed = qf;
        if r.is_err() {
            self.go_damping(Some(Fault::Wbc));
            return;
        }
        // torque control: no joint-impedance stiffness in these modes
        self.cmd.mode = Mode::JointImpedance;
        self.cmd.q_des.copy_from_slice(&self.qj);
        self.cmd.qd_des.fill(0.0);
        self.cmd.tau_ff.copy_from_slice(&self.wbc.out.tau);
        self.cmd.kp.fill(0.0);
        self.cmd.kd.fill(0.0);
        self.cmd.knee_int_force = self.wbc.out.f_int;
    }

    fn go_damping(&mut self, f: Option<Fault>) {
        if let Some(f) = f {
            self.fault = Some(f);
            self.fault_count += 1;
        }
        self.enter(StateId::Damping);
    }

    fn check(&self, q: &[f64], v: &[f64]) -> Option<Fault> {
        let m = &self.wbc.model;
        if q.len() != m.nq || v.len() != m.nv || !is_finite(q) || !is_finite(v) {
            return Some(Fault::NonFinite);
        }
        let qn = q[3..7].iter().map(|x| x * x).sum::<f64>().sqrt();
        let joints_ok = m
            .limits
            .iter()
            .enumerate()
            .all(|(j, l)| q[7 + j] > l.lower - 0.5 && q[7 + j] < l.upper + 0.5);
        let rates_ok = m
            .limits
            .iter()
            .enumerate()
            .all(|(j, l)| v[6 + j].abs() < 3.0 * l.velocity);
        if (qn - 1.0).abs() > 1e-3 || !joints_ok || !rates_ok {
            return Some(Fault::OutOfRange);
        }
        None
    }

    /// One control tick at time `t` (s) with the estimated state `(q, v)` (nq = 34, nv = 33).
    pub fn tick(&mut self, t: f64, q: &[f64], v: &[f64]) -> &JointCommand {
        self.t = t;
        if let Some(f) = self.check(q, v) {
            if self.state != StateId::Damping || self.fault != Some(f) {
                self.go_damping(Some(f));
            }
        }
        let n = self.wbc.model.njoints();
        if q.len() == self.wbc.model.nq {
            for j in 0..n {
                self.qj[j] = if q[7 + j].is_finite() { q[7 + j] } else { 0.0 };
            }
        }
        self.cmd.knee_int_force = [0.0; 2];
        match self.state {
            StateId::Idle | StateId::Damping => {
                self.cmd.mode = if self.state == StateId::Idle {
                    Mode::Off
                } else {
                    Mode::Damping
                };
                self.cmd.q_des.copy_from_slice(&self.qj);
                self.cmd.qd_des.fill(0.0);
                self.cmd.tau_ff.fill(0.0);
            }
            StateId::Initialize => {
                if self.q_start_pending {
                    self.q_start.copy_from_slice(&self.qj);
                    self.q_start_pending = false;
                }
                let dur = self.wbc.config.behavior.ini_joint_dur;
                let e = self.elapsed();
                for j in 0..n {
                    let s = min_jerk(self.q_start[j], self.q_nominal[j], dur, e);
                    self.cmd.q_des[j] = s.pos;
                    self.cmd.qd_des[j] = s.vel;
                }
                self.cmd.tau_ff.fill(0.0);
                self.cmd.mode = Mode::JointImpedance;
            }
            StateId::GravComp | StateId::FootOsc => self.fixed_base_tick(q, v),
            _ => self.wbc_tick(q, v),
        }
        if !matches!(self.state, StateId::GravComp | StateId::FootOsc) {
            self.cmd.kp.copy_from_slice(&self.kp_imp);
            self.cmd.kd.copy_from_slice(&self.kd_imp);
        }
        &self.cmd
    }

    fn start_wbc(&mut self, q: &[f64], v: &[f64]) {
        let b = self.timing;
        self.wbc.update_tasks(q, v);
        self.wbc
            .integrator
            .reset(&self.qj, &vec![0.0; self.qj.len()]);
        let d = &self.wbc.data;
        self.com_from = Vector2::new(d.com.x, d.com.y);
        self.z_from = d.o_m_f[self.wbc.com.height_frame].translation.z;
        let mut yaw = 0.0;
        for k in 0..2 {
            let f = self.wbc.contacts[k].frame;
            self.wbc.foot_pos[k].pos_des = d.o_m_f[f].translation;
            self.wbc.foot_pos[k].vel_des = Vector3::zeros();
            let r = nalgebra::Rotation3::from_matrix_unchecked(d.o_m_f[f].rotation);
            self.wbc.foot_ori[k].rot_des = UnitQuaternion::from_rotation_matrix(&r);
            yaw += r.euler_angles().2 / 2.0;
        }
        self.com_to = self.feet_mid();
        self.wbc.torso_ori.rot_des = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
        for (k, &j) in self.wbc.upper_body.joints.clone().iter().enumerate() {
            self.wbc.upper_body.q_des[k] = self.q_nominal[j];
        }
        self.wbc.in_contact = [true, true];
        let now = self.t;
        for k in 0..2 {
            self.foot_f[k].ramp = crate::managers::Ramp::hold(1e-3);
            self.foot_f[k].load(now, b.rf_z_max_time);
            self.foot_w[k].ramp = crate::managers::Ramp::hold(1.0);
            self.foot_ori_w[k].ramp = crate::managers::Ramp::hold(1.0);
        }
        self.wbc.com.integral = Vector2::zeros();
        // blend from the previous set-points if joint impedance was on, else from the measured posture
        if self.cmd.mode == Mode::JointImpedance {
            self.q_start.copy_from_slice(&self.cmd.q_des);
        } else {
            self.q_start.copy_from_slice(&self.qj);
        }
        self.wbc_start = now;
    }

    fn set_com(&mut self, from: Vector2<f64>, to: Vector2<f64>, dur: f64, e: f64) {
        let (x, y) = (
            min_jerk(from.x, to.x, dur, e),
            min_jerk(from.y, to.y, dur, e),
        );
        self.wbc.com.com_des = Vector2::new(x.pos, y.pos);
        self.wbc.com.com_vel_des = Vector2::new(x.vel, y.vel);
        self.wbc.com.com_acc_des = Vector2::new(x.acc, y.acc);
    }

    fn set_z(&mut self, z: crate::curves::Sample) {
        self.wbc.com.z_des = z.pos;
        self.wbc.com.zd_des = z.vel;
        self.wbc.com.zdd_des = z.acc;
    }

    fn references(&mut self) {
        let b = self.timing;
        let e = self.elapsed();
        let now = self.t;
        let sw = self.swing;
        match self.state {
            StateId::ContactTransitionStart | StateId::ContactTransitionEnd | StateId::Swing
                if self.walk.active =>
            {
                self.walk_references()
            }
            StateId::Standup => {
                self.set_com(self.com_from, self.com_to, b.stand_dur, e);
                self.set_z(min_jerk(self.z_from, b.base_height, b.stand_dur, e));
                if e >= b.stand_dur {
                    self.com_from = self.com_to;
                    self.z_from = b.base_height;
                    self.enter(StateId::Balance);
                }
            }
            StateId::Balance => {
                let mid = self.feet_mid();
                self.set_com(self.com_from, mid, 1.0, e);
                self.set_z(min_jerk(self.z_from, b.base_height, 1.0, e));
            }
            StateId::Sway => {
                let (axis, amp, f) = self.sway;
                let s = sinusoid(amp, f, e);
                let a = Vector2::new(axis[0], axis[1]);
                let a = if a.norm() > 0.0 { a / a.norm() } else { a };
                self.wbc.com.com_des = self.com_from + a * s.pos;
                self.wbc.com.com_vel_des = a * s.vel;
                self.wbc.com.com_acc_des = a * s.acc;
            }
            StateId::Squat => {
                // z = h - A (1 - cos 2πft): down from the base height and back, range 2A
                let (amp, f) = self.squat;
                let c = sinusoid(amp, f, e + 0.25 / f.max(1e-9));
                let s = crate::curves::Sample {
                    pos: b.base_height - amp + c.pos,
                    vel: c.vel,
                    acc: c.acc,
                };
                self.set_z(s);
                self.z_from = s.pos;
            }
            StateId::MoveComToFoot => {
                self.set_com(self.com_from, self.com_to, b.com_move_dur, e);
                if e >= b.com_move_dur {
                    self.foot_f[sw].unload(now, b.transition_dur);
                    self.foot_w[sw].to_swing(now, b.transition_dur, now);
                    self.foot_ori_w[sw].to_swing(now, b.transition_dur, now);
                    self.enter(StateId::ContactTransitionEnd);
                }
            }
            StateId::ContactTransitionEnd if e >= b.transition_dur => {
                self.wbc.in_contact[sw] = false;
                self.foot_start = self.wbc.foot_pos[sw].pos_des;
                self.enter(StateId::LiftFoot);
            }
            StateId::LiftFoot | StateId::LandFoot => {
                let (a, z) = if self.state == StateId::LiftFoot {
                    (0.0, self.lift_height)
                } else {
                    (self.lift_height, 0.0)
                };
                let s = min_jerk(a, z, b.foot_move_dur, e);
                self.wbc.foot_pos[sw].pos_des.z = self.foot_start.z + s.pos;
                self.wbc.foot_pos[sw].vel_des.z = s.vel;
                self.wbc.foot_pos[sw].acc_des.z = s.acc;
                if e >= b.foot_move_dur {
                    if self.state == StateId::LiftFoot {
                        self.enter(StateId::HoldFoot);
                    } else {
                        self.wbc.in_contact[sw] = true;
                        self.foot_f[sw].ramp = crate::managers::Ramp::hold(1e-3);
                        self.foot_f[sw].load(now, b.transition_dur);
                        self.foot_w[sw].to_contact(now, b.transition_dur, now);
                        self.foot_ori_w[sw].to_contact(now, b.transition_dur, now);
                        self.enter(StateId::ContactTransitionStart);
                    }
                }
            }
            StateId::HoldFoot if e >= self.hold => self.enter(StateId::LandFoot),
            StateId::ContactTransitionStart if e >= b.transition_dur => {
                self.com_from = self.wbc.com.com_des;
                self.com_to = self.feet_mid();
                self.enter(StateId::MoveComToCenter);
            }
            StateId::MoveComToCenter => {
                self.set_com(self.com_from, self.com_to, b.com_move_dur, e);
                if e >= b.com_move_dur {
                    self.com_from = self.com_to;
                    self.z_from = self.wbc.com.z_des;
                    self.enter(StateId::Balance);
                }
            }
            _ => {}
        }
    }

    fn wbc_tick(&mut self, q: &[f64], v: &[f64]) {
        if self.wbc_start_pending {
            self.start_wbc(q, v);
            self.wbc_start_pending = false;
        }
        self.references();
        let now = self.t;
        for k in 0..2 {
            let (p, o) = if k == 0 {
                (TaskId::LFootPos, TaskId::LFootOri)
            } else {
                (TaskId::RFootPos, TaskId::RFootOri)
            };
            let wp = self.foot_w[k].weights(now);
            let wo = self.foot_ori_w[k].weights(now);
            self.wbc.rows[p as usize].w.copy_from_slice(&wp);
            self.wbc.rows[o as usize].w.copy_from_slice(&wo);
            self.wbc.contacts[k].rf_z_max = self.foot_f[k].rf_z_max(now);
        }
        if self.wbc.update(q, v).is_err() {
            self.go_damping(Some(Fault::Wbc));
            self.cmd.mode = Mode::Damping;
            self.cmd.q_des.copy_from_slice(&self.qj);
            self.cmd.qd_des.fill(0.0);
            self.cmd.tau_ff.fill(0.0);
            return;
        }
        let s = half_cosine(
            0.0,
            1.0,
            self.wbc.config.behavior.smoothing_dur,
            now - self.wbc_start,
        )
        .pos;
        let out = &self.wbc.out;
        for j in 0..self.qj.len() {
            self.cmd.tau_ff[j] = s * out.tau[j];
            self.cmd.qd_des[j] = s * out.qd_des[j];
            self.cmd.q_des[j] = self.q_start[j] + s * (out.q_des[j] - self.q_start[j]);
        }
        self.cmd.knee_int_force = out.f_int;
        self.cmd.mode = Mode::JointImpedance;
    }
}
