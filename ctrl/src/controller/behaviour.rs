//! The behaviours, held in one enum so a tick dispatches without the heap (the pattern of
//! MIT Cheetah-Software's `FSM_State`: enter, run, check transition). Each behaviour's type,
//! in a file of its own, has a `step` that returns the next behaviour when it ends; a
//! behaviour that starts from the measured state does so in its `enter`, run on its first tick.

use super::balance::Balance;
use super::gantry::{FootOsc, GravComp};
use super::initialize::Initialize;
use super::one_leg::OneLeg;
use super::reach::Reach;
use super::squat::Squat;
use super::standup::Standup;
use super::state_id::StateId;
use super::sway::Sway;
use super::walking::Walking;

/// Every behaviour, with its parameters and progress.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Behaviour {
    /// Before any request: no torque.
    Idle,
    /// Joint-space move to the nominal posture.
    Initialize(Initialize),
    /// Stand-up (the WBC starts).
    Standup(Standup),
    /// Double-support balance.
    Balance(Balance),
    /// CoM sway.
    Sway(Sway),
    /// Base-height cycles.
    Squat(Squat),
    /// The one-leg sequence.
    OneLeg(OneLeg),
    /// A walk along a DCM plan.
    Walking(Walking),
    /// A hand reach.
    Reach(Reach),
    /// Joint damping.
    Damping,
    /// Base fixed: gravity compensation.
    GravComp(GravComp),
    /// Base fixed: foot tracking.
    FootOsc(FootOsc),
}

/// What a behaviour's tick leads to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Transition {
    /// Keep the behaviour.
    Stay,
    /// Change to this behaviour (from this tick on).
    To(Behaviour),
}

/// How a behaviour produces its command.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Drive {
    /// No posture held: torque off or bridge damping.
    Passive,
    /// Joint impedance alone.
    JointSpace,
    /// Fixed-base torques (gantry).
    FixedBase,
    /// The whole-body controller.
    WholeBody,
}

impl Behaviour {
    /// The state id telemetry carries.
    pub fn id(&self) -> StateId {
        match self {
            Behaviour::Idle => StateId::Idle,
            Behaviour::Initialize(_) => StateId::Initialize,
            Behaviour::Standup(_) => StateId::Standup,
            Behaviour::Balance(_) => StateId::Balance,
            Behaviour::Sway(_) => StateId::Sway,
            Behaviour::Squat(_) => StateId::Squat,
            Behaviour::OneLeg(o) => o.id(),
            Behaviour::Walking(w) => w.id(),
            Behaviour::Reach(r) => r.id(),
            Behaviour::Damping => StateId::Damping,
            Behaviour::GravComp(_) => StateId::GravComp,
            Behaviour::FootOsc(_) => StateId::FootOsc,
        }
    }

    /// How its command is produced.
    pub fn drive(&self) -> Drive {
        match self {
            Behaviour::Idle | Behaviour::Damping => Drive::Passive,
            Behaviour::Initialize(_) => Drive::JointSpace,
            Behaviour::GravComp(_) | Behaviour::FootOsc(_) => Drive::FixedBase,
            _ => Drive::WholeBody,
        }
    }

    /// Whether the robot stands on both feet under the WBC with no sequence under way
    /// (balance, sway, squat): the behaviours that admit balance, sway and squat requests.
    pub fn standing(&self) -> bool {
        matches!(
            self,
            Behaviour::Balance(_) | Behaviour::Sway(_) | Behaviour::Squat(_)
        )
    }
}
