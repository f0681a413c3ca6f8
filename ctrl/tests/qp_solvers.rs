//! Our Goldfarb–Idnani solver against clarabel on random strictly convex QPs with equality and
//! inequality constraints, including degenerate vertices (many constraints active at once).

use ctrl::dense_qp::{DenseQp, QpStatus};
use ctrl::goldfarb_idnani::GoldfarbIdnani;
use nalgebra::{DMatrix, DVector};

struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn sym(&mut self) -> f64 {
        2.0 * self.uniform() - 1.0
    }
}

#[test]
fn goldfarb_idnani_matches_clarabel_on_random_qps() {
    let mut rng = Rng(42);
    let mut worst: f64 = 0.0;
    for case in 0..300 {
        let n = 2 + case % 11;
        let me = case % 3;
        let mi = 3 * n;
        let m = DMatrix::from_fn(n, n, |_, _| rng.sym());
        let p = &m * m.transpose() + DMatrix::identity(n, n) * (0.01 + rng.uniform());
        let q: Vec<f64> = (0..n).map(|_| 5.0 * rng.sym()).collect();
        // constraints feasible at a random point x0 (some exactly active there: degenerate)
        let x0 = DVector::from_fn(n, |_, _| rng.sym());
        let a = DMatrix::from_fn(me, n, |_, _| rng.sym());
        let b: Vec<f64> = (&a * &x0).iter().copied().collect();
        let g = DMatrix::from_fn(mi, n, |_, _| rng.sym());
        let h: Vec<f64> = (&g * &x0)
            .iter()
            .enumerate()
            .map(|(i, v)| if i % 4 == 0 { *v } else { v - rng.uniform() })
            .collect();
        let mut gi = GoldfarbIdnani::new(n, me + mi);
        gi.solve(&p, &q, &a, &b, &g, &h)
            .unwrap_or_else(|e| panic!("case {case}: {e}"));
        let mut cl = DenseQp::new(n, me, mi);
        let st = cl.solve(&p, &q, &a, &b, &g, &h);
        assert_eq!(st, QpStatus::Solved, "case {case}");
        let d =
            gi.x.iter()
                .zip(&cl.x)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
        let scale = 1.0 + cl.x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        worst = worst.max(d / scale);
        assert!(
            d / scale < 1e-7,
            "case {case} (n {n}, me {me}): differ by {d:.2e}"
        );
        // feasibility of ours
        assert!((&a * &gi.x)
            .iter()
            .zip(&b)
            .all(|(x, y)| (x - y).abs() < 1e-9));
        assert!((&g * &gi.x).iter().zip(&h).all(|(x, y)| x - y > -1e-9));
    }
    println!("Goldfarb–Idnani vs clarabel, worst relative difference over 300 QPs: {worst:.2e}");
}

#[test]
fn goldfarb_idnani_reports_infeasible() {
    let p = DMatrix::identity(2, 2);
    let g = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0, 0.0]);
    let mut gi = GoldfarbIdnani::new(2, 2);
    // x0 >= 1 and -x0 >= 0: infeasible
    let r = gi.solve(&p, &[0.0, 0.0], &DMatrix::zeros(0, 2), &[], &g, &[1.0, 0.0]);
    assert_eq!(r, Err(ctrl::goldfarb_idnani::GiError::Infeasible));
}
