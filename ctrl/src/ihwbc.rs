//! The implicit hierarchical whole-body controller's QP (Bang et al. 2023 eq. 1; PnC `IHWBC`):
//!
//! ```text
//! min_{q̈, F}  Σ_t |J_t q̈ + J̇_t q̇ - ẍ_t|²_{W_t} + λ_q̈ q̈ᵀ A q̈ + Fᵀ W_F F
//! s.t.        S_f (A q̈ + N_intᵀ (b + g) - N_intᵀ J_cᵀ F) = 0     (floating-base rows, eq. 8)
//!             J_int q̈ = -J̇_int q̇                                (rolling knees, eq. 1c)
//!             U F >= u                                           (wrench cones)
//! ```
//!
//! Two exactly equivalent forms: the full QP over `[q̈; F]` (the reference) and the condensed
//! QP over `F` alone with `q̈(F)` eliminated through the Schur complement (docs/ihwbc.md,
//! "Condensation"), which is what runs at 1 kHz.

use crate::contact::{SurfaceContact, CONE_ROWS};
use crate::dense::{mat, matmul, Cholesky, FactorError};
use crate::dense_qp::{DenseQp, QpStatus};
use crate::goldfarb_idnani::GoldfarbIdnani;
use crate::task::TaskRows;
use nalgebra::{DMatrix, DVector, Matrix6xX};

mod bounded;
pub use bounded::QpBounds;

/// Maximum number of simultaneous surface contacts (two feet).
pub const MAX_CONTACTS: usize = 2;
/// Equality rows: 6 floating-base rows plus one per rolling knee.
pub const fn n_eq(n_int: usize) -> usize {
    6 + n_int
}

/// Weight of the augmented-Lagrangian term `ρ |J_int q̈|²` added to the full form's Hessian.
pub const KNEE_PENALTY: f64 = 100.0;

/// Solver of the condensed QP.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CondensedSolver {
    /// Our Goldfarb–Idnani dual active set (exact active set, allocation-free; the default).
    GoldfarbIdnani,
    /// clarabel's interior point (allocates one timer table per solve).
    Clarabel,
}

/// Which QP form to solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpForm {
    /// Condensed over the wrenches (the real-time path).
    Condensed,
    /// Full over `[q̈; F]` (the reference).
    Full,
}

/// One active contact: its cone, its LOCAL frame Jacobian and its wrench regularisation.
pub struct ActiveContact<'a> {
    /// The cone.
    pub contact: &'a SurfaceContact,
    /// Frame Jacobian in the contact frame (LOCAL, 6 x nv).
    pub jacobian: &'a Matrix6xX<f64>,
    /// Diagonal of `W_F` for this contact, `[fx fy fz τx τy τz]` in the foot frame.
    pub w_rf: [f64; 6],
}

/// The robot's dynamics at this tick.
pub struct Dynamics<'a> {
    /// Joint-space inertia `A` (nv x nv).
    pub mass: &'a DMatrix<f64>,
    /// `b + g` (nv).
    pub nle: &'a DVector<f64>,
    /// Internal-constraint Jacobian (n_int x nv); `J̇_int q̇ = 0` for the rolling knee.
    pub j_int: &'a DMatrix<f64>,
}

/// Errors of a WBC solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum WbcError {
    /// The cost Hessian or the Schur complement is not positive definite.
    #[error("factorization: {0}")]
    Factor(#[from] FactorError),
    /// The QP solver did not converge.
    #[error("QP not solved")]
    QpFailed,
    /// Too many contacts.
    #[error("more than {MAX_CONTACTS} contacts")]
    TooManyContacts,
}

/// Solution of the QP.
#[derive(Clone, Debug)]
pub struct WbcSolution {
    /// Joint accelerations (nv).
    pub qdd: DVector<f64>,
    /// Contact wrenches, 6 per active contact in the contact frame (`[f; τ]`).
    pub wrench: Vec<f64>,
    /// Number of active contacts.
    pub n_contacts: usize,
    /// Solver status.
    pub status: QpStatus,
    /// Interior-point iterations.
    pub iterations: u32,
}

/// A QP in the form `min ½xᵀPx + qᵀx s.t. A x = b, G x >= h`.
#[derive(Clone, Debug)]
pub struct ExportedQp {
    /// Hessian.
    pub p: DMatrix<f64>,
    /// Gradient.
    pub q: DVector<f64>,
    /// Equality matrix.
    pub a: DMatrix<f64>,
    /// Equality right-hand side.
    pub b: DVector<f64>,
    /// Inequality matrix.
    pub g: DMatrix<f64>,
    /// Inequality bound.
    pub h: DVector<f64>,
}

struct Workspace {
    gi: GoldfarbIdnani,
    qp_condensed: Option<DenseQp>,
    qp_full: DenseQp,
    d_mat: DMatrix<f64>,
    sinv_d6: DMatrix<f64>,
    p_red: DMatrix<f64>,
    q_red: DVector<f64>,
    cone: DMatrix<f64>,
    cone_b: DVector<f64>,
    p_full: DMatrix<f64>,
    q_full: DVector<f64>,
    a_full: DMatrix<f64>,
    g_full: DMatrix<f64>,
}

/// The IHWBC QP with every buffer preallocated.
pub struct Ihwbc {
    nv: usize,
    n_int: usize,
    /// `λ_q̈`, the weight of `q̈ᵀ A q̈`.
    pub lambda_qdd: f64,
    /// Solver of the condensed form.
    pub condensed_solver: CondensedSolver,
    h_mat: DMatrix<f64>,
    h_vec: DVector<f64>,
    e_mat: DMatrix<f64>,
    d_vec: DVector<f64>,
    j_int_cached: DMatrix<f64>,
    t_mat: DMatrix<f64>,
    ht: DMatrix<f64>,
    hr: DMatrix<f64>,
    lr: DMatrix<f64>,
    hr_vec: DVector<f64>,
    er: DMatrix<f64>,
    yr: DMatrix<f64>,
    sr: DMatrix<f64>,
    zr: DVector<f64>,
    g0r: DVector<f64>,
    mur: DVector<f64>,
    xi: DVector<f64>,
    nz: Vec<usize>,
    /// `w j_a` over the nonzeros `nz` of one task row.
    wj: Vec<f64>,
    chol: Cholesky,
    ws: Vec<Workspace>,
    bounded: Vec<bounded::BoundedWorkspace>,
    /// `H_r`, `h_r`, `E_r` are those of the current tick (a condensed solve computed them).
    reduced: bool,
    sol: WbcSolution,
}

impl Ihwbc {
    /// A WBC for `nv` velocities and `n_int` internal constraints.
    pub fn new(nv: usize, n_int: usize, lambda_qdd: f64) -> Self {
        let ne = n_eq(n_int);
        let ws = (0..=MAX_CONTACTS)
            .map(|nc| {
                let nf = 6 * nc;
                let mi = CONE_ROWS * nc;
                Workspace {
                    gi: GoldfarbIdnani::new(nf, mi),
                    qp_condensed: (nc > 0).then(|| DenseQp::new(nf, 0, mi)),
                    qp_full: DenseQp::new(nv + nf, ne, mi),
                    d_mat: DMatrix::zeros(ne, nf),
                    sinv_d6: DMatrix::zeros(6, nf),
                    p_red: DMatrix::zeros(nf, nf),
                    q_red: DVector::zeros(nf),
                    cone: DMatrix::zeros(mi, nf),
                    cone_b: DVector::zeros(mi),
                    p_full: DMatrix::zeros(nv + nf, nv + nf),
                    q_full: DVector::zeros(nv + nf),
                    a_full: DMatrix::zeros(ne, nv + nf),
                    g_full: DMatrix::zeros(mi, nv + nf),
                }
            })
            .collect();
        Ihwbc {
            nv,
            n_int,
            lambda_qdd,
            condensed_solver: CondensedSolver::GoldfarbIdnani,
            h_mat: DMatrix::zeros(nv, nv),
            h_vec: DVector::zeros(nv),
            e_mat: DMatrix::zeros(ne, nv),
            d_vec: DVector::zeros(ne),
            j_int_cached: DMatrix::zeros(0, 0),
            t_mat: DMatrix::zeros(nv, nv - n_int),
            ht: DMatrix::zeros(nv, nv - n_int),
            hr: DMatrix::zeros(nv - n_int, nv - n_int),
            lr: DMatrix::zeros(nv - n_int, nv - n_int),
            hr_vec: DVector::zeros(nv - n_int),
            er: DMatrix::zeros(6, nv - n_int),
            yr: DMatrix::zeros(nv - n_int, 6),
            sr: DMatrix::zeros(6, 6),
            zr: DVector::zeros(nv - n_int),
            g0r: DVector::zeros(6),
            mur: DVector::zeros(6),
            xi: DVector::zeros(nv - n_int),
            nz: Vec::with_capacity(nv),
            wj: Vec::with_capacity(nv),
            chol: Cholesky::new(nv),
            ws,
            bounded: Vec::new(),
            reduced: false,
            sol: WbcSolution {
                qdd: DVector::zeros(nv),
                wrench: Vec::with_capacity(6 * MAX_CONTACTS),
                n_contacts: 0,
                status: QpStatus::Failed,
                iterations: 0,
            },
        }
    }

    /// The full-form QP of the last [`QpForm::Full`] solve with `n_contacts` contacts, as
    /// `min ½xᵀPx + qᵀx s.t. A x = b, G x >= h` over `x = [q̈; F]` (for outside solvers).
    pub fn export_full(&self, n_contacts: usize) -> ExportedQp {
        let ws = &self.ws[n_contacts];
        ExportedQp {
            p: ws.p_full.clone(),
            q: ws.q_full.clone(),
            a: ws.a_full.clone(),
            b: self.d_vec.clone(),
            g: ws.g_full.clone(),
            h: ws.cone_b.clone(),
        }
    }

    /// The last solution.
    pub fn solution(&self) -> &WbcSolution {
        &self.sol
    }

    /// The cost Hessian `H = Σ J_tᵀ W_t J_t + λ_q̈ A` and gradient `h = Σ J_tᵀ W_t (J̇_t q̇ - ẍ_t)`.
    fn build_cost(&mut self, dynamics: &Dynamics, tasks: &[&TaskRows]) {
        let nv = self.nv;
        self.h_mat.copy_from(dynamics.mass);
        self.h_mat *= self.lambda_qdd;
        self.h_vec.fill(0.0);
        for t in tasks {
            for r in 0..t.j.nrows() {
                let w = t.w[r];
                if w == 0.0 {
                    continue;
                }
                // the row's nonzeros `j_a` and `w j_a`, then H[a, b] += (w j_a) j_b column by
                // column (each entry sums the same products in the same order as a dense loop)
                self.nz.clear();
                self.wj.clear();
                for c in 0..nv {
                    let x = t.j[(r, c)];
                    if x != 0.0 {
                        self.nz.push(c);
                        self.wj.push(w * x);
                    }
                }
                let c0 = t.jdqd[r] - t.acc[r];
                for (&a, &wa) in self.nz.iter().zip(&self.wj) {
                    self.h_vec[a] += wa * c0;
                }
                let h = self.h_mat.as_mut_slice();
                for &b in &self.nz {
                    let jb = t.j[(r, b)];
                    let col = &mut h[b * nv..(b + 1) * nv];
                    for (&a, &wa) in self.nz.iter().zip(&self.wj) {
                        col[a] += wa * jb;
                    }
                }
            }
        }
    }

    /// Solves the QP for the given tasks and contacts.
    pub fn solve(
        &mut self,
        dynamics: &Dynamics,
        tasks: &[&TaskRows],
        contacts: &[ActiveContact],
        form: QpForm,
    ) -> Result<&WbcSolution, WbcError> {
        self.set_problem(dynamics, tasks, contacts)?;
        match form {
            QpForm::Full => self.solve_full(contacts, dynamics.j_int),
            QpForm::Condensed => self.solve_condensed(contacts),
        }?;
        Ok(&self.sol)
    }

    /// The tick's QP for the given tasks and contacts, set up but not solved: the next call is
    /// [`Ihwbc::solve_bounded`] (which then needs no [`Ihwbc::solve`] before it).
    pub fn prepare(
        &mut self,
        dynamics: &Dynamics,
        tasks: &[&TaskRows],
        contacts: &[ActiveContact],
    ) -> Result<(), WbcError> {
        self.set_problem(dynamics, tasks, contacts)
    }

    /// Cost, floating-base rows, wrench cones and the knee null space of the tick.
    fn set_problem(
        &mut self,
        dynamics: &Dynamics,
        tasks: &[&TaskRows],
        contacts: &[ActiveContact],
    ) -> Result<(), WbcError> {
        let nc = contacts.len();
        if nc > MAX_CONTACTS {
            return Err(WbcError::TooManyContacts);
        }
        let nv = self.nv;
        self.build_cost(dynamics, tasks);
        // E = [S_f A; J_int], D = [S_f J_cᵀ; 0], d = [-S_f (b + g); -J̇_int q̇ = 0]
        // (S_f N_intᵀ = S_f because J_int has no floating-base columns.)
        for c in 0..nv {
            for r in 0..6 {
                self.e_mat[(r, c)] = dynamics.mass[(r, c)];
            }
            for r in 0..self.n_int {
                self.e_mat[(6 + r, c)] = dynamics.j_int[(r, c)];
            }
        }
        self.d_vec.fill(0.0);
        for r in 0..6 {
            self.d_vec[r] = -dynamics.nle[r];
        }
        let ws = &mut self.ws[nc];
        ws.d_mat.fill(0.0);
        ws.cone.fill(0.0);
        for (k, ac) in contacts.iter().enumerate() {
            for i in 0..6 {
                for r in 0..6 {
                    ws.d_mat[(r, 6 * k + i)] = ac.jacobian[(i, r)];
                }
            }
            let u = ac.contact.cone();
            let ub = ac.contact.cone_bound();
            for r in 0..CONE_ROWS {
                for i in 0..6 {
                    ws.cone[(CONE_ROWS * k + r, 6 * k + i)] = u[(r, i)];
                }
                ws.cone_b[CONE_ROWS * k + r] = ub[r];
            }
        }
        self.update_null_space(dynamics.j_int);
        self.reduced = false;
        Ok(())
    }

    fn solve_full(
        &mut self,
        contacts: &[ActiveContact],
        j_int: &DMatrix<f64>,
    ) -> Result<(), WbcError> {
        let (nv, nc) = (self.nv, contacts.len());
        let nf = 6 * nc;
        let ne = n_eq(self.n_int);
        let ws = &mut self.ws[nc];
        ws.p_full.fill(0.0);
        ws.p_full.view_mut((0, 0), (nv, nv)).copy_from(&self.h_mat);
        // + ρ J_intᵀ J_int: zero on the feasible set (J_int q̈ = 0), so the QP is unchanged, but it
        // removes the near-singular knee direction that only λ_q̈ A weighs otherwise.
        for a in j_int.row_iter() {
            for c1 in 0..nv {
                if a[c1] == 0.0 {
                    continue;
                }
                for c2 in 0..nv {
                    ws.p_full[(c1, c2)] += KNEE_PENALTY * a[c1] * a[c2];
                }
            }
        }
        for (k, ac) in contacts.iter().enumerate() {
            for i in 0..6 {
                ws.p_full[(nv + 6 * k + i, nv + 6 * k + i)] = ac.w_rf[i];
            }
        }
        ws.q_full.fill(0.0);
        ws.q_full.rows_mut(0, nv).copy_from(&self.h_vec);
        ws.a_full.view_mut((0, 0), (ne, nv)).copy_from(&self.e_mat);
        for c in 0..nf {
            for r in 0..ne {
                ws.a_full[(r, nv + c)] = -ws.d_mat[(r, c)];
            }
        }
        ws.g_full.fill(0.0);
        ws.g_full
            .view_mut((0, nv), (CONE_ROWS * nc, nf))
            .copy_from(&ws.cone);
        let status = ws.qp_full.solve(
            &ws.p_full,
            ws.q_full.as_slice(),
            &ws.a_full,
            self.d_vec.as_slice(),
            &ws.g_full,
            ws.cone_b.as_slice(),
        );
        self.sol.status = status;
        self.sol.iterations = ws.qp_full.iterations;
        if status == QpStatus::Failed {
            return Err(WbcError::QpFailed);
        }
        self.sol
            .qdd
            .as_mut_slice()
            .copy_from_slice(&ws.qp_full.x[..nv]);
        self.sol.wrench.clear();
        self.sol
            .wrench
            .extend_from_slice(&ws.qp_full.x[nv..nv + nf]);
        self.sol.n_contacts = nc;
        Ok(())
    }

    /// Orthonormal basis `T` of the null space of `J_int` (q̈ = T ξ satisfies `J_int q̈ = 0`
    /// exactly); recomputed only when `J_int` changes.
    fn update_null_space(&mut self, j_int: &DMatrix<f64>) {
        if self.j_int_cached.shape() == j_int.shape() && self.j_int_cached == *j_int {
            return;
        }
        let nv = self.nv;
        let mut full = DMatrix::zeros(nv, nv);
        full.view_mut((0, 0), j_int.shape()).copy_from(j_int);
        let svd = full.svd(false, true);
        let vt = svd.v_t.expect("V requested");
        let mut order: Vec<usize> = (0..nv).collect();
        order.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
        let rank = j_int.nrows();
        for (c, &k) in order[rank..].iter().enumerate() {
            for r in 0..nv {
                self.t_mat[(r, c)] = vt[(k, r)];
            }
        }
        self.j_int_cached = j_int.clone();
    }

    /// The cost and floating-base rows in the knee null space `q̈ = T ξ` (T current):
    /// `H_r = Tᵀ H T`, `h_r = Tᵀ h`, `E_r = S_f A T`.
    fn reduce_cost(&mut self) {
        // H_r = Tᵀ H T, h_r = Tᵀ h, E_r = S_f A T
        matmul(&mut self.ht, false, mat(&self.h_mat), mat(&self.t_mat), 1.0);
        matmul(
            &mut self.hr,
            false,
            mat(&self.t_mat).transpose(),
            mat(&self.ht),
            1.0,
        );
        self.hr_vec.gemv_tr(1.0, &self.t_mat, &self.h_vec, 0.0);
        matmul(
            &mut self.er,
            false,
            mat(&self.e_mat).subrows(0, 6),
            mat(&self.t_mat),
            1.0,
        );
    }

    /// The condensed QP (docs/ihwbc.md "Condensation"), with the knee constraint eliminated first by
    /// `q̈ = T ξ` so the cost Hessian `Tᵀ H T` stays well conditioned (the knees' internal
    /// direction is otherwise weighted only by `λ_q̈ A`); requires `J̇_int q̇ = 0`.
    fn solve_condensed(&mut self, contacts: &[ActiveContact]) -> Result<(), WbcError> {
        let nc = contacts.len();
        let nf = 6 * nc;
        self.reduce_cost();
        self.reduced = true;
        // H_r = L Lᵀ; Y = H_r⁻¹ E_rᵀ; S = E_r Y; z = H_r⁻¹ h_r; g0 = d + E_r z
        self.lr.copy_from(&self.hr);
        self.chol.factor(&mut self.lr)?;
        self.yr.tr_copy_from(&self.er);
        self.chol.solve(&self.lr, &mut self.yr);
        matmul(&mut self.sr, false, mat(&self.er), mat(&self.yr), 1.0);
        self.zr.copy_from(&self.hr_vec);
        self.chol.solve_vec(&self.lr, self.zr.as_mut_slice());
        self.g0r.copy_from(&self.d_vec.rows(0, 6));
        self.g0r.gemv(1.0, &self.er, &self.zr, 1.0);
        self.chol.factor(&mut self.sr)?;
        let ws = &mut self.ws[nc];
        // P_red = W_F + Dᵀ S⁻¹ D; q_red = Dᵀ S⁻¹ g0
        ws.sinv_d6.copy_from(&ws.d_mat.rows(0, 6));
        self.chol.solve(&self.sr, &mut ws.sinv_d6);
        matmul(
            &mut ws.p_red,
            false,
            mat(&ws.d_mat).subrows(0, 6).transpose(),
            mat(&ws.sinv_d6),
            1.0,
        );
        for (k, ac) in contacts.iter().enumerate() {
            for i in 0..6 {
                ws.p_red[(6 * k + i, 6 * k + i)] += ac.w_rf[i];
            }
        }
        ws.q_red.gemv_tr(1.0, &ws.sinv_d6, &self.g0r, 0.0);
        self.sol.wrench.clear();
        if nc > 0 {
            let no_eq = DMatrix::zeros(0, nf);
            let (p, q, g, h) = (
                &ws.p_red,
                ws.q_red.as_slice(),
                &ws.cone,
                ws.cone_b.as_slice(),
            );
            let (status, iterations, x) = match (self.condensed_solver, ws.qp_condensed.as_mut()) {
                (CondensedSolver::Clarabel, Some(qp)) => {
                    let st = qp.solve(p, q, &no_eq, &[], g, h);
                    (st, qp.iterations, &qp.x[..])
                }
                _ => {
                    let st = match ws.gi.solve(p, q, &no_eq, &[], g, h) {
                        Ok(()) => QpStatus::Solved,
                        Err(_) => QpStatus::Failed,
                    };
                    (st, ws.gi.iterations as u32, ws.gi.x.as_slice())
                }
            };
            self.sol.status = status;
            self.sol.iterations = iterations;
            if status == QpStatus::Failed {
                return Err(WbcError::QpFailed);
            }
            self.sol.wrench.extend_from_slice(x);
        } else {
            self.sol.status = QpStatus::Solved;
            self.sol.iterations = 0;
        }
        // μ = -S⁻¹ (D F + g0); ξ = -z - Y μ; q̈ = T ξ
        self.mur.copy_from(&self.g0r);
        for (c, f) in self.sol.wrench.iter().enumerate() {
            for r in 0..6 {
                self.mur[r] += ws.d_mat[(r, c)] * f;
            }
        }
        self.chol.solve_vec(&self.sr, self.mur.as_mut_slice());
        self.mur *= -1.0;
        self.xi.copy_from(&self.zr);
        self.xi.gemv(-1.0, &self.yr, &self.mur, -1.0);
        self.sol.qdd.gemv(1.0, &self.t_mat, &self.xi, 0.0);
        self.sol.n_contacts = nc;
        Ok(())
    }
}
