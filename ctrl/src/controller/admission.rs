//! Which requests each behaviour admits, and what they start: the controller's one table of
//! requested transitions (the reasons for a refusal are in `refusal.rs`).

use super::balance::Balance;
use super::behaviour::{Behaviour, Drive};
use super::gantry::{FootOsc, GravComp};
use super::initialize::Initialize;
use super::one_leg::OneLeg;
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
