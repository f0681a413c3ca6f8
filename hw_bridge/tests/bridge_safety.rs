//! The bridge's safety through the whole EtherCAT path (master, process data, software boards
//! whose firmware applies what it is told): unarmed means no torque, clamps and refusals are
//! counted, the watchdog, e-stop from the Medulla, and a board dropping off the ring.

use hw_bridge::bridge::Bridge;
use hw_bridge::master::{Link, Master};
use hw_bridge::ring::Ring;
use hw_bridge::transport::SharedRing;
use hw_bridge::{ActuatorState, Board, BusConfig, JointCommand, Mode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// What each actuator board reports (its own side) and its damping parameter.
const Q: f64 = 0.1;
const QD: f64 = 1.0;
const D: f64 = 2.0;

struct Rig {
    m: Master,
    br: Bridge,
    ring: SharedRing,
    /// Torque each actuator board applied in the last exchange (ring order of actuators).
    applied: Arc<Mutex<Vec<f64>>>,
    estop: Arc<AtomicBool>,
    k: u64,
}

impl Rig {
    fn new(arm: bool) -> Self {
        let bus = BusConfig::load(robot_dir().ethercat_toml()).unwrap();
        let model = model::draco3(&robot_dir(), model::BaseKind::Floating).unwrap();
        let br = Bridge::new(&bus, &model, 20.0).unwrap();
        let io = br.io.clone();
        let limits = br.map.limits(&model);
        let ring = Arc::new(Mutex::new(hw_bridge::softbus::ring(&bus, &io)));
        let applied = Arc::new(Mutex::new(vec![f64::NAN; br.map.len()]));
        let estop = Arc::new(AtomicBool::new(false));
        let (ap, es) = (applied.clone(), estop.clone());
        let fw = Box::new(move |ring: &mut Ring| {
            let mut a = 0;
            let mut ap = ap.lock().unwrap();
            for (i, d) in ring.devices.iter_mut().enumerate() {
                match io.boards[i] {
                    Board::Joint(_) | Board::RollingKnee(..) => {
                        let s = ActuatorState {
                            q: Q,
                            qd: QD,
                            tau: 0.0,
                        };
                        let o = io.actuator_outputs(d.outputs());
                        ap[a] = hw_bridge::softbus::board_torque(&o, &s, limits[a].effort, D);
                        let v = hw_bridge::io::ActuatorInputs {
                            state: s,
                            ..Default::default()
                        };
                        io.put_actuator_inputs(d.inputs_mut(), &v);
                        a += 1;
                    }
                    Board::Medulla => {
                        let v = hw_bridge::io::MedullaInputs {
                            status_word: 1,
                            estop: es.load(Ordering::Relaxed),
                            bus_voltage: 48.0,
                        };
                        io.put_medulla_inputs(d.inputs_mut(), &v);
                    }
                    Board::Sensillum => {}
                }
            }
        });
        let m = Master::bring_up(
            Link::InProcess(ring.clone(), fw),
            &bus.names(),
            &bus.load_params().unwrap(),
        )
        .unwrap();
        let mut br = br;
        if arm {
            br.gate.arm(0.0);
        }
        Rig {
            m,
            br,
            ring,
            applied,
            estop,
            k: 0,
        }
    }

    fn now(&self) -> f64 {
        self.k as f64 * 1e-3
    }

    /// One bridge cycle as the hw node runs it; returns the decided mode.
    fn cycle(&mut self) -> Mode {
        let now = self.now();
        let (br, m) = (&mut self.br, &mut self.m);
        m.with_io(|i, _, o| br.write(i, o));
        let healthy = m.cycle().map(|r| r.healthy(27)).unwrap_or(false);
        m.with_io(|i, inp, _| br.read(i, inp));
        br.after_read(now);
        self.k += 1;
        br.decide(now, healthy)
    }

    fn applied(&self) -> Vec<f64> {
        self.applied.lock().unwrap().clone()
    }
}

/// Every joint at `q`, or at the middle of its range (`None`).
fn command(q: Option<f64>) -> JointCommand {
    let model = model::draco3(&robot_dir(), model::BaseKind::Floating).unwrap();
    let mid: Vec<f64> = model
        .limits
        .iter()
        .map(|l| 0.5 * (l.lower + l.upper))
        .collect();
    JointCommand {
        q: q.map_or(mid, |q| vec![q; 27]),
        qd: vec![0.0; 27],
        tau: vec![0.5; 27],
        kp: vec![40.0; 27],
        kd: vec![1.0; 27],
    }
}

/// What a board applies for `c` once the gains are in: τ_ff + kp (q* − q) + kd (0 − q̇) on
/// its side (knee: q* = 2 q_jd*, τ_ff / 2, gains / 4), within its effort limit.
fn expected(rig: &Rig, c: &JointCommand) -> Vec<f64> {
    let mut a = vec![hw_bridge::ActuatorCommand::default(); rig.br.map.len()];
    rig.br.map.actuator_commands(c, &mut a);
    let model = model::draco3(&robot_dir(), model::BaseKind::Floating).unwrap();
    let lim = rig.br.map.limits(&model);
    a.iter()
        .zip(&lim)
        .map(|(x, l)| (x.tau + x.kp * (x.q - Q) - x.kd * QD).clamp(-l.effort, l.effort))
        .collect()
}

fn close(a: &[f64], b: &[f64]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-4)
}

#[test]
fn unarmed_bridge_gives_no_torque_whatever_is_commanded() {
    let mut r = Rig::new(false);
    for _ in 0..50 {
        assert!(r.br.command(r.now(), &command(None)));
        assert_eq!(r.cycle(), Mode::Off);
    }
    assert!(r.applied().iter().all(|t| *t == 0.0), "{:?}", r.applied());
}

#[test]
fn commands_are_clamped_or_refused_and_counted() {
    let mut r = Rig::new(true);
    let c = command(None);
    for _ in 0..1100 {
        r.br.command(r.now(), &c);
        assert_eq!(r.cycle(), Mode::Running);
    }
    r.cycle(); // the exchange that carries the last decision
    assert!(
        close(&r.applied(), &expected(&r, &c)),
        "{:?}\n{:?}",
        r.applied(),
        expected(&r, &c)
    );
    assert_eq!(r.br.gate.stats().clamped, 0);

    // far outside every joint's range: clamped to the limit, counted
    let mut far = command(Some(50.0));
    far.tau = vec![1e4; 27];
    r.br.command(r.now(), &far);
    r.cycle();
    r.cycle();
    assert_eq!(r.br.gate.stats().clamped, 1);
    let model = model::draco3(&robot_dir(), model::BaseKind::Floating).unwrap();
    let lim = r.br.map.limits(&model);
    let mut a = vec![hw_bridge::ActuatorCommand::default(); lim.len()];
    r.br.map.actuator_commands(&far, &mut a);
    for (i, (t, l)) in r.applied().iter().zip(&lim).enumerate() {
        let want = (l.effort + a[i].kp * (l.upper - Q) - a[i].kd * QD).clamp(-l.effort, l.effort);
        assert!((t - want).abs() < 1e-3, "actuator {i}: {t} vs {want}");
    }

    // NaN anywhere: refused whole, counted, the last good command stays
    let mut bad = command(None);
    bad.kd[5] = f64::NAN;
    assert!(!r.br.command(r.now(), &bad));
    assert_eq!(r.br.gate.stats().refused, 1);
}

#[test]
fn silence_trips_the_watchdog_within_5_ms_and_estop_damps_in_one_cycle() {
    let mut r = Rig::new(true);
    let c = command(None);
    for _ in 0..200 {
        r.br.command(r.now(), &c);
        r.cycle();
    }
    let t_last = r.now() - 1e-3;
    // the controller stops
    let mut k = 0;
    while r.cycle() == Mode::Running {
        k += 1;
        assert!(k < 100, "watchdog never tripped");
    }
    let t_trip = r.now() - 1e-3;
    assert!(
        t_trip - t_last <= 0.005 + 1e-3 + 1e-9,
        "{} s",
        t_trip - t_last
    );
    assert_eq!(r.br.gate.stats().watchdog_trips, 1);
    r.cycle();
    assert!(
        r.applied().iter().all(|t| (t + D * QD).abs() < 1e-6),
        "{:?}",
        r.applied()
    );

    // e-stop on the Medulla: damping from the cycle that reads it, off after 2 s
    let mut r = Rig::new(true);
    for _ in 0..50 {
        r.br.command(r.now(), &c);
        r.cycle();
    }
    r.estop.store(true, Ordering::Relaxed);
    r.br.command(r.now(), &c);
    assert_eq!(
        r.cycle(),
        Mode::Damping,
        "the first cycle that reads the e-stop"
    );
    assert_eq!(r.br.gate.stats().estops, 1);
    r.cycle();
    assert!(r.applied().iter().all(|t| (t + D * QD).abs() < 1e-6));
    for _ in 0..2001 {
        r.br.command(r.now(), &c);
        r.cycle();
    }
    assert_eq!(r.cycle(), Mode::Off);
    r.cycle();
    assert!(r.applied().iter().all(|t| *t == 0.0));
}

#[test]
fn a_board_dropping_off_the_ring_is_a_fault_and_the_others_hold_damping() {
    let mut r = Rig::new(true);
    let c = command(None);
    for _ in 0..100 {
        r.br.command(r.now(), &c);
        assert_eq!(r.cycle(), Mode::Running);
    }
    let gone = 7; // R_Hip_AA
    r.ring.lock().unwrap().set_plugged(gone, false);
    r.applied.lock().unwrap().fill(f64::NAN);
    r.br.command(r.now(), &c);
    assert_eq!(r.cycle(), Mode::Fault, "detected in the cycle it happens");
    assert_eq!(r.br.gate.stats().faults, 1);
    assert_eq!(
        r.m.absent(),
        vec!["R_Hip_AA".to_string()],
        "the lost board is named"
    );
    for _ in 0..20 {
        r.br.command(r.now(), &c);
        assert_eq!(r.cycle(), Mode::Fault, "latched until re-armed");
    }
    let ap = r.applied();
    for (a, t) in ap.iter().enumerate() {
        if a == gone {
            continue; // its outputs no longer reach it
        }
        assert!((t + D * QD).abs() < 1e-6, "actuator {a}: {t}");
    }
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}
