//! A fixed delay of whole steps in preallocated slots: the actuation delay and the sensor
//! latency of a perturbed plant (README, "A plant that differs from the model").

/// A delay of `steps` pushes: each push returns what was pushed `steps` pushes before (the
/// first value until then). Values are cloned into their slot with `clone_from`, so a value
/// that owns buffers is copied without allocating once its slot has the size.
#[derive(Debug, Clone)]
pub struct DelayLine<T> {
    slots: Vec<T>,
    pushed: usize,
}

impl<T: Clone> DelayLine<T> {
    /// A delay of `steps`, its slots shaped like `init`.
    pub fn new(steps: usize, init: &T) -> Self {
        DelayLine {
            slots: vec![init.clone(); steps + 1],
            pushed: 0,
        }
    }

    /// Pushes `x` and returns the value `steps` pushes old.
    pub fn push(&mut self, x: &T) -> &T {
        let n = self.slots.len();
        self.slots[self.pushed % n].clone_from(x);
        let oldest = if self.pushed + 1 >= n {
            (self.pushed + 1 - n) % n
        } else {
            0
        };
        self.pushed += 1;
        &self.slots[oldest]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_delay_line_returns_what_was_pushed_steps_ago() {
        let mut d = DelayLine::new(2, &0);
        let out: Vec<i32> = (1..=5).map(|x| *d.push(&x)).collect();
        assert_eq!(out, [1, 1, 1, 2, 3]);
        let mut none = DelayLine::new(0, &0);
        assert_eq!(
            (1..=3).map(|x| *none.push(&x)).collect::<Vec<_>>(),
            [1, 2, 3]
        );
    }
}
