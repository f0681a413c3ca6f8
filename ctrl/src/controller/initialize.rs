//! Initialize (PnC `InitializeState`): a joint-space move, minimum-jerk, from the measured
//! posture to the nominal one over `behavior.ini_joint_dur`, on the joint impedance alone
//! (the robot hangs from the gantry; no WBC).

use super::command::Mode;
use super::shared::Shared;
use crate::curves::min_jerk;

/// The joint-space move to the nominal posture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Initialize;

impl Initialize {
    /// First tick: the move starts from the measured posture.
    pub fn enter(&mut self, s: &mut Shared) {
        s.q_start.copy_from_slice(&s.qj);
    }

    /// The set-points `min_jerk(q_start, q_nominal, T, t)` per joint, no feed-forward.
    pub fn step(&mut self, s: &mut Shared) {
        let (dur, e) = (s.behavior.ini_joint_dur, s.elapsed());
        let c = &mut s.cmd;
        let moves = s.q_start.iter().zip(&s.q_nominal);
        for ((q, qd), (&from, &to)) in c.q_des.iter_mut().zip(c.qd_des.iter_mut()).zip(moves) {
            let m = min_jerk(from, to, dur, e);
            *q = m.pos;
            *qd = m.vel;
        }
        c.tau_ff.fill(0.0);
        c.mode = Mode::JointImpedance;
    }
}
