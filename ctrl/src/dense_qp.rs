//! A dense convex QP `min ½ xᵀP x + qᵀx  s.t.  A_eq x = b_eq,  G x >= h` solved by clarabel
//! (Goulart & Chen, "Clarabel: an interior-point solver for conic programs with quadratic
//! objectives", 2024), set up once with a dense sparsity pattern and then only updated in place
//! (clarabel's data-updating API, presolve off), so a solve reuses every buffer.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;

/// Outcome of a QP solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// Solved to the requested accuracy.
    Solved,
    /// Solved to clarabel's reduced accuracy.
    AlmostSolved,
    /// Infeasible, iteration limit or numerical failure.
    Failed,
}

/// Dense QP with fixed dimensions, reusable across solves.
pub struct DenseQp {
    n: usize,
    m_eq: usize,
    m_in: usize,
    p_vals: Vec<f64>,
    a_vals: Vec<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    dscale: Vec<f64>,
    rscale: Vec<f64>,
    solver: Option<DefaultSolver<f64>>,
    settings: DefaultSettings<f64>,
    /// Primal solution of the last solve.
    pub x: Vec<f64>,
    /// Interior-point iterations of the last solve.
    pub iterations: u32,
}

fn dense_csc(m: usize, n: usize, upper_only: bool, vals: &[f64]) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    for c in 0..n {
        let rows = if upper_only { c + 1 } else { m };
        rowval.extend(0..rows);
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, vals.to_vec())
}

impl DenseQp {
    /// A QP of `n` variables, `m_eq` equalities and `m_in` inequalities.
    pub fn new(n: usize, m_eq: usize, m_in: usize) -> Self {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .tol_gap_abs(1e-12)
            .tol_gap_rel(1e-13)
            .tol_feas(1e-12)
            .tol_ktratio(1e-8)
            .max_iter(100)
            .equilibrate_enable(false)
            .build()
            .expect("valid clarabel settings");
        DenseQp {
            n,
            m_eq,
            m_in,
            p_vals: vec![0.0; n * (n + 1) / 2],
            a_vals: vec![0.0; (m_eq + m_in) * n],
            q: vec![0.0; n],
            b: vec![0.0; m_eq + m_in],
            dscale: vec![1.0; n],
            rscale: vec![1.0; m_eq + m_in],
            solver: None,
            settings,
            x: vec![0.0; n],
            iterations: 0,
        }
    }

    /// Number of variables.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Solves with `P` (n x n, symmetric; its upper triangle is read), `q`, `A_eq x = b_eq`
    /// and `G x >= h`.
    pub fn solve(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        a_eq: &DMatrix<f64>,
        b_eq: &[f64],
        g: &DMatrix<f64>,
        h: &[f64],
    ) -> QpStatus {
        let (n, me, mi) = (self.n, self.m_eq, self.m_in);
        assert_eq!(
            (
                p.nrows(),
                q.len(),
                a_eq.shape(),
                b_eq.len(),
                g.shape(),
                h.len()
            ),
            (n, n, (me, n), me, (mi, n), mi)
        );
        self.scale(p, a_eq, g);
        self.load(p, q, a_eq, b_eq, g, h);
        self.set_up_or_update();
        let s = self.solver.as_mut().expect("solver set up");
        s.solve();
        self.iterations = s.info.iterations;
        for c in 0..n {
            self.x[c] = s.solution.x[c] * self.dscale[c];
        }
        match s.solution.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            _ => QpStatus::Failed,
        }
    }

    /// Our own scaling each solve (clarabel's equilibration is frozen at set-up when data are
    /// updated): x = D y with D = diag(P)^-1/2, every constraint row of [A_eq D; G D] to unit
    /// norm. Solving in y and mapping back gives the same minimiser.
    fn scale(&mut self, p: &DMatrix<f64>, a_eq: &DMatrix<f64>, g: &DMatrix<f64>) {
        let (n, me, mi) = (self.n, self.m_eq, self.m_in);
        for c in 0..n {
            let pc = p[(c, c)];
            self.dscale[c] = if pc > 0.0 { 1.0 / pc.sqrt() } else { 1.0 };
        }
        for r in 0..me {
            let nrm = (0..n)
                .map(|c| (a_eq[(r, c)] * self.dscale[c]).powi(2))
                .sum::<f64>()
                .sqrt();
            self.rscale[r] = if nrm > 0.0 { 1.0 / nrm } else { 1.0 };
        }
        for r in 0..mi {
            let nrm = (0..n)
                .map(|c| (g[(r, c)] * self.dscale[c]).powi(2))
                .sum::<f64>()
                .sqrt();
            self.rscale[me + r] = if nrm > 0.0 { 1.0 / nrm } else { 1.0 };
        }
    }

    /// The scaled problem in clarabel's form: A x + s = b, s in {0}^me x R+^mi, i.e.
    /// A_eq x = b_eq and -G x + s = -h.
    fn load(
        &mut self,
        p: &DMatrix<f64>,
        q: &[f64],
        a_eq: &DMatrix<f64>,
        b_eq: &[f64],
        g: &DMatrix<f64>,
        h: &[f64],
    ) {
        let (n, me, mi) = (self.n, self.m_eq, self.m_in);
        let mut k = 0;
        for c in 0..n {
            for r in 0..=c {
                self.p_vals[k] = p[(r, c)] * self.dscale[r] * self.dscale[c];
                k += 1;
            }
        }
        let mut k = 0;
        for c in 0..n {
            for r in 0..me {
                self.a_vals[k] = a_eq[(r, c)] * self.dscale[c] * self.rscale[r];
                k += 1;
            }
            for r in 0..mi {
                self.a_vals[k] = -g[(r, c)] * self.dscale[c] * self.rscale[me + r];
                k += 1;
            }
        }
        for c in 0..n {
            self.q[c] = q[c] * self.dscale[c];
        }
        for r in 0..me {
            self.b[r] = b_eq[r] * self.rscale[r];
        }
        for r in 0..mi {
            self.b[me + r] = -h[r] * self.rscale[me + r];
        }
    }

    /// The solver built on the first solve, its data updated on the next ones.
    fn set_up_or_update(&mut self) {
        let (n, me, mi) = (self.n, self.m_eq, self.m_in);
        match &mut self.solver {
            None => {
                let pm = dense_csc(n, n, true, &self.p_vals);
                let am = dense_csc(me + mi, n, false, &self.a_vals);
                let mut cones = Vec::new();
                if me > 0 {
                    cones.push(SupportedConeT::ZeroConeT(me));
                }
                if mi > 0 {
                    cones.push(SupportedConeT::NonnegativeConeT(mi));
                }
                let solver =
                    DefaultSolver::new(&pm, &self.q, &am, &self.b, &cones, self.settings.clone())
                        .expect("well-formed QP");
                self.solver = Some(solver);
            }
            Some(s) => {
                s.update_P(&self.p_vals).expect("P update");
                s.update_q(&self.q).expect("q update");
                s.update_A(&self.a_vals).expect("A update");
                s.update_b(&self.b).expect("b update");
            }
        }
    }
}
