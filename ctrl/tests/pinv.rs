//! The certified Cholesky route of the pseudo-inverse equals the SVD pseudo-inverse, and the
//! SVD route drops singular values below the threshold.

use ctrl::dense::PseudoInverse;
use nalgebra::DMatrix;

#[test]
fn spd_route_equals_svd_pseudo_inverse() {
    let mut s = 1u64;
    let mut rnd = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for n in [2, 5, 25] {
        let m = DMatrix::from_fn(n, n, |_, _| rnd());
        let a = &m * m.transpose() + DMatrix::identity(n, n) * 0.1;
        let mut p = PseudoInverse::new(n);
        let (mut fast, mut svd) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        p.compute_spd(&a, 1e-5, &mut fast).unwrap();
        assert!(!p.used_svd);
        p.compute(&a, 1e-5, &mut svd).unwrap();
        let d = (&fast - &svd).abs().max() / svd.abs().max();
        assert!(d < 1e-10, "n {n}: {d:.2e}");
        assert!((&a * &fast - DMatrix::identity(n, n)).abs().max() < 1e-9);
    }
    // rank-deficient: the SVD route runs and drops the null direction
    let v = DMatrix::from_column_slice(3, 1, &[1.0, 2.0, 2.0]);
    let a = &v * v.transpose(); // rank 1, eigenvalue 9
    let mut p = PseudoInverse::new(3);
    let mut out = DMatrix::zeros(3, 3);
    p.compute_spd(&a, 1e-5, &mut out).unwrap();
    assert!(p.used_svd);
    let expect = &a / 81.0; // (v vᵀ)^+ = v vᵀ / |v|^4
    assert!((&out - &expect).abs().max() < 1e-12);
}
