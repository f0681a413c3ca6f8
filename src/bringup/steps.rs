//! What each step of a script does and measures (docs/bringup.md, "Steps"). Every step ends
//! with its measurements against its gates; the encoder-continuity monitor of the session is a
//! gate of every step.

use super::gantry_dynamics::GantryDynamics;
use super::ledger::{Ledger, Offsets};
use super::measure::{Measurements, Stats};
use super::robot::Reading;
use super::script::{Arming, Calibration, EstopProof, GravityHold, JointTest, SensorsAtRest};
use super::session::Session;
use crate::checks::Bound;
use hw_bridge::{ActuatorCommand, Mode};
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
        let mode = s.cycle(|_, _| false)?;
        off += f64::from(u8::from(mode == Mode::Off));
    }
    m.add("off_cycles_before_arming_of_10", off, Bound::AtLeast(10.0));
    s.robot.press_estop();
    let mut latency = None;
    for k in 0..=p.latency_cycles_max + 5 {
        let mode = s.cycle(|_, _| false)?;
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
        let mode = s.cycle(|r, cmd| {
            posture_command(r, 0.5, 0.5, &bounds, cmd);
            true
        })?;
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

/// Holds every actuator where the reading `r` has it, at fractions of its gain bounds
/// (into `cmd`).
fn posture_command(
    r: &super::robot::Reading,
    stiffness: f64,
    damping: f64,
    bounds: &[[f64; 2]],
    cmd: &mut [ActuatorCommand],
) {
    for ((c, a), [kp, kd]) in cmd.iter_mut().zip(&r.actuators).zip(bounds) {
        *c = ActuatorCommand {
            q: a.q,
            kp: stiffness * kp,
            kd: damping * kd,
            ..Default::default()
        };
    }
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
        s.cycle(|_, _| false)?;
        w.add(s.reading(), &limits, &names);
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
    let (mut first, mut err) = (s.hold.clone(), f64::INFINITY);
    s.cycle(|r, cmd| {
        posture_command(r, p.stiffness, p.damping, &bounds, cmd);
        err = cmd
            .iter()
            .zip(&r.actuators)
            .map(|(c, a)| (c.q - a.q).abs())
            .fold(0.0, f64::max);
        first.copy_from_slice(cmd);
        true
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
    let mut past = vec![vec![0.0; s.hold.len()]; RATE_WINDOW];
    for k in 0..cycles {
        if s.tripped() {
            break;
        }
        let mode = s.cycle(|_, _| true)?;
        // the reading RATE_WINDOW cycles ago, replaced by this one
        let old = &mut past[k % RATE_WINDOW];
        let now = s.reading().actuators.iter().map(|a| a.q);
        let window = RATE_WINDOW as f64 * 1e-3;
        for (b, a) in old.iter_mut().zip(now) {
            if k >= RATE_WINDOW {
                qd_max = qd_max.max((a - *b).abs() / window);
            }
            *b = a;
        }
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

/// One actuator's sinusoid: the measured against the commanded displacement, the reported
/// against the model's torque, and the hottest winding on the bus.
#[derive(Default)]
struct Track {
    sum_cm: f64,
    sum_cc: f64,
    sum_mm: f64,
    sum_err2: f64,
    sum_torque_err2: f64,
    n: usize,
    measured: Stats,
}

/// The hottest winding seen on the bus and its actuator (ring order).
#[derive(Debug, Clone, Copy, Default)]
struct Hottest {
    celsius: f64,
    actuator: usize,
}

impl Hottest {
    fn watch(&mut self, temperature: &[f64]) {
        for (a, &c) in temperature.iter().enumerate() {
            // NaN (a sensor that reads nothing) counts as the hottest
            if c.is_nan() || c > self.celsius {
                (self.celsius, self.actuator) = (c, a);
            }
        }
    }

    /// Whether the hottest winding is past `max` (or unread).
    fn past(&self, max: f64) -> bool {
        self.celsius.is_nan() || self.celsius > max
    }
}

impl Track {
    fn add(&mut self, commanded: f64, measured: f64, torque_error: f64) {
        self.sum_cm += commanded * measured;
        self.sum_cc += commanded * commanded;
        self.sum_mm += measured * measured;
        self.sum_err2 += (measured - commanded).powi(2);
        self.sum_torque_err2 += torque_error * torque_error;
        self.n += 1;
        self.measured.add(measured);
    }

    /// Correlation of the commanded with the measured excursion (about zero, not the mean:
    /// a joint that does not move scores 0, one that moves the wrong way below 0).
    fn correlation(&self) -> f64 {
        self.sum_cm / (self.sum_cc * self.sum_mm).sqrt().max(1e-300)
    }

    fn rms(sum2: f64, n: usize) -> f64 {
        (sum2 / n as f64).sqrt()
    }
}

/// The joint test's excursion of one actuator, `d(t) = ±A (1 - cos ωt) / 2`, `ω = 2π/T`.
struct Excursion {
    signed_amplitude: f64,
    omega: f64,
}

impl Excursion {
    /// `d`, `ḋ` and `d̈` at `t`.
    fn at(&self, t: f64) -> [f64; 3] {
        let (a, w) = (self.signed_amplitude, self.omega);
        let wt = w * t;
        [
            a * (1.0 - wt.cos()) / 2.0,
            a * w * wt.sin() / 2.0,
            a * w * w * wt.cos() / 2.0,
        ]
    }
}

/// Runs actuator `a`'s excursion `e` from `q0` at the test's gains, watching every winding
/// (`hottest`); returns its track and whether it ended early: it ran off (three amplitudes
/// from its start) or a winding passed the step's limit.
fn excursion(
    s: &mut Session,
    p: &JointTest,
    a: usize,
    e: &Excursion,
    dynamics: &mut GantryDynamics,
    gains: [f64; 2],
    hottest: &mut Hottest,
) -> anyhow::Result<(Track, bool)> {
    let q0 = s.hold[a].q;
    let map = s.robot.map().clone();
    let mut track = Track::default();
    for k in 1..=(p.period_s / s.dt()).round() as usize {
        let [d, dd, ddd] = e.at(k as f64 * s.dt());
        s.cycle(|_, cmd| {
            cmd[a] = ActuatorCommand {
                q: q0 + d,
                qd: dd,
                kp: gains[0],
                kd: gains[1],
                tau: 0.0,
            };
            true
        })?;
        let r = s.reading();
        dynamics.torques(&map, &r.joints.q, Some((a, ddd)));
        let measured = r.actuators[a].q - q0;
        track.add(d, measured, r.actuators[a].tau - dynamics.actuators[a].tau);
        hottest.watch(&r.temperature);
        if measured.abs() > 3.0 * p.amplitude || hottest.past(p.temperature_max_c) {
            return Ok((track, true));
        }
        if s.tripped() {
            break;
        }
    }
    Ok((track, false))
}

/// One actuator at a time, the others held: an excursion of `amplitude` from where it is
/// into its range and back, `d(t) = ±A (1 - cos 2πt/T) / 2` over one period (toward the
/// farther limit, so a joint resting on a stop moves off it), at the test's gains; polarity
/// (the correlation of the measured with the commanded excursion), range (the measured peak
/// to peak over `A`), tracking (RMS error over `A`), torque (RMS of the reported torque
/// minus the model's `M(q) q̈ + g(q)` on the gantry, [`GantryDynamics`]) and the hottest
/// winding on the bus, against their gates. A joint that runs off ends the step at once.
pub fn joint_test(s: &mut Session, p: &JointTest) -> anyhow::Result<Measurements> {
    let mut m = Measurements::default();
    let bounds = gain_bounds(s);
    let names: Vec<String> = s.robot.map().names().to_vec();
    let limits = s.robot.gate().config().limits.clone();
    let mut dynamics = GantryDynamics::new(s.robot.model(), s.robot.map())?;
    let mut hottest = Hottest::default();
    for (a, name) in names.iter().enumerate() {
        let (q0, l) = (s.hold[a].q, limits[a]);
        let (dir, room) = if l.upper - q0 >= q0 - l.lower {
            (1.0, l.upper - q0)
        } else {
            (-1.0, q0 - l.lower)
        };
        m.add(
            format!("room_rad[{name}]"),
            room,
            Bound::AtLeast(p.amplitude),
        );
        if room < p.amplitude {
            break;
        }
        let e = Excursion {
            signed_amplitude: dir * p.amplitude,
            omega: 2.0 * std::f64::consts::PI / p.period_s,
        };
        let gains = [p.stiffness * bounds[a][0], p.damping * bounds[a][1]];
        let (track, ended) = excursion(s, p, a, &e, &mut dynamics, gains, &mut hottest)?;
        if hottest.past(p.temperature_max_c) {
            break;
        }
        joint_verdicts(&mut m, p, name, &track, ended);
        if !m.pass() || s.tripped() {
            break;
        }
        s.hold_for(0.2)?;
    }
    m.add(
        format!("hottest_winding_c[{}]", names[hottest.actuator]),
        hottest.celsius,
        Bound::AtMost(p.temperature_max_c),
    );
    monitors(s, &mut m);
    Ok(m)
}

/// The joint test's gates on one actuator's `track`.
fn joint_verdicts(m: &mut Measurements, p: &JointTest, name: &str, track: &Track, ran_off: bool) {
    let range = (track.measured.max - track.measured.min) / p.amplitude;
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
        Track::rms(track.sum_err2, track.n) / p.amplitude,
        Bound::AtMost(p.tracking_rms_max),
    );
    m.add(
        format!("torque_residual_rms_nm[{name}]"),
        Track::rms(track.sum_torque_err2, track.n),
        Bound::AtMost(p.torque_residual_max_nm),
    );
}

/// Gravity compensation on the gantry: the hold plus the model's gravity torque at the
/// measured posture as feed-forward ([`GantryDynamics`] at rest); each actuated joint's
/// measured torque against the model's.
pub fn gravity_hold(s: &mut Session, p: &GravityHold) -> anyhow::Result<Measurements> {
    let map = s.robot.map().clone();
    let mut dynamics = GantryDynamics::new(s.robot.model(), &map)?;
    let n = s.robot.model().njoints();
    let mut residual = vec![Stats::default(); n];
    let (settle, window) = (
        (p.settle_s / 1e-3).round() as usize,
        (p.window_s / 1e-3).round() as usize,
    );
    for k in 0..settle + window {
        if s.tripped() {
            break;
        }
        s.cycle(|r, cmd| {
            dynamics.torques(&map, &r.joints.q, None);
            for (c, f) in cmd.iter_mut().zip(&dynamics.actuators) {
                c.tau = f.tau;
            }
            true
        })?;
        let r = s.reading();
        if k >= settle {
            for (j, st) in residual.iter_mut().enumerate() {
                st.add(r.joints.tau[j] - dynamics.joint.tau[j]);
            }
        }
    }
    let mut m = Measurements::default();
    let (worst, value) = residual
        .iter()
        .enumerate()
        .filter(|(j, _)| !dynamics.is_passive(*j))
        .map(|(j, st)| (j, st.mean().abs()))
        .fold((0, 0.0), |best, x| if x.1 > best.1 { x } else { best });
    m.add(
        format!(
            "gravity_residual_nm[{}]",
            s.robot.model().joint_names[worst]
        ),
        value,
        Bound::AtMost(p.residual_max),
    );
    monitors(s, &mut m);
    Ok(m)
}
