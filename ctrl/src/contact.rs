//! Surface contact of a rectangular foot: the 18-row wrench cone (Caron, Pham & Nakamura,
//! "Stability of surface contacts for humanoid robots: closed-form formulae of the contact
//! wrench cone for rectangular support areas", ICRA 2015; PnC `SurfaceContact::_get_u`).
//!
//! The wrench is expressed in the foot frame, ordered `[fx, fy, fz, τx, τy, τz]` (linear first,
//! like every spatial vector here), so the cone `U F >= u` is constant.

use nalgebra::{SMatrix, SVector};

/// Rows of the cone.
pub const CONE_ROWS: usize = 18;

/// A rectangular surface contact at a frame.
#[derive(Clone, Debug)]
pub struct SurfaceContact {
    /// Model frame of the contact (its origin at the sole centre, z normal).
    pub frame: model::FrameId,
    /// Half length of the support rectangle along the frame's x (m).
    pub half_length: f64,
    /// Half width along y (m).
    pub half_width: f64,
    /// Friction coefficient (pyramid).
    pub mu: f64,
    /// Upper bound of the normal force (N), ramped for contact transitions.
    pub rf_z_max: f64,
}

impl SurfaceContact {
    /// `U` (18 x 6) with `U F >= u`: fz >= 0; |fx|, |fy| <= μ fz; |τx| <= Y fz, |τy| <= X fz;
    /// the eight yaw-torque rows of Caron et al. 2015 eq. 26; fz <= rf_z_max (last row).
    pub fn cone(&self) -> SMatrix<f64, CONE_ROWS, 6> {
        let (x, y, mu) = (self.half_length, self.half_width, self.mu);
        let mut u = SMatrix::<f64, CONE_ROWS, 6>::zeros();
        let mut row = 0;
        let mut put = |r: [f64; 6]| {
            for (c, v) in r.iter().enumerate() {
                u[(row, c)] = *v;
            }
            row += 1;
        };
        put([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        put([-1.0, 0.0, mu, 0.0, 0.0, 0.0]);
        put([1.0, 0.0, mu, 0.0, 0.0, 0.0]);
        put([0.0, -1.0, mu, 0.0, 0.0, 0.0]);
        put([0.0, 1.0, mu, 0.0, 0.0, 0.0]);
        put([0.0, 0.0, y, -1.0, 0.0, 0.0]);
        put([0.0, 0.0, y, 1.0, 0.0, 0.0]);
        put([0.0, 0.0, x, 0.0, -1.0, 0.0]);
        put([0.0, 0.0, x, 0.0, 1.0, 0.0]);
        let k = mu * (x + y);
        for s1 in [1.0, -1.0] {
            for s2 in [1.0, -1.0] {
                // τz <= μ(X+Y) fz - s1 (Y fx + μ τx) - s2 (X fy + μ τy)
                put([-s1 * y, -s2 * x, k, -s1 * mu, -s2 * mu, -1.0]);
                // τz >= -μ(X+Y) fz + s1 (Y fx - μ τx) + s2 (X fy - μ τy)
                put([-s1 * y, -s2 * x, k, s1 * mu, s2 * mu, 1.0]);
            }
        }
        put([0.0, 0.0, -1.0, 0.0, 0.0, 0.0]);
        debug_assert_eq!(row, CONE_ROWS);
        u
    }

    /// `u` of `U F >= u`: zero except `-rf_z_max` in the last row.
    pub fn cone_bound(&self) -> SVector<f64, CONE_ROWS> {
        let mut b = SVector::<f64, CONE_ROWS>::zeros();
        b[CONE_ROWS - 1] = -self.rf_z_max;
        b
    }
}
