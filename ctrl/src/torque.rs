//! Joint torques from the QP solution through the dynamically consistent inverse of the
//! internal-constraint-projected actuation (Bang et al. 2023 eq. 9; PnC `IHWBC::solve`):
//!
//! ```text
//! τ = X̄ᵀ S_nf [A q̈ + N_intᵀ (b + g) - N_intᵀ J_cᵀ F],   X = (S_a N_int)_trc,
//! X̄ = A⁻¹_trc Xᵀ (X A⁻¹_trc Xᵀ)⁺
//! ```
//!
//! with `N_int = I - J̄_int J_int`, `J̄_int = A⁻¹ J_intᵀ (J_int A⁻¹ J_intᵀ)⁺`, the floating
//! columns truncated, and the knees' internal forces `f_int = J̄_intᵀ (b + g - S_aᵀ τ - J_cᵀ F)`.

use crate::dense::{mat, matmul, Cholesky, FactorError, PseudoInverse};
use nalgebra::{DMatrix, DVector, Matrix6xX};

/// Threshold of the pseudo-inverse of `J_int A⁻¹ J_intᵀ` (PnC: 1e-4).
pub const PINV_THRESHOLD_INT: f64 = 1e-4;
/// Threshold of the pseudo-inverse of `X A⁻¹_trc Xᵀ` (PnC: 1e-5).
pub const PINV_THRESHOLD_ACT: f64 = 1e-5;

/// Workspace of the torque computation.
pub struct TorqueSolver {
    nv: usize,
    /// Velocity indices of the actuated joints (in `v`).
    actuated: Vec<usize>,
    chol: Cholesky,
    pinv_int: PseudoInverse,
    pinv_act: PseudoInverse,
    l: DMatrix<f64>,
    minv: DMatrix<f64>,
    minv_jt: DMatrix<f64>,
    j_minv: DMatrix<f64>,
    xa: DMatrix<f64>,
    lam_inv: DMatrix<f64>,
    lam: DMatrix<f64>,
    jbar: DMatrix<f64>,
    n_int: DMatrix<f64>,
    x: DMatrix<f64>,
    ainv_trc: DMatrix<f64>,
    ainv_xt: DMatrix<f64>,
    xaxt: DMatrix<f64>,
    xaxt_pinv: DMatrix<f64>,
    xbar: DMatrix<f64>,
    gen: DVector<f64>,
    proj: DVector<f64>,
    rhs: DVector<f64>,
    /// Actuated joint torques (one per entry of `actuated`).
    pub tau: DVector<f64>,
    /// Internal forces, one per internal constraint row.
    pub f_int: DVector<f64>,
}

impl TorqueSolver {
    /// For `nv` velocities (6 floating), the given actuated velocity indices and `n_int`
    /// internal constraints.
    pub fn new(nv: usize, actuated: Vec<usize>, n_int: usize) -> Self {
        let (na, nj) = (actuated.len(), nv - 6);
        TorqueSolver {
            nv,
            chol: Cholesky::new(nv),
            pinv_int: PseudoInverse::new(n_int),
            pinv_act: PseudoInverse::new(na),
            l: DMatrix::zeros(nv, nv),
            minv: DMatrix::zeros(nv, nv),
            minv_jt: DMatrix::zeros(nv, n_int),
            j_minv: DMatrix::zeros(n_int, nv),
            xa: DMatrix::zeros(na, nj),
            lam_inv: DMatrix::zeros(n_int, n_int),
            lam: DMatrix::zeros(n_int, n_int),
            jbar: DMatrix::zeros(nv, n_int),
            n_int: DMatrix::zeros(nv, nv),
            x: DMatrix::zeros(na, nj),
            ainv_trc: DMatrix::zeros(nj, nj),
            ainv_xt: DMatrix::zeros(nj, na),
            xaxt: DMatrix::zeros(na, na),
            xaxt_pinv: DMatrix::zeros(na, na),
            xbar: DMatrix::zeros(nj, na),
            gen: DVector::zeros(nv),
            proj: DVector::zeros(nv),
            rhs: DVector::zeros(nj),
            tau: DVector::zeros(na),
            f_int: DVector::zeros(n_int),
            actuated,
        }
    }

    /// Velocity indices of the actuated joints.
    pub fn actuated(&self) -> &[usize] {
        &self.actuated
    }

    /// Computes `tau` and `f_int` from `A`, `b + g`, `J_int`, `q̈` and the contact wrenches
    /// (LOCAL Jacobians, wrenches `[f; τ]` in the contact frames).
    pub fn compute(
        &mut self,
        mass: &DMatrix<f64>,
        nle: &DVector<f64>,
        j_int: &DMatrix<f64>,
        qdd: &DVector<f64>,
        contacts: &[(&Matrix6xX<f64>, &[f64])],
    ) -> Result<(), FactorError> {
        self.prepare(mass, j_int)?;
        self.evaluate(mass, nle, qdd, contacts);
        Ok(())
    }

    /// The state's part of eq. 9 (`A⁻¹`, `N_int`, `J̄_int`, `X̄`), which
    /// [`TorqueSolver::evaluate`] and [`TorqueSolver::affine`] reuse.
    pub fn prepare(
        &mut self,
        mass: &DMatrix<f64>,
        j_int: &DMatrix<f64>,
    ) -> Result<(), FactorError> {
        self.internal_projection(mass, j_int)?;
        self.actuation_inverse()
    }

    /// `tau` and `f_int` of eq. 9 for `q̈` and the contact wrenches, at the state of the last
    /// [`TorqueSolver::prepare`] (`mass` and `nle` of that state).
    pub fn evaluate(
        &mut self,
        mass: &DMatrix<f64>,
        nle: &DVector<f64>,
        qdd: &DVector<f64>,
        contacts: &[(&Matrix6xX<f64>, &[f64])],
    ) {
        let nv = self.nv;
        // gen = b + g - J_cᵀ F; proj = A q̈ + N_intᵀ gen
        self.gen.copy_from(nle);
        for (j, f) in contacts {
            for c in 0..nv {
                let mut s = 0.0;
                for i in 0..6 {
                    s += j[(i, c)] * f[i];
                }
                self.gen[c] -= s;
            }
        }
        self.proj.gemv(1.0, mass, qdd, 0.0);
        self.proj.gemv_tr(1.0, &self.n_int, &self.gen, 1.0);
        for c in 6..nv {
            self.rhs[c - 6] = self.proj[c];
        }
        self.tau.gemv_tr(1.0, &self.xbar, &self.rhs, 0.0);
        // f_int = J̄ᵀ (gen - S_aᵀ τ)
        for (k, &a) in self.actuated.iter().enumerate() {
            self.gen[a] -= self.tau[k];
        }
        self.f_int.gemv_tr(1.0, &self.jbar, &self.gen, 0.0);
    }
}

impl TorqueSolver {
    /// `A⁻¹`, `Λ_int = (J_int A⁻¹ J_intᵀ)⁺`, `J̄_int = A⁻¹ J_intᵀ Λ_int` and
    /// `N_int = I - J̄_int J_int` (eq. 9's internal-constraint projection).
    fn internal_projection(
        &mut self,
        mass: &DMatrix<f64>,
        j_int: &DMatrix<f64>,
    ) -> Result<(), FactorError> {
        // A⁻¹
        self.l.copy_from(mass);
        self.chol.factor(&mut self.l)?;
        self.minv.fill_with_identity();
        self.chol.solve(&self.l, &mut self.minv);
        // Λ_int = (J_int A⁻¹ J_intᵀ)⁺, J̄_int = A⁻¹ J_intᵀ Λ_int, N_int = I - J̄_int J_int
        // A⁻¹ is symmetric: A⁻¹ J_intᵀ = (J_int A⁻¹)ᵀ
        matmul(&mut self.j_minv, false, mat(j_int), mat(&self.minv), 1.0);
        self.minv_jt.tr_copy_from(&self.j_minv);
        matmul(
            &mut self.lam_inv,
            false,
            mat(j_int),
            mat(&self.minv_jt),
            1.0,
        );
        self.pinv_int
            .compute_spd(&self.lam_inv, PINV_THRESHOLD_INT, &mut self.lam)?;
        matmul(
            &mut self.jbar,
            false,
            mat(&self.minv_jt),
            mat(&self.lam),
            1.0,
        );
        self.n_int.fill_with_identity();
        matmul(&mut self.n_int, true, mat(&self.jbar), mat(j_int), -1.0);
        Ok(())
    }

    /// `X = S_a N_int` without the floating columns and `X̄ = A⁻¹_trc Xᵀ (X A⁻¹_trc Xᵀ)⁺`,
    /// from the `A⁻¹` and `N_int` of [`TorqueSolver::internal_projection`].
    fn actuation_inverse(&mut self) -> Result<(), FactorError> {
        let nv = self.nv;
        // X = (S_a N_int) without the floating columns; A⁻¹_trc
        for (r, &a) in self.actuated.iter().enumerate() {
            for c in 6..nv {
                self.x[(r, c - 6)] = self.n_int[(a, c)];
            }
        }
        self.ainv_trc
            .copy_from(&self.minv.view((6, 6), (nv - 6, nv - 6)));
        // X̄ = A⁻¹_trc Xᵀ (X A⁻¹_trc Xᵀ)⁺
        matmul(&mut self.xa, false, mat(&self.x), mat(&self.ainv_trc), 1.0);
        self.ainv_xt.tr_copy_from(&self.xa);
        matmul(&mut self.xaxt, false, mat(&self.x), mat(&self.ainv_xt), 1.0);
        self.pinv_act
            .compute_spd(&self.xaxt, PINV_THRESHOLD_ACT, &mut self.xaxt_pinv)?;
        matmul(
            &mut self.xbar,
            false,
            mat(&self.ainv_xt),
            mat(&self.xaxt_pinv),
            1.0,
        );
        Ok(())
    }
}

impl TorqueSolver {
    /// Eq. 9 as an affine map of the QP's variables at the state of the last
    /// [`TorqueSolver::compute`] (docs/ihwbc.md, "Limits"): `τ = Φ_q̈ q̈ + Φ_F F + τ₀` with
    /// `Φ_q̈ = X̄ᵀ S_nf A`, `Φ_F = -X̄ᵀ S_nf N_intᵀ J_cᵀ` and `τ₀ = X̄ᵀ S_nf N_intᵀ (b + g)`.
    /// `phi_f` gets 6 columns per contact, in the order of `contacts`; its other columns are
    /// left as they are.
    pub fn affine(
        &mut self,
        mass: &DMatrix<f64>,
        nle: &DVector<f64>,
        contacts: &[&Matrix6xX<f64>],
        phi_qdd: &mut DMatrix<f64>,
        phi_f: &mut DMatrix<f64>,
        tau0: &mut DVector<f64>,
    ) {
        let nv = self.nv;
        // Φ_q̈ = X̄ᵀ A[6.., :]
        matmul(
            phi_qdd,
            false,
            mat(&self.xbar).transpose(),
            mat(mass).subrows(6, nv - 6),
            1.0,
        );
        // τ₀ = X̄ᵀ (N_intᵀ (b + g))[6..]
        self.proj.gemv_tr(1.0, &self.n_int, nle, 0.0);
        self.rhs.copy_from(&self.proj.rows(6, nv - 6));
        tau0.gemv_tr(1.0, &self.xbar, &self.rhs, 0.0);
        // Φ_F column of contact k, wrench axis i: -X̄ᵀ (N_intᵀ J_k[i, :]ᵀ)[6..]
        for (k, jc) in contacts.iter().enumerate() {
            for i in 0..6 {
                for c in 0..nv {
                    self.gen[c] = jc[(i, c)];
                }
                self.proj.gemv_tr(1.0, &self.n_int, &self.gen, 0.0);
                self.rhs.copy_from(&self.proj.rows(6, nv - 6));
                phi_f
                    .column_mut(6 * k + i)
                    .gemv_tr(-1.0, &self.xbar, &self.rhs, 0.0);
            }
        }
    }

    /// Whether the last compute fell back to the SVD for (Λ_int, X A⁻¹ Xᵀ).
    pub fn used_svd(&self) -> (bool, bool) {
        (self.pinv_int.used_svd, self.pinv_act.used_svd)
    }
    /// `J_int A⁻¹ J_intᵀ` of the last compute.
    pub fn lambda_inv(&self) -> &DMatrix<f64> {
        &self.lam_inv
    }
}
