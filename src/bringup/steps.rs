//! What each step of a script does and measures (docs/bringup.md, "Steps"). Every step ends
//! with its measurements against its gates; the encoder-continuity monitor of the session is a
//! gate of every step.

use super::ledger::{Ledger, Offsets};
use super::measure::{Measurements, Stats};
use super::robot::Reading;
use super::script::{Arming, Calibration, EstopProof, GravityHold, JointTest, SensorsAtRest};
use super::session::Session;
use crate::checks::Bound;
use hw_bridge::{ActuatorCommand, JointCommand, Mode};
use nalgebra::Vector3;

/// Standard gravity (m/s²).
const G: f64 = 9.81;

/// Cycles over which the arming step measures each joint's rate (50 ms: a 14-bit encoder
/// resolves 8 mrad/s over it, and the rate signal's white noise averages out).
const RATE_WINDOW: usize = 50;

/// The monitors' gates, added to every step: no encoder jump, each board's motor encoder
/// agreeing with its absolute sensor, and no bus fault (a lost exchange) latched by the gate.
pub fn monitors(s: &Session, m: &mut Measurements) {
    let (key, value) = match &s.discontinuity {
        Some(d) => (format!("encoder_jump_rad[{}]", d.board), d.step),
        None => ("encoder_jump_rad".to_string(), 0.0),
    };
    m.add(key, value, Bound::AtMost(0.0));
    let (key, value) = match &s.disagreement {
        Some(d) => (format!("encoder_disagreement_rad[{}]", d.board), d.step),
        None => ("encoder_disagreement_rad".to_string(), 0.0),
    };
    m.add(
        key,
        value,
        Bound::AtMost(super::session::ENCODER_AGREEMENT_RAD),
    );
    m.add(
        "bus_faults",
        s.robot.gate().stats().faults as f64,
        Bound::AtMost(0.0),
    );
}

/// The e-stop proof: a few cycles unarmed (outputs off), the e-stop input, then a command
/// offered without re-arming.
pub fn estop_proof(s: &mut Session, p: &EstopProof) -> anyhow::Result<Measurements> {
    let mut m = Measurements::default();
    let mut off = 0.0;
    for _ in 0..10 {
        let (_, mode) = s.cycle(|_| None)?;
        off += f64::from(u8::from(mode == Mode::Off));
    }
    m.add("off_cycles_before_arming_of_10", off, Bound::AtLeast(10.0));
    s.robot.press_estop();
    let mut latency = None;
    for k in 0..=p.latency_cycles_max + 5 {
        let (_, mode) = s.cycle(|_| None)?;
        if mode == Mode::Damping {
            latency = Some(k);
            break;
        }
    }
    let latency = latency.map_or(f64::INFINITY, f64::from);
    m.add(
        "estop_to_damping_cycles",
        latency,
        Bound::AtMost(f64::from(p.latency_cycles_max)),
    );
    // a command is offered, stiff, at the measured posture: nothing may run until re-armed
    let mut running = 0.0;
    let bounds = gain_bounds(s);
    for _ in 0..50 {
        let b = bounds.clone();
        let (_, mode) = s.cycle(|r| Some(posture_command(r, 0.5, 0.5, b)))?;
        running += f64::from(u8::from(mode == Mode::Running));
    }
    m.add("running_cycles_without_rearm", running, Bound::AtMost(0.0));
    monitors(s, &mut m);
    Ok(m)
}

/// The gate's gain bounds (board side), each actuator's `(kp_max, kd_max)`.
fn gain_bounds(s: &Session) -> Vec<[f64; 2]> {
    let cfg = s.robot.gate().config();
    cfg.gains.iter().map(|g| [g.kp_max, g.kd_max]).collect()
}

/// Holds every actuator where the reading `r` has it, at fractions of its gain bounds.
fn posture_command(
    r: &super::robot::Reading,
    stiffness: f64,
    damping: f64,
    bounds: Vec<[f64; 2]>,
) -> Vec<ActuatorCommand> {
    r.actuators
        .iter()
        .zip(bounds)
        .map(|(a, [kp, kd])| ActuatorCommand {
            q: a.q,
            kp: stiffness * kp,
            kd: damping * kd,
            ..Default::default()
        })
        .collect()
}

/// The first encoder found outside its range.
struct OutOfRange {
    board: String,
    excess: f64,
}

/// What the sensors report over a window at rest.
struct RestWindow {
    accel: [Stats; 3],
    gyro: [Stats; 3],
    feet: [Stats; 2],
    hanging: Vec<Stats>,
    /// Samples whose IMU reading differs from the one before, and samples compared.
    fresh: usize,
    compared: usize,
    prev_imu: Option<[f64; 6]>,
    outside: Option<OutOfRange>,
}

impl RestWindow {
    fn new(actuators: usize) -> Self {
        RestWindow {
            accel: Default::default(),
            gyro: Default::default(),
            feet: Default::default(),
            hanging: vec![Stats::default(); actuators],
            fresh: 0,
            compared: 0,
            prev_imu: None,
            outside: None,
        }
    }

    fn add(&mut self, r: &Reading, limits: &[model::JointLimits], names: &[String]) {
        for (h, a) in self.hanging.iter_mut().zip(&r.actuators) {
            h.add(a.q);
        }
        for i in 0..3 {
            self.accel[i].add(r.imu_accel[i]);
            self.gyro[i].add(r.imu_gyro[i]);
        }
        for (f, x) in self.feet.iter_mut().zip(r.foot_force_z) {
            f.add(x);
        }
        let [gx, gy, gz] = r.imu_gyro;
        let [ax, ay, az] = r.imu_accel;
        let imu = [gx, gy, gz, ax, ay, az];
        if let Some(before) = self.prev_imu {
            self.fresh += usize::from(before != imu);
            self.compared += 1;
        }
        self.prev_imu = Some(imu);
        for ((st, l), name) in r.actuators.iter().zip(limits).zip(names) {
            let excess = (l.lower - st.q).max(st.q - l.upper);
            if excess > 1e-3 && self.outside.is_none() {
                self.outside = Some(OutOfRange {
                    board: name.clone(),
                    excess,
                });
            }
        }
    }

    fn mean(s: &[Stats; 3]) -> Vector3<f64> {
        Vector3::new(s[0].mean(), s[1].mean(), s[2].mean())
    }

    /// The offsets the window found, for the calibration ledger.
    fn offsets(&self, names: &[String]) -> Offsets {
        Offsets {
            sole_zero_n: [self.feet[0].mean(), self.feet[1].mean()],
            gyro_bias_rad_s: Self::mean(&self.gyro).into(),
            hanging_rad: names
                .iter()
                .cloned()
                .zip(self.hanging.iter().map(Stats::mean))
                .collect(),
        }
    }
}

/// The sensors at rest on the gantry, outputs off: IMU magnitude, direction, bias and
/// freshness, the soles' zero offsets, every encoder inside its range. What they found is
/// kept for the calibration step.
pub fn sensors_at_rest(s: &mut Session, p: &SensorsAtRest) -> anyhow::Result<Measurements> {
    s.hold_for(p.settle_s)?;
    let names = s.robot.map().names().to_vec();
    let limits = s.robot.gate().config().limits.clone();
    let mut w = RestWindow::new(names.len());
    for _ in 0..(p.window_s / 1e-3).round() as usize {
        if s.tripped() {
            break;
        }
        let (r, _) = s.cycle(|_| None)?;
        w.add(&r, &limits, &names);
    }
    let mut m = Measurements::default();
    let a = RestWindow::mean(&w.accel);
    let gravity = Bound::Within {
        target: G,
        tolerance: p.gravity_tol,
    };
    m.add("imu_gravity_m_s2", a.norm(), gravity);
    let expected = expected_specific_force(s.robot.model())?;
    let direction = Bound::AtMost(p.gravity_direction_tol);
    m.add(
        "imu_gravity_direction_err_rad",
        a.angle(&expected),
        direction,
    );
    let bias = RestWindow::mean(&w.gyro).norm();
    m.add("gyro_bias_rad_s", bias, Bound::AtMost(p.gyro_bias_max));
    let fresh = w.fresh as f64 / w.compared.max(1) as f64;
    m.add("imu_fresh_fraction", fresh, Bound::AtLeast(p.imu_fresh_min));
    for (side, f) in ["left", "right"].iter().zip(&w.feet) {
        let key = format!("sole_zero_offset_n[{side}]");
        m.add(key, f.mean().abs(), Bound::AtMost(p.foot_offset_max));
    }
    let (key, excess) = match &w.outside {
        Some(o) => (format!("encoder_outside_range_rad[{}]", o.board), o.excess),
        None => ("encoder_outside_range_rad".to_string(), 0.0),
    };
    m.add(key, excess, Bound::AtMost(0.0));
    s.offsets = Some(w.offsets(&names));
    monitors(s, &mut m);
    Ok(m)
}

/// The specific force an IMU at rest reads when the torso is upright (the gantry holds it so):
/// `R_imuᵀ (0, 0, g)`, `R_imu` the IMU frame's rotation in the torso (the model's).
fn expected_specific_force(model: &model::Model) -> anyhow::Result<Vector3<f64>> {
    let parts = model::Parts::resolve(model)?;
    let r = model.frames[parts.imu].placement.rotation;
    Ok(r.transpose() * Vector3::new(0.0, 0.0, G))
}

/// The calibration ledger: what the sensors at rest found against the last passing run's
/// (the largest change of each kind, naming the board); the ledger is rewritten when every
/// change is inside its gate, or on the first run.
pub fn calibration(s: &mut Session, p: &Calibration) -> anyhow::Result<Measurements> {
    let found = s
        .offsets
        .clone()
        .ok_or_else(|| anyhow::anyhow!("calibration: no sensors-at-rest step ran before it"))?;
    let mut m = Measurements::default();
    let last = Ledger::load(&s.ledger)?;
    m.add(
        "previous_runs_in_ledger",
        f64::from(u8::from(last.is_some())),
        Bound::AtLeast(0.0),
    );
    if let Some(l) = &last {
        let (board, drift) = found
            .hanging_rad
            .iter()
            .map(|(b, q)| {
                (
                    b.clone(),
                    (q - l.last.hanging_rad.get(b).copied().unwrap_or(f64::NAN)).abs(),
                )
            })
            .fold((String::new(), 0.0), |w, x| {
                if x.1.is_nan() || x.1 > w.1 {
                    x
                } else {
                    w
                }
            });
        m.add(
            format!("hanging_drift_rad[{board}]"),
            drift,
            Bound::AtMost(p.hanging_drift_max),
        );
        let sole = (0..2)
            .map(|k| (found.sole_zero_n[k] - l.last.sole_zero_n[k]).abs())
            .fold(0.0, f64::max);
        m.add("sole_zero_drift_n", sole, Bound::AtMost(p.sole_drift_max));
        let gyro = (0..3)
            .map(|k| (found.gyro_bias_rad_s[k] - l.last.gyro_bias_rad_s[k]).abs())
            .fold(0.0, f64::max);
        m.add(
            "gyro_bias_drift_rad_s",
            gyro,
            Bound::AtMost(p.gyro_drift_max),
        );
    }
    monitors(s, &mut m);
    if m.pass() {
        Ledger { last: found }.save(&s.ledger)?;
    }
    Ok(m)
}

/// Arming: the first command is the measured posture; the gate ramps the gains in; the
/// joints stay still through the ramp and the hold.
pub fn arming(s: &mut Session, p: &Arming) -> anyhow::Result<Measurements> {
    let bounds = gain_bounds(s);
    let ramp = s.robot.gate().config().gain_ramp_s;
    let mut m = Measurements::default();
    s.robot.arm();
    // the first command, from the reading it answers
    let (mut first, mut err) = (Vec::new(), f64::INFINITY);
    s.cycle(|r| {
        first = posture_command(r, p.stiffness, p.damping, bounds);
        err = first
            .iter()
            .zip(&r.actuators)
            .map(|(c, a)| (c.q - a.q).abs())
            .fold(0.0, f64::max);
        Some(first.clone())
    })?;
    m.add(
        "first_command_err_rad",
        err,
        Bound::AtMost(p.first_command_err_max),
    );
    s.hold = first;
    s.armed = true;
    let (mut qd_max, mut running) = (0.0f64, false);
    let cycles = ((ramp + p.hold_s) / 1e-3).round() as usize;
    // the rate of each encoder over the last RATE_WINDOW cycles: motion, not the rate
    // signal's noise
    let mut past: std::collections::VecDeque<Vec<f64>> = Default::default();
    for _ in 0..cycles {
        if s.tripped() {
            break;
        }
        let hold = s.hold.clone();
        let (r, mode) = s.cycle(|_| Some(hold))?;
        let q: Vec<f64> = r.actuators.iter().map(|a| a.q).collect();
        if past.len() == RATE_WINDOW {
            let old = past.pop_front().expect("full");
            let window = RATE_WINDOW as f64 * 1e-3;
            qd_max = q
                .iter()
                .zip(&old)
                .fold(qd_max, |x, (a, b)| x.max((a - b).abs() / window));
        }
        past.push_back(q);
        running = mode == Mode::Running;
    }
    m.add("peak_joint_rate_rad_s", qd_max, Bound::AtMost(p.qd_max));
    m.add(
        "running_after_ramp",
        f64::from(u8::from(running)),
        Bound::AtLeast(1.0),
    );
    m.add(
        "gate_clamped_commands",
        s.robot.gate().stats().clamped as f64,
        Bound::AtMost(0.0),
    );
    monitors(s, &mut m);
    Ok(m)
}

/// One actuator's sinusoid: the measured against the commanded displacement.
#[derive(Default)]
struct Track {
    sum_cm: f64,
    sum_cc: f64,
    sum_mm: f64,
    sum_err2: f64,
    n: usize,
    measured: Stats,
}

impl Track {
    fn add(&mut self, commanded: f64, measured: f64) {
        self.sum_cm += commanded * measured;
        self.sum_cc += commanded * commanded;
        self.sum_mm += measured * measured;
        self.sum_err2 += (measured - commanded).powi(2);
        self.n += 1;
        self.measured.add(measured);
    }

    /// Correlation of the commanded with the measured excursion (about zero, not the mean:
    /// a joint that does not move scores 0, one that moves the wrong way below 0).
    fn correlation(&self) -> f64 {
        self.sum_cm / (self.sum_cc * self.sum_mm).sqrt().max(1e-300)
    }
}

/// One actuator at a time, the others held: an excursion of `amplitude` from where it is
/// into its range and back, `d(t) = ±A (1 - cos 2πt/T) / 2` over one period (toward the
/// farther limit, so a joint resting on a stop moves off it), at the test's gains; polarity
/// (the correlation of the measured with the commanded excursion), range (the measured peak
/// to peak over `A`) and tracking (RMS error over `A`) against their gates. A joint that runs
/// off (three amplitudes from its start) ends the step at once.
pub fn joint_test(s: &mut Session, p: &JointTest) -> anyhow::Result<Measurements> {
    let mut m = Measurements::default();
    let bounds = gain_bounds(s);
    let names: Vec<String> = s.robot.map().names().to_vec();
    let limits = s.robot.gate().config().limits.clone();
    let cycles = (p.period_s / 1e-3).round() as usize;
    let w = 2.0 * std::f64::consts::PI / p.period_s;
    for (a, name) in names.iter().enumerate() {
        let q0 = s.hold[a].q;
        let l = limits[a];
        let dir = if l.upper - q0 >= q0 - l.lower {
            1.0
        } else {
            -1.0
        };
        let room = if dir > 0.0 {
            l.upper - q0
        } else {
            q0 - l.lower
        };
        m.add(
            format!("room_rad[{name}]"),
            room,
            Bound::AtLeast(p.amplitude),
        );
        if room < p.amplitude {
            break;
        }
        let mut track = Track::default();
        let mut ran_off = false;
        for k in 1..=cycles {
            let t = k as f64 * 1e-3;
            let mut cmd = s.hold.clone();
            let d = dir * p.amplitude * (1.0 - (w * t).cos()) / 2.0;
            cmd[a] = ActuatorCommand {
                q: q0 + d,
                qd: dir * p.amplitude * w * (w * t).sin() / 2.0,
                kp: p.stiffness * bounds[a][0],
                kd: p.damping * bounds[a][1],
                tau: 0.0,
            };
            let (r, _) = s.cycle(|_| Some(cmd))?;
            let measured = r.actuators[a].q - q0;
            track.add(d, measured);
            if measured.abs() > 3.0 * p.amplitude {
                ran_off = true;
                break;
            }
            if s.tripped() {
                break;
            }
        }
        let range = (track.measured.max - track.measured.min) / p.amplitude;
        let rms = (track.sum_err2 / track.n as f64).sqrt() / p.amplitude;
        m.add(
            format!("polarity[{name}]"),
            track.correlation(),
            Bound::AtLeast(p.polarity_min),
        );
        m.add(
            format!("range[{name}]"),
            if ran_off { f64::INFINITY } else { range },
            Bound::Within {
                target: 1.0,
                tolerance: 1.0 - p.range_min,
            },
        );
        m.add(
            format!("tracking_rms[{name}]"),
            rms,
            Bound::AtMost(p.tracking_rms_max),
        );
        if !m.pass() || s.tripped() {
            break;
        }
        s.hold_for(0.2)?;
    }
    monitors(s, &mut m);
    Ok(m)
}

/// Gravity compensation on the gantry: the hold plus the model's gravity torque at the
/// measured posture as feed-forward; each actuated joint's measured torque against the model's.
pub fn gravity_hold(s: &mut Session, p: &GravityHold) -> anyhow::Result<Measurements> {
    let model = s.robot.model().clone();
    let mut data = model::Data::new(&model);
    let n = model.njoints();
    let parts = model::Parts::resolve(&model)?;
    let mut joint = JointCommand {
        q: vec![0.0; n],
        qd: vec![0.0; n],
        tau: vec![0.0; n],
        kp: vec![0.0; n],
        kd: vec![0.0; n],
    };
    let mut q = model.neutral();
    let map = s.robot.map().clone();
    let mut ff = vec![ActuatorCommand::default(); map.len()];
    let mut residual = vec![Stats::default(); n];
    let (settle, window) = (
        (p.settle_s / 1e-3).round() as usize,
        (p.window_s / 1e-3).round() as usize,
    );
    for k in 0..settle + window {
        if s.tripped() {
            break;
        }
        let hold = &s.hold.clone();
        let (r, _) = s.cycle(|r| {
            // the torso upright at the origin (the gantry), the joints as measured
            q[model.q_offset()..].copy_from_slice(&r.joints.q);
            let g = model::generalized_gravity(&model, &mut data, &q);
            let gj = &g.as_slice()[model.v_offset()..];
            joint.tau.copy_from_slice(gj);
            for knee in &parts.knees {
                // the distal joint carries the whole knee (docs/draco3.md, Model)
                joint.tau[knee.distal] = gj[knee.proximal.index()] + gj[knee.distal.index()];
                joint.tau[knee.proximal] = 0.0;
            }
            map.actuator_commands(&joint, &mut ff);
            let cmd = hold.iter().zip(&ff);
            Some(
                cmd.map(|(h, f)| ActuatorCommand { tau: f.tau, ..*h })
                    .collect(),
            )
        })?;
        if k >= settle {
            for (j, st) in residual.iter_mut().enumerate() {
                st.add(r.joints.tau[j] - joint.tau[j]);
            }
        }
    }
    let mut m = Measurements::default();
    let passive: Vec<usize> = parts.knees.iter().map(|k| k.proximal.index()).collect();
    let (worst, value) = residual
        .iter()
        .enumerate()
        .filter(|(j, _)| !passive.contains(j))
        .map(|(j, st)| (j, st.mean().abs()))
        .fold((0, 0.0), |best, x| if x.1 > best.1 { x } else { best });
    m.add(
        format!("gravity_residual_nm[{}]", model.joint_names[worst]),
        value,
        Bound::AtMost(p.residual_max),
    );
    monitors(s, &mut m);
    Ok(m)
}
