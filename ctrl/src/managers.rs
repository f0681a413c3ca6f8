//! Smooth task and contact transitions (PnC `TaskHierarchyManager`, `ReactionForceManager`):
//! task weights and the contacts' normal-force bound `rf_z_max` ramped between two levels so
//! that adding or removing a contact never steps the QP.

/// A scalar ramp between `from` and `to` over `duration` (half-cosine).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ramp {
    /// Start value.
    pub from: f64,
    /// End value.
    pub to: f64,
    /// Start time (s).
    pub start: f64,
    /// Duration (s).
    pub duration: f64,
}

impl Ramp {
    /// A ramp that has already reached `value`.
    pub fn hold(value: f64) -> Self {
        Ramp {
            from: value,
            to: value,
            start: 0.0,
            duration: 0.0,
        }
    }

    /// Value at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        crate::curves::half_cosine(self.from, self.to, self.duration, t - self.start).pos
    }

    /// Whether the ramp is over at `t`.
    pub fn done(&self, t: f64) -> bool {
        t - self.start >= self.duration
    }
}

/// Weight manager of an end-effector task: ramps between its swing and contact weights.
#[derive(Clone, Debug)]
pub struct WeightManager {
    /// Weights at the contact level.
    pub contact: [f64; 3],
    /// Weights at the swing level.
    pub swing: [f64; 3],
    /// Ramp of the blend (0 = swing, 1 = contact).
    pub ramp: Ramp,
}

impl WeightManager {
    /// Starts at the contact level.
    pub fn new(contact: [f64; 3], swing: [f64; 3]) -> Self {
        WeightManager {
            contact,
            swing,
            ramp: Ramp::hold(1.0),
        }
    }
    /// Ramps to the contact level from `t` over `duration`.
    pub fn to_contact(&mut self, t: f64, duration: f64, now: f64) {
        self.ramp = Ramp {
            from: self.ramp.at(now),
            to: 1.0,
            start: t,
            duration,
        };
    }
    /// Ramps to the swing level.
    pub fn to_swing(&mut self, t: f64, duration: f64, now: f64) {
        self.ramp = Ramp {
            from: self.ramp.at(now),
            to: 0.0,
            start: t,
            duration,
        };
    }
    /// Current weights (geometric blend, so the ramp is smooth over orders of magnitude),
    /// each level exactly at the ends of the ramp (a level of 0 included).
    pub fn weights(&self, t: f64) -> [f64; 3] {
        let s = self.ramp.at(t);
        if s <= 0.0 {
            return self.swing;
        }
        if s >= 1.0 {
            return self.contact;
        }
        std::array::from_fn(|i| {
            self.swing[i].max(1e-12).powf(1.0 - s) * self.contact[i].max(1e-12).powf(s)
        })
    }
}

/// Normal-force bound manager of a contact (quadratic-free half-cosine ramp of `rf_z_max`).
#[derive(Clone, Debug)]
pub struct ForceManager {
    /// Bound at full contact (N).
    pub max: f64,
    /// Bound when the contact is about to be released (N).
    pub min: f64,
    /// Current ramp.
    pub ramp: Ramp,
}

impl ForceManager {
    /// Starts fully loaded.
    pub fn new(max: f64, min: f64) -> Self {
        ForceManager {
            max,
            min,
            ramp: Ramp::hold(max),
        }
    }
    /// Ramps the bound up to `max`.
    pub fn load(&mut self, t: f64, duration: f64) {
        self.ramp = Ramp {
            from: self.ramp.at(t),
            to: self.max,
            start: t,
            duration,
        };
    }
    /// Ramps the bound up to `max` from `min` (a contact that has just joined the set), from
    /// `t` over `duration`.
    pub fn reload(&mut self, t: f64, duration: f64) {
        self.ramp = Ramp::hold(self.min);
        self.load(t, duration);
    }
    /// Ramps the bound down to `min`.
    pub fn unload(&mut self, t: f64, duration: f64) {
        self.ramp = Ramp {
            from: self.ramp.at(t),
            to: self.min,
            start: t,
            duration,
        };
    }
    /// Whether the bound ramps (or has ramped) down toward `min`: the contact is being released.
    pub fn releasing(&self) -> bool {
        self.ramp.to < self.max
    }
    /// Current bound.
    pub fn rf_z_max(&self, t: f64) -> f64 {
        self.ramp.at(t)
    }
}
