//! Interpolation curves for references and transitions: minimum-jerk (Flash & Hogan, "The
//! coordination of arm movements", J. Neurosci. 5(7), 1985), half-cosine (PnC `util::SmoothPos`)
//! and quaternion SLERP (Shoemake, "Animating rotation with quaternion curves", SIGGRAPH 1985).

use nalgebra::UnitQuaternion;

/// Position, velocity and acceleration of a scalar curve at one time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Value.
    pub pos: f64,
    /// First derivative.
    pub vel: f64,
    /// Second derivative.
    pub acc: f64,
}

/// Minimum-jerk move from `a` to `b` over `duration`, at time `t` (clamped to [0, duration]):
/// `a + (b - a)(10 s³ - 15 s⁴ + 6 s⁵)`, `s = t / T`.
pub fn min_jerk(a: f64, b: f64, duration: f64, t: f64) -> Sample {
    if duration <= 0.0 || t >= duration {
        return Sample {
            pos: b,
            vel: 0.0,
            acc: 0.0,
        };
    }
    let s = (t / duration).max(0.0);
    let d = b - a;
    let (s2, s3) = (s * s, s * s * s);
    Sample {
        pos: a + d * (10.0 * s3 - 15.0 * s3 * s + 6.0 * s3 * s2),
        vel: d * (30.0 * s2 - 60.0 * s3 + 30.0 * s2 * s2) / duration,
        acc: d * (60.0 * s - 180.0 * s2 + 120.0 * s3) / (duration * duration),
    }
}

/// Half-cosine move `a + (b - a) ½(1 - cos(π t / T))` (PnC `SmoothPos/Vel/Acc`).
pub fn half_cosine(a: f64, b: f64, duration: f64, t: f64) -> Sample {
    if duration <= 0.0 || t >= duration {
        return Sample {
            pos: b,
            vel: 0.0,
            acc: 0.0,
        };
    }
    let t = t.max(0.0);
    let w = std::f64::consts::PI / duration;
    let d = b - a;
    Sample {
        pos: a + d * 0.5 * (1.0 - (w * t).cos()),
        vel: d * 0.5 * w * (w * t).sin(),
        acc: d * 0.5 * w * w * (w * t).cos(),
    }
}

/// Spherical linear interpolation from `a` to `b` at fraction `s ∈ [0, 1]` (shortest arc).
pub fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, s: f64) -> UnitQuaternion<f64> {
    let s = s.clamp(0.0, 1.0);
    let rel = a.inverse() * b;
    a * UnitQuaternion::from_scaled_axis(rel.scaled_axis() * s)
}

/// A sinusoid `amplitude sin(2π f t)` with its derivatives.
pub fn sinusoid(amplitude: f64, frequency: f64, t: f64) -> Sample {
    let w = 2.0 * std::f64::consts::PI * frequency;
    Sample {
        pos: amplitude * (w * t).sin(),
        vel: amplitude * w * (w * t).cos(),
        acc: -amplitude * w * w * (w * t).sin(),
    }
}
