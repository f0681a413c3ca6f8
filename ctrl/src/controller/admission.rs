//! Which requests each behaviour admits, and what they start: the controller's one table of
//! requested transitions (the reasons for a refusal are in `refusal.rs`).

use super::balance::Balance;
use super::behaviour::{Behaviour, Drive};
use super::gantry::{FootOsc, GravComp};
use super::initialize::Initialize;
use super::one_leg::OneLeg;
use super::reach::Reach;
use super::squat::Squat;
use super::standup::Standup;
use super::sway::Sway;
use super::{Controller, Refused, Request};

impl Controller {
    /// The behaviour `r` starts from the current one, or why it is refused.
    pub(super) fn admit(&self, r: &Request) -> Result<Behaviour, Refused> {
        let now = &self.behaviour;
        let wbc = &self.wbc;
        // the WBC is off: the robot hangs from the gantry or lies in damping
        let wbc_off = now.drive() != Drive::WholeBody;
        let standing = now.standing();
        // a reach ends by bringing its hand back
        if let (Request::Balance | Request::Stop, Behaviour::Reach(reach)) = (r, now) {
            return Ok(Behaviour::Reach(reach.returning(wbc)));
        }
        let next = match *r {
            Request::Damp | Request::EStop => Behaviour::Damping,
            Request::GravComp if wbc_off => Behaviour::GravComp(GravComp),
            Request::FootOsc {
                foot,
                amplitude,
                frequency,
            } if wbc_off => Behaviour::FootOsc(FootOsc::new(wbc, foot, amplitude, frequency)),
            Request::Initialize => Behaviour::Initialize(Initialize),
            Request::Stand
                if matches!(
                    now,
                    Behaviour::Initialize(_) | Behaviour::Idle | Behaviour::Damping
                ) =>
            {
                Behaviour::Standup(Standup::new())
            }
            Request::Reach {
                hand,
                target,
                duration,
            } if matches!(now, Behaviour::Balance(_)) && reachable(&target) => {
                let cfg = &self.shared.behavior.reach;
                let d = if duration > 0.0 {
                    duration
                } else {
                    cfg.duration
                };
                Behaviour::Reach(Reach::new(wbc, hand, target, d, cfg))
            }
            Request::Balance | Request::Stop if standing => {
                Behaviour::Balance(Balance::from_references(wbc))
            }
            Request::Sway {
                axis,
                amplitude,
                frequency,
            } if standing => Behaviour::Sway(Sway::new(wbc, axis, amplitude, frequency)),
            Request::Squat {
                amplitude,
                frequency,
            } if standing => Behaviour::Squat(Squat::new(amplitude, frequency)),
            Request::OneLeg {
                swing,
                height,
                duration,
            } if matches!(now, Behaviour::Balance(_)) => {
                Behaviour::OneLeg(OneLeg::new(wbc, swing, height, duration))
            }
            _ => return Err(Refused::of(r, now.id())),
        };
        Ok(next)
    }
}

/// Farthest reach target from the stance frame's origin the controller accepts (m): twice
/// the robot's arm span from the ground, beyond any pose.
const REACH_RANGE_MAX: f64 = 2.0;

/// Whether a reach target is a point the controller will move a hand to: finite and within
/// [`REACH_RANGE_MAX`] of the stance.
fn reachable(target: &[f64; 3]) -> bool {
    let n = target.iter().map(|x| x * x).sum::<f64>().sqrt();
    n.is_finite() && n <= REACH_RANGE_MAX
}
