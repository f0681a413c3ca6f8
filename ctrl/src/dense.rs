//! Allocation-free dense factorizations for the WBC, on nalgebra storage viewed as faer
//! matrices (column-major, zero copy): Cholesky (faer `llt`) and the SVD pseudo-inverse with a
//! singular-value threshold (faer `svd`), as the IHWBC's dynamically consistent inverses need
//! (Bang et al. 2023 eq. 9; PnC `util::pseudoInverse`).

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{
    cholesky_in_place, cholesky_in_place_scratch, LltRegularization,
};
use faer::linalg::svd::{svd, svd_scratch, ComputeSvdVectors};
use faer::{Conj, MatMut, MatRef, Par};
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

/// Cholesky factorization `A = L L^T` in place for matrices up to a fixed size.
pub struct Cholesky {
    buf: MemBuffer,
}

impl Cholesky {
    /// Workspace for matrices up to `n x n`.
    pub fn new(n: usize) -> Self {
        Cholesky {
            buf: MemBuffer::new(cholesky_in_place_scratch::<f64>(
                n,
                Par::Seq,
                Default::default(),
            )),
        }
    }

    /// Overwrites the lower triangle of `a` with `L` (the upper triangle is left as is).
    pub fn factor(&mut self, a: &mut DMatrix<f64>) -> Result<(), FactorError> {
        let stack = MemStack::new(&mut self.buf);
        cholesky_in_place(
            view_mut(a),
            LltRegularization::default(),
            Par::Seq,
            stack,
            Default::default(),
        )
        .map(|_| ())
        .map_err(|_| FactorError::NotPositiveDefinite)
    }

    /// Solves `L L^T X = B` in place (`b` holds B, n x k), with `l` from [`Cholesky::factor`].
    pub fn solve(&mut self, l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
        let stack = MemStack::new(&mut self.buf);
        faer::linalg::cholesky::llt::solve::solve_in_place_with_conj(
            view(l),
            Conj::No,
            view_mut(b),
            Par::Seq,
            stack,
        );
    }

    /// Solves for one right-hand side given as a slice.
    pub fn solve_vec(&mut self, l: &DMatrix<f64>, b: &mut [f64]) {
        let stack = MemStack::new(&mut self.buf);
        let n = b.len();
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        faer::linalg::cholesky::llt::solve::solve_in_place_with_conj(
            view(l),
            Conj::No,
            rhs,
            Par::Seq,
            stack,
        );
    }
}

/// Pseudo-inverse `A^+` of a square matrix by SVD, singular values below `threshold` dropped.
pub struct PseudoInverse {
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
            buf: MemBuffer::new(req),
            s: DMatrix::zeros(n, 1),
            u: DMatrix::zeros(n, n),
            v: DMatrix::zeros(n, n),
        }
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
