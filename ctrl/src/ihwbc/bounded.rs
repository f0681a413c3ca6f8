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

/// Buffers of the bounded form for one contact count.
pub(super) struct BoundedWorkspace {
    gi: GoldfarbIdnani,
    p: DMatrix<f64>,
    q: DVector<f64>,
    a: DMatrix<f64>,
    b: DVector<f64>,
    g: DMatrix<f64>,
    h: DVector<f64>,
    scale: DVector<f64>,
    inv_norm: Vec<f64>,
    g_xi: DMatrix<f64>,
}

impl BoundedWorkspace {
    fn new(n_xi: usize, nf: usize, rows: usize) -> Self {
        let n = n_xi + nf;
        let mi = CONE_ROWS * nf / 6 + rows;
        BoundedWorkspace {
            gi: GoldfarbIdnani::new(n, 6 + mi),
            p: DMatrix::zeros(n, n),
            q: DVector::zeros(n),
            a: DMatrix::zeros(6, n),
            b: DVector::zeros(6),
            g: DMatrix::zeros(mi, n),
            h: DVector::zeros(mi),
            scale: DVector::zeros(n),
            inv_norm: vec![0.0; mi.max(6)],
            g_xi: DMatrix::zeros(rows, n_xi),
        }
    }

    /// `x = D y` with `D = diag(P)^-1/2`, then each constraint row to unit norm: the same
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
        for c in 0..n {
            for r in 0..n {
                self.p[(r, c)] *= self.scale[r] * self.scale[c];
            }
            self.q[c] *= self.scale[c];
            self.a.column_mut(c).scale_mut(self.scale[c]);
            self.g.column_mut(c).scale_mut(self.scale[c]);
        }
        normalise_rows(&mut self.a, self.b.as_mut_slice(), &mut self.inv_norm);
        normalise_rows(&mut self.g, self.h.as_mut_slice(), &mut self.inv_norm);
    }

    /// `G = [0, U; G_q̈ T, G_F]`, `h = [u; h_b]`: the wrench cones `U F >= u` of the `nf / 6`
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
        self.g.fill(0.0);
        self.g.view_mut((0, n_xi), (mi_cone, nf)).copy_from(cone);
        self.h.rows_mut(0, mi_cone).copy_from(cone_b);
        matmul(&mut self.g_xi, false, mat(bounds.g_qdd), mat(t_mat), 1.0);
        self.g
            .view_mut((mi_cone, 0), (rows, n_xi))
            .copy_from(&self.g_xi);
        self.g
            .view_mut((mi_cone, n_xi), (rows, nf))
            .copy_from(&bounds.g_f.columns(0, nf));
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

/// Every row of `m` (and its `rhs`) to unit norm, by column sweeps (`m` is column-major);
/// `inv_norm` is scratch of at least `m.nrows()`.
#[inline(always)]
fn normalise_rows(m: &mut DMatrix<f64>, rhs: &mut [f64], inv_norm: &mut [f64]) {
    let inv = &mut inv_norm[..m.nrows()];
    inv.fill(0.0);
    for col in m.column_iter() {
        for (s, x) in inv.iter_mut().zip(col.iter()) {
            *s += x * x;
        }
    }
    for (s, b) in inv.iter_mut().zip(rhs.iter_mut()) {
        *s = if *s > 0.0 { 1.0 / s.sqrt() } else { 1.0 };
        *b *= *s;
    }
    for mut col in m.column_iter_mut() {
        for (x, s) in col.iter_mut().zip(inv.iter()) {
            *x *= s;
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
        self.bounded.first().map_or(0, |w| w.g_xi.nrows())
    }

    /// Solves the QP of the last [`Ihwbc::solve`] (same tasks, dynamics and `contacts`) with the
    /// extra rows `bounds` (docs/ihwbc.md, "Limits").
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
        // P = blkdiag(H_r, W_F), q = [h_r; 0]
        bw.p.fill(0.0);
        bw.p.view_mut((0, 0), (n_xi, n_xi)).copy_from(&self.hr);
        bw.q.fill(0.0);
        bw.q.rows_mut(0, n_xi).copy_from(&self.hr_vec);
        for (k, ac) in contacts.iter().enumerate() {
            for i in 0..6 {
                bw.p[(n_xi + 6 * k + i, n_xi + 6 * k + i)] = ac.w_rf[i];
            }
        }
        // A = [E_r, -D₆], b = d₆
        bw.a.view_mut((0, 0), (6, n_xi)).copy_from(&self.er);
        for c in 0..nf {
            for r in 0..6 {
                bw.a[(r, n_xi + c)] = -ws.d_mat[(r, c)];
            }
        }
        bw.b.copy_from(&self.d_vec.rows(0, 6));
        // G = [0, U; G_q̈ T, G_F], h = [u; h_b]
        bw.set_inequalities(&ws.cone, &ws.cone_b, &self.t_mat, bounds, nf);
        bw.equilibrate();
        let solved = bw.gi.solve(
            &bw.p,
            bw.q.as_slice(),
            &bw.a,
            bw.b.as_slice(),
            &bw.g,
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
