//! The lab's estimator filters (PnC `pnc/filters/digital_filters.cpp`): a first-order
//! exponential smoother and a moving average.

/// Exponential smoother `y ← y + α (x - y)`, `α = 1 - exp(-dt / max(T, 2 dt))`, output clamped.
#[derive(Clone, Debug)]
pub struct ExpFilter {
    alpha: f64,
    limit: f64,
    /// Current output.
    pub y: f64,
    initialized: bool,
}

impl ExpFilter {
    /// Filter with time constant `t_const` (s) at period `dt`, output clamped to ±`limit`.
    pub fn new(dt: f64, t_const: f64, limit: f64) -> Self {
        ExpFilter {
            alpha: 1.0 - (-dt / t_const.max(2.0 * dt)).exp(),
            limit,
            y: 0.0,
            initialized: false,
        }
    }

    /// Feeds one sample.
    pub fn update(&mut self, x: f64) -> f64 {
        if !self.initialized {
            self.y = x;
            self.initialized = true;
        } else {
            self.y += self.alpha * (x - self.y);
        }
        self.y = self.y.clamp(-self.limit, self.limit);
        self.y
    }
}
