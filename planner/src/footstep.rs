//! Footstep generation from the current stance feet (PnC `DCMTrajectoryManager::
//! {walkForward, walkInPlace, turnLeft, strafeLeft, ...}` generalised): a mid-foot frame walks
//! by per-step increments `(Δx, Δy, Δψ)`, each footprint sits `±w/2` to its side, and the last
//! step squares the feet up. Every step is checked against kinematic limits.

use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

/// Which foot (DRACO 3's one left/right, `model::description::Side`).
pub use model::description::Side;

/// Pose of a sole frame (`*_foot_contact`) in the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolePose {
    /// Position (m).
    pub position: Vector3<f64>,
    /// Orientation.
    pub orientation: UnitQuaternion<f64>,
}

impl SolePose {
    /// Yaw of the sole (rad).
    pub fn yaw(&self) -> f64 {
        self.orientation.euler_angles().2
    }
    /// A pose on flat ground at `position` with heading `yaw`.
    pub fn flat(position: Vector3<f64>, yaw: f64) -> Self {
        SolePose {
            position,
            orientation: UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
        }
    }
}

/// One footprint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footstep {
    /// Where the sole lands.
    pub pose: SolePose,
    /// Which foot.
    pub side: Side,
}

/// Kinematic limits of one step, in the frame of the stance sole (x forward, y to the side of
/// the swing foot).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct StepLimits {
    /// Nominal distance between the sole centres (m), PnC `nominal_footwidth`.
    pub nominal_width: f64,
    /// Largest forward offset of the landing foot (m).
    pub max_forward: f64,
    /// Largest backward offset (m).
    pub max_backward: f64,
    /// Smallest lateral distance between the soles (m): keeps the feet from colliding.
    pub min_width: f64,
    /// Largest lateral distance (m).
    pub max_width: f64,
    /// Largest yaw change between the stance and the landing sole (rad).
    pub max_turn: f64,
    /// Highest swing a walk may ask for (m): the sole's rise above the line between its
    /// footprints, inside the leg's reach at the nominal base height.
    #[serde(default = "StepLimits::default_max_swing_height")]
    pub max_swing_height: f64,
    /// Shortest step time a walk may ask for (s): one double plus one single support.
    #[serde(default = "StepLimits::default_min_step_time")]
    pub min_step_time: f64,
}

impl StepLimits {
    fn default_max_swing_height() -> f64 {
        0.30
    }

    fn default_min_step_time() -> f64 {
        0.75
    }
}

impl Default for StepLimits {
    fn default() -> Self {
        StepLimits {
            nominal_width: 0.22,
            max_forward: 0.45,
            max_backward: 0.2,
            min_width: 0.16,
            max_width: 0.40,
            max_turn: 0.35,
            max_swing_height: Self::default_max_swing_height(),
            min_step_time: Self::default_min_step_time(),
        }
    }
}

/// What to walk: totals over the sequence. With no length, turn, strafe or width, the soles
/// step back onto their own footprints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkRequest {
    /// Number of footsteps; 0 picks the fewest the limits allow (at least 2).
    pub n_steps: usize,
    /// Forward distance between consecutive footprints (m); negative walks backward.
    pub step_length: f64,
    /// Distance between the soles (m); 0 uses the nominal width.
    pub step_width: f64,
    /// Total yaw change (rad), positive to the left.
    pub turn: f64,
    /// Total lateral displacement (m), positive to the left.
    pub strafe: f64,
    /// First swing foot; `None` chooses the foot on the side of the turn or strafe (the right
    /// foot when there is neither, as in PnC).
    pub first_swing: Option<Side>,
}

impl WalkRequest {
    /// `n` steps in place.
    pub fn in_place(n: usize) -> Self {
        WalkRequest {
            n_steps: n,
            step_length: 0.0,
            step_width: 0.0,
            turn: 0.0,
            strafe: 0.0,
            first_swing: None,
        }
    }
}

/// Why a request cannot be walked.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FootstepError {
    /// A step leaves the kinematic limits.
    #[error("step {step}: {what} {value:.3} outside [{min:.3}, {max:.3}]")]
    OutOfLimits {
        /// Index of the step (0-based).
        step: usize,
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: f64,
        /// Lower limit.
        min: f64,
        /// Upper limit.
        max: f64,
    },
    /// Non-finite or otherwise unusable request.
    #[error("invalid walk request: {0}")]
    Invalid(&'static str),
}

/// The mid-foot frame of two soles: midpoint, mean heading.
pub fn mid_frame(left: &SolePose, right: &SolePose) -> SolePose {
    let p = (left.position + right.position) / 2.0;
    let yl = left.yaw();
    SolePose::flat(p, yl + wrap_angle(right.yaw() - yl) / 2.0)
}

/// An angle wrapped into `[-π, π)`.
fn wrap_angle(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

fn offset(frame: &SolePose, dx: f64, dy: f64, dyaw: f64) -> SolePose {
    let p = frame.position + frame.orientation * Vector3::new(dx, dy, 0.0);
    SolePose::flat(p, frame.yaw() + dyaw)
}

/// The footsteps of `req` from the stance soles `feet` (`[left, right]`), each checked with
/// [`check_step`].
pub fn generate(
    feet: &[SolePose; 2],
    req: &WalkRequest,
    limits: &StepLimits,
) -> Result<Vec<Footstep>, FootstepError> {
    let finite = [req.step_length, req.step_width, req.turn, req.strafe]
        .iter()
        .all(|x| x.is_finite());
    if !finite {
        return Err(FootstepError::Invalid("non-finite parameter"));
    }
    let width = if req.step_width > 0.0 {
        req.step_width
    } else {
        limits.nominal_width
    };
    let lead = if req.strafe > 0.0 {
        Side::Left
    } else {
        Side::Right
    };
    let n = if req.n_steps > 0 {
        req.n_steps
    } else {
        steps_needed(feet, req, limits, width)
    };
    let first = req.first_swing.unwrap_or(if req.strafe != 0.0 {
        lead
    } else if req.turn > 0.0 {
        Side::Left
    } else {
        Side::Right
    });
    // progressing steps move the mid frame; the last squares the feet up. A strafe moves the
    // mid frame only when the lead foot (on the strafe side) steps out, so the trailing foot
    // closes back to the nominal width.
    let moves = n.saturating_sub(1).max(1);
    let lead_moves = (0..n.saturating_sub(1))
        .filter(|k| (if k % 2 == 0 { first } else { first.other() }) == lead)
        .count();
    if req.strafe != 0.0 && lead_moves == 0 {
        return Err(FootstepError::Invalid("a strafe needs at least two steps"));
    }
    let dyaw = req.turn / moves as f64;
    let dy = req.strafe / lead_moves.max(1) as f64;
    // in place at the current stance (no motion, no width asked): each sole steps back onto
    // its own footprint
    let in_place =
        req.step_length == 0.0 && req.turn == 0.0 && req.strafe == 0.0 && req.step_width <= 0.0;
    let mut mid = mid_frame(&feet[0], &feet[1]);
    let mut cur = *feet;
    let mut out = Vec::with_capacity(n);
    let mut side = first;
    for k in 0..n {
        if k + 1 < n {
            let lateral = if side == lead { dy } else { 0.0 };
            mid = offset(&mid, req.step_length, lateral, dyaw);
        }
        let pose = if in_place {
            let f = feet[side.index()];
            SolePose::flat(f.position, f.yaw())
        } else {
            let p = offset(&mid, 0.0, side.sign() * width / 2.0, 0.0);
            SolePose {
                position: Vector3::new(p.position.x, p.position.y, mid.position.z),
                ..p
            }
        };
        let step = Footstep { pose, side };
        check_step(&cur[side.other().index()], &step, limits, k)?;
        cur[side.index()] = pose;
        out.push(step);
        side = side.other();
    }
    Ok(out)
}

/// The fewest footsteps a request without a count needs: the progressing steps the turn needs,
/// and twice the lead-foot steps the strafe needs, then one squaring the feet. The first step
/// turns from a stance sole that may already be half the feet's yaw spread off the mid frame,
/// so each step's share of the turn leaves that much of the limit free.
fn steps_needed(feet: &[SolePose; 2], req: &WalkRequest, limits: &StepLimits, width: f64) -> usize {
    let spread = wrap_angle(feet[1].yaw() - feet[0].yaw()).abs();
    let per_step = (limits.max_turn - spread / 2.0).max(0.1 * limits.max_turn);
    let by_turn = (req.turn.abs() / per_step).ceil() as usize;
    let leads = (req.strafe.abs() / (limits.max_width - width).max(1e-3)).ceil() as usize;
    by_turn.max(2 * leads).max(1) + 1
}

/// Checks a landing `step` against the `stance` sole: forward offset in
/// `[−max_backward, max_forward]`, lateral distance (towards the swing side) in
/// `[min_width, max_width]`, yaw change within `±max_turn`.
pub fn check_step(
    stance: &SolePose,
    step: &Footstep,
    limits: &StepLimits,
    index: usize,
) -> Result<(), FootstepError> {
    let rel = stance.orientation.inverse() * (step.pose.position - stance.position);
    let lateral = rel.y * step.side.sign();
    let dyaw = wrap_angle(step.pose.yaw() - stance.yaw());
    let checks = [
        (
            "forward offset",
            rel.x,
            -limits.max_backward,
            limits.max_forward,
        ),
        ("width", lateral, limits.min_width, limits.max_width),
        ("yaw change", dyaw, -limits.max_turn, limits.max_turn),
    ];
    for (what, value, min, max) in checks {
        if !(value >= min - 1e-9 && value <= max + 1e-9) {
            return Err(FootstepError::OutOfLimits {
                step: index,
                what,
                value,
                min,
                max,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feet() -> [SolePose; 2] {
        [
            SolePose::flat(Vector3::new(0.0, 0.11, 0.0), 0.0),
            SolePose::flat(Vector3::new(0.0, -0.11, 0.0), 0.0),
        ]
    }

    #[test]
    fn forward_walk_advances_by_the_step_length_and_squares_up() {
        let req = WalkRequest {
            n_steps: 5,
            step_length: 0.25,
            ..WalkRequest::in_place(0)
        };
        let s = generate(&feet(), &req, &StepLimits::default()).unwrap();
        let xs: Vec<f64> = s.iter().map(|f| f.pose.position.x).collect();
        for (a, b) in xs.iter().zip([0.25, 0.5, 0.75, 1.0, 1.0]) {
            assert!((a - b).abs() < 1e-12, "{xs:?}");
        }
        assert_eq!(s[0].side, Side::Right);
        assert_eq!(s[4].side, Side::Right);
    }

    #[test]
    fn turn_in_place_reaches_the_total_yaw() {
        let req = WalkRequest {
            turn: std::f64::consts::FRAC_PI_2,
            ..WalkRequest::in_place(0)
        };
        let l = StepLimits::default();
        let s = generate(&feet(), &req, &l).unwrap();
        assert_eq!(s[0].side, Side::Left);
        let last = s.last().unwrap().pose.yaw();
        assert!((last - std::f64::consts::FRAC_PI_2).abs() < 1e-9);
        let prev = s[s.len() - 2].pose.yaw();
        assert!((prev - last).abs() < 1e-9, "feet end parallel");
    }

    #[test]
    fn a_half_turn_from_feet_not_quite_parallel_keeps_every_step_in_its_limit() {
        // as a walk leaves them: the right sole 10 mrad off the left
        let feet = [
            SolePose::flat(Vector3::new(0.0, 0.11, 0.0), 0.0),
            SolePose::flat(Vector3::new(0.0, -0.11, 0.0), -0.01),
        ];
        let req = WalkRequest {
            turn: std::f64::consts::PI,
            ..WalkRequest::in_place(0)
        };
        // (with each step's share at the whole limit, the first broke it: 0.354 rad)
        let s = generate(&feet, &req, &StepLimits::default()).unwrap();
        // half round from the mid frame's heading
        let last = s.last().unwrap().pose.yaw();
        let want = -0.005 + std::f64::consts::PI;
        assert!(wrap_angle(last - want).abs() < 1e-9, "{last}");
    }

    #[test]
    fn over_long_step_is_refused() {
        let req = WalkRequest {
            n_steps: 3,
            step_length: 0.6,
            ..WalkRequest::in_place(0)
        };
        let e = generate(&feet(), &req, &StepLimits::default()).unwrap_err();
        assert!(matches!(
            e,
            FootstepError::OutOfLimits {
                step: 0,
                what: "forward offset",
                ..
            }
        ));
    }
}
