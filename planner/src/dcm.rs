//! The 3-D DCM planner of Englsberger, Ott and Albu-Schäffer, "Three-Dimensional Bipedal
//! Walking Control Based on Divergent Component of Motion", IEEE T-RO 31(2), 2015, as PnC's
//! `DCMPlanner` implements it (docs/draco3.md, "Studies"):
//!
//! - `b = √(Δz_vrp / g)`, DCM `ξ = x + b ẋ`, VRP `r = ξ − b ξ̇`;
//! - single support: `ξ(t) = r_i + e^{(t − T_i)/b} (ξ_eos,i − r_i)` (eq. 23);
//! - backward recursion from the final VRP: `ξ_ini,i = r_i + e^{−T_i/b} (ξ_eos,i − r_i)`,
//!   `ξ_eos,i−1 = ξ_ini,i` (eq. 24–25);
//! - double support: a cubic Hermite between the nominal DCM `α t_ds` before and
//!   `(1 − α) t_ds` after each VRP switch (eq. 26–31);
//! - an initial transfer from the measured DCM, a final transfer to rest and a settling hold.
//!
//! The CoM is the solution of `ẋ = (ξ − x)/b` (eq. 9) in closed form on every segment.

use crate::footstep::{mid_frame, Footstep, SolePose};
use crate::hermite::{CubicHermite, Sample3};
use nalgebra::Vector3;
use serde::Deserialize;

/// Timing of a walk (PnC `walking:` block, docs/draco3.md "Controller").
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DcmConfig {
    /// Extra time of the initial transfer, on top of one double support (s).
    pub t_transfer: f64,
    /// Double-support duration `t_ds` (PnC `t_contact_trans`) (s).
    pub t_ds: f64,
    /// Single-support (swing) duration `t_ss` (s).
    pub t_ss: f64,
    /// Fraction of `t_ds` before each VRP switch (PnC `alpha_ds`).
    pub alpha_ds: f64,
    /// Fraction of the CoM's convergence onto the final DCM the settling hold waits for.
    pub percentage_settle: f64,
    /// Swing apex above the mid-foot (m).
    pub swing_height: f64,
    /// Gravity (m/s²).
    pub gravity: f64,
}

impl DcmConfig {
    /// The same plan with a step time `t_ds + t_ss` of `step_time`, double and single support
    /// in this configuration's proportion.
    pub fn with_step_time(&self, step_time: f64) -> Self {
        let ds = self.t_ds / (self.t_ds + self.t_ss);
        DcmConfig {
            t_ds: step_time * ds,
            t_ss: step_time * (1.0 - ds),
            ..*self
        }
    }
}

impl Default for DcmConfig {
    fn default() -> Self {
        DcmConfig {
            t_transfer: 0.5,
            t_ds: 0.4,
            t_ss: 0.6,
            alpha_ds: 0.5,
            percentage_settle: 0.99,
            swing_height: 0.05,
            gravity: 9.81,
        }
    }
}

/// How the DCM moves on a segment (the values of `draco.dcm_segment_t` kinds).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentKind {
    /// Single support: `ξ(τ) = r + e^{(τ − T)/b} (ξ_end − r)`.
    Exponential = 0,
    /// Double support: cubic Hermite between the end points and velocities.
    Cubic = 1,
    /// At rest on `dcm_end`.
    Hold = 2,
}

/// One piece of the DCM plan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Segment {
    /// Kind.
    pub kind: SegmentKind,
    /// Plan time the segment starts (s).
    pub t_start: f64,
    /// Duration (s).
    pub duration: f64,
    /// VRP of an exponential segment (m).
    pub vrp: Vector3<f64>,
    /// DCM at the start.
    pub dcm_start: Vector3<f64>,
    /// DCM at the end.
    pub dcm_end: Vector3<f64>,
    /// DCM velocity at the start.
    pub dcm_vel_start: Vector3<f64>,
    /// DCM velocity at the end.
    pub dcm_vel_end: Vector3<f64>,
}

/// A footstep with its timing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlannedStep {
    /// Where it lands.
    pub footstep: Footstep,
    /// Plan time the foot leaves the ground (s).
    pub t_liftoff: f64,
    /// Plan time it lands (s).
    pub t_touchdown: f64,
    /// Swing apex (m).
    pub swing_height: f64,
}

impl PlannedStep {
    /// The double support around this step in a plan of `cfg`'s proportions: its single
    /// support times `t_ds / t_ss` (a step time keeps the proportion, [`DcmConfig::with_step_time`]).
    pub fn double_support(&self, cfg: &DcmConfig) -> f64 {
        (self.t_touchdown - self.t_liftoff) * cfg.t_ds / cfg.t_ss
    }
}

/// Where a plan starts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanStart {
    /// CoM position (m).
    pub com: Vector3<f64>,
    /// DCM position (m); the CoM for a robot at rest.
    pub dcm: Vector3<f64>,
    /// DCM velocity (m/s).
    pub dcm_vel: Vector3<f64>,
    /// The soles `[left, right]`.
    pub feet: [SolePose; 2],
    /// Duration of the first double support (s): `t_transfer + t_ds` from rest, `t_ds` when
    /// replanning at a touchdown.
    pub transfer: f64,
    /// Height of the VRP above the soles `Δz_vrp` (m): the CoM height.
    pub dz_vrp: f64,
}

/// A DCM plan: segments in time order and the footsteps they walk.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Time constant `b = √(Δz_vrp / g)` (s).
    pub b: f64,
    /// Segments, contiguous from plan time 0.
    pub segments: Vec<Segment>,
    /// Footsteps with their lift-off and touchdown times.
    pub steps: Vec<PlannedStep>,
    /// CoM at the start of each segment (closed-form propagation of eq. 9).
    pub com_start: Vec<Vector3<f64>>,
}

/// The DCM plan for `footsteps` from `start` (Englsberger 2015 §IV).
pub fn plan(cfg: &DcmConfig, start: &PlanStart, footsteps: &[Footstep]) -> Plan {
    let b = (start.dz_vrp / cfg.gravity).sqrt();
    let dz = Vector3::new(0.0, 0.0, start.dz_vrp);
    let n = footsteps.len();
    // VRPs: r_1..r_n on the stance sole of each step, r_{n+1} between the final feet
    let mut feet = start.feet;
    let mut r = Vec::with_capacity(n + 1);
    for f in footsteps {
        r.push(feet[f.side.other().index()].position + dz);
        feet[f.side.index()] = f.pose;
    }
    r.push(mid_frame(&feet[0], &feet[1]).position + dz);
    // backward recursion: ξ_ini,i for each VRP (the final one at rest on itself)
    let t_step = cfg.t_ss + cfg.t_ds;
    let mut xi_ini = vec![Vector3::zeros(); n + 1];
    xi_ini[n] = r[n];
    for i in (0..n).rev() {
        xi_ini[i] = r[i] + (-t_step / b).exp() * (xi_ini[i + 1] - r[i]);
    }
    let a_after = (1.0 - cfg.alpha_ds) * cfg.t_ds;
    // nominal DCM and its velocity (1/b)(ξ - r) on VRP i's exponential, `dt` from its switch
    let nominal = |i: usize, dt: f64| {
        let x = r[i] + (dt / b).exp() * (xi_ini[i] - r[i]);
        (x, (x - r[i]) / b)
    };
    let mut segs = Vec::with_capacity(2 * n + 2);
    let mut steps = Vec::with_capacity(n);
    let mut t = 0.0;
    let push_cubic =
        |segs: &mut Vec<Segment>, t: &mut f64, p0: (Vector3<f64>, Vector3<f64>), p1, dur| {
            let (x1, v1): (Vector3<f64>, Vector3<f64>) = p1;
            segs.push(Segment {
                kind: SegmentKind::Cubic,
                t_start: *t,
                duration: dur,
                vrp: x1 - b * v1,
                dcm_start: p0.0,
                dcm_end: x1,
                dcm_vel_start: p0.1,
                dcm_vel_end: v1,
            });
            *t += dur;
        };
    // initial transfer to the end of the first double support (or to rest when no step)
    let first_end = if n > 0 {
        nominal(0, a_after)
    } else {
        (r[0], Vector3::zeros())
    };
    push_cubic(
        &mut segs,
        &mut t,
        (start.dcm, start.dcm_vel),
        first_end,
        start.transfer,
    );
    for (i, f) in footsteps.iter().enumerate() {
        let s0 = nominal(i, a_after);
        let s1 = nominal(i, a_after + cfg.t_ss);
        segs.push(Segment {
            kind: SegmentKind::Exponential,
            t_start: t,
            duration: cfg.t_ss,
            vrp: r[i],
            dcm_start: s0.0,
            dcm_end: s1.0,
            dcm_vel_start: s0.1,
            dcm_vel_end: s1.1,
        });
        steps.push(PlannedStep {
            footstep: *f,
            t_liftoff: t,
            t_touchdown: t + cfg.t_ss,
            swing_height: cfg.swing_height,
        });
        t += cfg.t_ss;
        // double support around the switch to VRP i+1
        let e = if i + 1 < n {
            nominal(i + 1, a_after)
        } else {
            (r[n], Vector3::zeros())
        };
        push_cubic(&mut segs, &mut t, s1, e, cfg.t_ds);
    }
    let settle = -b * (1.0 - cfg.percentage_settle.clamp(0.0, 0.999_999)).ln();
    let rest = r[n];
    segs.push(Segment {
        kind: SegmentKind::Hold,
        t_start: t,
        duration: settle,
        vrp: rest,
        dcm_start: rest,
        dcm_end: rest,
        dcm_vel_start: Vector3::zeros(),
        dcm_vel_end: Vector3::zeros(),
    });
    let mut p = Plan {
        b,
        segments: segs,
        steps,
        com_start: Vec::new(),
    };
    p.propagate_com(start.com);
    p
}

impl Plan {
    /// Total duration (s).
    pub fn duration(&self) -> f64 {
        self.segments
            .last()
            .map(|s| s.t_start + s.duration)
            .unwrap_or(0.0)
    }

    /// Index of the segment active at plan time `t` (the first before 0, the last after the end).
    pub fn segment_at(&self, t: f64) -> usize {
        let n = self.segments.len();
        (0..n)
            .find(|&k| t < self.segments[k].t_start + self.segments[k].duration)
            .unwrap_or(n.saturating_sub(1))
    }

    /// Recomputes the CoM at each segment start from `com0` at plan time 0.
    pub fn propagate_com(&mut self, com0: Vector3<f64>) {
        self.com_start.clear();
        let mut x = com0;
        for k in 0..self.segments.len() {
            self.com_start.push(x);
            let s = &self.segments[k];
            x = self.com_on(k, s.duration).pos;
        }
    }

    /// DCM and DCM velocity at plan time `t`.
    pub fn dcm(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        if self.segments.is_empty() {
            return (Vector3::zeros(), Vector3::zeros());
        }
        let k = self.segment_at(t);
        let s = &self.segments[k];
        let tau = (t - s.t_start).clamp(0.0, s.duration);
        dcm_on(s, self.b, tau)
    }

    /// VRP `r = ξ − b ξ̇` at plan time `t`.
    pub fn vrp(&self, t: f64) -> Vector3<f64> {
        let (x, v) = self.dcm(t);
        x - self.b * v
    }

    /// CoM position, velocity and acceleration at plan time `t` (eq. 9 in closed form).
    pub fn com(&self, t: f64) -> Sample3 {
        if self.segments.is_empty() {
            let z = Vector3::zeros();
            return Sample3 {
                pos: z,
                vel: z,
                acc: z,
            };
        }
        let k = self.segment_at(t);
        let s = &self.segments[k];
        self.com_on(k, (t - s.t_start).clamp(0.0, s.duration))
    }

    fn com_on(&self, k: usize, tau: f64) -> Sample3 {
        let s = &self.segments[k];
        let b = self.b;
        let x0 = self.com_start.get(k).copied().unwrap_or(s.dcm_start);
        // a particular solution x_p of x + b ẋ = ξ, plus the homogeneous decay
        let xp = |tau: f64| -> Vector3<f64> {
            match s.kind {
                SegmentKind::Hold => s.dcm_end,
                SegmentKind::Exponential => {
                    let a = (-s.duration / b).exp() * (s.dcm_end - s.vrp);
                    s.vrp + a * (tau / b).exp() / 2.0
                }
                SegmentKind::Cubic => {
                    let c = cubic_of(s);
                    c.derivative(0, tau) - b * c.derivative(1, tau) + b * b * c.derivative(2, tau)
                        - b * b * b * c.derivative(3, tau)
                }
            }
        };
        let pos = xp(tau) + (x0 - xp(0.0)) * (-tau / b).exp();
        let (xi, xid) = dcm_on(s, b, tau);
        let vel = (xi - pos) / b;
        let acc = (xid - vel) / b;
        Sample3 { pos, vel, acc }
    }

    /// Index of the step whose swing contains plan time `t`, if any.
    pub fn swing_at(&self, t: f64) -> Option<usize> {
        self.steps
            .iter()
            .position(|s| t >= s.t_liftoff && t < s.t_touchdown)
    }
}

fn cubic_of(s: &Segment) -> CubicHermite {
    CubicHermite::new(
        s.dcm_start,
        s.dcm_vel_start,
        s.dcm_end,
        s.dcm_vel_end,
        s.duration,
    )
}

/// DCM and its velocity on segment `s` at `τ` from its start.
pub fn dcm_on(s: &Segment, b: f64, tau: f64) -> (Vector3<f64>, Vector3<f64>) {
    match s.kind {
        SegmentKind::Hold => (s.dcm_end, Vector3::zeros()),
        SegmentKind::Exponential => {
            let x = s.vrp + ((tau - s.duration) / b).exp() * (s.dcm_end - s.vrp);
            (x, (x - s.vrp) / b)
        }
        SegmentKind::Cubic => {
            let c = cubic_of(s);
            (c.derivative(0, tau), c.derivative(1, tau))
        }
    }
}
