//! The controller's state ids, as telemetry carries them (`draco.wbc_t.state`): one per
//! behaviour, and one per phase of the one-leg and walking sequences.

/// State-machine states.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateId {
    /// Before any request: no torque.
    Idle,
    /// Joint-space move to the nominal posture.
    Initialize,
    /// Stand-up transition (WBC on).
    Standup,
    /// Double-support balance.
    Balance,
    /// CoM sway.
    Sway,
    /// Base-height sinusoid.
    Squat,
    /// CoM moves over the stance foot.
    MoveComToFoot,
    /// Swing-foot unloading.
    ContactTransitionEnd,
    /// Swing foot rises.
    LiftFoot,
    /// Swing foot held up.
    HoldFoot,
    /// Swing foot lands.
    LandFoot,
    /// Swing-foot reloading (and, walking, the double support before the next unloading).
    ContactTransitionStart,
    /// Walking: the swing foot follows its curve to the next footstep.
    Swing,
    /// CoM back to the middle of the feet.
    MoveComToCenter,
    /// Joint damping (after a fault or on request).
    Damping,
    /// Base fixed: gravity compensation.
    GravComp,
    /// Base fixed: operational-space foot tracking.
    FootOsc,
    /// A hand moves to its reach target.
    HandReach,
    /// A hand holds its reach target.
    HandHold,
    /// A hand returns from its reach.
    HandReturn,
}

impl StateId {
    /// Whether this state belongs to the one-leg sequence (CoM shift, unloading, lift, hold,
    /// landing, reloading, CoM return); walking reuses the two contact transitions.
    pub fn in_one_leg_sequence(self) -> bool {
        use StateId::*;
        matches!(
            self,
            MoveComToFoot
                | ContactTransitionEnd
                | LiftFoot
                | HoldFoot
                | LandFoot
                | ContactTransitionStart
                | MoveComToCenter
        )
    }

    /// Every state, in the order of their numeric ids.
    pub const ALL: [StateId; 20] = [
        StateId::Idle,
        StateId::Initialize,
        StateId::Standup,
        StateId::Balance,
        StateId::Sway,
        StateId::Squat,
        StateId::MoveComToFoot,
        StateId::ContactTransitionEnd,
        StateId::LiftFoot,
        StateId::HoldFoot,
        StateId::LandFoot,
        StateId::ContactTransitionStart,
        StateId::Swing,
        StateId::MoveComToCenter,
        StateId::Damping,
        StateId::GravComp,
        StateId::FootOsc,
        StateId::HandReach,
        StateId::HandHold,
        StateId::HandReturn,
    ];

    /// Numeric id for telemetry (`DRACO_WBC.state`).
    pub fn id(self) -> i8 {
        self as i8
    }
}

/// A numeric value on the wire that names no variant of an enum.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{value} is not a {what}")]
pub struct UnknownValue {
    /// The enum's name.
    pub what: &'static str,
    /// The value received.
    pub value: i64,
}

impl TryFrom<i32> for StateId {
    type Error = UnknownValue;

    /// The state of a telemetry id ([`StateId::id`]).
    fn try_from(value: i32) -> Result<Self, UnknownValue> {
        StateId::ALL
            .into_iter()
            .find(|s| s.id() as i32 == value)
            .ok_or(UnknownValue {
                what: "controller state id",
                value: value.into(),
            })
    }
}
