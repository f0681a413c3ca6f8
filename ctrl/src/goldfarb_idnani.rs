//! Dense strictly convex QP by the dual active-set method of Goldfarb & Idnani, "A numerically
//! stable dual method for solving strictly convex quadratic programs", Math. Programming 27
//! (1983) — the method of the lab's IHWBC (QuadProg++). It starts from the unconstrained
//! minimum and adds violated constraints one at a time, keeping `J = L⁻ᵀ Q` and the triangular
//! `R` of the active normals up to date with Givens rotations, so it lands exactly on the
//! active set. Every buffer is sized at construction: a solve allocates nothing.
//!
//! Layout: the constraint normals are copied once per solve into the columns of one matrix,
//! and `J`, `L` are column-major, so every inner loop (the products `Jᵀ n`, `J₂ d₂`, the
//! violation scan `nᵢᵀ x` and the Givens rotations of `J`'s columns) runs over contiguous
//! memory; the dot products keep four partial sums so they vectorise.
//!
//! Problem: `min ½ xᵀP x + qᵀx  s.t.  A x = b,  G x >= h` with `P` positive definite.

use crate::dense::{Cholesky, FactorError};
use nalgebra::{DMatrix, DVector};

/// Why a solve failed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GiError {
    /// `P` is not positive definite.
    #[error("Hessian not positive definite")]
    NotPositiveDefinite,
    /// The constraints are infeasible (or linearly dependent equalities).
    #[error("infeasible constraints")]
    Infeasible,
    /// The iteration limit was reached.
    #[error("iteration limit")]
    IterationLimit,
}

impl From<FactorError> for GiError {
    fn from(_: FactorError) -> Self {
        GiError::NotPositiveDefinite
    }
}

/// Workspace of the solver for `n` variables and up to `m` constraints.
pub struct GoldfarbIdnani {
    n: usize,
    chol: Cholesky,
    l: DMatrix<f64>,
    j: DMatrix<f64>,
    r: DMatrix<f64>,
    /// Normal of each stacked constraint of `[A; G]`, as the columns of an `n x m` matrix.
    normals: DMatrix<f64>,
    /// Range of entries of each normal outside which it is zero (a cone row touches one
    /// contact's wrench, an acceleration row one or two joints): every product with a normal
    /// runs over its span only.
    span: Vec<(usize, usize)>,
    d: DVector<f64>,
    z: DVector<f64>,
    rv: DVector<f64>,
    /// Dual of each active constraint, in `active` order.
    u: Vec<f64>,
    /// Active constraints: index into the stacked `[A; G]`.
    active: Vec<usize>,
    /// Whether constraint `i` of `[A; G]` is active.
    is_active: Vec<bool>,
    /// Solution.
    pub x: DVector<f64>,
    /// Iterations (constraint additions and drops) of the last solve.
    pub iterations: usize,
}

/// `aᵀ b` over the common length, with four partial sums (so the loop vectorises).
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut s = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for k in 0..4 {
            s[k] += x[k] * y[k];
        }
    }
    (s[0] + s[2]) + (s[1] + s[3]) + tail
}

/// `y += alpha x`.
#[inline(always)]
fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// Column `c` of a column-major matrix.
#[inline(always)]
fn col(m: &DMatrix<f64>, c: usize) -> &[f64] {
    let n = m.nrows();
    &m.as_slice()[c * n..(c + 1) * n]
}

/// Columns `c` and `c + 1` of a column-major matrix, both mutable.
#[inline(always)]
fn col_pair(m: &mut DMatrix<f64>, c: usize) -> (&mut [f64], &mut [f64]) {
    let n = m.nrows();
    let (left, right) = m.as_mut_slice().split_at_mut((c + 1) * n);
    (&mut left[c * n..], &mut right[..n])
}

/// The Givens rotation `(c, s, h)` with `[c s; -s c] [a; b] = [h; 0]`.
#[inline(always)]
fn givens(a: f64, b: f64) -> (f64, f64, f64) {
    let h = (a * a + b * b).sqrt();
    (a / h, b / h, h)
}

/// Applies the rotation `(c, s)` to the columns `x, y`: `x ← c x + s y`, `y ← -s x + c y`.
#[inline(always)]
fn rotate(x: &mut [f64], y: &mut [f64], c: f64, s: f64) {
    for (xi, yi) in x.iter_mut().zip(y.iter_mut()) {
        let (a, b) = (*xi, *yi);
        *xi = c * a + s * b;
        *yi = -s * a + c * b;
    }
}

impl GoldfarbIdnani {
    /// Workspace for `n` variables and at most `m` constraints in total.
    pub fn new(n: usize, m: usize) -> Self {
        GoldfarbIdnani {
            n,
            chol: Cholesky::new(n),
            l: DMatrix::zeros(n, n),
            j: DMatrix::zeros(n, n),
            r: DMatrix::zeros(n, n),
            normals: DMatrix::zeros(n, m),
            span: vec![(0, 0); m],
            d: DVector::zeros(n),
            z: DVector::zeros(n),
            rv: DVector::zeros(n),
            u: Vec::with_capacity(n),
            active: Vec::with_capacity(n),
            is_active: vec![false; m],
            x: DVector::zeros(n),
            iterations: 0,
        }
    }

    /// The rows of `A` then of `G` into the columns of `normals` (one transposed copy).
    #[inline(always)]
    fn load_normals(&mut self, a: &DMatrix<f64>, g: &DMatrix<f64>) {
        let n = self.n;
        let me = a.nrows();
        let out = self.normals.as_mut_slice();
        for (first, m) in [(0, a), (me, g)] {
            for (c, column) in m.column_iter().enumerate() {
                for (i, v) in column.iter().enumerate() {
                    out[(first + i) * n + c] = *v;
                }
            }
        }
        self.find_spans(me + g.nrows());
    }

    /// The columns of `Aᵀ` then of `Gᵀ` (the normals themselves) into `normals`.
    #[inline(always)]
    fn load_normals_t(&mut self, at: &DMatrix<f64>, gt: &DMatrix<f64>) {
        let n = self.n;
        let (me, mi) = (at.ncols(), gt.ncols());
        let out = self.normals.as_mut_slice();
        out[..me * n].copy_from_slice(at.as_slice());
        out[me * n..(me + mi) * n].copy_from_slice(gt.as_slice());
        self.find_spans(me + mi);
    }

    /// Each of the first `m` normals' span of nonzero entries.
    #[inline(always)]
    fn find_spans(&mut self, m: usize) {
        let n = self.n;
        for (normal, span) in self
            .normals
            .as_slice()
            .chunks_exact(n)
            .zip(self.span.iter_mut())
            .take(m)
        {
            let lo = normal.iter().position(|v| *v != 0.0).unwrap_or(0);
            let hi = normal.iter().rposition(|v| *v != 0.0).map_or(lo, |h| h + 1);
            *span = (lo, hi);
        }
    }

    /// `nᵢᵀ v` over the span of normal `i`.
    #[inline(always)]
    fn dot_normal(&self, i: usize, v: &[f64]) -> f64 {
        let (lo, hi) = self.span[i];
        dot(&col(&self.normals, i)[lo..hi], &v[lo..hi])
    }

    /// Normal `nᵢ` of stacked constraint `i`, into `self.d` as `Jᵀ nᵢ`, and the primal step
    /// `z = J₂ J₂ᵀ nᵢ` and dual step `r = R⁻¹ J₁ᵀ nᵢ`.
    #[inline(always)]
    fn directions(&mut self, i: usize) {
        let (n, qa) = (self.n, self.active.len());
        for k in 0..n {
            self.d[k] = self.dot_normal(i, col(&self.j, k));
        }
        let z = self.z.as_mut_slice();
        z.fill(0.0);
        for k in qa..n {
            axpy(self.d[k], col(&self.j, k), z);
        }
        for k in (0..qa).rev() {
            let mut s = self.d[k];
            for m in k + 1..qa {
                s -= self.r[(k, m)] * self.rv[m];
            }
            self.rv[k] = s / self.r[(k, k)];
        }
    }

    /// Adds constraint `i` (whose `d = Jᵀ n` is current) to the active set.
    #[inline(always)]
    fn add(&mut self, i: usize, dual: f64) -> Result<(), GiError> {
        let (n, qa) = (self.n, self.active.len());
        for k in (qa + 1..n).rev() {
            let (a, b) = (self.d[k - 1], self.d[k]);
            if b == 0.0 {
                continue;
            }
            let (c, s, h) = givens(a, b);
            self.d[k - 1] = h;
            self.d[k] = 0.0;
            let (x, y) = col_pair(&mut self.j, k - 1);
            rotate(x, y, c, s);
        }
        if self.d[qa].abs() <= f64::EPSILON * 1e3 * self.d.amax().max(1.0) {
            return Err(GiError::Infeasible);
        }
        for k in 0..=qa {
            self.r[(k, qa)] = self.d[k];
        }
        self.active.push(i);
        self.u.push(dual);
        self.is_active[i] = true;
        Ok(())
    }

    /// Drops the active constraint at position `k`.
    #[inline(always)]
    fn drop_at(&mut self, k: usize) {
        let qa = self.active.len();
        self.is_active[self.active[k]] = false;
        self.active.remove(k);
        self.u.remove(k);
        for c in k..qa - 1 {
            for row in 0..=c + 1 {
                self.r[(row, c)] = self.r[(row, c + 1)];
            }
        }
        self.r.column_mut(qa - 1).fill(0.0);
        for c in k..qa - 1 {
            let (a, b) = (self.r[(c, c)], self.r[(c + 1, c)]);
            if b == 0.0 {
                continue;
            }
            let (cs, sn, _) = givens(a, b);
            for m in c..qa - 1 {
                let (x, y) = (self.r[(c, m)], self.r[(c + 1, m)]);
                self.r[(c, m)] = cs * x + sn * y;
                self.r[(c + 1, m)] = -sn * x + cs * y;
            }
            self.r[(c + 1, c)] = 0.0;
            let (x, y) = col_pair(&mut self.j, c);
            rotate(x, y, cs, sn);
        }
    }

    /// Solves the QP; the solution is in `self.x`. On x86-64 CPUs with AVX2 the iterations run
    /// compiled for 256-bit vectors (no fused multiply-add, so the result is bit for bit the
    /// portable one).
    pub fn solve(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
        g: &DMatrix<f64>,
        h: &[f64],
    ) -> Result<(), GiError> {
        assert!(a.ncols() == self.n && g.ncols() == self.n);
        assert!(a.nrows() + g.nrows() <= self.is_active.len());
        self.load_normals(a, g);
        self.solve_loaded(p, q, b, h)
    }

    /// [`GoldfarbIdnani::solve`] with the constraints given by their normals: the columns of
    /// `at` (`n x me`) and `gt` (`n x mi`) are the rows of `A` and `G`.
    pub fn solve_t(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        at: &DMatrix<f64>,
        b: &[f64],
        gt: &DMatrix<f64>,
        h: &[f64],
    ) -> Result<(), GiError> {
        assert!(at.nrows() == self.n && gt.nrows() == self.n);
        assert!(at.ncols() + gt.ncols() <= self.is_active.len());
        self.load_normals_t(at, gt);
        self.solve_loaded(p, q, b, h)
    }

    /// The iterations on the normals loaded, with the vectorised build where the CPU has it.
    fn solve_loaded(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        b: &[f64],
        h: &[f64],
    ) -> Result<(), GiError> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX and AVX2 (checked just above).
            return unsafe { self.solve_avx2(p, q, b, h) };
        }
        self.solve_portable(p, q, b, h)
    }

    /// [`GoldfarbIdnani::solve_loaded`] compiled with AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx,avx2")]
    unsafe fn solve_avx2(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        b: &[f64],
        h: &[f64],
    ) -> Result<(), GiError> {
        self.solve_portable(p, q, b, h)
    }

    /// The dual active-set iterations on the loaded normals (`b.len()` equalities, then
    /// `h.len()` inequalities): the unconstrained minimum, the equalities, then the most
    /// violated inequality until none is.
    #[inline(always)]
    fn solve_portable(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        b: &[f64],
        h: &[f64],
    ) -> Result<(), GiError> {
        let n = self.n;
        let (me, mi) = (b.len(), h.len());
        assert!(me + mi <= self.is_active.len() && p.nrows() == n && q.len() == n);
        self.unconstrained(p, q, me + mi)?;
        self.equalities(b)?;
        let max_iter = 10 * (n + me + mi) + 50;
        let scale = 1.0 + h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        while let Some(p_sel) = self.most_violated(h, me, scale) {
            self.enforce(h, me, p_sel, max_iter)?;
        }
        Ok(())
    }

    /// The unconstrained minimum `x = -P⁻¹ q`, with `P = L Lᵀ`, `J = L⁻ᵀ` and no constraint
    /// active (of `m` in all).
    #[inline(always)]
    fn unconstrained(&mut self, p: &DMatrix<f64>, q: &[f64], m: usize) -> Result<(), GiError> {
        let n = self.n;
        self.l.copy_from(p);
        self.chol.factor(&mut self.l)?;
        self.j.fill(0.0);
        // solve Lᵀ J = I (upper triangular, column by column; rows below the diagonal stay 0):
        // J[row, c] = (δ - L[row+1..=c, row]ᵀ J[row+1..=c, c]) / L[row, row], the product over
        // the rows of J[.., c] already nonzero (`lo..`: a block-diagonal P keeps J's blocks)
        let l = self.l.as_slice();
        let js = self.j.as_mut_slice();
        for c in 0..n {
            let jc = &mut js[c * n..(c + 1) * n];
            let mut lo = c;
            for row in (0..=c).rev() {
                let lrow = &l[row * n..(row + 1) * n];
                let from = lo.max(row + 1);
                let s = if row == c { 1.0 } else { 0.0 } - dot(&lrow[from..=c], &jc[from..=c]);
                jc[row] = s / lrow[row];
                if s != 0.0 {
                    lo = row;
                }
            }
        }
        self.x.copy_from_slice(q);
        self.chol.solve_vec(&self.l, self.x.as_mut_slice());
        self.x *= -1.0;
        self.r.fill(0.0);
        self.active.clear();
        self.u.clear();
        self.is_active[..m].fill(false);
        self.iterations = 0;
        Ok(())
    }

    /// The equalities `A x = b` (the first `b.len()` normals), added one by one with full
    /// steps (duals of either sign).
    #[inline(always)]
    fn equalities(&mut self, b: &[f64]) -> Result<(), GiError> {
        for (i, bi) in b.iter().enumerate() {
            self.directions(i);
            let zn = self.dot_normal(i, self.z.as_slice());
            if zn.abs() < 1e-14 {
                return Err(GiError::Infeasible);
            }
            let t = -(self.dot_normal(i, self.x.as_slice()) - bi) / zn;
            axpy(t, self.z.as_slice(), self.x.as_mut_slice());
            for k in 0..self.active.len() {
                self.u[k] -= t * self.rv[k];
            }
            self.add(i, t)?;
        }
        Ok(())
    }

    /// The most violated inactive inequality of `G x >= h` (normals `me..`), if one is
    /// violated by more than `1e-12 scale`.
    #[inline(always)]
    fn most_violated(&self, h: &[f64], me: usize, scale: f64) -> Option<usize> {
        let mut p_sel = None;
        let mut worst = -1e-12 * scale;
        for (i, hi) in h.iter().enumerate() {
            if self.is_active[me + i] {
                continue;
            }
            let s = self.dot_normal(me + i, self.x.as_slice()) - hi;
            if s < worst {
                worst = s;
                p_sel = Some(i);
            }
        }
        p_sel
    }

    /// Steps until inequality `p_sel` is active: partial steps drop the active inequality
    /// whose dual reaches 0 first, a full step adds `p_sel`.
    #[inline(always)]
    fn enforce(
        &mut self,
        h: &[f64],
        me: usize,
        p_sel: usize,
        max_iter: usize,
    ) -> Result<(), GiError> {
        let ip = me + p_sel;
        let mut u_plus = 0.0;
        loop {
            self.iterations += 1;
            if self.iterations > max_iter {
                return Err(GiError::IterationLimit);
            }
            self.directions(ip);
            // partial step: largest step keeping the inequality duals >= 0
            let mut t1 = f64::INFINITY;
            let mut k_drop = usize::MAX;
            for k in 0..self.active.len() {
                if self.active[k] >= me && self.rv[k] > 0.0 {
                    let t = self.u[k] / self.rv[k];
                    if t < t1 {
                        t1 = t;
                        k_drop = k;
                    }
                }
            }
            let zn = self.dot_normal(ip, self.z.as_slice());
            let sp = self.dot_normal(ip, self.x.as_slice()) - h[p_sel];
            let t2 = if self.z.amax() > 1e-14 && zn > 0.0 {
                -sp / zn
            } else {
                f64::INFINITY
            };
            let t = t1.min(t2);
            if t.is_infinite() {
                return Err(GiError::Infeasible);
            }
            for k in 0..self.active.len() {
                self.u[k] -= t * self.rv[k];
            }
            u_plus += t;
            if t2.is_finite() {
                axpy(t, self.z.as_slice(), self.x.as_mut_slice());
            }
            if t2 <= t1 {
                // full step: p becomes active (d = Jᵀ n_p is still current)
                return self.add(ip, u_plus);
            }
            self.drop_at(k_drop);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `min ½ xᵀP x + qᵀx  s.t.  A x = b,  G x >= h`.
    struct Qp {
        p: DMatrix<f64>,
        q: Vec<f64>,
        a: DMatrix<f64>,
        b: Vec<f64>,
        g: DMatrix<f64>,
        h: Vec<f64>,
    }

    /// A strictly convex QP of `n` variables with `me` equalities and `3 n` inequalities,
    /// feasible at a point where a quarter of the inequalities are exactly active.
    fn random_qp(n: usize, me: usize, seed: u64) -> Qp {
        let mut s = seed;
        let mut r = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            2.0 * ((s >> 11) as f64 / (1u64 << 53) as f64) - 1.0
        };
        let m = DMatrix::from_fn(n, n, |_, _| r());
        let p = &m * m.transpose() + DMatrix::identity(n, n);
        let q = (0..n).map(|_| 5.0 * r()).collect();
        let x0 = DVector::from_fn(n, |_, _| r());
        let a = DMatrix::from_fn(me, n, |_, _| r());
        let b = (&a * &x0).iter().copied().collect();
        let g = DMatrix::from_fn(3 * n, n, |_, _| r());
        let h = (&g * &x0)
            .iter()
            .enumerate()
            .map(|(i, v)| if i % 4 == 0 { *v } else { v - 0.5 })
            .collect();
        Qp { p, q, a, b, g, h }
    }

    #[test]
    fn the_vectorised_build_gives_the_portable_result_bit_for_bit() {
        for (k, n) in [5usize, 17, 43].into_iter().enumerate() {
            let Qp { p, q, a, b, g, h } = random_qp(n, 3, 7 + k as u64);
            let mut fast = GoldfarbIdnani::new(n, 3 + 3 * n);
            let mut portable = GoldfarbIdnani::new(n, 3 + 3 * n);
            fast.solve(&p, &q, &a, &b, &g, &h).unwrap();
            portable.load_normals(&a, &g);
            portable.solve_portable(&p, &q, &b, &h).unwrap();
            assert!(fast.iterations > 3, "n {n}: nothing was active");
            let bits = |x: &DVector<f64>| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast.x), bits(&portable.x), "n {n}");
        }
    }

    #[test]
    fn normals_given_as_columns_give_the_same_solution_bit_for_bit() {
        let Qp { p, q, a, b, g, h } = random_qp(17, 3, 11);
        let mut rows = GoldfarbIdnani::new(17, 3 + 3 * 17);
        let mut columns = GoldfarbIdnani::new(17, 3 + 3 * 17);
        rows.solve(&p, &q, &a, &b, &g, &h).unwrap();
        columns
            .solve_t(&p, &q, &a.transpose(), &b, &g.transpose(), &h)
            .unwrap();
        assert!(rows.iterations > 3, "nothing was active");
        assert_eq!(rows.iterations, columns.iterations);
        let bits = |x: &DVector<f64>| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&rows.x), bits(&columns.x));
    }
}
