//! Sway: the CoM follows `A sin(2πft)` along a horizontal axis about where it stood (the
//! paper's CoM-sway test; PnC `DoubleSupportSwaying`). Ends on a balance or stop request.

use super::shared::Shared;
use crate::curves::sinusoid;
use crate::wbc::Wbc;
use nalgebra::Vector2;

/// CoM sway.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Sway {
    axis: Vector2<f64>,
    amplitude: f64,
    frequency: f64,
    centre: Vector2<f64>,
}

impl Sway {
    /// A sway along `axis` (world x, y; normalised here) about the WBC's current CoM
    /// reference.
    pub fn new(wbc: &Wbc, axis: [f64; 2], amplitude: f64, frequency: f64) -> Self {
        let a = Vector2::new(axis[0], axis[1]);
        Sway {
            axis: if a.norm() > 0.0 { a / a.norm() } else { a },
            amplitude,
            frequency,
            centre: wbc.tasks().com.com_des,
        }
    }

    /// The CoM reference `centre + axis A sin(2πft)` with its derivatives.
    pub fn step(&mut self, s: &Shared, wbc: &mut Wbc) {
        wbc.follow_contact_soles();
        let w = sinusoid(self.amplitude, self.frequency, s.elapsed());
        wbc.tasks_mut().com.set_com_reference(
            self.centre + self.axis * w.pos,
            self.axis * w.vel,
            self.axis * w.acc,
        );
    }
}
