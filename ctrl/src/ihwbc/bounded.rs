//! The IHWBC QP with inequality rows on `q̈` as well as on `F` (the torque and acceleration
//! limits of eq. 1e and 1f; docs/ihwbc.md, "Limits"). The condensed form eliminates `q̈` as the
//! task-optimal function of `F`, which is exact only while no inequality involves `q̈`; this
//! form keeps `q̈` as a variable. The knee constraint is still eliminated by `q̈ = T ξ`, so the
//! QP is over `y = [ξ; F]`:
//!
//! ```text
//! min ½ ξᵀ H_r ξ + h_rᵀ ξ + ½ Fᵀ W_F F
//! s.t. E_r ξ - D₆ F = d₆            (floating-base rows)
//!      U F >= u                      (wrench cones)
//!      G_q̈ T ξ + G_F F >= h         (the limit rows)
//! ```
//!
//! solved by Goldfarb–Idnani after a Jacobi scaling of the variables and unit-norm rows.

use super::{ActiveContact, Ihwbc, WbcError, WbcSolution};
use crate::contact::CONE_ROWS;
use crate::dense::{mat, matmul};
use crate::dense_qp::QpStatus;
use crate::goldfarb_idnani::GoldfarbIdnani;
use nalgebra::{DMatrix, DVector};

/// Inequality rows `G_q̈ q̈ + G_F F >= h` over the QP's variables.
pub struct QpBounds<'a> {
    /// Coefficients on `q̈` (m x nv).
    pub g_qdd: &'a DMatrix<f64>,
    /// Coefficients on the wrenches (m x at least 6 per active contact; the first are read).
    pub g_f: &'a DMatrix<f64>,
    /// Right-hand side (m).
    pub h: &'a [f64],
}

/// Buffers of the bounded form for one contact count. The constraints are kept by their
/// normals, as the columns of `at` and `gt` (the layout the solver iterates on), so nothing is
/// transposed per tick; the zero blocks of `p` and `gt` are written once, at construction.
pub(super) struct BoundedWorkspace {
    gi: GoldfarbIdnani,
    p: DMatrix<f64>,
    q: DVector<f64>,
    /// `[E_r, -D₆]ᵀ` (n x 6).
    at: DMatrix<f64>,
    b: DVector<f64>,
    /// `[0, U; G_q̈ T, G_F]ᵀ` (n x mi).
    gt: DMatrix<f64>,
    h: DVector<f64>,
    scale: DVector<f64>,
    /// `(G_q̈ T)ᵀ = Tᵀ G_q̈ᵀ` (n_ξ x rows).
    g_xi_t: DMatrix<f64>,
}

impl BoundedWorkspace {
    fn new(n_xi: usize, nf: usize, rows: usize) -> Self {
        let n = n_xi + nf;
        let mi = CONE_ROWS * nf / 6 + rows;
        BoundedWorkspace {
            gi: GoldfarbIdnani::new(n, 6 + mi),
            p: DMatrix::zeros(n, n),
            q: DVector::zeros(n),
            at: DMatrix::zeros(n, 6),
            b: DVector::zeros(6),
            gt: DMatrix::zeros(n, mi),
            h: DVector::zeros(mi),
            scale: DVector::zeros(n),
            g_xi_t: DMatrix::zeros(n_xi, rows),
        }
    }

    /// `x = D y` with `D = diag(P)^-1/2`, then each constraint normal to unit norm: the same
    /// minimiser, with the units of forces, torques and accelerations out of the active-set
    /// choices.
    fn equilibrate(&mut self) {
        crate::dense::with_avx2(|| self.equilibrate_portable());
    }

    /// [`BoundedWorkspace::equilibrate`], as built.
    #[inline(always)]
    fn equilibrate_portable(&mut self) {
        let n = self.p.nrows();
        for c in 0..n {
            let pc = self.p[(c, c)];
            self.scale[c] = if pc > 0.0 { 1.0 / pc.sqrt() } else { 1.0 };
        }
        let scale = self.scale.as_slice();
        for (c, col) in self.p.as_mut_slice().chunks_exact_mut(n).enumerate() {
            for (x, s) in col.iter_mut().zip(scale) {
                *x *= s * scale[c];
            }
        }
        for (x, s) in self.q.iter_mut().zip(scale) {
            *x *= s;
        }
        normalise_normals(&mut self.at, self.b.as_mut_slice(), scale);
        normalise_normals(&mut self.gt, self.h.as_mut_slice(), scale);
    }

    /// `Gᵀ = [0, U; G_q̈ T, G_F]ᵀ`, `h = [u; h_b]`: the wrench cones `U F >= u` of the `nf / 6`
    /// contacts, then the limit rows of `bounds` with `q̈ = T ξ` substituted.
    fn set_inequalities(
        &mut self,
        cone: &DMatrix<f64>,
        cone_b: &DVector<f64>,
        t_mat: &DMatrix<f64>,
        bounds: &QpBounds,
        nf: usize,
    ) {
        let mi_cone = CONE_ROWS * nf / 6;
        let n_xi = t_mat.ncols();
        let rows = bounds.h.len();
        self.gt
            .view_mut((n_xi, 0), (nf, mi_cone))
            .tr_copy_from(cone);
        self.h.rows_mut(0, mi_cone).copy_from(cone_b);
        matmul(
            &mut self.g_xi_t,
            false,
            mat(t_mat).transpose(),
            mat(bounds.g_qdd).transpose(),
            1.0,
        );
        self.gt
            .view_mut((0, mi_cone), (n_xi, rows))
            .copy_from(&self.g_xi_t);
        self.gt
            .view_mut((n_xi, mi_cone), (nf, rows))
            .tr_copy_from(&bounds.g_f.columns(0, nf));
        self.h.rows_mut(mi_cone, rows).copy_from_slice(bounds.h);
    }

    /// The solver's scaled minimiser back in the QP's units, `x = D y`: `ξ` into `xi` and the
    /// wrenches into `wrench`.
    fn unscale(&self, xi: &mut DVector<f64>, wrench: &mut Vec<f64>) {
        let n_xi = xi.len();
        for c in 0..n_xi {
            xi[c] = self.scale[c] * self.gi.x[c];
        }
        wrench.clear();
        for c in n_xi..self.scale.len() {
            wrench.push(self.scale[c] * self.gi.x[c]);
        }
    }
}

/// Each normal (column of `nt`) in the scaled variables, `D n` with `D = diag(scale)`, then to
/// unit norm with its `rhs`.
#[inline(always)]
fn normalise_normals(nt: &mut DMatrix<f64>, rhs: &mut [f64], scale: &[f64]) {
    let n = nt.nrows();
    if n == 0 {
        return;
    }
    for (col, b) in nt.as_mut_slice().chunks_exact_mut(n).zip(rhs.iter_mut()) {
        let mut ss = 0.0;
        for (x, s) in col.iter_mut().zip(scale) {
            *x *= s;
            ss += *x * *x;
        }
        let inv = if ss > 0.0 { 1.0 / ss.sqrt() } else { 1.0 };
        *b *= inv;
        for x in col.iter_mut() {
            *x *= inv;
        }
    }
}

impl Ihwbc {
    /// Preallocates the bounded form for `rows` limit rows (call once, before any
    /// [`Ihwbc::solve_bounded`]).
    pub fn enable_bounds(&mut self, rows: usize) {
        let n_xi = self.nv - self.n_int;
        self.bounded = (0..=super::MAX_CONTACTS)
            .map(|nc| BoundedWorkspace::new(n_xi, 6 * nc, rows))
            .collect();
    }

    /// Number of limit rows the bounded form was allocated for.
    pub fn bound_rows(&self) -> usize {
        self.bounded.first().map_or(0, |w| w.g_xi_t.ncols())
    }

    /// Solves the QP of the last [`Ihwbc::solve`] or [`Ihwbc::prepare`] (same tasks, dynamics
    /// and `contacts`) with the extra rows `bounds` (docs/ihwbc.md, "Limits").
    pub fn solve_bounded(
        &mut self,
        contacts: &[ActiveContact],
        bounds: &QpBounds,
    ) -> Result<&WbcSolution, WbcError> {
        let nc = contacts.len();
        let nf = 6 * nc;
        let n_xi = self.nv - self.n_int;
        let rows = bounds.h.len();
        assert_eq!(
            rows,
            self.bound_rows(),
            "enable_bounds sized another row count"
        );
        if !self.reduced {
            // the tick's solve was the full form
            self.reduce_cost();
            self.reduced = true;
        }
        let ws = &mut self.ws[nc];
        let bw = &mut self.bounded[nc];
        // P = blkdiag(H_r, W_F), q = [h_r; 0] (the off-diagonal blocks stay 0)
        bw.p.view_mut((0, 0), (n_xi, n_xi)).copy_from(&self.hr);
        bw.q.rows_mut(0, n_xi).copy_from(&self.hr_vec);
        bw.q.rows_mut(n_xi, nf).fill(0.0);
        for (k, ac) in contacts.iter().enumerate() {
            for i in 0..6 {
                bw.p[(n_xi + 6 * k + i, n_xi + 6 * k + i)] = ac.w_rf[i];
            }
        }
        // Aᵀ = [E_r, -D₆]ᵀ, b = d₆
        bw.at.view_mut((0, 0), (n_xi, 6)).tr_copy_from(&self.er);
        for r in 0..6 {
            for c in 0..nf {
                bw.at[(n_xi + c, r)] = -ws.d_mat[(r, c)];
            }
        }
        bw.b.copy_from(&self.d_vec.rows(0, 6));
        // Gᵀ = [0, U; G_q̈ T, G_F]ᵀ, h = [u; h_b]
        bw.set_inequalities(&ws.cone, &ws.cone_b, &self.t_mat, bounds, nf);
        bw.equilibrate();
        let solved = bw.gi.solve_t(
            &bw.p,
            bw.q.as_slice(),
            &bw.at,
            bw.b.as_slice(),
            &bw.gt,
            bw.h.as_slice(),
        );
        self.sol.iterations = bw.gi.iterations as u32;
        if solved.is_err() {
            self.sol.status = QpStatus::Failed;
            return Err(WbcError::QpFailed);
        }
        self.sol.status = QpStatus::Solved;
        // x = D y; q̈ = T ξ
        bw.unscale(&mut self.xi, &mut self.sol.wrench);
        self.sol.qdd.gemv(1.0, &self.t_mat, &self.xi, 0.0);
        self.sol.n_contacts = nc;
        Ok(&self.sol)
    }
}
