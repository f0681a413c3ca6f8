//! Hermite polynomial curves in R³: the cubic that smooths the DCM through double support
//! (Englsberger et al. 2015, §IV-C; PnC `DCMPlanner::get_DCM_DS_poly`) and the quintic of the
//! swing-foot halves (PnC `HermiteQuinticCurveVec`).

use nalgebra::Vector3;

/// Cubic Hermite polynomial `p(τ)`, `τ ∈ [0, T]`, with `p(0) = p0`, `p'(0) = v0`, `p(T) = p1`,
/// `p'(T) = v1`. Stored as power-series coefficients `c0 + c1 τ + c2 τ² + c3 τ³`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicHermite {
    /// Coefficients `c0..c3`.
    pub c: [Vector3<f64>; 4],
    /// Duration `T` (s).
    pub duration: f64,
}

impl CubicHermite {
    /// The cubic through the two end points and end velocities.
    pub fn new(
        p0: Vector3<f64>,
        v0: Vector3<f64>,
        p1: Vector3<f64>,
        v1: Vector3<f64>,
        duration: f64,
    ) -> Self {
        let t = duration.max(1e-9);
        let d = p1 - p0;
        let c2 = (3.0 * d - t * (2.0 * v0 + v1)) / (t * t);
        let c3 = (-2.0 * d + t * (v0 + v1)) / (t * t * t);
        CubicHermite {
            c: [p0, v0, c2, c3],
            duration,
        }
    }

    /// The `k`-th derivative (`k` = 0..3) at `τ` (clamped to `[0, T]`).
    pub fn derivative(&self, k: usize, tau: f64) -> Vector3<f64> {
        let s = tau.clamp(0.0, self.duration);
        let c = &self.c;
        match k {
            0 => c[0] + s * (c[1] + s * (c[2] + s * c[3])),
            1 => c[1] + s * (2.0 * c[2] + 3.0 * s * c[3]),
            2 => 2.0 * c[2] + 6.0 * s * c[3],
            3 => 6.0 * c[3],
            _ => Vector3::zeros(),
        }
    }
}

/// Quintic Hermite polynomial with position, velocity and acceleration given at both ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuinticHermite {
    /// Coefficients `c0..c5` of `Σ c_k τ^k`.
    pub c: [Vector3<f64>; 6],
    /// Duration `T` (s).
    pub duration: f64,
}

/// Position, velocity and acceleration of a curve in R³ at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample3 {
    /// Position.
    pub pos: Vector3<f64>,
    /// Velocity.
    pub vel: Vector3<f64>,
    /// Acceleration.
    pub acc: Vector3<f64>,
}

impl QuinticHermite {
    /// The quintic with end conditions `(p0, v0, a0)` and `(p1, v1, a1)` over `duration`.
    pub fn new(
        (p0, v0, a0): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
        (p1, v1, a1): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
        duration: f64,
    ) -> Self {
        let t = duration.max(1e-9);
        let (t2, t3) = (t * t, t * t * t);
        // remaining residuals once c0..c2 match the start
        let r0 = p1 - (p0 + v0 * t + 0.5 * a0 * t2);
        let r1 = v1 - (v0 + a0 * t);
        let r2 = a1 - a0;
        let c3 = (10.0 * r0 - 4.0 * t * r1 + 0.5 * t2 * r2) / t3;
        let c4 = (-15.0 * r0 + 7.0 * t * r1 - t2 * r2) / (t3 * t);
        let c5 = (6.0 * r0 - 3.0 * t * r1 + 0.5 * t2 * r2) / (t3 * t2);
        QuinticHermite {
            c: [p0, v0, 0.5 * a0, c3, c4, c5],
            duration,
        }
    }

    /// Position, velocity and acceleration at `τ` (clamped to `[0, T]`).
    pub fn sample(&self, tau: f64) -> Sample3 {
        let s = tau.clamp(0.0, self.duration);
        let c = &self.c;
        let pos = c[0] + s * (c[1] + s * (c[2] + s * (c[3] + s * (c[4] + s * c[5]))));
        let vel = c[1] + s * (2.0 * c[2] + s * (3.0 * c[3] + s * (4.0 * c[4] + s * 5.0 * c[5])));
        let acc = 2.0 * c[2] + s * (6.0 * c[3] + s * (12.0 * c[4] + s * 20.0 * c[5]));
        Sample3 { pos, vel, acc }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_meets_its_end_conditions() {
        let (p0, v0, p1, v1) = (
            Vector3::new(0.1, -0.2, 0.7),
            Vector3::new(0.3, 0.0, -0.1),
            Vector3::new(0.4, 0.1, 0.7),
            Vector3::new(-0.2, 0.5, 0.0),
        );
        let c = CubicHermite::new(p0, v0, p1, v1, 0.37);
        assert!((c.derivative(0, 0.0) - p0).norm() < 1e-12);
        assert!((c.derivative(1, 0.0) - v0).norm() < 1e-12);
        assert!((c.derivative(0, 0.37) - p1).norm() < 1e-12);
        assert!((c.derivative(1, 0.37) - v1).norm() < 1e-12);
    }

    #[test]
    fn quintic_meets_its_end_conditions() {
        let a = (
            Vector3::new(0.0, 0.1, 0.0),
            Vector3::new(0.2, 0.0, 0.4),
            Vector3::new(1.0, -1.0, 0.0),
        );
        let b = (
            Vector3::new(0.3, 0.1, 0.05),
            Vector3::new(0.0, 0.1, 0.0),
            Vector3::new(0.0, 2.0, -3.0),
        );
        let q = QuinticHermite::new(a, b, 0.4);
        let (s0, s1) = (q.sample(0.0), q.sample(0.4));
        for (x, y) in [
            (s0.pos, a.0),
            (s0.vel, a.1),
            (s0.acc, a.2),
            (s1.pos, b.0),
            (s1.vel, b.1),
            (s1.acc, b.2),
        ] {
            assert!((x - y).norm() < 1e-10, "{x} vs {y}");
        }
    }
}
