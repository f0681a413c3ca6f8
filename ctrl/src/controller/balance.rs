//! Balance (PnC `DoubleSupportBalance`): both feet in contact; the CoM moves to the middle of
//! the feet and the base to `behavior.base_height` over 1 s (minimum jerk) from wherever the
//! previous behaviour left their references, then holds them.

use super::shared::{feet_mid, set_com_move, set_height, Shared};
use crate::curves::min_jerk;
use crate::wbc::Wbc;
use nalgebra::Vector2;

/// How long the CoM and base take to settle at the stance's centre (s).
const SETTLE_DURATION: f64 = 1.0;

/// Double-support balance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Balance {
    com_from: Vector2<f64>,
    z_from: f64,
}

impl Balance {
    /// Balance, settling from the CoM reference `com_from` and base height `z_from`.
    pub fn new(com_from: Vector2<f64>, z_from: f64) -> Self {
        Balance { com_from, z_from }
    }

    /// Balance from the WBC's current CoM and base-height references.
    pub fn from_references(wbc: &Wbc) -> Self {
        Balance::new(wbc.tasks().com.com_des, wbc.tasks().com.z_des)
    }

    /// The settling moves.
    pub fn step(&mut self, s: &Shared, wbc: &mut Wbc) {
        let (b, e) = (&s.behavior, s.elapsed());
        let mid = feet_mid(wbc);
        set_com_move(wbc, self.com_from, mid, SETTLE_DURATION, e);
        set_height(
            wbc,
            min_jerk(self.z_from, b.base_height, SETTLE_DURATION, e),
        );
    }
}
