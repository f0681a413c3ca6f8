//! Lowering and standing (docs/bringup.md, "Steps"): the robot's own estimator and whole-body
//! controller run in the bring-up, cycle by cycle, on what the boards read. Initialize moves the
//! joints to the nominal posture on the gantry; the winch pays out until both soles carry load;
//! the controller stands up while the gantry still holds the torso, the gantry's share is
//! released, and the robot balances alone. The sole forces and the torso's tilt, both read by
//! the robot's own sensors, are watched throughout: a lopsided load or a tilt ends the step.

use super::measure::Measurements;
use super::robot::{Gantry, Reading};
use super::script::LowerAndStand;
use super::session::Session;
use crate::checks::Bound;
use crate::nodes::base_msg::{self, QuatInput, WireBase};
use ctrl::controller::{Controller, Request};
use hw_bridge::{ActuatorCommand, JointCommand};
use nalgebra::{UnitQuaternion, Vector3};

/// Time constant of the sole forces' low-pass filter (s): the load, not an impact's chatter.
const SOLE_FILTER_S: f64 = 0.05;

/// The phases, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Joint-space move to the nominal posture, on the gantry.
    Initialize,
    /// The winch pays out until both soles carry load.
    Lower,
    /// The controller stands while the gantry holds.
    Stand,
    /// The gantry's share goes to zero.
    Release,
    /// Alone, in Balance.
    Balance,
}

/// The robot's estimator and controller, fed from the readings.
struct Stack {
    est: estimator::Estimator,
    ctrl: Controller,
    q: Vec<f64>,
    v: Vec<f64>,
    joint: JointCommand,
    out: Vec<ActuatorCommand>,
    damping_kd: f64,
}

impl Stack {
    fn new(model: &model::Model, actuators: usize) -> anyhow::Result<Self> {
        let dir = crate::robot::dir()?;
        let est_cfg = estimator::EstimatorConfig::draco3(dir).map_err(anyhow::Error::msg)?;
        let wbc = ctrl::config::WbcConfig::draco3(dir)?;
        let bus = hw_bridge::BusConfig::load(dir.ethercat_toml())?;
        let n = model.njoints();
        Ok(Stack {
            est: estimator::Estimator::new(model.clone(), est_cfg)?,
            ctrl: Controller::new(model.clone(), wbc)?,
            q: vec![0.0; model.nq],
            v: vec![0.0; model.nv],
            joint: JointCommand::zeros(n),
            out: vec![ActuatorCommand::default(); actuators],
            damping_kd: bus.damping_kd,
        })
    }

    /// One tick on reading `r`: the estimate, the controller's joint command, as the bridge
    /// takes it (`draco node hw`): impedance per joint, damping as gains, off as none.
    fn tick(&mut self, r: &Reading, map: &hw_bridge::ActuationMap) -> &[ActuatorCommand] {
        let e = self.est.update(&estimator::SensorSample {
            t: r.t,
            q: &r.joints.q,
            qd: &r.joints.qd,
            imu_quat: r.imu_quat,
            imu_gyro: r.imu_gyro,
            imu_accel: r.imu_accel,
            foot_force_z: r.foot_force_z,
        });
        let position: [f64; 3] = e.q[base_msg::Q_POSITION].try_into().expect("3");
        let quat = base_msg::wire_quat(&e.q);
        let base = WireBase {
            position: &position,
            quat_wxyz: &quat,
            lin_vel_world: &e.base_lin_vel_world,
            ang_vel_world: &e.base_ang_vel_world,
        };
        base_msg::set_q_v(
            &base,
            (&r.joints.q, &r.joints.qd),
            QuatInput::Normalized,
            &mut self.q,
            &mut self.v,
        );
        self.ctrl.set_foot_forces(r.foot_force_z);
        let c = self.ctrl.tick(r.t, &self.q, &self.v);
        let j = &mut self.joint;
        let stiff = c.mode == ctrl::controller::Mode::JointImpedance;
        let damped = c.mode == ctrl::controller::Mode::Damping;
        for i in 0..j.q.len() {
            j.q[i] = c.q_des[i];
            j.qd[i] = if stiff { c.qd_des[i] } else { 0.0 };
            j.tau[i] = if stiff { c.tau_ff[i] } else { 0.0 };
            j.kp[i] = if stiff { c.kp[i] } else { 0.0 };
            j.kd[i] = match (stiff, damped) {
                (true, _) => c.kd[i],
                (false, true) => self.damping_kd,
                _ => 0.0,
            };
        }
        map.actuator_commands(j, &mut self.out);
        &self.out
    }
}

/// The IMU's attitude in a reading.
fn attitude(r: &Reading) -> UnitQuaternion<f64> {
    let [w, x, y, z] = r.imu_quat;
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
}

/// The torso's tilt: how far the IMU axis that was up at the step's start (the gantry holds the
/// torso upright), `up`, is from the world's up now.
fn tilt(r: &Reading, up: &Vector3<f64>) -> f64 {
    (attitude(r) * up).angle(&Vector3::z())
}

/// What the step watched, and where it is.
struct Watch {
    phase: Phase,
    /// When the phase began (s).
    t_phase: f64,
    /// The IMU axis that was up on the gantry.
    up: Option<Vector3<f64>>,
    /// The soles' filtered loads (N).
    soles: [f64; 2],
    /// The robot's weight (N).
    weight: f64,
    tilt_max: f64,
    asymmetry_max: f64,
    lowered: f64,
    balanced_s: f64,
    last_share: f64,
    aborted: Option<Phase>,
}

impl Watch {
    /// The soles' asymmetry (filtered over ~50 ms, not one cycle's contact chatter) and the
    /// torso's tilt on reading `r`; whether either is past its gate.
    fn observe(&mut self, r: &Reading, dt: f64, p: &LowerAndStand) -> bool {
        for (f, m) in self.soles.iter_mut().zip(r.foot_force_z) {
            *f += (m - *f) * (dt / SOLE_FILTER_S);
        }
        let total = self.soles[0] + self.soles[1];
        self.last_share = total / self.weight;
        if total > p.loaded_share * self.weight {
            let a = (self.soles[0] - self.soles[1]).abs() / total;
            self.asymmetry_max = self.asymmetry_max.max(a);
        }
        let up = self
            .up
            .get_or_insert_with(|| attitude(r).inverse() * Vector3::z());
        self.tilt_max = self.tilt_max.max(tilt(r, up));
        self.asymmetry_max > p.asymmetry_max || self.tilt_max > p.tilt_max_rad
    }

    /// The phase that follows on the session's last reading, working the gantry as the phase
    /// asks; `None` to stay.
    fn advance(&mut self, s: &mut Session, p: &LowerAndStand) -> anyhow::Result<Option<Phase>> {
        let (t, soles) = (s.reading().t, s.reading().foot_force_z);
        let since = t - self.t_phase;
        Ok(match self.phase {
            Phase::Initialize => (since >= p.initialize_s).then_some(Phase::Lower),
            Phase::Lower => {
                self.lowered = p.lower_speed_mps * since;
                s.robot.gantry(Gantry::Winch {
                    lowered_m: self.lowered,
                    max_force_n: 10.0 * self.weight,
                })?;
                if self.lowered > p.lower_max_m {
                    self.aborted = Some(Phase::Lower);
                }
                let loaded = soles.iter().all(|f| *f > p.contact_n);
                loaded.then_some(Phase::Stand)
            }
            Phase::Stand => (since >= p.stand_s).then_some(Phase::Release),
            Phase::Release => {
                let share = (1.0 - since / p.release_s).max(0.0);
                s.robot.gantry(Gantry::Winch {
                    lowered_m: self.lowered,
                    max_force_n: share * self.weight,
                })?;
                (share == 0.0).then_some(Phase::Balance)
            }
            Phase::Balance => {
                self.balanced_s = since;
                None
            }
        })
    }

    /// The step's measurements against the gates of `p`.
    fn measurements(&self, p: &LowerAndStand, ctrl: &Controller) -> Measurements {
        let mut m = Measurements::default();
        m.add("tilt_max_rad", self.tilt_max, Bound::AtMost(p.tilt_max_rad));
        let asymmetry = Bound::AtMost(p.asymmetry_max);
        m.add("sole_asymmetry_max", self.asymmetry_max, asymmetry);
        let reach = Bound::AtMost(p.lower_max_m);
        m.add("lowered_to_contact_m", self.lowered, reach);
        let alone = Bound::AtLeast(p.balance_s);
        m.add("balanced_alone_s", self.balanced_s, alone);
        let share = Bound::Within {
            target: 1.0,
            tolerance: p.weight_share_tol,
        };
        m.add("soles_carry_share_of_weight", self.last_share, share);
        let balancing = ctrl.state() == ctrl::controller::StateId::Balance;
        let in_balance = f64::from(u8::from(balancing));
        m.add("controller_in_balance", in_balance, Bound::AtLeast(1.0));
        let faults = ctrl.fault_count() as f64;
        m.add("controller_faults", faults, Bound::AtMost(0.0));
        if let Some(ph) = self.aborted {
            m.add(format!("aborted_in[{ph:?}]"), 1.0, Bound::AtMost(0.0));
        }
        m
    }
}

/// Lowering and standing: see the module's documentation.
pub fn lower_and_stand(s: &mut Session, p: &LowerAndStand) -> anyhow::Result<Measurements> {
    let model = s.robot.model().clone();
    let map = s.robot.map().clone();
    let mut stack = Stack::new(&model, map.len())?;
    // the controller's first tick sees the posture Initialize starts from; until it is asked,
    // the arming's hold holds the robot
    s.cycle(|r, _| {
        stack.tick(r, &map);
        true
    })?;
    let t0 = s.reading().t;
    stack.ctrl.request(Request::Initialize)?;
    let mut w = Watch {
        phase: Phase::Initialize,
        t_phase: t0,
        up: None,
        soles: [0.0; 2],
        weight: model.total_mass() * 9.81,
        tilt_max: 0.0,
        asymmetry_max: 0.0,
        lowered: 0.0,
        balanced_s: 0.0,
        last_share: 0.0,
        aborted: None,
    };
    while w.aborted.is_none() && !s.tripped() && w.balanced_s < p.balance_s {
        s.cycle(|r, cmd| {
            cmd.copy_from_slice(stack.tick(r, &map));
            true
        })?;
        if w.observe(s.reading(), s.dt(), p) {
            w.aborted = Some(w.phase);
            break;
        }
        if let Some(next) = w.advance(s, p)? {
            match next {
                Phase::Stand => stack.ctrl.request(Request::Stand)?,
                // (the controller goes from its stand-up to Balance by itself)
                Phase::Balance => s.robot.gantry(Gantry::Detached)?,
                _ => {}
            }
            w.phase = next;
            w.t_phase = s.reading().t;
        }
    }
    if let Some(f) = stack.ctrl.fault() {
        eprintln!("bringup: standing: the controller faulted: {f:?}");
    }
    let mut m = w.measurements(p, &stack.ctrl);
    super::steps::monitors(s, &mut m);
    Ok(m)
}
