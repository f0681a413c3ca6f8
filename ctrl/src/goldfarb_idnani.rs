//! Dense strictly convex QP by the dual active-set method of Goldfarb & Idnani, "A numerically
//! stable dual method for solving strictly convex quadratic programs", Math. Programming 27
//! (1983) — the method of the lab's IHWBC (QuadProg++). It starts from the unconstrained
//! minimum and adds violated constraints one at a time, keeping `J = L⁻ᵀ Q` and the triangular
//! `R` of the active normals up to date with Givens rotations, so it lands exactly on the
//! active set. Every buffer is sized at construction: a solve allocates nothing.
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
    d: DVector<f64>,
    z: DVector<f64>,
    rv: DVector<f64>,
    /// Dual of each active constraint, in `active` order.
    u: Vec<f64>,
    /// Active constraints: index into the stacked `[A; G]`.
    active: Vec<usize>,
    /// Whether constraint `i` of `[A; G]` is active.
    is_active: Vec<bool>,
    /// `G x` of the current iterate (the violation scan, by columns of `G`).
    gx: Vec<f64>,
    /// Solution.
    pub x: DVector<f64>,
    /// Iterations (constraint additions and drops) of the last solve.
    pub iterations: usize,
}

fn row_dot(m: &DMatrix<f64>, r: usize, x: &DVector<f64>) -> f64 {
    (0..m.ncols()).map(|c| m[(r, c)] * x[c]).sum()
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
            d: DVector::zeros(n),
            z: DVector::zeros(n),
            rv: DVector::zeros(n),
            u: Vec::with_capacity(n),
            active: Vec::with_capacity(n),
            is_active: vec![false; m],
            gx: vec![0.0; m],
            x: DVector::zeros(n),
            iterations: 0,
        }
    }

    /// Normal of stacked constraint `i` (`[A; G]`), into `self.d` as `Jᵀ n`, and the primal
    /// step `z = J₂ J₂ᵀ n` and dual step `r = R⁻¹ J₁ᵀ n`.
    fn directions(&mut self, a: &DMatrix<f64>, g: &DMatrix<f64>, i: usize) {
        let (n, qa) = (self.n, self.active.len());
        let me = a.nrows();
        for k in 0..n {
            let mut s = 0.0;
            for c in 0..n {
                let nc = if i < me { a[(i, c)] } else { g[(i - me, c)] };
                s += self.j[(c, k)] * nc;
            }
            self.d[k] = s;
        }
        for c in 0..n {
            let mut s = 0.0;
            for k in qa..n {
                s += self.j[(c, k)] * self.d[k];
            }
            self.z[c] = s;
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
    fn add(&mut self, i: usize, dual: f64) -> Result<(), GiError> {
        let (n, qa) = (self.n, self.active.len());
        for k in (qa + 1..n).rev() {
            let (a, b) = (self.d[k - 1], self.d[k]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (c, s) = (a / h, b / h);
            self.d[k - 1] = h;
            self.d[k] = 0.0;
            for row in 0..n {
                let (x, y) = (self.j[(row, k - 1)], self.j[(row, k)]);
                self.j[(row, k - 1)] = c * x + s * y;
                self.j[(row, k)] = -s * x + c * y;
            }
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
    fn drop_at(&mut self, k: usize) {
        let (n, qa) = (self.n, self.active.len());
        self.is_active[self.active[k]] = false;
        self.active.remove(k);
        self.u.remove(k);
        for c in k..qa - 1 {
            for row in 0..=c + 1 {
                self.r[(row, c)] = self.r[(row, c + 1)];
            }
        }
        for row in 0..n {
            self.r[(row, qa - 1)] = 0.0;
        }
        for c in k..qa - 1 {
            let (a, b) = (self.r[(c, c)], self.r[(c + 1, c)]);
            if b == 0.0 {
                continue;
            }
            let h = a.hypot(b);
            let (cs, sn) = (a / h, b / h);
            for m in c..qa - 1 {
                let (x, y) = (self.r[(c, m)], self.r[(c + 1, m)]);
                self.r[(c, m)] = cs * x + sn * y;
                self.r[(c + 1, m)] = -sn * x + cs * y;
            }
            self.r[(c + 1, c)] = 0.0;
            for row in 0..n {
                let (x, y) = (self.j[(row, c)], self.j[(row, c + 1)]);
                self.j[(row, c)] = cs * x + sn * y;
                self.j[(row, c + 1)] = -sn * x + cs * y;
            }
        }
    }

    /// Solves the QP; the solution is in `self.x`.
    pub fn solve(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        a: &DMatrix<f64>,
        b: &[f64],
        g: &DMatrix<f64>,
        h: &[f64],
    ) -> Result<(), GiError> {
        let n = self.n;
        let (me, mi) = (a.nrows(), g.nrows());
        assert!(me + mi <= self.is_active.len() && p.nrows() == n && q.len() == n);
        self.unconstrained(p, q, me + mi)?;
        self.equalities(a, b, g)?;
        let max_iter = 10 * (n + me + mi) + 50;
        let scale = 1.0 + h.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        while let Some(p_sel) = self.most_violated(g, h, me, scale) {
            self.enforce(a, g, h, p_sel, max_iter)?;
        }
        Ok(())
    }

    /// The unconstrained minimum `x = -P⁻¹ q`, with `P = L Lᵀ`, `J = L⁻ᵀ` and no constraint
    /// active (of `m` in all).
    fn unconstrained(&mut self, p: &DMatrix<f64>, q: &[f64], m: usize) -> Result<(), GiError> {
        let n = self.n;
        self.l.copy_from(p);
        self.chol.factor(&mut self.l)?;
        self.j.fill_with_identity();
        // solve Lᵀ J = I (upper triangular, column by column; rows below the diagonal stay 0)
        for c in 0..n {
            for row in (0..=c).rev() {
                let mut s = if row == c { 1.0 } else { 0.0 };
                for k in row + 1..n {
                    s -= self.l[(k, row)] * self.j[(k, c)];
                }
                self.j[(row, c)] = s / self.l[(row, row)];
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

    /// The equalities `A x = b`, added one by one with full steps (duals of either sign).
    fn equalities(&mut self, a: &DMatrix<f64>, b: &[f64], g: &DMatrix<f64>) -> Result<(), GiError> {
        let n = self.n;
        for i in 0..a.nrows() {
            self.directions(a, g, i);
            let zn: f64 = (0..n).map(|c| self.z[c] * a[(i, c)]).sum();
            if zn.abs() < 1e-14 {
                return Err(GiError::Infeasible);
            }
            let t = -(row_dot(a, i, &self.x) - b[i]) / zn;
            for c in 0..n {
                self.x[c] += t * self.z[c];
            }
            for k in 0..self.active.len() {
                self.u[k] -= t * self.rv[k];
            }
            self.add(i, t)?;
        }
        Ok(())
    }

    /// The most violated inactive inequality of `G x <= h`, if one is violated by more than
    /// `1e-12 scale`. `G x` is formed by columns (G is column-major), each entry the same sum in
    /// the same order as a row dot product.
    fn most_violated(
        &mut self,
        g: &DMatrix<f64>,
        h: &[f64],
        me: usize,
        scale: f64,
    ) -> Option<usize> {
        let mi = g.nrows();
        let gx = &mut self.gx[..mi];
        gx.fill(0.0);
        for c in 0..self.n {
            let xc = self.x[c];
            for (s, gic) in gx.iter_mut().zip(g.column(c).iter()) {
                *s += gic * xc;
            }
        }
        let mut p_sel = None;
        let mut worst = -1e-12 * scale;
        for i in 0..mi {
            if self.is_active[me + i] {
                continue;
            }
            let s = self.gx[i] - h[i];
            if s < worst {
                worst = s;
                p_sel = Some(i);
            }
        }
        p_sel
    }

    /// Steps until inequality `p_sel` is active: partial steps drop the active inequality
    /// whose dual reaches 0 first, a full step adds `p_sel`.
    fn enforce(
        &mut self,
        a: &DMatrix<f64>,
        g: &DMatrix<f64>,
        h: &[f64],
        p_sel: usize,
        max_iter: usize,
    ) -> Result<(), GiError> {
        let (n, me) = (self.n, a.nrows());
        let ip = me + p_sel;
        let mut u_plus = 0.0;
        loop {
            self.iterations += 1;
            if self.iterations > max_iter {
                return Err(GiError::IterationLimit);
            }
            self.directions(a, g, ip);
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
            let zn: f64 = (0..n).map(|c| self.z[c] * g[(p_sel, c)]).sum();
            let sp = row_dot(g, p_sel, &self.x) - h[p_sel];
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
                for c in 0..n {
                    self.x[c] += t * self.z[c];
                }
            }
            if t2 <= t1 {
                // full step: p becomes active (d = Jᵀ n_p is still current)
                return self.add(ip, u_plus);
            }
            self.drop_at(k_drop);
        }
    }
}
