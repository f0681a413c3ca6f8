//! The capture step of a standing robot (docs/draco3.md "Push recovery by stepping"): the
//! instantaneous capture point (ICP, the DCM `ξ = x + ẋ/ω`) moves as `ξ̇ = ω (ξ − p)`
//! (Pratt et al., Humanoids 2006; Englsberger et al., IROS 2011), so once it leaves the
//! support polygon no centre of pressure `p` inside it brings it back: the ankle strategy has
//! lost, and a foot must land near where the ICP will be. With the CoP held at the point of the
//! support nearest the ICP — both soles' polygon while the swing sole unloads, the stance
//! sole's in the swing — the ICP after a time `t` is `ξ(t) = p + (ξ₀ − p) e^{ωt}` on each
//! phase; the swing sole lands `landing_margin` beyond the ICP predicted at its touchdown,
//! within the step limits, and only when the new support polygon then holds it. Until the
//! lift-off the landing is recomputed from the ICP as it moves ([`retarget`]).

use crate::footstep::{check_step, Footstep, Side, SolePose, StepLimits};
use nalgebra::{Vector2, Vector3};
use serde::Deserialize;

/// When and how a standing robot steps to catch itself (`[capture]` of the robot's
/// `wbc.toml`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CaptureConfig {
    /// Whether the planner steps at all.
    pub enabled: bool,
    /// The rim of each sole the CoP does not reach in practice (m): an ICP past the soles
    /// less this rim starts a step.
    pub icp_margin: f64,
    /// From the decision to the lift-off (s): the swing sole unloads meanwhile.
    pub transfer: f64,
    /// Swing duration (s).
    pub t_ss: f64,
    /// Double support after the touchdown, to rest (s).
    pub t_ds: f64,
    /// Swing apex (m).
    pub swing_height: f64,
    /// How far beyond the predicted ICP the sole lands (m), along the step.
    pub landing_margin: f64,
}

impl CaptureConfig {
    /// Time from the decision to the touchdown `T` (s).
    pub fn time_to_touchdown(&self) -> f64 {
        self.transfer + self.t_ss
    }

    /// The part of a footprint the CoP reaches: `icp_margin` less on every side.
    pub fn reach(&self, foot: &Footprint) -> Footprint {
        Footprint {
            half_length: (foot.half_length - self.icp_margin).max(0.0),
            half_width: (foot.half_width - self.icp_margin).max(0.0),
        }
    }
}

/// A sole's footprint: half its length and half its width (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Half the length, along the sole's x (m).
    pub half_length: f64,
    /// Half the width (m).
    pub half_width: f64,
}

/// The convex hull of the footprints of some soles on flat ground, counter-clockwise.
#[derive(Clone, Debug, PartialEq)]
pub struct SupportPolygon {
    vertices: Vec<Vector2<f64>>,
}

impl SupportPolygon {
    /// The hull of the footprints of `soles` (Andrew's monotone chain).
    pub fn of(soles: &[SolePose], foot: &Footprint) -> Self {
        let mut pts: Vec<Vector2<f64>> = soles.iter().flat_map(|s| corners(s, foot)).collect();
        pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        let mut hull: Vec<Vector2<f64>> = Vec::with_capacity(pts.len() + 1);
        let turns_left = |h: &[Vector2<f64>], p| cross(h[h.len() - 2], h[h.len() - 1], p) > 0.0;
        // the lower chain, left to right, then the upper one back
        for &p in &pts {
            while hull.len() >= 2 && !turns_left(&hull, p) {
                hull.pop();
            }
            hull.push(p);
        }
        let lower = hull.len() + 1;
        for &p in pts.iter().rev().skip(1) {
            while hull.len() >= lower && !turns_left(&hull, p) {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
        SupportPolygon { vertices: hull }
    }

    /// The edges, each from a vertex to the next.
    fn edges(&self) -> impl Iterator<Item = (Vector2<f64>, Vector2<f64>)> + '_ {
        let n = self.vertices.len();
        (0..n).map(move |i| (self.vertices[i], self.vertices[(i + 1) % n]))
    }

    /// How far `p` lies inside the polygon (m): the distance to the nearest edge's line,
    /// negative outside.
    pub fn depth(&self, p: Vector2<f64>) -> f64 {
        self.edges()
            .map(|(a, b)| cross(a, b, p) / (b - a).norm())
            .fold(f64::INFINITY, f64::min)
    }

    /// The CoP that holds the ICP `p` back best: `p` itself inside the polygon, else the
    /// boundary's point nearest it.
    pub fn cop_toward(&self, p: Vector2<f64>) -> Vector2<f64> {
        if self.depth(p) >= 0.0 {
            p
        } else {
            self.nearest_on_boundary(p)
        }
    }

    /// The point of the polygon's boundary nearest `p`.
    pub fn nearest_on_boundary(&self, p: Vector2<f64>) -> Vector2<f64> {
        self.edges()
            .map(|(a, b)| {
                let d = b - a;
                a + d * ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
            })
            .min_by(|x, y| (x - p).norm().total_cmp(&(y - p).norm()))
            .unwrap_or(p)
    }
}

/// `(b − a) × (p − a)`: positive when `p` is left of the line from `a` to `b`.
fn cross(a: Vector2<f64>, b: Vector2<f64>, p: Vector2<f64>) -> f64 {
    let (u, v) = (b - a, p - a);
    u.x * v.y - u.y * v.x
}

/// The four corners of a sole's footprint on the ground plane.
fn corners(s: &SolePose, foot: &Footprint) -> [Vector2<f64>; 4] {
    let (l, w) = (foot.half_length, foot.half_width);
    [(l, w), (-l, w), (-l, -w), (l, -w)].map(|(x, y)| {
        let c = s.position + s.orientation * Vector3::new(x, y, 0.0);
        c.xy()
    })
}

/// The ICP `t` seconds from now with the CoP held at `cop`: `ξ(t) = p + (ξ₀ − p) e^{ωt}`
/// (the LIPM's divergent component, Englsberger 2011 eq. 6).
pub fn predicted_icp(icp: Vector2<f64>, cop: Vector2<f64>, omega: f64, t: f64) -> Vector2<f64> {
    cop + (icp - cop) * (omega * t).exp()
}

/// A capture step and what it was planned from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureStep {
    /// Where the swing sole lands.
    pub footstep: Footstep,
    /// The ICP predicted at the touchdown (m).
    pub predicted_icp: Vector2<f64>,
    /// How far inside the new support polygon (the soles less `icp_margin`) the predicted ICP
    /// lies (m).
    pub depth_after: f64,
}

/// The step of one of `swing_sides` that catches a robot standing on `feet` (`[left, right]`)
/// whose ICP is `icp`, or
/// `None` while the ICP is inside the polygon the CoP reaches (the soles less `icp_margin`: the
/// ankle holds it). Of two capturing steps (whose new support holds the predicted ICP), the
/// shorter; when none captures, the one that leaves the predicted ICP least outside, if that
/// is `landing_margin` less than without a step (a second step may finish the job; a step
/// that only takes the CoP off the sole holding it is not taken).
pub fn capture_step(
    feet: &[SolePose; 2],
    swing_sides: &[Side],
    icp: Vector2<f64>,
    omega: f64,
    foot: &Footprint,
    cfg: &CaptureConfig,
    limits: &StepLimits,
) -> Option<CaptureStep> {
    let support = SupportPolygon::of(feet, &cfg.reach(foot));
    if !cfg.enabled || support.depth(icp) >= 0.0 {
        return None;
    }
    let steps: Vec<CaptureStep> = swing_sides
        .iter()
        .filter_map(|&swing| retarget(feet, swing, icp, omega, foot, cfg, limits, cfg.transfer))
        .collect();
    let travel = |c: &CaptureStep| {
        let k = c.footstep.side.index();
        (c.footstep.pose.position - feet[k].position).norm()
    };
    let capturing = steps
        .iter()
        .filter(|c| c.depth_after >= 0.0)
        .min_by(|a, b| travel(a).total_cmp(&travel(b)));
    let standing = support.depth(predicted_icp(
        icp,
        support.cop_toward(icp),
        omega,
        cfg.time_to_touchdown(),
    ));
    let best = || {
        steps
            .iter()
            .filter(|c| c.depth_after > standing + cfg.landing_margin)
            .max_by(|a, b| a.depth_after.total_cmp(&b.depth_after))
    };
    capturing.or_else(best).copied()
}

/// The capture step of `swing`, lifting off `to_lift_off` seconds from now, for the ICP `icp`:
/// `to_lift_off` with the CoP at the point of both soles' polygon nearest the ICP, then `t_ss`
/// at the stance sole's (each polygon of the soles less `icp_margin`). It also says where a
/// step already decided should land as the ICP moves on (a push still acting moves it faster
/// than the prediction assumed). `None` when no landing is within the limits.
#[allow(clippy::too_many_arguments)]
pub fn retarget(
    feet: &[SolePose; 2],
    swing: Side,
    icp: Vector2<f64>,
    omega: f64,
    foot: &Footprint,
    cfg: &CaptureConfig,
    limits: &StepLimits,
    to_lift_off: f64,
) -> Option<CaptureStep> {
    let reach = cfg.reach(foot);
    let support = SupportPolygon::of(feet, &reach);
    let cop = support.cop_toward(icp);
    let lift_off = predicted_icp(icp, cop, omega, to_lift_off.max(0.0));
    let stance = SupportPolygon::of(&[feet[swing.other().index()]], &reach);
    let xi_t = predicted_icp(lift_off, stance.cop_toward(lift_off), omega, cfg.t_ss);
    landing(feet, swing, xi_t, &reach, cfg, limits)
}

/// Where `swing` lands to put the predicted ICP `xi_t` inside the new support: in the stance
/// sole's frame, `landing_margin` beyond it forward or back, at least the nominal width to
/// the side, clamped to the step limits; the stance sole's heading.
fn landing(
    feet: &[SolePose; 2],
    swing: Side,
    xi_t: Vector2<f64>,
    foot: &Footprint,
    cfg: &CaptureConfig,
    limits: &StepLimits,
) -> Option<CaptureStep> {
    let stance = feet[swing.other().index()];
    let rel = stance.orientation.inverse()
        * (Vector3::new(xi_t.x, xi_t.y, stance.position.z) - stance.position);
    let forward = (rel.x + cfg.landing_margin * rel.x.signum())
        .clamp(-limits.max_backward, limits.max_forward);
    let lateral = (rel.y * swing.sign() + cfg.landing_margin)
        .max(limits.nominal_width)
        .min(limits.max_width);
    let position =
        stance.position + stance.orientation * Vector3::new(forward, lateral * swing.sign(), 0.0);
    let footstep = Footstep {
        pose: SolePose::flat(position, stance.yaw()),
        side: swing,
    };
    check_step(&stance, &footstep, limits, 0).ok()?;
    let after = SupportPolygon::of(&[stance, footstep.pose], foot);
    Some(CaptureStep {
        footstep,
        predicted_icp: xi_t,
        depth_after: after.depth(xi_t),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const FOOT: Footprint = Footprint {
        half_length: 0.09,
        half_width: 0.04,
    };

    fn cfg() -> CaptureConfig {
        CaptureConfig {
            enabled: true,
            icp_margin: 0.01,
            transfer: 0.15,
            t_ss: 0.4,
            t_ds: 0.3,
            swing_height: 0.05,
            landing_margin: 0.05,
        }
    }

    fn feet() -> [SolePose; 2] {
        [
            SolePose::flat(Vector3::new(0.0, 0.11, 0.0), 0.0),
            SolePose::flat(Vector3::new(0.0, -0.11, 0.0), 0.0),
        ]
    }

    /// ω of a CoM 0.7 m above the soles.
    const OMEGA: f64 = 3.74;

    #[test]
    fn the_support_polygon_of_two_soles_is_their_outer_rectangle() {
        let s = SupportPolygon::of(&feet(), &FOOT);
        assert_eq!(s.vertices.len(), 4);
        assert!((s.depth(Vector2::zeros()) - 0.09).abs() < 1e-12);
        assert!((s.depth(Vector2::new(0.0, 0.14)) - 0.01).abs() < 1e-12);
        assert!((s.depth(Vector2::new(0.12, 0.0)) + 0.03).abs() < 1e-12);
        let e = s.nearest_on_boundary(Vector2::new(0.2, 0.05));
        assert!((e - Vector2::new(0.09, 0.05)).norm() < 1e-12);
        // a staggered stance: the hull has six corners, and the diagonal edge counts
        let mut f = feet();
        f[0].position.x = 0.3;
        let s = SupportPolygon::of(&f, &FOOT);
        assert_eq!(s.vertices.len(), 6);
        assert!(s.depth(Vector2::new(0.15, 0.0)) > 0.0);
        assert!(s.depth(Vector2::new(0.3, -0.11)) < 0.0);
    }

    #[test]
    fn an_icp_the_ankle_holds_takes_no_step() {
        let (f, c, l) = (feet(), cfg(), StepLimits::default());
        for p in [[0.0, 0.0], [0.07, 0.0], [-0.07, 0.1], [0.0, -0.135]] {
            let icp = Vector2::new(p[0], p[1]);
            assert_eq!(
                capture_step(&f, &Side::BOTH, icp, OMEGA, &FOOT, &c, &l),
                None,
                "{p:?}"
            );
        }
        let off = CaptureConfig {
            enabled: false,
            ..c
        };
        assert_eq!(
            capture_step(
                &f,
                &Side::BOTH,
                Vector2::new(0.12, 0.0),
                OMEGA,
                &FOOT,
                &off,
                &l
            ),
            None
        );
    }

    #[test]
    fn a_forward_icp_steps_beyond_where_it_will_be_at_touchdown() {
        let (f, c, l) = (feet(), cfg(), StepLimits::default());
        let icp = Vector2::new(0.10, 0.01);
        let s = capture_step(&f, &Side::BOTH, icp, OMEGA, &FOOT, &c, &l).expect("a step");
        // the CoP on the front edge of both soles' reach, then of the stance sole's
        let edge = FOOT.half_length - c.icp_margin;
        let xi_t = edge + (icp.x - edge) * (OMEGA * c.time_to_touchdown()).exp();
        assert!((s.predicted_icp.x - xi_t).abs() < 1e-12);
        let u = s.footstep.pose.position;
        assert!((u.x - (xi_t + c.landing_margin)).abs() < 1e-12, "{u}");
        // on one sole the ICP runs away from it sideways too: the step widens
        let stance = f[s.footstep.side.other().index()];
        let width = (u.y - stance.position.y).abs();
        assert!(width > l.nominal_width && width <= l.max_width, "{width}");
        assert!(s.depth_after > 0.0);
        check_step(&f[s.footstep.side.other().index()], &s.footstep, &l, 0).unwrap();
    }

    #[test]
    fn a_backward_icp_steps_back_within_the_limit_as_far_as_it_can() {
        let (f, c, l) = (feet(), cfg(), StepLimits::default());
        let s = capture_step(
            &f,
            &Side::BOTH,
            Vector2::new(-0.095, 0.0),
            OMEGA,
            &FOOT,
            &c,
            &l,
        )
        .expect("a step");
        assert!(s.footstep.pose.position.x < -0.09);
        assert!(s.footstep.pose.position.x >= -l.max_backward - 1e-12);
        assert!(s.depth_after >= 0.0);
        // an ICP that will run past any reachable backward foothold: the longest step back,
        // which leaves it less far out than standing would
        let s = capture_step(
            &f,
            &Side::BOTH,
            Vector2::new(-0.2, 0.0),
            OMEGA,
            &FOOT,
            &c,
            &l,
        )
        .expect("a step");
        assert!((s.footstep.pose.position.x + l.max_backward).abs() < 1e-12);
        assert!(s.depth_after < 0.0);
    }

    #[test]
    fn a_lateral_icp_past_the_loaded_sole_takes_no_step_it_cannot_land() {
        // the left sole carries the ICP: lifting it gives up the CoP that holds it, and the
        // right foot cannot cross over; no landing leaves the predicted ICP less far out
        let (f, c, l) = (feet(), cfg(), StepLimits::default());
        assert_eq!(
            capture_step(
                &f,
                &Side::BOTH,
                Vector2::new(0.0, 0.16),
                OMEGA,
                &FOOT,
                &c,
                &l
            ),
            None
        );
    }
}
