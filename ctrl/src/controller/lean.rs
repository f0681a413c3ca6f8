//! Balance's lean against a sustained push (docs/ihwbc.md "Leaning against a push").
//!
//! The linear inverted pendulum with an external horizontal force `F` reads
//! `c̈ = ω² (c − p) + F/m`, `p` the CMP (Englsberger et al. 2015). The push, in CMP units
//! `δ = F / (m ω²)`, is therefore `δ = (p − c) + c̈/ω²`: the momentum-rate error of Griffin et al.
//! 2016 ("Disturbance compensation and step optimization for push recovery", IROS), with the
//! CMP of the QP's contact forces standing for the one the contacts apply. Low-passed (time constant
//! `T`), `c̈` needs no differentiation: `LP(c̈) = (ċ − LP(ċ)) / T`.
//!
//! A push held for a while needs the CMP `δ` past the CoM; the lean moves the CoM reference
//! `−gain·δ̂` (less a `deadband`, clamped to `limit`), so the CMP sits about `(1 − gain)·δ` from
//! the stance's centre and the soles keep their margin: the robot leans into the push.
//!
//! The estimate takes the QP's contact forces for the ones the soles make. Where they differ the
//! difference reads as a small push, and a lean that followed it would soften the CoM task until
//! the robot wandered (measured with the ICP law's CMP in its place: 3.3 mm of drift in 20 s of
//! `balance`, against 0.45 mm without the lean); the deadband leaves that to the ICP law and
//! leans only against a push. (The ICP law's CMP also overstates a push once it asks for a CoP
//! past a sole's edge: the lean grew as the robot tipped, and it fell back when the push went.)

use crate::config::LeanConfig;
use nalgebra::Vector2;

/// The push estimate and the lean it asks for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct PushLean {
    cfg: LeanConfig,
    /// Low-passed CMP offset from the CoM, `LP(p − c)` (m).
    cmp_offset: Vector2<f64>,
    /// Low-passed CoM velocity, `LP(ċ)` (m/s).
    com_vel: Vector2<f64>,
    /// Time of the last update (s), `None` before the first.
    t_last: Option<f64>,
}

/// What the lean reads of the last tick: the CMP of the QP's contact forces and the CoM.
#[derive(Clone, Copy, Debug)]
pub(super) struct CmpSample {
    /// Time (s).
    pub t: f64,
    /// The CMP of the contact forces (x, y).
    pub cmp: Vector2<f64>,
    /// The CoM (x, y).
    pub com: Vector2<f64>,
    /// The CoM velocity (x, y).
    pub com_vel: Vector2<f64>,
    /// The pendulum's natural frequency ω (1/s).
    pub omega: f64,
}

impl PushLean {
    /// A lean with no push estimated yet.
    pub fn new(cfg: LeanConfig) -> Self {
        PushLean {
            cfg,
            cmp_offset: Vector2::zeros(),
            com_vel: Vector2::zeros(),
            t_last: None,
        }
    }

    /// Takes one sample and returns the CoM reference's offset from the stance's centre:
    /// `−gain·(|δ̂| − deadband)` along `δ̂` (none inside the deadband), no longer than `limit`.
    pub fn update(&mut self, s: &CmpSample) -> Vector2<f64> {
        if self.cfg.gain == 0.0 {
            return Vector2::zeros();
        }
        let dt = match self.t_last {
            Some(t0) => (s.t - t0).max(0.0),
            None => {
                self.com_vel = s.com_vel;
                0.0
            }
        };
        self.t_last = Some(s.t);
        // first-order low-pass, exact for a sample held over dt
        let a = 1.0 - (-dt / self.cfg.time_constant).exp();
        self.cmp_offset += (s.cmp - s.com - self.cmp_offset) * a;
        self.com_vel += (s.com_vel - self.com_vel) * a;
        let push = self.push(s.omega, s.com_vel);
        let n = push.norm();
        if n <= self.cfg.deadband {
            return Vector2::zeros();
        }
        let lean = (self.cfg.gain * (n - self.cfg.deadband)).min(self.cfg.limit);
        push * (-lean / n)
    }

    /// The push estimate in CMP units, `δ̂ = LP(p − c) + LP(c̈)/ω²` (m).
    fn push(&self, omega: f64, com_vel: Vector2<f64>) -> Vector2<f64> {
        let acc = (com_vel - self.com_vel) / self.cfg.time_constant;
        self.cmp_offset + acc / (omega * omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CFG: LeanConfig = LeanConfig {
        gain: 0.5,
        time_constant: 0.5,
        limit: 0.08,
        deadband: 0.01,
    };

    /// Simulates the pendulum `c̈ = ω² (c − p + δ)` under a stiff CMP law that holds the CoM
    /// on the lean, with a constant push `δ` (CMP units) from t = 0: returns the CoM and CMP.
    fn pendulum_with_push(delta: f64, seconds: f64) -> (f64, f64) {
        let (omega, dt) = (3.5, 1e-3);
        let mut lean = PushLean::new(CFG);
        let (mut c, mut cd, mut offset) = (0.0, 0.0, 0.0);
        let mut p = 0.0;
        for k in 0..(seconds / dt) as usize {
            // a critically damped CoM PD (44.7 rad/s) in CMP form: p = c + (kp (c − r) + kd ċ) / ω²
            p = c + (2000.0 * (c - offset) + 90.0 * cd) / (omega * omega);
            let acc = omega * omega * (c - p + delta);
            cd += acc * dt;
            c += cd * dt;
            let s = CmpSample {
                t: k as f64 * dt,
                cmp: Vector2::new(p, 0.0),
                com: Vector2::new(c, 0.0),
                com_vel: Vector2::new(cd, 0.0),
                omega,
            };
            offset = lean.update(&s).x;
        }
        (c, p)
    }

    #[test]
    fn a_held_push_moves_the_com_against_it_and_the_cmp_keeps_its_share() {
        let delta = 0.1;
        let (c, p) = pendulum_with_push(delta, 6.0);
        // the lean settles at −gain·(δ − deadband), the CMP δ past it
        let lean = CFG.gain * (delta - CFG.deadband);
        assert!((c + lean).abs() < 2e-3, "CoM {c}");
        assert!((p - (delta - lean)).abs() < 2e-3, "CMP {p}");
    }

    #[test]
    fn a_push_inside_the_deadband_leans_nothing() {
        let (c, _) = pendulum_with_push(0.8 * CFG.deadband, 6.0);
        // the CoM stays where the PD's stiffness holds it: δ ω² / kp = 0.05 mm
        assert!(c.abs() < 1e-4, "CoM {c}");
    }

    #[test]
    fn the_lean_stops_at_its_limit() {
        let (c, _) = pendulum_with_push(0.4, 6.0);
        assert!((c + CFG.limit).abs() < 3e-3, "CoM {c}");
    }

    #[test]
    fn with_no_push_the_robot_does_not_lean() {
        let (c, p) = pendulum_with_push(0.0, 3.0);
        assert!(c.abs() < 1e-9 && p.abs() < 1e-9);
    }

    #[test]
    fn gain_zero_is_off() {
        let mut lean = PushLean::new(LeanConfig::default());
        let s = CmpSample {
            t: 0.0,
            cmp: Vector2::new(0.1, 0.1),
            com: Vector2::zeros(),
            com_vel: Vector2::zeros(),
            omega: 3.5,
        };
        assert_eq!(lean.update(&s), Vector2::zeros());
    }
}
