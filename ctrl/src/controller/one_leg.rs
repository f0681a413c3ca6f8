//! Balance on one leg (PnC's single-leg test sequence; docs/draco3.md "Controller"): the CoM
//! moves over the stance foot, the swing foot unloads (force bound and weights ramp down over
//! `behavior.transition_dur`), leaves the contact set, rises by the lift height, holds, lands,
//! reloads, and the CoM returns to the middle of the feet; then Balance.

use super::balance::Balance;
use super::shared::{feet_mid, set_com_move, Shared};
use super::state_id::StateId;
use super::{Behaviour, Transition};
use crate::curves::min_jerk;
use crate::wbc::Wbc;
use model::description::Side;
use nalgebra::{Vector2, Vector3};

/// The phases, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Phase {
    /// The CoM moves over the stance foot.
    MoveComToFoot,
    /// The swing foot unloads.
    Unloading,
    /// The swing foot rises.
    Lift,
    /// The swing foot is held up.
    Hold,
    /// The swing foot comes down.
    Land,
    /// The swing foot reloads.
    Reloading,
    /// The CoM returns to the middle of the feet.
    MoveComToCenter,
}

/// The one-leg sequence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct OneLeg {
    swing: Side,
    height: f64,
    hold: f64,
    com_from: Vector2<f64>,
    com_to: Vector2<f64>,
    foot_start: Vector3<f64>,
    phase: Phase,
}

impl OneLeg {
    /// Lift foot `swing` by `height` for `hold` seconds, starting from the WBC's CoM reference
    /// towards the stance sole.
    pub fn new(wbc: &Wbc, swing: Side, height: f64, hold: f64) -> Self {
        let stance = wbc.data().o_m_f[wbc.contact_frame(swing.other().index())].translation;
        OneLeg {
            swing,
            height,
            hold,
            com_from: wbc.tasks().com.com_des,
            com_to: Vector2::new(stance.x, stance.y),
            foot_start: Vector3::zeros(),
            phase: Phase::MoveComToFoot,
        }
    }

    /// The state id of the current phase.
    pub fn id(&self) -> StateId {
        match self.phase {
            Phase::MoveComToFoot => StateId::MoveComToFoot,
            Phase::Unloading => StateId::ContactTransitionEnd,
            Phase::Lift => StateId::LiftFoot,
            Phase::Hold => StateId::HoldFoot,
            Phase::Land => StateId::LandFoot,
            Phase::Reloading => StateId::ContactTransitionStart,
            Phase::MoveComToCenter => StateId::MoveComToCenter,
        }
    }

    fn to(self, phase: Phase) -> Transition {
        Transition::To(Behaviour::OneLeg(OneLeg { phase, ..self }))
    }

    /// The current phase's references; the next phase once it ends.
    pub fn step(&mut self, s: &Shared, wbc: &mut Wbc) -> Transition {
        let (b, e, now, sw) = (&s.behavior, s.elapsed(), s.t, self.swing.index());
        match self.phase {
            Phase::MoveComToFoot => {
                set_com_move(wbc, self.com_from, self.com_to, b.com_move_dur, e);
                if e >= b.com_move_dur {
                    wbc.release_contact(sw, now, b.transition_dur);
                    return self.to(Phase::Unloading);
                }
            }
            Phase::Unloading if e >= b.transition_dur => {
                wbc.remove_contact(sw);
                self.foot_start = wbc.tasks().foot_pos[sw].pos_des;
                return self.to(Phase::Lift);
            }
            Phase::Lift | Phase::Land => return self.foot_move(s, wbc),
            Phase::Hold if e >= self.hold => return self.to(Phase::Land),
            Phase::Reloading if e >= b.transition_dur => {
                self.com_from = wbc.tasks().com.com_des;
                self.com_to = feet_mid(wbc);
                return self.to(Phase::MoveComToCenter);
            }
            Phase::MoveComToCenter => {
                set_com_move(wbc, self.com_from, self.com_to, b.com_move_dur, e);
                if e >= b.com_move_dur {
                    let balance = Balance::new(self.com_to, wbc.tasks().com.z_des);
                    return Transition::To(Behaviour::Balance(balance));
                }
            }
            _ => {}
        }
        Transition::Stay
    }

    /// The swing sole's height, minimum jerk over `behavior.foot_move_dur`: up by the lift
    /// height, or back down; at the end of the descent the foot rejoins the contact set.
    fn foot_move(&mut self, s: &Shared, wbc: &mut Wbc) -> Transition {
        let (b, e, sw) = (&s.behavior, s.elapsed(), self.swing.index());
        let lifting = self.phase == Phase::Lift;
        let (from, to) = if lifting {
            (0.0, self.height)
        } else {
            (self.height, 0.0)
        };
        let m = min_jerk(from, to, b.foot_move_dur, e);
        let foot = &mut wbc.tasks_mut().foot_pos[sw];
        foot.pos_des.z = self.foot_start.z + m.pos;
        foot.vel_des.z = m.vel;
        foot.acc_des.z = m.acc;
        if e < b.foot_move_dur {
            Transition::Stay
        } else if lifting {
            self.to(Phase::Hold)
        } else {
            wbc.add_contact(sw, s.t, b.transition_dur);
            self.to(Phase::Reloading)
        }
    }
}
