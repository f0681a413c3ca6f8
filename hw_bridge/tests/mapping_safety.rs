//! Golden tests of the actuation mapping (both directions, knee and transmissions) against the
//! lab's conventions and firmware limits (docs/draco3.md, Model), and of the safety gate.

use hw_bridge::{
    ActuationMap, ActuatorCommand, ActuatorState, BusConfig, JointCommand, JointState, Mode,
    SafetyConfig, SafetyGate,
};
use model::{BaseKind, Model};

fn setup() -> (BusConfig, Model, ActuationMap) {
    let bus = BusConfig::load(robot_dir().ethercat_toml()).unwrap();
    let model = model::draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let map = ActuationMap::new(&bus, &model).unwrap();
    (bus, model, map)
}

fn zero_command(model: &Model) -> JointCommand {
    JointCommand::zeros(model.joint_names.len())
}

fn j(model: &Model, name: &str) -> model::JointId {
    model.joint_id(name).unwrap()
}

fn a(map: &ActuationMap, name: &str) -> usize {
    map.names().iter().position(|n| n == name).unwrap()
}

#[test]
fn ring_has_27_subdevices_and_25_actuators_in_order() {
    let (bus, _, map) = setup();
    assert_eq!(bus.subdevice.len(), 27);
    assert_eq!(map.len(), 25);
    let names: Vec<&str> = bus.subdevice.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names[0], "L_Hip_IE");
    assert_eq!(&names[24..], ["Neck_Pitch", "Medulla", "Sensillum"]);
}

#[test]
fn knee_limits_equal_the_firmware_values() {
    // the lab's L_Knee_FE.params: effort 81.7 N m, velocity 26.7 rad/s, range [-0.175, 3.054]
    let (_, model, map) = setup();
    let l = map.limits(&model)[a(&map, "L_Knee_FE")];
    assert!((l.effort - 81.7).abs() < 1e-9, "{l:?}");
    assert!((l.velocity - 26.7).abs() < 1e-9, "{l:?}");
    assert!(
        (l.lower + 0.175).abs() < 1e-3 && (l.upper - 3.054).abs() < 1e-3,
        "{l:?}"
    );
    let hip = map.limits(&model)[a(&map, "L_Hip_FE")];
    assert!((hip.effort - 59.6).abs() < 1e-9, "{hip:?}");
}

#[test]
fn knee_in_and_out_follow_the_lab_nodelet() {
    let (_, model, map) = setup();
    let (jp, jd, k) = (
        j(&model, "l_knee_fe_jp"),
        j(&model, "l_knee_fe_jd"),
        a(&map, "L_Knee_FE"),
    );
    let hip = (j(&model, "l_hip_fe"), a(&map, "L_Hip_FE"));
    let mut act = vec![ActuatorState::default(); 25];
    act[k] = ActuatorState {
        q: 1.2,
        qd: -0.8,
        tau: 30.0,
    };
    act[hip.1] = ActuatorState {
        q: -0.4,
        qd: 0.3,
        tau: -12.0,
    };
    let mut js = JointState {
        q: vec![],
        qd: vec![],
        tau: vec![],
    };
    map.joint_state(&act, &mut js);
    assert_eq!((js.q[jp], js.q[jd]), (0.6, 0.6));
    assert_eq!((js.qd[jp], js.qd[jd]), (-0.4, -0.4));
    assert_eq!((js.tau[jp], js.tau[jd]), (0.0, 60.0));
    assert_eq!(
        (js.q[hip.0], js.qd[hip.0], js.tau[hip.0]),
        (-0.4, 0.3, -12.0)
    );

    let mut c = zero_command(&model);
    (c.q[jd], c.qd[jd], c.tau[jd], c.kp[jd], c.kd[jd]) = (0.7, 0.5, 40.0, 100.0, 8.0);
    c.q[jp] = 0.7;
    let mut out = vec![ActuatorCommand::default(); 25];
    map.actuator_commands(&c, &mut out);
    assert_eq!(
        out[k],
        ActuatorCommand {
            q: 1.4,
            qd: 1.0,
            tau: 20.0,
            kp: 25.0,
            kd: 2.0
        }
    );
    // same joint torque: kp_knee (q_knee* - q_knee) = tau_jd / 2 for kp_jd (q_jd* - q_jd)
    let (q_knee, q_jd) = (1.2, 0.6);
    let tau_knee = out[k].kp * (out[k].q - q_knee);
    let tau_jd = c.kp[jd] * (c.q[jd] - q_jd);
    assert!((tau_knee - tau_jd / 2.0).abs() < 1e-12);
}

#[test]
fn a_motor_side_transmission_scales_both_ways() {
    let (mut bus, model, _) = setup();
    let s = bus
        .subdevice
        .iter_mut()
        .find(|s| s.name == "L_Hip_FE")
        .unwrap();
    s.motor_ratio = Some(2.5);
    let map = ActuationMap::new(&bus, &model).unwrap();
    let (jh, ah) = (j(&model, "l_hip_fe"), a(&map, "L_Hip_FE"));
    let mut act = vec![ActuatorState::default(); 25];
    act[ah] = ActuatorState {
        q: 1.0,
        qd: 2.0,
        tau: 4.0,
    };
    let mut js = JointState {
        q: vec![],
        qd: vec![],
        tau: vec![],
    };
    map.joint_state(&act, &mut js);
    assert_eq!((js.q[jh], js.qd[jh], js.tau[jh]), (0.4, 0.8, 10.0));
    let mut c = zero_command(&model);
    (c.q[jh], c.qd[jh], c.tau[jh], c.kp[jh], c.kd[jh]) = (0.4, 0.8, 10.0, 50.0, 5.0);
    let mut out = vec![ActuatorCommand::default(); 25];
    map.actuator_commands(&c, &mut out);
    assert_eq!(
        out[ah],
        ActuatorCommand {
            q: 1.0,
            qd: 2.0,
            tau: 4.0,
            kp: 8.0,
            kd: 0.8
        }
    );
    // the motor-side impedance gives the same joint torque
    let tau_m = out[ah].kp * (out[ah].q - 0.9);
    assert!((tau_m * 2.5 - c.kp[jh] * (c.q[jh] - 0.9 / 2.5)).abs() < 1e-12);
    let l = map.limits(&model)[ah];
    assert!((l.effort - 59.6 / 2.5).abs() < 1e-9);
}

#[test]
fn bad_bus_descriptions_are_refused() {
    let (mut bus, model, _) = setup();
    bus.subdevice[1].joint = Some("l_hip_ie".into());
    let e = ActuationMap::new(&bus, &model).unwrap_err().to_string();
    assert!(e.contains("driven twice"), "{e}");
    let (mut bus, _, _) = setup();
    bus.subdevice[0].joint = Some("no_such_joint".into());
    assert!(ActuationMap::new(&bus, &model).is_err());
}

fn gate() -> (SafetyGate, usize) {
    let (bus, model, map) = setup();
    let g = SafetyGate::new(SafetyConfig::new(&bus, &map, map.limits(&model)));
    (g, map.len())
}

fn cmd(n: usize, tau: f64) -> Vec<ActuatorCommand> {
    vec![
        ActuatorCommand {
            q: 0.1,
            qd: 0.0,
            tau,
            kp: 50.0,
            kd: 2.0
        };
        n
    ]
}

#[test]
fn unarmed_gives_zero_torque() {
    let (mut g, n) = gate();
    assert!(g.command(0.0, &cmd(n, 5.0)));
    let mut out = vec![
        ActuatorCommand {
            tau: 9.0,
            ..Default::default()
        };
        n
    ];
    let st = vec![ActuatorState::default(); n];
    assert_eq!(g.output(0.0005, &st, &mut out), Mode::Off);
    assert!(out.iter().all(|o| *o == ActuatorCommand::default()));
}

#[test]
fn nan_is_refused_and_out_of_limit_clamped_and_gains_ramp_in() {
    let (mut g, n) = gate();
    let st = vec![ActuatorState::default(); n];
    let mut out = vec![ActuatorCommand::default(); n];
    g.arm(0.0);
    let mut bad = cmd(n, 1.0);
    bad[3].tau = f64::NAN;
    assert!(!g.command(0.001, &bad));
    assert_eq!(g.stats().refused, 1);
    assert!(!g.command(0.001, &cmd(n - 1, 1.0)), "wrong length");
    let mut big = cmd(n, 1000.0);
    big[0].q = 50.0;
    assert!(g.command(0.5, &big));
    assert_eq!(g.stats().clamped, 1);
    assert_eq!(g.output(0.5, &st, &mut out), Mode::Running);
    // half-way through the 1 s ramp: half the gains and the feed-forward
    assert!((out[0].kp - 25.0).abs() < 1e-12 && (out[0].kd - 1.0).abs() < 1e-12);
    assert!(
        (out[0].tau - 0.5 * 44.0).abs() < 1e-9,
        "L_Hip_IE effort 44: {:?}",
        out[0]
    );
    assert!(out[0].q <= 0.873 + 1e-9);
}

#[test]
fn watchdog_trips_within_5_ms() {
    let (mut g, n) = gate();
    let st = vec![
        ActuatorState {
            q: 0.2,
            qd: 1.0,
            tau: 0.0
        };
        n
    ];
    let mut out = vec![ActuatorCommand::default(); n];
    g.arm(0.0);
    let mut t = 0.0;
    let mut tripped_at = None;
    for k in 0..20 {
        t = k as f64 * 1e-3;
        if k <= 10 {
            assert!(g.command(t, &cmd(n, 1.0)));
        }
        if g.output(t, &st, &mut out) == Mode::Damping && tripped_at.is_none() {
            tripped_at = Some(t);
        }
    }
    let dt = tripped_at.expect("watchdog never tripped") - 0.010;
    assert!(
        dt > 0.0 && dt <= 0.005 + 1.5e-3,
        "tripped {dt} s after the last command (t {t})"
    );
    assert_eq!(g.stats().watchdog_trips, 1);
    // the age it tripped on: the last answered sample's, at the first cycle past 5 ms
    assert_eq!(g.stats().watchdog_age_us, (dt * 1e6).round() as u64);
    assert!(out
        .iter()
        .all(|o| o.kp == 0.0 && o.tau == 0.0 && o.kd > 0.0));
}

#[test]
fn estop_damps_in_one_cycle_then_turns_off_and_bus_faults_damp() {
    let (mut g, n) = gate();
    let st = vec![ActuatorState::default(); n];
    let mut out = vec![ActuatorCommand::default(); n];
    g.arm(0.0);
    assert!(g.command(1.0, &cmd(n, 1.0)));
    assert_eq!(g.output(1.0, &st, &mut out), Mode::Running);
    g.estop(1.0005);
    assert!(g.command(1.001, &cmd(n, 1.0)));
    assert_eq!(g.output(1.001, &st, &mut out), Mode::Damping);
    assert_eq!(g.output(3.1, &st, &mut out), Mode::Off);
    assert!(out.iter().all(|o| *o == ActuatorCommand::default()));
    g.arm(4.0);
    g.bus_fault();
    assert!(g.command(4.0, &cmd(n, 1.0)));
    assert_eq!(g.output(4.0, &st, &mut out), Mode::Fault);
    assert!(out.iter().all(|o| o.tau == 0.0 && o.kp == 0.0));
    assert_eq!(g.stats().faults, 1);
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}

#[test]
fn gains_above_the_actuators_bounds_are_clamped() {
    let (mut g, n) = gate();
    let bounds = g.config().gains.clone();
    // L_Hip_IE: 44 N m of effort; bounds from ethercat.toml's [gain_bounds]
    // (full effort at 0.05 rad and at 1 rad/s)
    assert!(
        (bounds[0].kp_max - 44.0 / 0.05).abs() < 1e-9,
        "{:?}",
        bounds[0]
    );
    assert!((bounds[0].kd_max - 44.0).abs() < 1e-9, "{:?}", bounds[0]);
    let st = vec![ActuatorState::default(); n];
    let mut out = vec![ActuatorCommand::default(); n];
    g.arm(0.0);
    let mut c = cmd(n, 0.0);
    c[0].kp = 1e6;
    c[1].kd = 1e6;
    assert!(g.command(2.0, &c));
    assert_eq!(g.stats().clamped, 1);
    assert_eq!(g.output(2.0, &st, &mut out), Mode::Running);
    assert_eq!(out[0].kp, bounds[0].kp_max);
    assert_eq!(out[1].kd, bounds[1].kd_max);
    assert_eq!(out[2].kp, 50.0, "a gain inside its bound passes");
}

#[test]
fn a_watchdog_trip_holds_until_re_armed_then_ramps_from_the_measured_posture() {
    let (mut g, n) = gate();
    let mut st = vec![ActuatorState::default(); n];
    let mut out = vec![ActuatorCommand::default(); n];
    g.arm(0.0);
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        assert!(g.command(t, &cmd(n, 1.0)));
        assert_eq!(g.output(t, &st, &mut out), Mode::Running);
    }
    // the commands stop for 10 ms, then come back fresh
    assert_eq!(g.output(1.510, &st, &mut out), Mode::Damping);
    assert_eq!(g.stats().watchdog_trips, 1);
    for k in 1511..2000 {
        let t = k as f64 * 1e-3;
        assert!(g.command(t, &cmd(n, 1.0)));
        assert_eq!(g.output(t, &st, &mut out), Mode::Damping, "t {t}");
        assert!(out.iter().all(|o| o.kp == 0.0 && o.tau == 0.0));
    }
    assert_eq!(g.stats().watchdog_trips, 1, "one trip, held");
    // re-armed where the joints now are (0.3 rad); the command asks for 0.1 rad
    for s in st.iter_mut() {
        s.q = 0.3;
    }
    assert!(g.arm(2.0));
    assert!(
        !g.arm(2.0005),
        "arming again changes nothing while it waits or runs"
    );
    assert!(g.command(2.0, &cmd(n, 1.0)));
    assert_eq!(g.output(2.0, &st, &mut out), Mode::Running);
    assert!(
        (out[0].q - 0.3).abs() < 1e-12 && out[0].kp == 0.0,
        "{:?}",
        out[0]
    );
    assert!(g.command(2.5, &cmd(n, 1.0)));
    assert_eq!(g.output(2.5, &st, &mut out), Mode::Running);
    // half-way: q* = 0.3 + 0.5 (0.1 - 0.3), half the gains
    assert!((out[0].q - 0.2).abs() < 1e-12 && (out[0].kp - 25.0).abs() < 1e-12);
    assert!(!g.arm(2.6), "arming while running keeps the gains");
}

#[test]
fn a_joint_command_built_from_actuator_commands_maps_back_onto_them() {
    let (_bus, model, map) = setup();
    let act: Vec<ActuatorCommand> = (0..map.len())
        .map(|a| {
            let x = a as f64 + 1.0;
            ActuatorCommand {
                q: 0.01 * x,
                qd: -0.02 * x,
                tau: 0.3 * x,
                kp: 10.0 * x,
                kd: 0.5 * x,
            }
        })
        .collect();
    let mut joint = zero_command(&model);
    map.joint_command(&act, &mut joint);
    let mut back = vec![ActuatorCommand::default(); map.len()];
    map.actuator_commands(&joint, &mut back);
    for (a, (b, c)) in back.iter().zip(&act).enumerate() {
        let d = [
            b.q - c.q,
            b.qd - c.qd,
            b.tau - c.tau,
            b.kp - c.kp,
            b.kd - c.kd,
        ];
        assert!(
            d.iter().all(|e| e.abs() < 1e-12),
            "actuator {a}: {b:?} vs {c:?}"
        );
    }
}
