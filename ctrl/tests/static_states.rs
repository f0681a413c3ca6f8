//! Static-state tests of the IHWBC at random standing states of our URDF: the QP solution
//! satisfies the floating-base dynamics, the knee constraint and every cone row; the condensed
//! and full forms agree; quadprog (PyPI, fed the exported QP) agrees; the torques and wrenches
//! applied to the model's constrained forward dynamics reproduce the QP's q̈.

mod common;

use common::{random_state, wbc, wbc_unlimited, wbc_with, Rng};
use ctrl::contact::CONE_ROWS;
use ctrl::ihwbc::QpForm;
use ctrl::wbc::TaskId;
use nalgebra::{DMatrix, DVector};

const STATES: usize = 40;

fn contact_sets() -> [[bool; 2]; 3] {
    [[true, true], [true, false], [false, true]]
}

fn max_abs(v: &DVector<f64>) -> f64 {
    v.iter().fold(0.0f64, |a, x| a.max(x.abs()))
}

/// Generalized contact force Σ J_cᵀ F of the active feet.
fn jc_t_f(w: &ctrl::wbc::Wbc) -> DVector<f64> {
    let mut out = DVector::zeros(w.model().nv);
    for k in 0..2 {
        if w.in_contact()[k] {
            let f = DVector::from_row_slice(&w.output().wrench[k]);
            out += w.foot_jacobian(k).transpose() * f;
        }
    }
    out
}

#[test]
fn qp_solution_satisfies_dynamics_constraints_and_cones() {
    let mut w = wbc();
    let mut rng = Rng(5);
    for s in 0..STATES {
        let (_q, _v) = random_state(&mut w, &mut rng);
        w.set_contact_set(contact_sets()[s % 3]);
        for form in [QpForm::Condensed, QpForm::Full] {
            w.set_form(form);
            w.solve_qp()
                .unwrap_or_else(|e| panic!("state {s} {form:?}: {e}"));
            let res = &w.data().m * &w.output().qdd + &w.data().nle - jc_t_f(&w);
            let fb = max_abs(&res.rows(0, 6).into_owned());
            assert!(
                fb < 1e-8 * (1.0 + max_abs(&w.data().nle)),
                "state {s} {form:?}: floating-base residual {fb}"
            );
            let ji = max_abs(&(w.j_int() * &w.output().qdd));
            assert!(ji < 1e-8, "state {s} {form:?}: J_int q̈ = {ji}");
            for k in 0..2 {
                if !w.in_contact()[k] {
                    continue;
                }
                let u = w.contact(k).cone();
                let ub = w.contact(k).cone_bound();
                let f = nalgebra::SVector::<f64, 6>::from_row_slice(&w.output().wrench[k]);
                let slack = u * f - ub;
                for r in 0..CONE_ROWS {
                    assert!(
                        slack[r] >= -1e-8,
                        "state {s} {form:?} foot {k}: cone row {r} = {}",
                        slack[r]
                    );
                }
            }
        }
    }
}

#[test]
fn condensed_and_full_forms_agree() {
    let mut w = wbc();
    let mut rng = Rng(6);
    let mut worst: f64 = 0.0;
    for s in 0..STATES {
        random_state(&mut w, &mut rng);
        w.set_contact_set(contact_sets()[s % 3]);
        w.set_form(QpForm::Full);
        w.solve_qp().unwrap();
        let (qdd_full, f_full) = (w.output().qdd.clone(), w.output().wrench);
        w.set_form(QpForm::Condensed);
        w.solve_qp().unwrap();
        let dq = max_abs(&(&w.output().qdd - &qdd_full)) / (1.0 + max_abs(&qdd_full));
        let df = (0..2)
            .flat_map(|k| (0..6).map(move |i| (k, i)))
            .map(|(k, i)| (w.output().wrench[k][i] - f_full[k][i]).abs())
            .fold(0.0, f64::max)
            / (1.0 + f_full.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs())));
        worst = worst.max(dq).max(df);
        assert!(
            dq < 1e-6 && df < 1e-6,
            "state {s}: condensed vs full q̈ {dq:.2e}, F {df:.2e}"
        );
    }
    println!("condensed vs full, worst relative difference over {STATES} states: {worst:.2e}");
}

#[test]
fn quadprog_agrees_with_the_full_qp() {
    // the QP of eq. 1a–1d; tests/limits.rs has the limit rows
    let mut w = wbc_unlimited();
    let mut rng = Rng(7);
    let mut exported = Vec::new();
    let mut ours = Vec::new();
    for s in 0..STATES {
        random_state(&mut w, &mut rng);
        w.set_contact_set(contact_sets()[s % 3]);
        w.set_form(QpForm::Full);
        w.solve_qp().unwrap();
        let n = w.in_contact().iter().filter(|c| **c).count();
        exported.push(w.qp().export_full(n));
        // compare against the condensed form, the one the controller runs
        w.set_form(QpForm::Condensed);
        w.solve_qp().unwrap();
        ours.push(common::decision(&w));
    }
    let theirs = common::quadprog(&exported);
    let mut worst: f64 = 0.0;
    for (s, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        let d = common::relative_difference(a, b);
        worst = worst.max(d);
        assert!(
            d < 1e-5,
            "state {s}: condensed QP (clarabel) vs quadprog differ by {d:.2e}"
        );
    }
    println!("condensed QP (clarabel) vs quadprog on the full QP, worst relative difference over {STATES} QPs: {worst:.2e}");
}

#[test]
fn torques_reproduce_the_qp_accelerations_in_forward_dynamics() {
    let mut w = wbc();
    let mut rng = Rng(8);
    let (nv, nj) = (w.model().nv, w.model().njoints());
    let mut worst: f64 = 0.0;
    for s in 0..STATES {
        random_state(&mut w, &mut rng);
        w.set_contact_set(contact_sets()[s % 3]);
        w.set_form(QpForm::Condensed);
        w.solve_qp().unwrap();
        // passive proximal knees get no torque
        for p in model::description::KNEES.map(|k| k.proximal) {
            assert_eq!(w.output().tau[w.model().joint_id(p).unwrap()], 0.0);
        }
        // [A  -J_intᵀ; J_int  0] [q̈; λ] = [S_aᵀ τ + J_cᵀ F - (b + g); -J̇_int q̇ = 0]
        let ni = w.j_int().nrows();
        let mut k = DMatrix::zeros(nv + ni, nv + ni);
        k.view_mut((0, 0), (nv, nv)).copy_from(&w.data().m);
        k.view_mut((0, nv), (nv, ni))
            .copy_from(&(-w.j_int().transpose()));
        k.view_mut((nv, 0), (ni, nv)).copy_from(w.j_int());
        let mut rhs = DVector::zeros(nv + ni);
        let gen = jc_t_f(&w) - &w.data().nle;
        rhs.rows_mut(0, nv).copy_from(&gen);
        for j in 0..nj {
            rhs[6 + j] += w.output().tau[j];
        }
        let sol = k.lu().solve(&rhs).expect("constrained dynamics solvable");
        let qdd_fd = sol.rows(0, nv).into_owned();
        let d = max_abs(&(&qdd_fd - &w.output().qdd)) / (1.0 + max_abs(&w.output().qdd));
        worst = worst.max(d);
        assert!(d < 1e-6, "state {s}: forward dynamics q̈ differs by {d:.2e}");
        assert!(
            max_abs(&(w.j_int() * &qdd_fd)) < 1e-9,
            "knee constraint broken in forward dynamics"
        );
        // the internal forces are the constraint's Lagrange multipliers
        let lam = sol.rows(nv, ni);
        for i in 0..ni {
            assert!(
                (lam[i] - w.output().f_int[i]).abs() < 1e-6 * (1.0 + lam[i].abs()),
                "f_int {} vs λ {}",
                w.output().f_int[i],
                lam[i]
            );
        }
    }
    println!(
        "forward dynamics vs QP q̈, worst relative difference over {STATES} states: {worst:.2e}"
    );
}

/// A task's weight is what the QP trades it by: with every other term fixed, the optimum's
/// residual of a task cannot grow when its weight grows (compare the two optima in each
/// other's cost), and at 100 times the weight the torso tracks its commanded acceleration more
/// closely.
#[test]
fn raising_a_task_weight_never_tracks_it_worse() {
    let mut w = wbc_unlimited();
    let mut rng = Rng(23);
    let task = TaskId::TorsoOri;
    let mut closer = 0;
    for s in 0..12 {
        random_state(&mut w, &mut rng);
        w.set_contact_set(contact_sets()[s % 3]);
        let w0 = w.weight(task)[0];
        w.solve_qp().unwrap();
        let before = w.task_residual(task);
        w.set_weight(task, 100.0 * w0);
        w.solve_qp().unwrap();
        let after = w.task_residual(task);
        w.set_weight(task, w0);
        assert!(
            after <= before * (1.0 + 1e-9) + 1e-12,
            "state {s}: residual {before} at weight {w0}, {after} at 100 times it"
        );
        closer += usize::from(after < 0.5 * before);
    }
    assert!(
        closer >= 6,
        "only {closer} of 12 states tracked the torso closer"
    );
}

/// `upper_body.weight_swing`: the posture weight ramps to its single-support level while a
/// foot leaves the contact set and back once both feet stand again (geometrically, as the
/// feet's weights); without it the weight stays where it is.
#[test]
fn the_upper_body_weight_follows_the_contact_transitions() {
    let weights = |swing: Option<f64>| {
        let mut w = wbc_with(|c| c.upper_body.weight_swing = swing);
        let (q, v) = random_state(&mut w, &mut Rng(5));
        let at = |w: &mut ctrl::wbc::Wbc, t: f64| {
            w.update_at(t, &q, &v).unwrap();
            w.weight(TaskId::UpperBody)[0]
        };
        let standing = at(&mut w, 0.0);
        w.release_contact(1, 0.0, 0.2);
        let leaving = at(&mut w, 0.1);
        let swinging = at(&mut w, 0.2);
        w.remove_contact(1);
        let still = at(&mut w, 0.4);
        w.add_contact(1, 0.5, 0.2);
        let landed = at(&mut w, 0.8);
        [standing, leaving, swinging, still, landed]
    };
    let w0 = wbc().config().upper_body.weight;
    let [standing, leaving, swinging, still, landed] = weights(Some(w0 / 10.0));
    assert_eq!(standing, w0);
    assert!((leaving - w0 / 10f64.sqrt()).abs() < 1e-9 * w0, "{leaving}");
    assert!((swinging - w0 / 10.0).abs() < 1e-12 * w0 && swinging == still);
    assert_eq!(landed, w0);
    for w in weights(None) {
        assert!((w - w0).abs() < 1e-12 * w0, "{w}");
    }
}
