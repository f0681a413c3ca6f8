//! The joint limits the IHWBC QP enforces (Bang et al. 2023 eq. 1e and 1f; docs/ihwbc.md,
//! "Limits"): actuator torque bounds and joint-acceleration bounds that keep every joint able
//! to stop inside its position range without exceeding its velocity limit (the viability
//! bounds of Del Prete, "Joint position and velocity bounds in discrete-time
//! acceleration/torque control of robot manipulators", RA-L 3(1), 2018).

use model::Model;
use serde::Deserialize;

/// `[limits]` of `wbc.toml`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LimitsConfig {
    /// Bound the actuator torques (eq. 1f), `|τ| <= τ_max` per actuator.
    pub torque: bool,
    /// Bound the joint accelerations (eq. 1e) by the viability bounds.
    pub joint: bool,
    /// `q̈_max`: the largest joint acceleration the QP may ask for (rad/s²).
    pub qdd_max: f64,
    /// `a_M`: the braking acceleration the viability bounds assume (rad/s², <= `qdd_max`).
    pub qdd_brake: f64,
    /// Fraction of each actuator's effort limit the QP may use for the feed-forward torque
    /// plus the joint impedance's predicted feedback (the rest absorbs the difference between
    /// the estimate and what the actuator measures).
    pub torque_fraction: f64,
    /// `τ_lat`: the loop latency the torque rows budget for (s). The impedance feedback the
    /// actuator adds is predicted from the estimate; when the actuator's own encoder is ahead
    /// of it by `τ_lat`, the feedback differs by about `kp |q̇| τ_lat`, which each torque bound
    /// keeps free (docs/ihwbc.md, "Limits").
    pub latency_s: f64,
}

impl LimitsConfig {
    /// Whether any limit is enforced.
    pub fn any(&self) -> bool {
        self.torque || self.joint
    }
}

/// The limits of one actuated joint, in the model's joint order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActuatedJoint {
    /// Index in the model's joints (`q[q_offset + joint]`, `v[v_offset + joint]`).
    pub joint: usize,
    /// Torque bound `τ_max` (N m) the QP enforces.
    pub tau_max: f64,
    /// Position range (rad).
    pub q_min: f64,
    /// Position range (rad).
    pub q_max: f64,
    /// Velocity limit (rad/s).
    pub v_max: f64,
}

/// Limits of every actuated joint (the order of the torque solver's `actuated`).
pub fn actuated_joints(
    model: &Model,
    actuated_joints: &[usize],
    config: &LimitsConfig,
) -> Vec<ActuatedJoint> {
    let effort = model::actuation::effort_limits(model);
    actuated_joints
        .iter()
        .map(|&j| {
            let l = model.limits[j];
            ActuatedJoint {
                joint: j,
                tau_max: config.torque_fraction * effort[j],
                q_min: l.lower,
                q_max: l.upper,
                v_max: l.velocity,
            }
        })
        .collect()
}

/// An acceleration interval `[lower, upper]` (rad/s²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AccelerationBounds {
    /// Lower bound.
    pub lower: f64,
    /// Upper bound.
    pub upper: f64,
}

/// Acceleration bounds of one joint at `(q, v)` for a step `dt` (docs/ihwbc.md, "Limits";
/// Del Prete 2018 §III–IV), with `a` held over the step (`q⁺ = q + dt v + ½dt² a`,
/// `v⁺ = v + dt a`): the intersection of `|a| <= a_max`, the velocity bound `|v⁺| <= v_max`,
/// the parabola-aware position bound and the viability bound that keeps
/// `|v⁺| <= √(2 a_M d⁺)` with `d⁺` the distance of `q⁺` to the limit, so the joint can always
/// brake at `a_M` before its limit. When the state is not viable (after an impact, say) and
/// the interval is empty, the bound on the side of the limit being approached wins.
pub fn viable_acceleration(
    j: &ActuatedJoint,
    q: f64,
    v: f64,
    dt: f64,
    a_max: f64,
    a_brake: f64,
) -> AccelerationBounds {
    let dt2 = dt * dt;
    let (mut lo, mut hi) = (-a_max, a_max);
    // velocity: |v + dt a| <= v_max
    hi = hi.min((j.v_max - v) / dt);
    lo = lo.max((-j.v_max - v) / dt);
    // position: q⁺ within [q_min, q_max], aware that the parabola may peak inside the step
    hi = hi.min(position_upper(j.q_max - q, v, dt));
    lo = lo.max(-position_upper(q - j.q_min, -v, dt));
    // viability: v⁺ <= √(2 a_M (q_max - q⁺)) and the mirror
    hi = hi.min(viability_upper(j.q_max - q, v, dt, dt2, a_brake));
    lo = lo.max(-viability_upper(q - j.q_min, -v, dt, dt2, a_brake));
    if lo > hi {
        // favour the limit the joint moves toward
        if v >= 0.0 {
            lo = hi;
        } else {
            hi = lo;
        }
    }
    // never more than q̈_max, even to save a joint that can no longer stop in time
    AccelerationBounds {
        lower: lo.clamp(-a_max, a_max),
        upper: hi.clamp(-a_max, a_max),
    }
}

/// Upper acceleration bound keeping `q⁺ <= q_max` with `d = q_max - q` (Del Prete 2018 eq. 12
/// and its parabola case): for `v > 0` the bound `2(d - dt v)/dt²` holds unless the parabola's
/// apex lies inside the step, where `-v²/(2d)` stops the joint exactly at the limit.
fn position_upper(d: f64, v: f64, dt: f64) -> f64 {
    let naive = 2.0 * (d - dt * v) / (dt * dt);
    if v <= 0.0 || naive > -v / dt {
        return naive;
    }
    if d <= 0.0 {
        return -v / dt;
    }
    (-v * v / (2.0 * d)).min(-v / dt)
}

/// Largest `a` with `v + dt a <= √(2 a_M (d - dt v - ½dt² a))` (Del Prete 2018 eq. 17): the
/// larger root of `dt² a² + (2 dt v + a_M dt²) a + v² - 2 a_M (d - dt v) = 0`, and never below
/// `-v/dt` (stopping within the step is always allowed).
fn viability_upper(d: f64, v: f64, dt: f64, dt2: f64, a_brake: f64) -> f64 {
    let b = 2.0 * dt * v + a_brake * dt2;
    let c = v * v - 2.0 * a_brake * (d - dt * v);
    let disc = b * b - 4.0 * dt2 * c;
    if disc < 0.0 {
        return -v / dt;
    }
    ((-b + disc.sqrt()) / (2.0 * dt2)).max(-v / dt)
}

#[cfg(test)]
mod tests {
    use super::*;

    const J: ActuatedJoint = ActuatedJoint {
        joint: 0,
        tau_max: 1.0,
        q_min: -1.0,
        q_max: 1.0,
        v_max: 3.0,
    };

    struct Lcg(u64);
    impl Lcg {
        fn uniform(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The physical oracle: a 1 ms double integrator pushed toward its limit as hard as the
    /// bounds allow, from random viable states, never leaves its range or its velocity limit,
    /// while the naive one-step position bound does.
    #[test]
    fn a_joint_driven_at_its_bound_stops_inside_its_range() {
        let (dt, a_max, a_brake) = (1e-3, 10.0, 10.0);
        let mut rng = Lcg(3);
        let mut naive_overshoots = 0;
        for run in 0..1000 {
            // odd runs drive toward the lower limit (the mirrored bounds)
            let s = if run % 2 == 0 { 1.0 } else { -1.0 };
            let q0 = s * (-0.9 + 1.8 * rng.uniform());
            let reach = (2.0 * a_brake * (J.q_max - s * q0)).sqrt().min(J.v_max);
            let v0 = s * reach * rng.uniform();
            let (mut q, mut v) = (q0, v0);
            let (mut qn, mut vn) = (q0, v0);
            for _ in 0..3000 {
                let b = viable_acceleration(&J, q, v, dt, a_max, a_brake);
                assert!(b.lower <= b.upper + 1e-9, "empty interval at q {q}, v {v}");
                let a = if s > 0.0 { b.upper } else { b.lower };
                q += dt * v + 0.5 * dt * dt * a;
                v += dt * a;
                assert!(
                    (J.q_min - 1e-9..=J.q_max + 1e-9).contains(&q),
                    "q {q} out of range"
                );
                assert!(v.abs() <= J.v_max + 1e-9, "v {v}");
                let gap = if s > 0.0 { J.q_max - qn } else { qn - J.q_min };
                let an = s * (2.0 * (gap - dt * s * vn) / (dt * dt)).clamp(-a_max, a_max);
                qn += dt * vn + 0.5 * dt * dt * an;
                vn += dt * an;
            }
            if !(J.q_min - 1e-6..=J.q_max + 1e-6).contains(&qn) {
                naive_overshoots += 1;
            }
        }
        assert!(
            naive_overshoots > 200,
            "the test must be able to fail: the naive bound overshot {naive_overshoots} times"
        );
    }

    #[test]
    fn far_from_its_limits_a_joint_keeps_the_whole_acceleration_range() {
        let b = viable_acceleration(&J, 0.0, 0.1, 1e-3, 10.0, 10.0);
        assert_eq!((b.lower, b.upper), (-10.0, 10.0));
    }

    #[test]
    fn a_joint_past_its_limit_is_pulled_back() {
        let b = viable_acceleration(&J, 1.01, 0.5, 1e-3, 10.0, 10.0);
        assert!(b.upper < 0.0 && b.lower <= b.upper, "{b:?}");
    }
}
