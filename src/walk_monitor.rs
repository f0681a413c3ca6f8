//! Walking metrics from simulator truth against DRACO_PLAN (issue 6): DCM error, torso roll and
//! pitch, footstep placement error, distance, speed, step length, turn and strafe.

use crate::nodes::plan_msg::from_msg;
use ctrl::controller::StateId;
use lcmtypes::draco::{plan_t, sim_truth_t};
use nalgebra::{Vector2, Vector3};
use planner::Plan;
use serde_json::{json, Map, Value};

/// A touchdown seen in the truth: side, time, and the sole's pose once settled.
#[derive(Clone, Copy, Debug)]
struct Touchdown {
    side: usize,
    t: f64,
    xy: Option<Vector2<f64>>,
}

/// Accumulates the walking metrics.
#[derive(Default)]
pub struct WalkMonitor {
    plan: Option<(Plan, f64)>,
    /// Footsteps of the walk (estimator frame): side and position, from the first plan.
    targets: Vec<(usize, Vector3<f64>)>,
    active: bool,
    done: bool,
    start: Option<(f64, Vector3<f64>, f64)>,
    end: Option<(f64, Vector3<f64>, f64)>,
    airborne: [bool; 2],
    touchdowns: Vec<Touchdown>,
    first_stance: Option<Vector2<f64>>,
    first_liftoff: Option<(f64, Vector3<f64>)>,
    last_touchdown: Option<(f64, Vector3<f64>)>,
    dcm_err_max: f64,
    roll_max: f64,
    pitch_max: f64,
    footstep_err_max: f64,
    /// Highest sole above the ground while airborne (m).
    swing_height_max: f64,
    /// Plans received and refused.
    pub plans: (u64, u64),
    /// Print DCM, sole and touchdown traces to stderr (`DRACO_WALK_TRACE`).
    trace: bool,
    /// The ground, world frame: a sole is airborne 1 cm above it.
    ground: planner::Terrain,
    /// Highest ground a sole landed on (m).
    highest_landing: f64,
}

fn wrap(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// The sole positions and the torso attitude of one truth sample (from the monitor's FK).
pub struct TruthPose {
    /// Sole positions (left, right), world.
    pub soles: [Vector3<f64>; 2],
    /// Torso roll, pitch, yaw.
    pub rpy: (f64, f64, f64),
}

impl WalkMonitor {
    /// A monitor; `trace` prints its samples and touchdowns to stderr.
    pub fn new(trace: bool) -> Self {
        WalkMonitor {
            trace,
            ..Default::default()
        }
    }

    /// Measures the soles above `ground` (world frame) instead of above z = 0.
    pub fn on_terrain(&mut self, ground: planner::Terrain) {
        self.ground = ground;
    }

    /// A DRACO_PLAN message.
    pub fn on_plan(&mut self, m: &plan_t) {
        match from_msg(m) {
            Ok((p, t0)) => {
                self.plans.0 += 1;
                if !self.active && !self.done {
                    self.targets = p
                        .steps
                        .iter()
                        .map(|s| (s.footstep.side.index(), s.footstep.pose.position))
                        .collect();
                    self.active = true;
                }
                self.plan = Some((p, t0));
            }
            Err(_) => self.plans.1 += 1,
        }
    }

    /// One truth sample; `origin` maps the estimator frame into the simulator's, `state` is
    /// the controller's state (from DRACO_WBC), if one was heard.
    pub fn on_truth(
        &mut self,
        s: &sim_truth_t,
        pose: &TruthPose,
        origin: [f64; 2],
        state: Option<StateId>,
    ) {
        if !self.active {
            return;
        }
        let t = s.utime as f64 * 1e-6;
        let com = Vector3::from(s.com_pos);
        let o = Vector2::new(origin[0], origin[1]);
        if self.start.is_none() {
            self.start = Some((t, com, pose.rpy.2));
        }
        let (roll, pitch, yaw) = pose.rpy;
        self.roll_max = self.roll_max.max(roll.abs());
        self.pitch_max = self.pitch_max.max(pitch.abs());
        if let Some((p, t0)) = &self.plan {
            // truth DCM ξ = x + b ẋ against the plan's
            let xi = com.xy() + p.b * Vector3::from(s.com_vel).xy();
            let (xd, _) = p.dcm(t - t0);
            self.dcm_err_max = self.dcm_err_max.max((xi - (xd.xy() + o)).norm());
            if self.trace && (s.utime / 1000) % 20 == 0 {
                let state = format!("{state:?}");
                eprintln!(
                    "walk t {t:.3} {state:<22} dcm {:+.4} {:+.4} plan {:+.4} {:+.4} err {:.4} rp {:+.3} {:+.3}",
                    xi.x, xi.y, xd.x + o.x, xd.y + o.y, (xi - (xd.xy() + o)).norm(), roll, pitch
                );
            }
        }
        self.track_soles(s, pose, t, com, state);
        self.settle_touchdowns(pose, t, o);
        // the controller is back in Balance after at least one step (all of them, or a STOP)
        if state == Some(StateId::Balance) && !self.touchdowns.is_empty() {
            self.active = false;
            self.done = true;
            self.end = Some((t, com, yaw));
        }
    }

    /// Lift-offs and touchdowns of each sole in the truth sample `s` at time `t`.
    fn track_soles(
        &mut self,
        s: &sim_truth_t,
        pose: &TruthPose,
        t: f64,
        com: Vector3<f64>,
        state: Option<StateId>,
    ) {
        let fz = [s.lfoot_wrench[5], s.rfoot_wrench[5]];
        if self.trace && (s.utime / 1000) % 100 == 0 {
            let state = format!("{state:?}");
            eprintln!(
                "soles t {t:.2} {state:<22} L {:+.4} {:+.4} {:+.4} R {:+.4} {:+.4} {:+.4} fz {:5.0} {:5.0}",
                pose.soles[0].x, pose.soles[0].y, pose.soles[0].z, pose.soles[1].x, pose.soles[1].y, pose.soles[1].z, fz[0], fz[1]
            );
        }
        for (k, &f) in fz.iter().enumerate() {
            // airborne: the sole 1 cm above the ground; landed: it carries 50 N again
            let p = pose.soles[k];
            let ground = self.ground.height_at(p.x, p.y);
            if p.z - ground > 0.01 {
                if !self.airborne[k] && self.first_stance.is_none() {
                    self.first_stance = Some(pose.soles[1 - k].xy());
                    self.first_liftoff = Some((t, com));
                }
                self.airborne[k] = true;
                self.swing_height_max = self.swing_height_max.max(p.z - ground);
            } else if self.airborne[k] && f > 50.0 {
                self.airborne[k] = false;
                self.highest_landing = self.highest_landing.max(ground);
                self.last_touchdown = Some((t, com));
                self.touchdowns.push(Touchdown {
                    side: k,
                    t,
                    xy: None,
                });
            }
        }
    }

    /// Records each landed sole's position once it has settled, and its error to the plan's
    /// target (`o` maps the estimator frame into the simulator's).
    fn settle_touchdowns(&mut self, pose: &TruthPose, t: f64, o: Vector2<f64>) {
        // the landed sole's position once it has settled (0.1 s after touchdown)
        let n_done = self.touchdowns.iter().filter(|d| d.xy.is_some()).count();
        if let Some(d) = self.touchdowns.get_mut(n_done) {
            if t - d.t >= 0.1 {
                let xy = pose.soles[d.side].xy();
                d.xy = Some(xy);
                if let Some((side, target)) = self.targets.get(n_done) {
                    let e = if *side == d.side {
                        (xy - (target.xy() + o)).norm()
                    } else {
                        f64::INFINITY
                    };
                    self.footstep_err_max = self.footstep_err_max.max(e);
                    if self.trace {
                        let d = xy - (target.xy() + o);
                        eprintln!("touchdown {n_done} side {side} err {e:.4} ({:+.4} {:+.4}) land {:+.4} {:+.4} target+o {:+.4} {:+.4} o {:+.4} {:+.4}", d.x, d.y, xy.x, xy.y, target.x + o.x, target.y + o.y, o.x, o.y);
                    }
                }
            }
        }
    }

    /// The walking entries of the summary.
    pub fn summary(&self, m: &mut Map<String, Value>) {
        if self.targets.is_empty() && !self.done {
            return;
        }
        m.insert("walk_finished".into(), json!(self.done));
        m.insert("footsteps_planned".into(), json!(self.targets.len()));
        m.insert("touchdowns".into(), json!(self.touchdowns.len()));
        m.insert("dcm_err_max_m".into(), json!(self.dcm_err_max));
        m.insert("torso_roll_max_rad".into(), json!(self.roll_max));
        m.insert("torso_pitch_max_rad".into(), json!(self.pitch_max));
        m.insert("footstep_err_max_m".into(), json!(self.footstep_err_max));
        m.insert("swing_height_max_m".into(), json!(self.swing_height_max));
        if !self.ground.is_flat() {
            m.insert("highest_landing_m".into(), json!(self.highest_landing));
        }
        let (Some((t0, c0, y0)), Some((t1, c1, y1))) = (self.start, self.end) else {
            return;
        };
        let d = (c1 - c0).xy();
        // displacement in the walk's initial heading frame
        let (fwd, lat) = (
            d.x * y0.cos() + d.y * y0.sin(),
            -d.x * y0.sin() + d.y * y0.cos(),
        );
        m.insert("distance_m".into(), json!(fwd));
        m.insert("strafe_m".into(), json!(lat));
        m.insert("turn_rad".into(), json!(wrap(y1 - y0)));
        m.insert("walk_time_s".into(), json!(t1 - t0));
        m.insert(
            "average_speed_mps".into(),
            json!(d.norm() / (t1 - t0).max(1e-9)),
        );
        // walking speed: CoM travel from the first lift-off to the last touchdown
        if let (Some((ta, ca)), Some((tb, cb))) = (self.first_liftoff, self.last_touchdown) {
            m.insert(
                "speed_mps".into(),
                json!((cb - ca).xy().norm() / (tb - ta).max(1e-9)),
            );
        }
        // forward advance between consecutive footprints (the squaring-up step excluded)
        let mut prints: Vec<Vector2<f64>> = self.first_stance.into_iter().collect();
        prints.extend(self.touchdowns.iter().filter_map(|d| d.xy));
        let h = Vector2::new(y0.cos(), y0.sin());
        let adv: Vec<f64> = prints.windows(2).map(|w| (w[1] - w[0]).dot(&h)).collect();
        if adv.len() >= 2 {
            let n = adv.len() - 1;
            m.insert(
                "step_length_m".into(),
                json!(adv[..n].iter().sum::<f64>() / n as f64),
            );
        }
    }
}
