//! Why the controller refuses a behaviour request, and what the operator does instead: each
//! request's precondition, as [`super::Controller::request`] checks it, in words.

use super::{Request, StateId};

/// A request the current state does not admit (the controller's state is unchanged).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{request} refused in state {state:?}: {hint}")]
pub struct Refused {
    /// The request's name, as `draco cmd` spells it.
    pub request: &'static str,
    /// The controller's state when it was refused.
    pub state: StateId,
    /// What to do first.
    pub hint: &'static str,
}

impl Refused {
    /// The refusal of `r` in `state`.
    pub fn of(r: &Request, state: StateId) -> Self {
        let hint = match r {
            Request::GravComp | Request::FootOsc { .. } => {
                "these need the base on the gantry with the WBC off: send damp or initialize first"
            }
            Request::Stand => {
                "stand starts from idle, initialize (on the gantry) or damping: send initialize first"
            }
            Request::Balance | Request::Stop => {
                "they apply while standing (balance, sway, squat): send initialize, then stand"
            }
            Request::Sway { .. } | Request::Squat { .. } => {
                "they start from balance, sway or squat: send balance (after stand) first"
            }
            Request::OneLeg { .. } => "one-leg starts from balance: send balance first",
            Request::Reach { .. } => {
                "reach starts from balance, its target finite and within 2 m of the stance: \
                 send balance first"
            }
            Request::Initialize | Request::Damp | Request::EStop => "it is always admitted",
        };
        Refused {
            request: r.name(),
            state,
            hint,
        }
    }
}
