//! Allocation-free dense linear algebra for the WBC, on nalgebra storage viewed as faer
//! matrices (column-major, zero copy): Cholesky (our loops for the factor, faer's blocked
//! triangular solves), the SVD pseudo-inverse with a singular-value threshold (faer `svd`) that
//! the IHWBC's dynamically consistent inverses need (Bang et al. 2023 eq. 9; PnC
//! `util::pseudoInverse`), and faer matmul.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::svd::{svd, svd_scratch, ComputeSvdVectors};
use faer::{MatMut, MatRef, Par};
use nalgebra::DMatrix;

fn view(m: &DMatrix<f64>) -> MatRef<'_, f64> {
    MatRef::from_column_major_slice(m.as_slice(), m.nrows(), m.ncols())
}

fn view_mut(m: &mut DMatrix<f64>) -> MatMut<'_, f64> {
    let (r, c) = m.shape();
    MatMut::from_column_major_slice_mut(m.as_mut_slice(), r, c)
}

/// Error of a factorization.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FactorError {
    /// The matrix is not (numerically) positive definite.
    #[error("matrix not positive definite")]
    NotPositiveDefinite,
    /// The SVD did not converge.
    #[error("SVD did not converge")]
    SvdNoConvergence,
}

/// Cholesky factorization `A = L L^T` in place, for the small dense matrices of the WBC
/// (n <= 64). Plain left-looking loops over the column-major storage: at these sizes faer's
/// SIMD-dispatched kernel is slower (`cargo bench -p ctrl --bench tick` prints both for n = 31).
pub struct Cholesky {
    _n: usize,
}

impl Cholesky {
    /// Workspace for matrices up to `n x n` (none is needed; kept for a uniform API).
    pub fn new(n: usize) -> Self {
        Cholesky { _n: n }
    }

    /// Overwrites the lower triangle of `a` with `L` (the strict upper triangle is left as is).
    pub fn factor(&mut self, a: &mut DMatrix<f64>) -> Result<(), FactorError> {
        with_avx2(|| factor_lower(a))
    }

    /// Solves `L L^T X = B` in place (`b` holds B, n x k), with `l` from [`Cholesky::factor`]
    /// (faer's blocked triangular solves, which read only the lower triangle).
    pub fn solve(&mut self, l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
        if b.ncols() == 1 {
            let n = b.nrows();
            solve_col(l.as_slice(), n, b.as_mut_slice());
            return;
        }
        let lv = view(l);
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(lv, view_mut(b), Par::Seq);
        faer::linalg::triangular_solve::solve_upper_triangular_in_place(
            lv.transpose(),
            view_mut(b),
            Par::Seq,
        );
    }

    /// Solves for one right-hand side given as a slice.
    pub fn solve_vec(&mut self, l: &DMatrix<f64>, b: &mut [f64]) {
        solve_col(l.as_slice(), b.len(), b);
    }
}

/// Runs `f` compiled for AVX2 where the CPU has it (x86-64), else as built. Only element-wise
/// and fixed-lane loops run under it, so the result is bit for bit the portable one.
#[inline(always)]
pub(crate) fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx,avx2")]
        unsafe fn run<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: the CPU has AVX and AVX2 (checked just above).
        return unsafe { run(f) };
    }
    f()
}

/// The lower Cholesky factor of `a` in place, column by column (left-looking).
#[inline(always)]
fn factor_lower(a: &mut DMatrix<f64>) -> Result<(), FactorError> {
    let n = a.nrows();
    let s = a.as_mut_slice();
    for j in 0..n {
        // column j (rows j..n) -= Σ_k<j L[j, k] L[j.., k]
        let (left, right) = s.split_at_mut(j * n);
        let colj = &mut right[j..n];
        for k in 0..j {
            let colk = &left[k * n + j..k * n + n];
            let ljk = colk[0];
            if ljk != 0.0 {
                for (x, y) in colj.iter_mut().zip(colk) {
                    *x -= y * ljk;
                }
            }
        }
        let d = colj[0];
        if d.is_nan() || d <= 0.0 || d.is_infinite() {
            return Err(FactorError::NotPositiveDefinite);
        }
        let r = d.sqrt();
        colj[0] = r;
        let inv = 1.0 / r;
        for x in &mut colj[1..] {
            *x *= inv;
        }
    }
    Ok(())
}

/// Forward then backward substitution with the column-major lower factor `l` (n x n).
fn solve_col(l: &[f64], n: usize, x: &mut [f64]) {
    for j in 0..n {
        let col = &l[j * n + j..(j + 1) * n];
        let v = x[j] / col[0];
        x[j] = v;
        if v != 0.0 {
            for (xi, li) in x[j + 1..n].iter_mut().zip(&col[1..]) {
                *xi -= li * v;
            }
        }
    }
    for j in (0..n).rev() {
        let col = &l[j * n + j..(j + 1) * n];
        let dot: f64 = x[j + 1..n].iter().zip(&col[1..]).map(|(a, b)| a * b).sum();
        x[j] = (x[j] - dot) / col[0];
    }
}

/// Pseudo-inverse `A^+` of a square matrix by SVD, singular values below `threshold` dropped.
///
/// For a symmetric positive-definite `A` whose smallest eigenvalue provably exceeds the
/// threshold, `A^+ = A^-1` exactly; [`PseudoInverse::compute_spd`] then takes the Cholesky
/// route, certified by `λ_min(A) >= 1 / |A^-1|_F`, and falls back to the SVD otherwise.
pub struct PseudoInverse {
    chol: Cholesky,
    l: DMatrix<f64>,
    /// Whether the last `compute_spd` needed the SVD.
    pub used_svd: bool,
    buf: MemBuffer,
    s: DMatrix<f64>,
    u: DMatrix<f64>,
    v: DMatrix<f64>,
}

impl PseudoInverse {
    /// Workspace for `n x n` matrices.
    pub fn new(n: usize) -> Self {
        let req = StackReq::any_of(&[svd_scratch::<f64>(
            n,
            n,
            ComputeSvdVectors::Full,
            ComputeSvdVectors::Full,
            Par::Seq,
            Default::default(),
        )]);
        PseudoInverse {
            chol: Cholesky::new(n),
            l: DMatrix::zeros(n, n),
            used_svd: false,
            buf: MemBuffer::new(req),
            s: DMatrix::zeros(n, 1),
            u: DMatrix::zeros(n, n),
            v: DMatrix::zeros(n, n),
        }
    }

    /// `out = A^+` for a symmetric `A` expected to be positive definite (see the type's doc).
    pub fn compute_spd(
        &mut self,
        a: &DMatrix<f64>,
        threshold: f64,
        out: &mut DMatrix<f64>,
    ) -> Result<(), FactorError> {
        self.l.copy_from(a);
        if self.chol.factor(&mut self.l).is_ok() {
            out.fill_with_identity();
            self.chol.solve(&self.l, out);
            let fro = out.iter().map(|x| x * x).sum::<f64>().sqrt();
            if fro.is_finite() && 1.0 / fro > threshold {
                self.used_svd = false;
                return Ok(());
            }
        }
        self.used_svd = true;
        self.compute(a, threshold, out)
    }

    /// `out = A^+` (A is n x n).
    pub fn compute(
        &mut self,
        a: &DMatrix<f64>,
        threshold: f64,
        out: &mut DMatrix<f64>,
    ) -> Result<(), FactorError> {
        let n = a.nrows();
        let stack = MemStack::new(&mut self.buf);
        let (s, u, v) = (&mut self.s, &mut self.u, &mut self.v);
        let sv = MatMut::from_column_major_slice_mut(s.as_mut_slice(), n, 1);
        svd(
            view(a),
            sv.col_mut(0).as_diagonal_mut(),
            Some(view_mut(u)),
            Some(view_mut(v)),
            Par::Seq,
            stack,
            Default::default(),
        )
        .map_err(|_| FactorError::SvdNoConvergence)?;
        // A^+ = V diag(1/s) U^T over the kept singular values
        out.fill(0.0);
        for k in 0..n {
            let sk = s[k];
            if sk <= threshold {
                continue;
            }
            let inv = 1.0 / sk;
            for c in 0..n {
                let uc = u[(c, k)] * inv;
                if uc == 0.0 {
                    continue;
                }
                for r in 0..n {
                    out[(r, c)] += v[(r, k)] * uc;
                }
            }
        }
        Ok(())
    }
}

/// faer view of a nalgebra matrix (column-major, zero copy).
pub fn mat(m: &DMatrix<f64>) -> MatRef<'_, f64> {
    view(m)
}

/// `dst = alpha a b` (or `dst += alpha a b` if `accumulate`), through faer's matmul, which
/// needs no heap (nalgebra's dynamic `gemm` allocates packing buffers).
pub fn matmul(
    dst: &mut DMatrix<f64>,
    accumulate: bool,
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    alpha: f64,
) {
    let accum = if accumulate {
        faer::Accum::Add
    } else {
        faer::Accum::Replace
    };
    faer::linalg::matmul::matmul(view_mut(dst), accum, a, b, alpha, Par::Seq);
}
