//! Hand reach (PnC's hand reaching and returning states; docs/ihwbc.md "Reaching"): from
//! Balance, one hand's position task ramps to its reaching weight and the hand moves along a
//! minimum-jerk line to a target given in the stance frame (x forward, y left of the soles'
//! midpoint, z above their ground), while the CoM stays over the feet and the base height
//! moves with the hand's height (by as much as the hand rises or falls, within the range of
//! `behavior.reach`), so the legs carry the arm up or down; the hand then holds there until a
//! stop or balance request brings it back along the same line, after which the hand task
//! ramps off and Balance takes over.

use super::balance::Balance;
use super::shared::{set_height, Shared};
use super::state_id::StateId;
use super::{Behaviour, Transition};
use crate::config::ReachConfig;
use crate::curves::{min_jerk, Sample};
use crate::wbc::Wbc;
use model::description::Side;
use nalgebra::{Rotation3, Vector3};

/// The phases, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Phase {
    /// The hand moves to the target.
    Reaching,
    /// The hand holds the target.
    Holding,
    /// The hand moves back to where it started.
    Returning,
}

/// How far the hand may fall behind its reference before the reference waits for it (m):
/// a target out of reach stops the reference where the hand can go, instead of the hand
/// task pulling the robot over after it (a reference governor; at 5 cm, 19 of the map's 101
/// unreachable targets fell, docs/ihwbc.md "Reaching").
const REFERENCE_LEAD: f64 = 0.03;

/// How far the hand may drag the base from its height reference before the reference waits
/// (m): past the legs' range, the hand would pull the knees to their stops.
const BASE_LEAD: f64 = 0.02;

/// A hand reach.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Reach {
    hand: Side,
    /// Time along the move's curve (s): the phase's elapsed time, less any waits.
    progress: f64,
    /// The last tick's time (s).
    last_t: Option<f64>,
    /// Where the hand was when the reach began (world).
    from: Vector3<f64>,
    /// The target (world).
    to: Vector3<f64>,
    /// The base-height reference when the reach began, and where the reach takes it.
    z_from: f64,
    z_to: f64,
    duration: f64,
    phase: Phase,
}

/// The stance frame's placement: the soles' midpoint and their mean heading.
fn stance_frame(wbc: &Wbc) -> (Vector3<f64>, Rotation3<f64>) {
    let d = wbc.data();
    let sole = |k: usize| &d.o_m_f[wbc.contact_frame(k)];
    let origin = (sole(0).translation + sole(1).translation) / 2.0;
    let heading = sole(0).rotation.column(0) + sole(1).rotation.column(0);
    let yaw = heading.y.atan2(heading.x);
    (origin, Rotation3::from_axis_angle(&Vector3::z_axis(), yaw))
}

/// A minimum-jerk line from `a` to `b` over `duration`, at `t` into it (each axis
/// [`min_jerk`]): position, velocity, acceleration.
fn min_jerk_line(a: &Vector3<f64>, b: &Vector3<f64>, duration: f64, t: f64) -> [Vector3<f64>; 3] {
    let s: [Sample; 3] = std::array::from_fn(|i| min_jerk(a[i], b[i], duration, t));
    [
        Vector3::new(s[0].pos, s[1].pos, s[2].pos),
        Vector3::new(s[0].vel, s[1].vel, s[2].vel),
        Vector3::new(s[0].acc, s[1].acc, s[2].acc),
    ]
}

impl Reach {
    /// A reach of `hand` to `target` (stance frame) over `duration` (s), from where the hand
    /// is now (the last tick's kinematics).
    pub fn new(
        wbc: &Wbc,
        hand: Side,
        target: [f64; 3],
        duration: f64,
        range: &ReachConfig,
    ) -> Self {
        let (origin, yaw) = stance_frame(wbc);
        let frame = wbc.tasks().hand_pos[hand.index()].frame;
        let from = wbc.data().o_m_f[frame].translation;
        let to = origin + yaw * Vector3::from(target);
        let z_from = wbc.tasks().com.z_des;
        let z_to = (z_from + to.z - from.z).clamp(range.base_height_min, range.base_height_max);
        Reach {
            hand,
            from,
            to,
            z_from,
            z_to,
            duration,
            phase: Phase::Reaching,
            progress: 0.0,
            last_t: None,
        }
    }

    /// The state id of the current phase.
    pub fn id(&self) -> StateId {
        match self.phase {
            Phase::Reaching => StateId::HandReach,
            Phase::Holding => StateId::HandHold,
            Phase::Returning => StateId::HandReturn,
        }
    }

    /// The same reach heading back (a stop or balance request) from the hand's current
    /// reference, so a reach stopped halfway turns back from where it is.
    pub fn returning(self, wbc: &Wbc) -> Self {
        Reach {
            to: wbc.tasks().hand_pos[self.hand.index()].pos_des,
            z_to: wbc.tasks().com.z_des,
            ..self
        }
        .in_phase(Phase::Returning)
    }

    /// The same reach in `phase`, its clock at the phase's start.
    fn in_phase(self, phase: Phase) -> Self {
        Reach {
            phase,
            progress: 0.0,
            last_t: None,
            ..self
        }
    }

    /// At the first tick: the hand task ramps up.
    pub fn enter(&mut self, s: &Shared, wbc: &mut Wbc) {
        if self.phase == Phase::Reaching {
            wbc.raise_hand(self.hand.index(), s.t, s.behavior.transition_dur);
        }
    }

    /// Advances the move's time by the tick's, unless the hand is more than
    /// [`REFERENCE_LEAD`] behind its reference or has dragged the base more than [`BASE_LEAD`]
    /// from its height reference; the time along the curve, and whether the reference moves
    /// this tick.
    fn advance(&mut self, t: f64, wbc: &Wbc) -> (f64, bool) {
        let (tasks, d) = (wbc.tasks(), wbc.data());
        let task = &tasks.hand_pos[self.hand.index()];
        let behind = (d.o_m_f[task.frame].translation - task.pos_des).norm();
        let dragged = (d.o_m_f[tasks.com.height_frame].translation.z - tasks.com.z_des).abs();
        let dt = self.last_t.map_or(0.0, |t0| t - t0);
        self.last_t = Some(t);
        let moving = behind <= REFERENCE_LEAD && dragged <= BASE_LEAD;
        if moving {
            self.progress += dt;
        }
        (self.progress, moving)
    }

    /// The hand's and the base height's references along their curves; the next phase once
    /// a move ends.
    pub fn step(&mut self, s: &Shared, wbc: &mut Wbc) -> Transition {
        let (e, moving) = self.advance(s.t, wbc);
        let d = self.duration;
        let ([pos, mut vel, mut acc], mut height) = match self.phase {
            Phase::Reaching => (
                min_jerk_line(&self.from, &self.to, d, e),
                min_jerk(self.z_from, self.z_to, d, e),
            ),
            Phase::Holding => (
                [self.to, Vector3::zeros(), Vector3::zeros()],
                Sample {
                    pos: self.z_to,
                    ..Sample::default()
                },
            ),
            Phase::Returning => (
                min_jerk_line(&self.to, &self.from, d, e),
                min_jerk(self.z_to, self.z_from, d, e),
            ),
        };
        if !moving {
            // a waiting reference stands still
            (vel, acc) = (Vector3::zeros(), Vector3::zeros());
            (height.vel, height.acc) = (0.0, 0.0);
        }
        let k = self.hand.index();
        wbc.tasks_mut().hand_pos[k].set_reference(pos, vel, acc);
        set_height(wbc, height);
        match self.phase {
            Phase::Reaching if e >= self.duration => {
                Transition::To(Behaviour::Reach(self.in_phase(Phase::Holding)))
            }
            Phase::Returning if e >= self.duration => {
                wbc.lower_hand(k, s.t, s.behavior.transition_dur);
                let com = wbc.tasks().com.com_des;
                Transition::To(Behaviour::Balance(Balance::new(com, self.z_from)))
            }
            _ => Transition::Stay,
        }
    }
}
