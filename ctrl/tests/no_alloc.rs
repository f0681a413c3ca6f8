//! A control tick (model terms, tasks, condensed QP, the limits' bounded QP, eq. 9 torques,
//! integrator) allocates
//! nothing once the controller is built (per-thread counting allocator).

mod common;

use common::{random_state, wbc, wbc_unlimited, Rng};
use ctrl::ihwbc::QpForm;

#[path = "../../tests/support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::*;

#[test]
fn control_tick_does_not_allocate() {
    let mut w = wbc();
    w.set_form(QpForm::Condensed);
    let mut rng = Rng(3);
    let sets = [[true, true], [true, false], [false, true]];
    // warm-up: each contact set's solver is set up on first use
    let mut states = Vec::new();
    for s in 0..6 {
        let st = random_state(&mut w, &mut rng);
        w.set_contact_set(sets[s % 3]);
        w.update(&st.0, &st.1).unwrap();
        states.push(st);
    }
    let mut bounded = 0;
    for (s, (q, v)) in states.iter().enumerate() {
        w.set_contact_set(sets[s % 3]);
        let before = allocations_so_far();
        w.update(q, v).unwrap();
        let n = allocations_so_far() - before;
        bounded += w.output().limit.bounded as usize;
        assert_eq!(
            n,
            0,
            "tick {s} (contacts {:?}) allocated {n} times",
            sets[s % 3]
        );
    }
    // the bounded form (torque or acceleration limits binding) is part of what is counted
    assert!(bounded > 0, "no tick exercised the limit rows");
}

/// A controller asked to stand, with the nominal posture 0.7 m up and at rest.
fn standing_controller() -> (ctrl::controller::Controller, Vec<f64>, Vec<f64>) {
    let m = model::draco3(&robot_dir(), model::BaseKind::Floating).unwrap();
    let cfg = ctrl::config::WbcConfig::draco3(&robot_dir()).unwrap();
    let mut q = m.neutral();
    let oq = m.q_offset();
    q[oq..].copy_from_slice(&cfg.behavior.nominal_posture(&m).unwrap());
    q[2] = 0.7;
    let v = vec![0.0; m.nv];
    let mut c = ctrl::controller::Controller::new(m, cfg).unwrap();
    c.request(ctrl::controller::Request::Stand).unwrap();
    (c, q, v)
}

#[test]
fn controller_tick_does_not_allocate() {
    use ctrl::controller::Request;
    let (mut c, q, v) = standing_controller();
    let mut t = 0.0;
    // stand up, then start the one-leg sequence (its transitions run inside ticks)
    for _ in 0..1500 {
        c.tick(t, &q, &v);
        t += 0.001;
    }
    c.request(Request::OneLeg {
        swing: model::description::Side::Right,
        height: 0.05,
        duration: 0.5,
    })
    .unwrap();
    for _ in 0..500 {
        c.tick(t, &q, &v);
        t += 0.001;
    }
    let before = allocations_so_far();
    for _ in 0..6000 {
        c.tick(t, &q, &v);
        t += 0.001;
    }
    let n = allocations_so_far() - before;
    assert_eq!(
        n,
        0,
        "6000 controller ticks (through {:?}) allocated {n} times",
        c.state()
    );
}

/// Why the condensed QP does not run on clarabel: its solve allocates (the nested timer maps of
/// clarabel 0.11.1 are rebuilt every solve). If this starts failing, clarabel may serve the
/// tick again.
#[test]
fn clarabel_condensed_solve_allocates() {
    // without limits, so that every tick runs the condensed form
    let mut w = wbc_unlimited();
    w.qp_mut().condensed_solver = ctrl::ihwbc::CondensedSolver::Clarabel;
    let mut rng = Rng(4);
    let (q, v) = random_state(&mut w, &mut rng);
    w.update(&q, &v).unwrap();
    let before = allocations_so_far();
    w.update(&q, &v).unwrap();
    let n = allocations_so_far() - before;
    println!("clarabel condensed tick: {n} allocations");
    assert!(n > 0);
}

#[test]
fn walking_tick_does_not_allocate() {
    use ctrl::controller::StateId;
    use planner::{PlanStart, SolePose, WalkRequest};
    let (mut c, q, v) = standing_controller();
    let (walking, limits) = (c.wbc().config().walking, c.wbc().config().step_limits);
    let mut t = 0.0;
    for _ in 0..2600 {
        c.tick(t, &q, &v);
        t += 0.001;
    }
    assert_eq!(c.state(), StateId::Balance);
    // a plan from the soles the controller sees (held still: every touchdown comes late)
    let d = &c.wbc().data();
    let sole = |k: usize| {
        let p = d.o_m_f[c.wbc().contact_frame(k)].translation;
        SolePose::flat(p, 0.0)
    };
    let feet = [sole(0), sole(1)];
    let steps = planner::generate(&feet, &WalkRequest::in_place(3), &limits).unwrap();
    let com = d.com;
    let start = PlanStart {
        com,
        dcm: com,
        dcm_vel: nalgebra::Vector3::zeros(),
        feet,
        transfer: walking.t_transfer + walking.t_ds,
        dz_vrp: com.z - feet[0].position.z,
    };
    let plan = planner::plan(&walking, &start, &steps);
    c.set_plan(&plan, t);
    let mut seen = std::collections::BTreeSet::new();
    let mut states = Vec::with_capacity(16);
    let before = allocations_so_far();
    let mut first: Option<(f64, StateId, StateId)> = None;
    for _ in 0..((plan.duration() + 1.0) / 0.001) as usize {
        let (b, s0) = (allocations_so_far(), c.state());
        c.tick(t, &q, &v);
        if first.is_none() && allocations_so_far() != b {
            first = Some((t, s0, c.state()));
        }
        if !states.contains(&c.state()) && states.len() < states.capacity() {
            states.push(c.state());
        }
        t += 0.001;
    }
    let n = allocations_so_far() - before;
    seen.extend(states.iter().map(|s| format!("{s:?}")));
    assert!(
        seen.contains("Swing") && seen.contains("ContactTransitionEnd"),
        "{seen:?}"
    );
    assert_eq!(c.state(), StateId::Balance, "the walk ends in Balance");
    assert_eq!(
        n, 0,
        "walking ticks through {seen:?} allocated {n} times, first at (t, from, to) {first:?}"
    );
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}
