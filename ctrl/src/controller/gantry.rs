//! The fixed-base behaviours, run with the robot on the gantry and the WBC off: gravity
//! compensation, and foot tracking in operational space (`FootOsc`, the paper's foot
//! oscillation test). The gantry holds the base: the solve takes it at the origin with zero
//! twist whatever the (stance-less) kinematic estimate says; the orientation is the IMU's.

use super::shared::Shared;
use crate::curves::{min_jerk, sinusoid, Sample};
use crate::dense::FactorError;
use crate::fixed_base::FixedBase;
use crate::wbc::Wbc;
use model::description::Side;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};

/// The fixed-base solver and the state it is given.
pub(super) struct Gantry {
    solver: FixedBase,
    q: Vec<f64>,
    v: Vec<f64>,
}

impl Gantry {
    pub(super) fn new(wbc: &Wbc) -> Self {
        Gantry {
            solver: FixedBase::new(wbc),
            q: vec![0.0; wbc.model().nq],
            v: vec![0.0; wbc.model().nv],
        }
    }

    /// The estimate `(q, v)` with the base at the origin and at rest.
    pub(super) fn hold_base(&mut self, q: &[f64], v: &[f64]) {
        self.v.copy_from_slice(v);
        self.v[..6].fill(0.0);
        self.q.copy_from_slice(q);
        self.q[..3].fill(0.0);
    }
}

/// Gravity (and Coriolis) compensation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct GravComp;

impl GravComp {
    /// The compensation torques into the WBC's output.
    pub fn step(&mut self, g: &mut Gantry, wbc: &mut Wbc) -> Result<(), FactorError> {
        g.solver.gravity_compensation(wbc, &g.q, &g.v)
    }
}

/// Foot `foot` tracks `z0 + A sin(2πft)` above where it was, its orientation held, the
/// amplitude faded in by a minimum-jerk envelope over the first period; the other joints hold
/// their posture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct FootOsc {
    foot: usize,
    amplitude: f64,
    frequency: f64,
    start_position: Vector3<f64>,
    start_orientation: UnitQuaternion<f64>,
    kp: f64,
    kd: f64,
}

impl FootOsc {
    /// An oscillation of foot `foot` with amplitude `A` (m) at `f` (Hz), tracked with the
    /// vertical gains of `foot_pos`.
    pub fn new(wbc: &Wbc, foot: Side, amplitude: f64, frequency: f64) -> Self {
        let gains = &wbc.config().foot_pos;
        FootOsc {
            kp: gains.kp[2],
            kd: gains.kd[2],
            foot: foot.index(),
            amplitude,
            frequency,
            start_position: Vector3::zeros(),
            start_orientation: UnitQuaternion::identity(),
        }
    }

    /// First tick: the foot's pose and the joints' posture are held from here.
    pub fn enter(&mut self, s: &mut Shared, g: &Gantry, wbc: &mut Wbc) {
        let frame = wbc.contact_frame(self.foot);
        let (m, d) = wbc.model_and_data();
        model::forward_kinematics(m, d, &g.q);
        let p = model::frame_placement(m, d, frame);
        self.start_position = p.translation;
        self.start_orientation =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(p.rotation));
        s.q_start.copy_from_slice(&s.qj);
    }

    /// The tracking torques into the WBC's output.
    pub fn step(&mut self, s: &Shared, g: &mut Gantry, wbc: &mut Wbc) -> Result<(), FactorError> {
        let (amp, f, e) = (self.amplitude, self.frequency, s.elapsed());
        let (w, env) = (
            sinusoid(amp, f, e),
            min_jerk(0.0, 1.0, 1.0 / f.max(1e-9), e),
        );
        // the product of the envelope and the sinusoid, with its derivatives
        let z = Sample {
            pos: env.pos * w.pos,
            vel: env.vel * w.pos + env.pos * w.vel,
            acc: env.acc * w.pos + 2.0 * env.vel * w.vel + env.pos * w.acc,
        };
        let des = [
            self.start_position + Vector3::new(0.0, 0.0, z.pos),
            Vector3::new(0.0, 0.0, z.vel),
            Vector3::new(0.0, 0.0, z.acc),
        ];
        let frame = wbc.contact_frame(self.foot);
        g.solver.foot_tracking(
            wbc,
            &g.q,
            &g.v,
            frame,
            &des,
            &self.start_orientation,
            self.kp,
            self.kd,
            &s.q_start,
        )
    }
}
