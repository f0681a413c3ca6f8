//! A step's measurements against its gates (docs/bringup.md, "Report").

use crate::checks::Bound;
use serde_json::{json, Value};

/// One measured quantity and its gate.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurement {
    /// What was measured (with the board or joint when it is one's).
    pub key: String,
    /// The value.
    pub value: f64,
    /// What it must satisfy.
    pub gate: Bound,
}

impl Measurement {
    /// Whether the value passes its gate.
    pub fn pass(&self) -> bool {
        self.gate.holds(self.value)
    }

    /// The JSON row of the report.
    pub fn json(&self) -> Value {
        json!({
            "key": self.key,
            "value": self.value,
            "gate": self.gate.describe(),
            "pass": self.pass(),
        })
    }
}

/// The measurements of one step.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Measurements(pub Vec<Measurement>);

impl Measurements {
    /// Records `value` of `key` against `gate`.
    pub fn add(&mut self, key: impl Into<String>, value: f64, gate: Bound) {
        self.0.push(Measurement {
            key: key.into(),
            value,
            gate,
        });
    }

    /// Whether every measurement passes.
    pub fn pass(&self) -> bool {
        self.0.iter().all(Measurement::pass)
    }

    /// The failed ones.
    pub fn failed(&self) -> impl Iterator<Item = &Measurement> {
        self.0.iter().filter(|m| !m.pass())
    }
}

/// Mean, min and max of a series.
#[derive(Debug, Clone, Copy)]
pub struct Stats {
    sum: f64,
    n: usize,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Default for Stats {
    fn default() -> Self {
        Stats {
            sum: 0.0,
            n: 0,
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
        }
    }
}

impl Stats {
    /// Adds `x`.
    pub fn add(&mut self, x: f64) {
        self.sum += x;
        self.n += 1;
        self.min = self.min.min(x);
        self.max = self.max.max(x);
    }

    /// The mean (NaN when empty).
    pub fn mean(&self) -> f64 {
        self.sum / self.n as f64
    }
}
