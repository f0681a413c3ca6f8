//! Helpers shared by the model tests: a seeded generator of random states and the test Python.
#![allow(dead_code)]

use model::{BaseKind, Model};
use std::path::PathBuf;

/// SplitMix64 (Steele, Lea & Flood 2014): deterministic, seedable.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u = self.uniform().max(1e-300);
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * self.uniform()).cos()
    }
}

/// A random configuration: base anywhere near the origin with a uniform random orientation,
/// joints uniform within their limits.
pub fn random_q(model: &Model, rng: &mut Rng) -> Vec<f64> {
    let mut q = model.neutral();
    if model.base == BaseKind::Floating {
        for x in q.iter_mut().take(3) {
            *x = rng.range(-1.0, 1.0);
        }
        let mut quat = [rng.normal(), rng.normal(), rng.normal(), rng.normal()];
        let n = quat.iter().map(|x| x * x).sum::<f64>().sqrt();
        quat.iter_mut().for_each(|x| *x /= n);
        q[3..7].copy_from_slice(&quat);
    }
    let o = model.q_offset();
    for (i, l) in model.limits.iter().enumerate() {
        q[o + i] = rng.range(l.lower, l.upper);
    }
    q
}

/// A random vector of `n` normal entries scaled by `s`.
pub fn random_vec(n: usize, s: f64, rng: &mut Rng) -> Vec<f64> {
    (0..n).map(|_| s * rng.normal()).collect()
}

/// The Python of the test venv (`DRACO_PYTHON`, else `<workspace>/.venv/bin/python`).
pub fn python() -> PathBuf {
    if let Ok(p) = std::env::var("DRACO_PYTHON") {
        return PathBuf::from(p);
    }
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/python");
    assert!(
        p.exists(),
        "test venv missing at {}: run scripts/setup.sh",
        p.display()
    );
    p
}
