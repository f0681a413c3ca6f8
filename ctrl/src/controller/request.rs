//! Behaviour requests, as `DRACO_USER_CMD` carries them (docs/architecture.md "Channels").

use model::description::Side;

/// A behaviour request (from `DRACO_USER_CMD`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Request {
    /// Joint-space move to the nominal posture (on the gantry).
    Initialize,
    /// Stand up to the base height on both feet (then balance).
    Stand,
    /// Hold the current stance.
    Balance,
    /// Sway the CoM along `axis` (world x, y) with `amplitude` (m) at `frequency` (Hz).
    Sway {
        /// Direction (world x, y).
        axis: [f64; 2],
        /// Amplitude (m).
        amplitude: f64,
        /// Frequency (Hz).
        frequency: f64,
    },
    /// Base-height cycles `z = h - A (1 - cos 2πft)` (down from the base height and back).
    Squat {
        /// Amplitude (m).
        amplitude: f64,
        /// Frequency (Hz).
        frequency: f64,
    },
    /// Balance on one leg: move the CoM over the stance foot, lift `swing`
    /// by `height`, hold `duration`, land and come back.
    OneLeg {
        /// Swing foot.
        swing: Side,
        /// Lift height (m).
        height: f64,
        /// Hold duration (s).
        duration: f64,
    },
    /// Reach with `hand` to `target` (stance frame: x forward, y left of the soles' midpoint,
    /// z above their ground; m) over `duration` (s; 0 takes `behavior.reach.duration`), and
    /// hold it until a stop or balance request brings the hand back.
    Reach {
        /// The reaching hand.
        hand: Side,
        /// Target in the stance frame (m).
        target: [f64; 3],
        /// Move duration (s), 0 = configured.
        duration: f64,
    },
    /// End the current motion and balance.
    Stop,
    /// Joint damping.
    Damp,
    /// Emergency stop: damping.
    EStop,
    /// Base fixed (on the gantry): gravity compensation.
    GravComp,
    /// Base fixed: foot `foot` tracks `z0 + amplitude sin(2π frequency t)`,
    /// the amplitude faded in over the first period (minimum-jerk envelope).
    FootOsc {
        /// Foot (0 left, 1 right).
        foot: Side,
        /// Amplitude (m).
        amplitude: f64,
        /// Frequency (Hz).
        frequency: f64,
    },
}

impl Request {
    /// The request's name, as `draco cmd` spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Request::Initialize => "initialize",
            Request::Stand => "stand",
            Request::Balance => "balance",
            Request::Sway { .. } => "sway",
            Request::Squat { .. } => "squat",
            Request::OneLeg { .. } => "one-leg",
            Request::Reach { .. } => "reach",
            Request::Stop => "stop",
            Request::Damp => "damp",
            Request::EStop => "estop",
            Request::GravComp => "gravcomp",
            Request::FootOsc { .. } => "foot-osc",
        }
    }
}
