//! Balance (PnC `DoubleSupportBalance`): both feet in contact; the CoM moves to the middle of
//! the feet and the base to `behavior.base_height` above the level they stand on
//! (`stance_level`) over 1 s (minimum jerk) from wherever the
//! previous behaviour left their references, then holds them, the CoM leaning against a
//! sustained push ([`PushLean`]).

use super::lean::{CmpSample, PushLean};
use super::shared::{feet_mid, set_com_move, set_height, stance_level, Shared};
use crate::curves::min_jerk;
use crate::wbc::Wbc;
use nalgebra::{Vector2, Vector3};

/// How long the CoM and base take to settle at the stance's centre (s).
const SETTLE_DURATION: f64 = 1.0;

/// Double-support balance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Balance {
    com_from: Vector2<f64>,
    z_from: f64,
    lean: Option<PushLean>,
}

impl Balance {
    /// Balance, settling from the CoM reference `com_from` and base height `z_from`.
    pub fn new(com_from: Vector2<f64>, z_from: f64) -> Self {
        Balance {
            com_from,
            z_from,
            lean: None,
        }
    }

    /// Balance from the WBC's current CoM and base-height references.
    pub fn from_references(wbc: &Wbc) -> Self {
        Balance::new(wbc.tasks().com.com_des, wbc.tasks().com.z_des)
    }

    /// The settling moves.
    pub fn step(&mut self, s: &Shared, wbc: &mut Wbc) {
        wbc.follow_contact_soles();
        let (b, e) = (&s.behavior, s.elapsed());
        let lean = self.lean.get_or_insert_with(|| PushLean::new(b.lean));
        let offset = lean.update(&cmp_sample(s.t, wbc));
        let mid = feet_mid(wbc) + offset;
        set_com_move(wbc, self.com_from, mid, SETTLE_DURATION, e);
        let z_to = b.base_height + stance_level(wbc);
        set_height(wbc, min_jerk(self.z_from, z_to, SETTLE_DURATION, e));
    }
}

/// The CMP of the last tick's contact forces (the QP's, inside the soles' CoP and friction
/// limits, so a CMP the ICP law asks for past a sole's edge does not count) and the CoM.
fn cmp_sample(t: f64, wbc: &Wbc) -> CmpSample {
    let (d, wrench) = (wbc.data(), &wbc.output().wrench);
    let sole = |k: usize| &d.o_m_f[wbc.contact_frame(k)];
    // each foot's force [f; τ] from its frame into the world (zero off contact)
    let force = (0..2).fold(Vector3::zeros(), |f, k| {
        let w = &wrench[k];
        f + sole(k).rotation * Vector3::new(w[0], w[1], w[2])
    });
    let height = (d.com.z - (sole(0).translation.z + sole(1).translation.z) / 2.0).max(0.05);
    // where the line through the CoM along the contact force meets the ground
    let cmp = d.com.xy() - force.xy() * (height / force.z.max(1.0));
    CmpSample {
        t,
        cmp,
        com: d.com.xy(),
        com_vel: d.vcom.xy(),
        omega: (wbc.tasks().com.gravity / height).sqrt(),
    }
}
