//! The state machine on a frozen standing state: modes, transitions, safety.

mod common;

use ctrl::config::WbcConfig;
use ctrl::controller::{Breach, Controller, Fault, Mode, Request, StateId};
use model::{draco3, BaseKind};

fn standing() -> (Controller, Vec<f64>, Vec<f64>) {
    standing_with(|_| {})
}

/// The standing state, with the controller's configuration changed by `edit`.
fn standing_with(edit: impl FnOnce(&mut WbcConfig)) -> (Controller, Vec<f64>, Vec<f64>) {
    let m = draco3(&robot_dir(), BaseKind::Floating).unwrap();
    let mut c = WbcConfig::draco3(&robot_dir()).unwrap();
    edit(&mut c);
    let mut q = m.neutral();
    let oq = m.q_offset();
    q[oq..].copy_from_slice(&c.behavior.nominal_posture(&m).unwrap());
    // put the soles on the ground (z = 0)
    let mut d = model::Data::new(&m);
    model::forward_kinematics(&m, &mut d, &q);
    let foot = model::frame_placement(&m, &d, m.frame_id("l_foot_contact").unwrap());
    q[2] = -foot.translation.z;
    let v = vec![0.0; m.nv];
    (Controller::new(m, c).unwrap(), q, v)
}

#[test]
fn idle_sends_no_torque_and_initialize_moves_to_the_nominal_posture() {
    let (mut c, mut q, v) = standing();
    assert_eq!(c.tick(0.0, &q, &v).mode, Mode::Off);
    // start from zero joints
    for x in q[7..].iter_mut() {
        *x = 0.0;
    }
    c.request(Request::Initialize).unwrap();
    let dur = c.wbc().config().behavior.ini_joint_dur;
    let hip = c.wbc().model().joint_id("l_hip_fe").unwrap();
    let mid = c.tick(dur / 2.0, &q, &v).q_des[hip];
    assert!(
        (mid - (-0.785 / 2.0)).abs() < 1e-9,
        "min-jerk midpoint {mid}"
    );
    let end = c.tick(dur + 0.1, &q, &v);
    assert_eq!(end.mode, Mode::JointImpedance);
    assert!((end.q_des[hip] + 0.785).abs() < 1e-12 && end.tau_ff.iter().all(|t| *t == 0.0));
}

#[test]
fn bad_state_sends_the_robot_to_damping() {
    let (mut c, q, v) = standing();
    c.request(Request::Stand).unwrap();
    c.tick(0.0, &q, &v);
    let mut bad = q.clone();
    bad[10] = f64::NAN;
    let cmd = c.tick(0.001, &bad, &v);
    assert_eq!(cmd.mode, Mode::Damping);
    assert!(cmd.tau_ff.iter().all(|t| *t == 0.0));
    assert_eq!(
        (c.state(), c.fault()),
        (StateId::Damping, Some(Fault::NonFinite))
    );
    assert_eq!(c.breach(), None);
    let (mut c2, _, _) = standing();
    let m = c2.wbc().model().clone();
    let knee = m.joint_id("l_knee_fe_jd").unwrap();
    let mut far = q.clone();
    far[m.q_offset() + knee.index()] = 10.0;
    c2.tick(0.0, &far, &v);
    assert_eq!(c2.fault(), Some(Fault::OutOfRange));
    let limit = m.limits[knee];
    let margin = c2.wbc().config().safety.joint_margin;
    assert_eq!(
        c2.breach(),
        Some(Breach::Position {
            joint: knee,
            value: 10.0,
            lower: limit.lower,
            upper: limit.upper,
            margin
        })
    );
    let text = c2.breach().unwrap().named(&m.joint_names).to_string();
    assert!(text.starts_with("l_knee_fe_jd at 10.0000 rad"), "{text}");
}

#[test]
fn a_joint_past_its_rate_bound_is_named() {
    let (mut c, q, mut v) = standing();
    c.request(Request::Stand).unwrap();
    c.tick(0.0, &q, &v);
    let m = c.wbc().model().clone();
    let ankle = m.joint_id("r_ankle_fe").unwrap();
    let bound = c.wbc().config().safety.rate_factor * m.limits[ankle].velocity;
    // just inside the bound: acted on
    v[m.v_offset() + ankle.index()] = -0.999 * bound;
    assert_ne!(c.tick(0.001, &q, &v).mode, Mode::Damping);
    v[m.v_offset() + ankle.index()] = -1.001 * bound;
    assert_eq!(c.tick(0.002, &q, &v).mode, Mode::Damping);
    assert_eq!(
        c.breach(),
        Some(Breach::Rate {
            joint: ankle,
            value: -1.001 * bound,
            bound,
            samples: 1
        })
    );
}

#[test]
fn a_rate_trips_only_after_rate_samples_consecutive_samples() {
    let (mut c, q, mut v) = standing_with(|c| c.safety.rate_samples = 3);
    c.request(Request::Stand).unwrap();
    c.tick(0.0, &q, &v);
    let m = c.wbc().model().clone();
    let ankle = m.joint_id("l_ankle_fe").unwrap().index() + m.v_offset();
    let past = 1.5 * c.wbc().config().safety.rate_factor * m.limits[ankle - m.v_offset()].velocity;
    let mut t = 0.0;
    let mut tick = |c: &mut Controller, rate: f64| {
        t += 0.001;
        v[ankle] = rate;
        c.tick(t, &q, &v).mode
    };
    // two samples past the bound, one below (the run restarts), two past: acted on throughout
    for rate in [past, -past, 0.0, past, past] {
        assert_ne!(tick(&mut c, rate), Mode::Damping, "at {rate}");
    }
    // the third consecutive one trips
    assert_eq!(tick(&mut c, past), Mode::Damping);
    assert!(matches!(c.breach(), Some(Breach::Rate { samples: 3, .. })));
}

#[test]
fn standup_balance_and_one_leg_sequence() {
    let (mut c, q, v) = standing();
    c.request(Request::Stand).unwrap();
    let dt = c.wbc().config().dt;
    let mut t = 0.0;
    let first = c.tick(t, &q, &v).clone();
    assert_eq!(first.mode, Mode::JointImpedance);
    assert!(
        first.tau_ff.iter().all(|x| x.abs() < 1e-9),
        "first tick is smoothed to zero torque"
    );
    for p in model::description::KNEES.map(|k| k.proximal) {
        assert_eq!(first.tau_ff[c.wbc().model().joint_id(p).unwrap()], 0.0);
    }
    let mut seen = vec![c.state()];
    let mut step = |c: &mut Controller, t: &mut f64, until: f64| {
        while *t < until {
            *t += dt;
            let cmd = c.tick(*t, &q, &v).clone();
            assert_eq!(
                cmd.mode,
                Mode::JointImpedance,
                "state {:?} at {t}",
                c.state()
            );
            assert!(cmd.tau_ff.iter().chain(&cmd.q_des).all(|x| x.is_finite()));
            if seen.last() != Some(&c.state()) {
                seen.push(c.state());
            }
        }
    };
    step(&mut c, &mut t, 1.5);
    assert_eq!(c.state(), StateId::Balance);
    // the knee actuator carries a real load when standing
    let jd = c.wbc().model().joint_id("l_knee_fe_jd").unwrap();
    assert!(
        c.command().tau_ff[jd].abs() > 1.0,
        "knee torque {}",
        c.command().tau_ff[jd]
    );
    c.request(Request::OneLeg {
        swing: model::description::Side::Right,
        height: 0.05,
        duration: 0.5,
    })
    .unwrap();
    step(&mut c, &mut t, 12.0);
    use StateId::*;
    assert_eq!(
        seen,
        vec![
            Standup,
            Balance,
            MoveComToFoot,
            ContactTransitionEnd,
            LiftFoot,
            HoldFoot,
            LandFoot,
            ContactTransitionStart,
            MoveComToCenter,
            Balance
        ]
    );
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}

#[test]
fn state_ids_and_modes_round_trip_through_their_wire_values() {
    use ctrl::controller::{Mode, StateId};
    for (i, s) in StateId::ALL.into_iter().enumerate() {
        assert_eq!(s.id() as usize, i, "{s:?}");
        assert_eq!(StateId::try_from(s.id() as i32), Ok(s));
    }
    let e = StateId::try_from(StateId::ALL.len() as i32).unwrap_err();
    assert_eq!(e.value, StateId::ALL.len() as i64);
    for m in [Mode::Off, Mode::Damping, Mode::JointImpedance] {
        assert_eq!(Mode::try_from(i8::from(m)), Ok(m));
    }
    assert!(Mode::try_from(3).is_err());
    assert!(Mode::try_from(-1).is_err());
}

#[test]
fn a_request_the_state_does_not_admit_is_refused_with_what_to_do() {
    let (mut c, q, v) = standing();
    c.tick(0.0, &q, &v);
    let one_leg = Request::OneLeg {
        swing: model::description::Side::Right,
        height: 0.1,
        duration: 1.0,
    };
    let e = c.request(one_leg).unwrap_err();
    assert_eq!((e.request, e.state), ("one-leg", StateId::Idle));
    assert!(e.to_string().contains("send balance first"), "{e}");
    assert_eq!(c.state(), StateId::Idle, "a refusal changes nothing");
    let e = c.request(Request::Balance).unwrap_err();
    assert!(e.to_string().contains("initialize, then stand"), "{e}");
    c.request(Request::Initialize).unwrap();
    assert_eq!(c.state(), StateId::Initialize);
}

/// A hand reach on the frozen state: a target that is not a point is refused with what to do;
/// an admitted one of 1 s is still under way 3 s later, its reference waiting for a hand (and
/// a base) that does not follow, never more than 5 cm ahead of the hand; a stop turns it back
/// from where it waited (the closed-loop return to Balance is `reach_in_process`).
#[test]
fn a_reach_waits_for_its_hand_and_a_stop_brings_it_back_to_balance() {
    let (mut c, q, v) = standing();
    c.request(Request::Stand).unwrap();
    let dt = c.wbc().config().dt;
    let mut t = 0.0;
    let run = |c: &mut Controller, t: &mut f64, until: f64| {
        while *t < until {
            *t += dt;
            let mode = c.tick(*t, &q, &v).mode;
            assert_eq!(mode, Mode::JointImpedance, "{:?} at {t}", c.state());
        }
    };
    run(&mut c, &mut t, 1.5);
    assert_eq!(c.state(), StateId::Balance);
    let hand = model::description::Side::Left;
    let reach = |target| Request::Reach {
        hand,
        target,
        duration: 1.0,
    };
    let e = c.request(reach([0.4, f64::NAN, 0.9])).unwrap_err();
    assert!(e.to_string().contains("finite"), "{e}");
    assert_eq!(c.state(), StateId::Balance);
    c.request(reach([0.4, 0.3, 0.9])).unwrap();
    run(&mut c, &mut t, 4.0);
    // the frozen hand never follows: the reference waits within the lead of it
    let w = c.wbc();
    let task = &w.tasks().hand_pos[hand.index()];
    let at = w.data().o_m_f[task.frame].translation;
    let lead = (task.pos_des - at).norm();
    assert_eq!(c.state(), StateId::HandReach, "the reach waits");
    assert!(lead <= 0.05 + 1e-3, "reference {lead} m ahead");
    assert!(w.weight(ctrl::wbc::TaskId::LHandPos)[0] > 0.0);
    c.request(Request::Stop).unwrap();
    assert_eq!(c.state(), StateId::HandReturn);
    run(&mut c, &mut t, 4.5);
    let back = c.wbc().tasks().hand_pos[hand.index()].pos_des;
    assert!(
        (back - at).norm() <= lead + 1e-9,
        "the return starts where it waited"
    );
    c.request(Request::Damp).unwrap();
    assert_eq!(c.state(), StateId::Damping);
}

/// A capture step moved before its lift-off takes over at once (docs/draco3.md "Push recovery
/// by stepping"): the swing curve ends at the moved footstep, not the first one; a plan that
/// lifts the other sole meanwhile waits for the touchdown.
#[test]
fn a_capture_step_moved_while_its_sole_unloads_lands_where_it_was_moved() {
    use planner::{Footstep, PlanStart, Side, SolePose};
    let (mut c, q, v) = standing();
    c.request(Request::Stand).unwrap();
    let dt = c.wbc().config().dt;
    let mut t = 0.0;
    // ticks until `done` or `within` seconds have passed
    let run = |c: &mut Controller, t: &mut f64, within: f64, done: &dyn Fn(&Controller) -> bool| {
        let end = *t + within;
        while !done(c) && *t < end - 1e-9 {
            *t += dt;
            c.tick(*t, &q, &v);
        }
    };
    run(&mut c, &mut t, 5.0, &|c| c.state() == StateId::Balance);
    let soles = [0, 1].map(|k| c.wbc().tasks().foot_pos[k].pos_des);
    let feet = soles.map(|p| SolePose::flat(p, 0.0));
    let cfg = c.wbc().config().walking;
    let plan = |side: Side, dx: f64| {
        let k = side.index();
        let mut pose = feet[k];
        pose.position.x += dx;
        let com = (soles[0] + soles[1]) / 2.0 + nalgebra::Vector3::new(0.0, 0.0, 0.7);
        let start = PlanStart {
            com,
            dcm: com,
            dcm_vel: nalgebra::Vector3::zeros(),
            feet,
            transfer: 0.3,
            dz_vrp: 0.7,
        };
        planner::plan(&cfg, &start, &[Footstep { pose, side }])
    };
    c.set_plan(&plan(Side::Right, 0.10), t);
    run(&mut c, &mut t, 5.0, &|c| {
        c.state() == StateId::ContactTransitionEnd
    });
    assert_eq!(c.state(), StateId::ContactTransitionEnd);
    // moved while its sole unloads: the lift-off 0.1 s from now, as the planner's retarget
    // keeps it
    let moved = plan(Side::Right, 0.25);
    let lift_off = moved.steps[0].t_liftoff;
    c.set_plan(&moved, t - (lift_off - 0.1));
    run(&mut c, &mut t, 5.0, &|c| c.state() == StateId::Swing);
    // the swing curve's end, a tick before the planned touchdown
    run(&mut c, &mut t, cfg.t_ss - dt, &|c| {
        c.state() != StateId::Swing
    });
    assert_eq!(c.state(), StateId::Swing);
    let landed = c.wbc().tasks().foot_pos[1].pos_des;
    assert!(
        (landed.x - (soles[1].x + 0.25)).abs() < 1e-3,
        "the sole landed at x = {}, not {}",
        landed.x,
        soles[1].x + 0.25
    );
    // a plan lifting the left sole while the right unloads waits: the right sole swings
    run(&mut c, &mut t, 5.0, &|c| c.state() == StateId::Balance);
    c.set_plan(&plan(Side::Right, 0.25), t);
    run(&mut c, &mut t, 5.0, &|c| {
        c.state() == StateId::ContactTransitionEnd
    });
    c.set_plan(&plan(Side::Left, 0.1), t);
    run(&mut c, &mut t, 5.0, &|c| c.state() == StateId::Swing);
    let soles_now = |c: &Controller| [0, 1].map(|k| c.wbc().tasks().foot_pos[k].pos_des);
    let swing_start = soles_now(&c);
    run(&mut c, &mut t, cfg.t_ss - dt, &|c| {
        c.state() != StateId::Swing
    });
    assert_eq!(c.state(), StateId::Swing);
    let now = soles_now(&c);
    assert!(
        (now[0] - swing_start[0]).norm() < 1e-9,
        "the left sole stayed"
    );
    assert!(
        (now[1] - swing_start[1]).norm() > 0.2,
        "the right sole swung"
    );
}

#[test]
fn a_rate_gate_of_zero_samples_is_refused_at_load() {
    let text = std::fs::read_to_string(robot_dir().wbc_toml()).unwrap();
    assert!(WbcConfig::parse(&text, "wbc.toml").is_ok());
    let zero = text.replace("rate_samples = 1", "rate_samples = 0");
    assert_ne!(zero, text);
    let e = WbcConfig::parse(&zero, "wbc.toml").unwrap_err().to_string();
    assert!(e.contains("rate_samples"), "{e}");
}

#[test]
fn a_negative_contact_follow_time_is_refused_at_load() {
    let text = std::fs::read_to_string(robot_dir().wbc_toml()).unwrap();
    let negative = text.replace("contact_follow_time = 0.2", "contact_follow_time = -0.2");
    assert_ne!(negative, text);
    let e = WbcConfig::parse(&negative, "wbc.toml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("contact_follow_time"), "{e}");
}
