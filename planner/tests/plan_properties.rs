//! Properties of the planner (issue 6 acceptance): DCM continuity across every segment
//! boundary, the CoM integrated from the plan ending on the final VRP, footsteps within the
//! kinematic limits, swing curves ending at rest on their targets.

use nalgebra::{UnitQuaternion, Vector3};
use planner::{
    generate, plan, DcmConfig, FootstepError, PlanStart, Side, SolePose, StepLimits,
    SwingTrajectory, WalkRequest,
};

fn feet(yaw: f64) -> [SolePose; 2] {
    let r = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
    [
        SolePose::flat(
            Vector3::new(0.3, 0.5, 0.0) + r * Vector3::new(0.0, 0.11, 0.0),
            yaw,
        ),
        SolePose::flat(
            Vector3::new(0.3, 0.5, 0.0) + r * Vector3::new(0.0, -0.11, 0.0),
            yaw,
        ),
    ]
}

fn requests() -> Vec<WalkRequest> {
    let base = WalkRequest::in_place(0);
    vec![
        WalkRequest::in_place(20),
        WalkRequest {
            n_steps: 12,
            step_length: 0.25,
            ..base
        },
        WalkRequest {
            n_steps: 6,
            step_length: -0.1,
            ..base
        },
        WalkRequest {
            n_steps: 8,
            step_length: 0.43,
            ..base
        },
        WalkRequest {
            turn: std::f64::consts::FRAC_PI_2,
            ..base
        },
        WalkRequest {
            turn: -1.2,
            step_length: 0.1,
            n_steps: 10,
            ..base
        },
        WalkRequest {
            strafe: 0.5,
            ..base
        },
        WalkRequest {
            strafe: -0.3,
            n_steps: 9,
            ..base
        },
        WalkRequest::in_place(1),
    ]
}

fn start(f: [SolePose; 2], com: Vector3<f64>) -> PlanStart {
    PlanStart {
        com,
        dcm: com,
        dcm_vel: Vector3::zeros(),
        feet: f,
        transfer: 0.9,
        dz_vrp: 0.7,
    }
}

#[test]
fn dcm_is_continuous_across_every_segment_boundary() {
    let cfg = DcmConfig::default();
    for (k, req) in requests().iter().enumerate() {
        let f = feet(0.3 * k as f64);
        let steps = generate(&f, req, &StepLimits::default()).unwrap();
        let com = (f[0].position + f[1].position) / 2.0 + Vector3::new(0.01, -0.005, 0.7);
        let p = plan(&cfg, &start(f, com), &steps);
        assert_eq!(p.segments.len(), 2 * steps.len() + 2);
        let eps = 1e-9;
        for w in p.segments.windows(2) {
            let tb = w[1].t_start;
            assert!((w[0].t_start + w[0].duration - tb).abs() < 1e-12);
            let (a, va) = p.dcm(tb - eps);
            let (b, vb) = p.dcm(tb + eps);
            assert!(
                (a - b).norm() < 1e-7,
                "request {k}: DCM jumps {} at {tb}",
                (a - b).norm()
            );
            assert!(
                (va - vb).norm() < 1e-6,
                "request {k}: DCM velocity jumps {} at {tb}",
                (va - vb).norm()
            );
            let (ca, cb) = (p.com(tb - eps), p.com(tb + eps));
            assert!((ca.pos - cb.pos).norm() < 1e-7);
            assert!((ca.vel - cb.vel).norm() < 1e-6);
        }
        // the DCM velocity is the finite difference of the DCM everywhere
        let h = 1e-6;
        let mut t = 0.003;
        while t < p.duration() {
            let (x0, _) = p.dcm(t - h);
            let (x1, _) = p.dcm(t + h);
            let (_, v) = p.dcm(t);
            assert!(((x1 - x0) / (2.0 * h) - v).norm() < 1e-4, "t {t}");
            t += 0.0137;
        }
    }
}

#[test]
fn com_integrated_from_the_plan_ends_on_the_final_vrp() {
    let cfg = DcmConfig::default();
    for (k, req) in requests().iter().enumerate() {
        let f = feet(-0.2 * k as f64);
        let steps = generate(&f, req, &StepLimits::default()).unwrap();
        let com = (f[0].position + f[1].position) / 2.0 + Vector3::new(-0.02, 0.01, 0.7);
        let p = plan(&cfg, &start(f, com), &steps);
        // RK4 on ẋ = (ξ(t) − x)/b, independent of the planner's closed form
        let dt = 1e-3;
        let mut x = com;
        let mut t = 0.0;
        let fdot = |t: f64, x: Vector3<f64>| (p.dcm(t).0 - x) / p.b;
        let mut worst_closed_form: f64 = 0.0;
        while t < p.duration() - 1e-12 {
            let k1 = fdot(t, x);
            let k2 = fdot(t + dt / 2.0, x + dt / 2.0 * k1);
            let k3 = fdot(t + dt / 2.0, x + dt / 2.0 * k2);
            let k4 = fdot(t + dt, x + dt * k3);
            x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            t += dt;
            worst_closed_form = worst_closed_form.max((p.com(t).pos - x).norm());
        }
        let last = p.steps.len();
        let final_feet = {
            let mut ff = f;
            for s in &steps {
                ff[s.side.index()] = s.pose;
            }
            ff
        };
        let vrp =
            (final_feet[0].position + final_feet[1].position) / 2.0 + Vector3::new(0.0, 0.0, 0.7);
        assert!(
            (x - vrp).norm() < 1e-3,
            "request {k} ({last} steps): CoM ends {:.4} m from the final VRP",
            (x - vrp).norm()
        );
        assert!(
            worst_closed_form < 1e-6,
            "closed-form CoM off by {worst_closed_form}"
        );
    }
}

fn within_limits(stance: &SolePose, land: &SolePose, side: Side, l: &StepLimits) -> bool {
    let rel = stance.orientation.inverse() * (land.position - stance.position);
    let lat = if side == Side::Left { rel.y } else { -rel.y };
    let dyaw = (stance.orientation.inverse() * land.orientation).angle();
    rel.x <= l.max_forward + 1e-9
        && rel.x >= -l.max_backward - 1e-9
        && lat >= l.min_width - 1e-9
        && lat <= l.max_width + 1e-9
        && dyaw <= l.max_turn + 1e-9
}

#[test]
fn footsteps_respect_the_kinematic_limits() {
    let l = StepLimits::default();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut uniform = |a: f64, b: f64| {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        a + (b - a) * ((rng >> 11) as f64 / (1u64 << 53) as f64)
    };
    let (mut accepted, mut refused) = (0, 0);
    for _ in 0..2000 {
        let req = WalkRequest {
            n_steps: uniform(0.0, 12.0) as usize,
            step_length: uniform(-0.4, 0.7),
            step_width: uniform(0.0, 0.45),
            turn: uniform(-3.0, 3.0),
            strafe: uniform(-0.8, 0.8),
            first_swing: None,
        };
        let f = feet(uniform(-3.0, 3.0));
        match generate(&f, &req, &l) {
            Ok(steps) => {
                accepted += 1;
                let mut cur = f;
                for s in &steps {
                    let stance = cur[s.side.other().index()];
                    assert!(within_limits(&stance, &s.pose, s.side, &l), "{req:?} {s:?}");
                    cur[s.side.index()] = s.pose;
                }
                // the sides alternate
                for w in steps.windows(2) {
                    assert_ne!(w[0].side, w[1].side);
                }
            }
            Err(FootstepError::OutOfLimits { .. } | FootstepError::Invalid(_)) => refused += 1,
        }
    }
    assert!(
        accepted > 100 && refused > 100,
        "{accepted} accepted, {refused} refused"
    );
}

#[test]
fn swing_curves_end_on_target_at_rest() {
    let start = SolePose::flat(Vector3::new(0.0, -0.11, 0.0), 0.0);
    let land = SolePose {
        position: Vector3::new(0.3, -0.13, 0.02),
        orientation: UnitQuaternion::from_euler_angles(0.0, 0.05, 0.4),
    };
    let s = SwingTrajectory::new(&start, &land, 0.05, 0.6);
    let a = s.sample(0.0);
    let e = s.sample(0.6);
    assert!((a.linear.pos - start.position).norm() < 1e-12);
    assert!((e.linear.pos - land.position).norm() < 1e-12);
    for v in [a.linear.vel, e.linear.vel, a.angular_vel, e.angular_vel] {
        assert!(v.norm() < 1e-12);
    }
    assert!(e.orientation.angle_to(&land.orientation) < 1e-12);
    let apex = s.sample(0.3).linear.pos;
    assert!((apex.z - (0.01 + 0.05)).abs() < 1e-12, "apex {apex}");
    // velocity is the derivative of position, and continuous at the apex
    let h = 1e-6;
    for t in [0.1, 0.3, 0.45] {
        let d = (s.sample(t + h).linear.pos - s.sample(t - h).linear.pos) / (2.0 * h);
        assert!((d - s.sample(t).linear.vel).norm() < 1e-6);
        let w = s.sample(t + h).orientation * s.sample(t - h).orientation.inverse();
        assert!((w.scaled_axis() / (2.0 * h) - s.sample(t).angular_vel).norm() < 1e-5);
    }
}

#[test]
fn totals_are_walked() {
    let l = StepLimits::default();
    let f = feet(0.0);
    let mid0 = (f[0].position + f[1].position) / 2.0;
    let end = |req: WalkRequest| {
        let s = generate(&f, &req, &l).unwrap();
        let n = s.len();
        let (a, b) = (s[n - 1].pose, s[n - 2].pose);
        ((a.position + b.position) / 2.0 - mid0, a.yaw(), b.yaw())
    };
    let base = WalkRequest::in_place(0);
    let (d, _, _) = end(WalkRequest {
        strafe: 0.5,
        ..base
    });
    assert!((d - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-12, "{d}");
    let (d, ya, yb) = end(WalkRequest { turn: 1.0, ..base });
    assert!(d.norm() < 1e-12 && (ya - 1.0).abs() < 1e-12 && (yb - 1.0).abs() < 1e-12);
    let (d, _, _) = end(WalkRequest {
        n_steps: 21,
        step_length: 0.25,
        ..base
    });
    assert!((d.x - 5.0).abs() < 1e-12);
}

/// The horizontal swing is one minimum-jerk move (docs/draco3.md "Swing"): its acceleration
/// peaks at 5.77 d / T² over the whole travel d and swing time T, once forward and once back,
/// where two Hermite halves through the mid-foot at the mean velocity peak at 7.88 d / T².
#[test]
fn the_horizontal_swing_accelerates_once_and_brakes_once() {
    let start = SolePose::flat(Vector3::new(0.0, -0.11, 0.0), 0.0);
    let land = SolePose::flat(Vector3::new(0.86, -0.11, 0.0), 0.0);
    let (d, t_ss) = (0.86, 0.6);
    let s = SwingTrajectory::new(&start, &land, 0.2, t_ss);
    let n = 6000;
    let acc: Vec<f64> = (0..=n)
        .map(|k| s.sample(t_ss * k as f64 / n as f64).linear.acc.x)
        .collect();
    let peak = acc.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let bound = 10.0 / 3.0f64.sqrt() * d / (t_ss * t_ss);
    assert!(
        (peak - bound).abs() < 1e-3 * bound,
        "{peak} against {bound}"
    );
    let signs: Vec<f64> = acc
        .iter()
        .filter(|a| a.abs() > 1e-9)
        .map(|a| a.signum())
        .collect();
    let sign_changes = signs.windows(2).filter(|w| w[0] != w[1]).count();
    assert_eq!(
        sign_changes, 1,
        "the foot speeds up once and slows down once"
    );
    // the sole stays over the line from lift-off to touchdown
    for k in 0..=n {
        let p = s.sample(t_ss * k as f64 / n as f64).linear.pos;
        assert!((p.y + 0.11).abs() < 1e-12 && p.x >= -1e-12 && p.x <= d + 1e-12);
    }
}
