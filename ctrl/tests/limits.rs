//! The QP's torque and acceleration limits (eq. 1e, 1f; docs/ihwbc.md, "Limits") at static
//! states whose unconstrained solution breaks them: every limit holds, the solution still
//! satisfies the dynamics and the cones, and it equals quadprog's on the full `[q̈; F]` QP
//! with the same rows; where no limit binds, the solution is the unconstrained one, bit for bit.

mod common;

use common::{decision, quadprog, random_state, relative_difference, wbc_unlimited, wbc_with, Rng};
use ctrl::ihwbc::{ExportedQp, QpForm};
use ctrl::wbc::Wbc;
use nalgebra::{DMatrix, DVector};

const STATES: u64 = 24;

fn contact_set(s: u64) -> [bool; 2] {
    [[true, true], [true, false], [false, true]][s as usize % 3]
}

/// `|τ_actuator| / τ_max` per actuator of the last tick (feed-forward plus the impedance's
/// predicted feedback).
fn torque_ratios(w: &Wbc) -> Vec<f64> {
    w.actuated_limits()
        .iter()
        .zip(w.actuator_torques())
        .map(|(j, t)| t.abs() / j.tau_max)
        .collect()
}

/// The QP of the last Full solve with the limit rows appended.
fn full_qp_with_limits(w: &mut Wbc) -> ExportedQp {
    w.set_form(QpForm::Full);
    w.solve_qp().unwrap();
    let n = w.in_contact().iter().filter(|c| **c).count();
    let mut e = w.qp().export_full(n);
    let rows = w.limit_rows();
    let (m, nv, nf) = (rows.h.len(), w.model().nv, 6 * n);
    let mi = e.g.nrows();
    let mut g = DMatrix::zeros(mi + m, nv + nf);
    g.view_mut((0, 0), (mi, nv + nf)).copy_from(&e.g);
    g.view_mut((mi, 0), (m, nv)).copy_from(rows.g_qdd);
    g.view_mut((mi, nv), (m, nf))
        .copy_from(&rows.g_f.columns(0, nf));
    let mut h = DVector::zeros(mi + m);
    h.rows_mut(0, mi).copy_from(&e.h);
    h.rows_mut(mi, m).copy_from_slice(rows.h);
    e.g = g;
    e.h = h;
    w.set_form(QpForm::Condensed);
    w.solve_qp().unwrap();
    e
}

fn max_abs(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Floating-base residual of `A q̈ + b + g - J_cᵀ F`, knee residual and worst cone slack.
fn assert_dynamics_and_cones(w: &Wbc, what: &str) {
    let mut jtf = DVector::zeros(w.model().nv);
    for k in 0..2 {
        if w.in_contact()[k] {
            jtf += w.foot_jacobian(k).transpose() * DVector::from_row_slice(&w.output().wrench[k]);
            let f = nalgebra::SVector::<f64, 6>::from_row_slice(&w.output().wrench[k]);
            let slack = w.contact(k).cone() * f - w.contact(k).cone_bound();
            assert!(slack.min() >= -1e-7, "{what}: cone slack {}", slack.min());
        }
    }
    let res = &w.data().m * &w.output().qdd + &w.data().nle - jtf;
    let fb = max_abs(&res.rows(0, 6).into_owned());
    assert!(
        fb < 1e-7 * (1.0 + max_abs(&w.data().nle)),
        "{what}: floating base {fb}"
    );
    assert!(
        max_abs(&(w.j_int() * &w.output().qdd)) < 1e-8,
        "{what}: knee"
    );
}

fn assert_matches(ours: &[Vec<f64>], theirs: &[Vec<f64>], what: &str) -> f64 {
    let mut worst: f64 = 0.0;
    for (s, (a, b)) in ours.iter().zip(theirs).enumerate() {
        let d = relative_difference(a, b);
        worst = worst.max(d);
        assert!(d < 1e-6, "{what} {s}: ours and quadprog differ by {d:.2e}");
    }
    worst
}

/// A `torque_fraction` putting every actuator's bound at 80 % of the largest ratio of the
/// unconstrained solution at state `seed`, so at least one bound binds.
fn binding_fraction(free: &mut Wbc, seed: u64, contacts: [bool; 2]) -> f64 {
    random_state(free, &mut Rng(seed));
    free.set_contact_set(contacts);
    free.solve_qp().unwrap();
    let worst = free
        .actuated_limits()
        .iter()
        .map(|j| {
            free.output().tau[j.joint].abs() / (j.tau_max / free.config().limits.torque_fraction)
        })
        .fold(0.0, f64::max);
    0.8 * worst
}

#[test]
fn torque_limits_below_the_unconstrained_torques_hold_and_match_quadprog() {
    let mut free = wbc_unlimited();
    let (mut exported, mut ours) = (Vec::new(), Vec::new());
    for s in 0..STATES {
        let fraction = binding_fraction(&mut free, 100 + s, contact_set(s));
        let mut w = wbc_with(|c| {
            c.limits.joint = false;
            c.limits.torque_fraction = fraction;
        });
        random_state(&mut w, &mut Rng(100 + s));
        w.set_contact_set(contact_set(s));
        w.solve_qp().unwrap();
        let what = format!("state {s}");
        assert!(
            w.output().limit.bounded && !w.output().limit.infeasible,
            "{what}: {:?}",
            w.output().limit
        );
        assert!(
            w.output().limit.torque_active >= 1,
            "{what}: {:?}",
            w.output().limit
        );
        let r = torque_ratios(&w).into_iter().fold(0.0, f64::max);
        assert!(r <= 1.0 + 1e-6, "{what}: |τ|/τ_max = {r}");
        assert_dynamics_and_cones(&w, &what);
        exported.push(full_qp_with_limits(&mut w));
        ours.push(decision(&w));
    }
    let worst = assert_matches(&ours, &quadprog(&exported), "state");
    println!("torque-limited QP vs quadprog, worst relative difference over {STATES}: {worst:.2e}");
}

/// A loop latency large enough that the budget `kp |q̇| τ_lat` is a visible part of a bound.
const LATENCY_S: f64 = 0.02;

#[test]
fn at_moving_states_each_torque_bound_keeps_the_latency_budget_free() {
    // docs/ihwbc.md, "Latency": the actuator's feedback runs on an encoder τ_lat ahead, so
    // each bound is τ_max - kp |q̇| τ_lat (never below ½ τ_max); the random states move
    let mut free = wbc_unlimited();
    let (mut exported, mut ours) = (Vec::new(), Vec::new());
    let mut at_reduced_bound = 0;
    for s in 0..STATES {
        let fraction = binding_fraction(&mut free, 500 + s, contact_set(s));
        let mut w = wbc_with(|c| {
            c.limits.joint = false;
            c.limits.torque_fraction = fraction;
            c.limits.latency_s = LATENCY_S;
        });
        let (_, v) = random_state(&mut w, &mut Rng(500 + s));
        w.set_contact_set(contact_set(s));
        w.solve_qp().unwrap();
        let what = format!("state {s}");
        assert!(
            !w.output().limit.infeasible,
            "{what}: {:?}",
            w.output().limit
        );
        let torques: Vec<f64> = w.actuator_torques().collect();
        for (j, t) in w.actuated_limits().iter().zip(torques) {
            let name = &w.model().joint_names[j.joint];
            let (kp, _) = w.config().impedance_of(name);
            let budget = kp * v[w.model().v_index(model::JointId::new(j.joint))].abs() * LATENCY_S;
            let bound = (j.tau_max - budget).max(0.5 * j.tau_max);
            let tol = 1e-6 * (1.0 + bound);
            assert!(
                t.abs() <= bound + tol,
                "{what}, {name}: |τ| {} > {bound}",
                t.abs()
            );
            if budget > 0.01 * j.tau_max && t.abs() >= bound - tol {
                at_reduced_bound += 1;
            }
        }
        assert_dynamics_and_cones(&w, &what);
        exported.push(full_qp_with_limits(&mut w));
        ours.push(decision(&w));
    }
    // the budget moved the optimum: actuators sit at a bound below their τ_max
    assert!(
        at_reduced_bound >= STATES as usize / 4,
        "only {at_reduced_bound} actuators at a latency-reduced bound over {STATES} states"
    );
    let worst = assert_matches(&ours, &quadprog(&exported), "state");
    println!("latency-budgeted QP vs quadprog, worst relative difference: {worst:.2e}");
}

/// Outward speed 1 mrad inside the limit: viable (below √(2 a_M 1 mrad) = 0.775 rad/s at
/// `wbc.toml`'s a_M = 300 rad/s²), but only if the joint starts braking now.
const V_OUT: f64 = 0.7;

#[test]
fn a_joint_pulled_past_its_limit_is_held_by_its_acceleration_bound() {
    let mut w = wbc_with(|_| {});
    let (mut exported, mut ours) = (Vec::new(), Vec::new());
    for s in 0..STATES {
        let (mut q, mut v) = random_state(&mut w, &mut Rng(200 + s));
        w.set_contact_set(contact_set(s));
        // an upper-body joint 1 mrad inside its upper limit, moving outward, its posture
        // target beyond the limit
        let k = s as usize % w.tasks().upper_body.joints.len();
        let j = w.tasks().upper_body.joints[k];
        let lim = w.model().limits[j];
        q[w.model().q_index(j)] = lim.upper - 1e-3;
        v[w.model().v_index(j)] = V_OUT;
        let (oq, ov, nj) = (
            w.model().q_offset(),
            w.model().v_offset(),
            w.model().njoints(),
        );
        w.reset_integrator(&q[oq..oq + nj], &v[ov..ov + nj]);
        w.update_tasks(&q, &v);
        w.tasks_mut().upper_body.q_des[k] = lim.upper + 0.5;
        w.update_tasks(&q, &v);
        w.solve_qp().unwrap();
        let what = format!("state {s}, joint {}", w.model().joint_names[j]);
        assert!(
            w.output().limit.bounded && !w.output().limit.infeasible,
            "{what}: {:?}",
            w.output().limit
        );
        assert!(
            w.output().limit.accel_active >= 1,
            "{what}: {:?}",
            w.output().limit
        );
        // the bound: after one step the joint can still brake at a_M before its limit
        let (dt, a_m) = (w.config().dt, w.config().limits.qdd_brake);
        let a = w.output().qdd[w.model().v_index(j)];
        let (q1, v1) = (
            lim.upper - 1e-3 + dt * V_OUT + 0.5 * dt * dt * a,
            V_OUT + dt * a,
        );
        assert!(q1 <= lim.upper, "{what}: q⁺ {q1} beyond {}", lim.upper);
        assert!(
            v1 <= (2.0 * a_m * (lim.upper - q1)).sqrt() + 1e-9,
            "{what}: cannot brake from v⁺ {v1}"
        );
        assert_dynamics_and_cones(&w, &what);
        exported.push(full_qp_with_limits(&mut w));
        ours.push(decision(&w));
    }
    let worst = assert_matches(&ours, &quadprog(&exported), "state");
    println!("acceleration-bounded QP vs quadprog, worst relative difference: {worst:.2e}");
}

#[test]
fn where_no_limit_binds_the_solution_is_the_unconstrained_one_bit_for_bit() {
    let mut free = wbc_unlimited();
    let mut unbounded = 0;
    for s in 0..STATES {
        // a WBC whose last tick had no limit active (a fresh one) certifies the condensed
        // solution first
        let mut limited = wbc_with(|_| {});
        for w in [&mut free, &mut limited] {
            random_state(w, &mut Rng(300 + s));
            w.set_contact_set(contact_set(s));
            w.solve_qp().unwrap();
        }
        if !limited.output().limit.bounded {
            unbounded += 1;
            assert_eq!(limited.output().qdd, free.output().qdd, "state {s}");
            assert_eq!(limited.output().tau, free.output().tau, "state {s}");
            assert_eq!(limited.output().wrench, free.output().wrench, "state {s}");
        }
    }
    // the random states are demanding: at about two in three a torque limit binds
    assert!(
        unbounded >= 5,
        "only {unbounded} of {STATES} states were unbounded"
    );
}

#[test]
fn after_a_tick_at_a_limit_the_bounded_form_comes_first_and_gives_the_same_optimum() {
    // a state at which a limit binds and one at which none does (fresh WBCs decide which)
    let binds = |s: u64| {
        let mut w = wbc_with(|_| {});
        random_state(&mut w, &mut Rng(300 + s));
        w.set_contact_set(contact_set(s));
        w.solve_qp().unwrap();
        w.output().limit.bounded
    };
    let bound = (0..STATES).find(|&s| binds(s)).expect("a state at a limit");
    let free_state = (0..STATES)
        .find(|&s| !binds(s) && contact_set(s) == contact_set(bound))
        .expect("a state at no limit with the same contacts");
    let (mut free, mut limited) = (wbc_unlimited(), wbc_with(|_| {}));
    let tick = |w: &mut Wbc, s: u64| {
        random_state(w, &mut Rng(300 + s));
        w.set_contact_set(contact_set(s));
        w.solve_qp().unwrap();
    };
    tick(&mut limited, bound);
    let at_limit = limited.output().limit;
    assert!(
        at_limit.torque_active + at_limit.accel_active > 0,
        "{at_limit:?}"
    );
    // the next tick, at no limit: the bounded form ran, nothing active, the unlimited optimum
    tick(&mut limited, free_state);
    tick(&mut free, free_state);
    let next = limited.output().limit;
    assert!(next.bounded && !next.infeasible, "{next:?}");
    assert_eq!(next.torque_active + next.accel_active, 0, "{next:?}");
    let close = |a: &[f64], b: &[f64], what: &str| {
        let scale = b.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let diff = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(
            diff <= 1e-9 * scale,
            "{what}: differs by {diff:.2e} (scale {scale:.1})"
        );
    };
    close(
        limited.output().qdd.as_slice(),
        free.output().qdd.as_slice(),
        "q̈",
    );
    close(&limited.output().tau, &free.output().tau, "τ");
    // and the tick after is the condensed one again, bit for bit
    tick(&mut limited, free_state);
    tick(&mut free, free_state);
    assert!(
        !limited.output().limit.bounded,
        "{:?}",
        limited.output().limit
    );
    assert_eq!(limited.output().qdd, free.output().qdd);
    assert_eq!(limited.output().tau, free.output().tau);
}

#[test]
fn torque_bounds_below_gravity_give_a_falling_solution_within_them() {
    // q̈ is free, so τ_max far below the gravity torques is feasible: the QP lets the robot
    // sag rather than break the bounds (the tasks' errors grow; nothing is hidden)
    let mut w = wbc_with(|c| c.limits.torque_fraction = 0.02);
    random_state(&mut w, &mut Rng(400));
    w.set_contact_set([true, true]);
    w.solve_qp().unwrap();
    assert!(
        w.output().limit.bounded && !w.output().limit.infeasible,
        "{:?}",
        w.output().limit
    );
    assert!(
        w.output().limit.torque_active >= 10,
        "{:?}",
        w.output().limit
    );
    let r = torque_ratios(&w).into_iter().fold(0.0, f64::max);
    assert!(r <= 1.0 + 1e-6, "|τ|/τ_max = {r}");
    assert_dynamics_and_cones(&w, "2 % of the effort limits");
    let torso = w.model().frame_id("torso_com_link").unwrap();
    let mut j = nalgebra::Matrix6xX::zeros(w.model().nv);
    model::frame_jacobian(
        w.model(),
        w.data(),
        torso,
        model::ReferenceFrame::LocalWorldAligned,
        &mut j,
    );
    let zdd = (j.row(2) * &w.output().qdd)[0];
    assert!(zdd < -1.0, "the torso sags: z̈ ≈ {zdd} m/s² (without J̇ q̇)");
}
