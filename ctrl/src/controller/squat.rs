//! Squat: base-height cycles `z = h - A (1 - cos 2πft)`, down from the base height `h` and
//! back, a range of 2A (the paper's squat test). Ends on a balance or stop request.

use super::shared::{set_height, Shared};
use crate::curves::{sinusoid, Sample};
use crate::wbc::Wbc;

/// Base-height cycles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Squat {
    amplitude: f64,
    frequency: f64,
}

impl Squat {
    /// Cycles of amplitude `A` (m, half the range) at `f` (Hz).
    pub fn new(amplitude: f64, frequency: f64) -> Self {
        Squat {
            amplitude,
            frequency,
        }
    }

    /// `z = h - A + A cos(2πft)`: a sinusoid a quarter period ahead.
    pub fn step(&mut self, s: &Shared, wbc: &mut Wbc) {
        wbc.follow_contact_soles();
        let (amp, f) = (self.amplitude, self.frequency);
        let c = sinusoid(amp, f, s.elapsed() + 0.25 / f.max(1e-9));
        set_height(
            wbc,
            Sample {
                pos: s.behavior.base_height - amp + c.pos,
                vel: c.vel,
                acc: c.acc,
            },
        );
    }
}
