//! `draco.plan_t` <-> [`planner::Plan`]: the DRACO_PLAN message and its validation (a
//! malformed plan is refused with a reason, never walked).

use ::planner::{Footstep, Plan, PlannedStep, Segment, SegmentKind, Side, SolePose};
use lcmtypes::draco::{dcm_segment_t, footstep_t, plan_t};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn arr(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// The message for `plan` whose time 0 is robot time `t0` (s).
pub fn to_msg(plan: &Plan, t0: f64, id: i64, utime: i64) -> plan_t {
    let footsteps: Vec<footstep_t> = plan
        .steps
        .iter()
        .map(|s| {
            let q = s.footstep.pose.orientation.quaternion();
            footstep_t {
                pos: arr(&s.footstep.pose.position),
                quat: [q.w, q.i, q.j, q.k],
                side: match s.footstep.side {
                    Side::Left => footstep_t::LEFT,
                    Side::Right => footstep_t::RIGHT,
                },
                t_liftoff: s.t_liftoff,
                t_touchdown: s.t_touchdown,
                swing_height: s.swing_height,
            }
        })
        .collect();
    let segments: Vec<dcm_segment_t> = plan
        .segments
        .iter()
        .map(|s| dcm_segment_t {
            kind: s.kind as i8,
            t_start: s.t_start,
            duration: s.duration,
            vrp: arr(&s.vrp),
            dcm_start: arr(&s.dcm_start),
            dcm_end: arr(&s.dcm_end),
            dcm_vel_start: arr(&s.dcm_vel_start),
            dcm_vel_end: arr(&s.dcm_vel_end),
        })
        .collect();
    plan_t {
        utime,
        plan_id: id,
        t0,
        omega: 1.0 / plan.b,
        com_start: plan.com_start.first().map(arr).unwrap_or([0.0; 3]),
        n_footsteps: footsteps.len() as i32,
        footsteps,
        n_segments: segments.len() as i32,
        segments,
    }
}

/// Why a DRACO_PLAN is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanMsgError {
    /// The header's numbers are unusable.
    #[error("omega, t0 or com_start not finite and positive")]
    Header,
    /// The plan has no DCM segment.
    #[error("no segments")]
    NoSegments,
    /// A segment's kind is none of `dcm_segment_t`'s.
    #[error("segment {segment}: unknown kind {kind}")]
    SegmentKind {
        /// Index.
        segment: usize,
        /// The kind received.
        kind: i8,
    },
    /// A segment has a non-finite value or a negative duration.
    #[error("segment {0}: non-finite value or negative duration")]
    SegmentValues(usize),
    /// A segment does not start where the previous one ended.
    #[error("segment {segment} starts at {start} s, not {expected} s")]
    SegmentGap {
        /// Index.
        segment: usize,
        /// Its start (s).
        start: f64,
        /// The previous segment's end (s).
        expected: f64,
    },
    /// A footstep has a non-finite value or an empty swing.
    #[error("footstep {0}: non-finite value or empty swing")]
    FootstepValues(usize),
    /// A footstep's side is none of `footstep_t`'s.
    #[error("footstep {footstep}: unknown side {side}")]
    FootstepSide {
        /// Index.
        footstep: usize,
        /// The side received.
        side: i8,
    },
    /// A footstep's orientation is not a unit quaternion.
    #[error("footstep {footstep}: quaternion norm {norm}")]
    FootstepQuaternion {
        /// Index.
        footstep: usize,
        /// Its norm.
        norm: f64,
    },
}

/// The plan in a message and its robot time 0, or why it is refused.
pub fn from_msg(m: &plan_t) -> Result<(Plan, f64), PlanMsgError> {
    if !(m.omega.is_finite() && m.omega > 0.0 && m.t0.is_finite() && finite(&m.com_start)) {
        return Err(PlanMsgError::Header);
    }
    if m.segments.is_empty() {
        return Err(PlanMsgError::NoSegments);
    }
    let mut segments = Vec::with_capacity(m.segments.len());
    let mut t = 0.0;
    for (i, s) in m.segments.iter().enumerate() {
        let seg = segment_of(i, s, t)?;
        t = seg.t_start + seg.duration;
        segments.push(seg);
    }
    let steps = m
        .footsteps
        .iter()
        .enumerate()
        .map(|(i, f)| step_of(i, f))
        .collect::<Result<Vec<_>, _>>()?;
    let mut p = Plan {
        b: 1.0 / m.omega,
        segments,
        steps,
        com_start: Vec::new(),
    };
    p.propagate_com(v3(&m.com_start));
    Ok((p, m.t0))
}

fn finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Segment `i`, which must start at `t` (where the previous one ended).
fn segment_of(i: usize, s: &dcm_segment_t, t: f64) -> Result<Segment, PlanMsgError> {
    let kind = match s.kind {
        dcm_segment_t::EXPONENTIAL => SegmentKind::Exponential,
        dcm_segment_t::CUBIC => SegmentKind::Cubic,
        dcm_segment_t::HOLD => SegmentKind::Hold,
        kind => return Err(PlanMsgError::SegmentKind { segment: i, kind }),
    };
    let nums = [
        &s.vrp[..],
        &s.dcm_start,
        &s.dcm_end,
        &s.dcm_vel_start,
        &s.dcm_vel_end,
        &[s.t_start, s.duration],
    ];
    if !nums.iter().all(|x| finite(x)) || s.duration < 0.0 {
        return Err(PlanMsgError::SegmentValues(i));
    }
    if (s.t_start - t).abs() > 1e-6 {
        return Err(PlanMsgError::SegmentGap {
            segment: i,
            start: s.t_start,
            expected: t,
        });
    }
    Ok(Segment {
        kind,
        t_start: s.t_start,
        duration: s.duration,
        vrp: v3(&s.vrp),
        dcm_start: v3(&s.dcm_start),
        dcm_end: v3(&s.dcm_end),
        dcm_vel_start: v3(&s.dcm_vel_start),
        dcm_vel_end: v3(&s.dcm_vel_end),
    })
}

/// Footstep `i`.
fn step_of(i: usize, f: &footstep_t) -> Result<PlannedStep, PlanMsgError> {
    let nums = [f.t_liftoff, f.t_touchdown, f.swing_height];
    if !finite(&f.pos) || !finite(&f.quat) || !finite(&nums) || f.t_touchdown <= f.t_liftoff {
        return Err(PlanMsgError::FootstepValues(i));
    }
    let side = match f.side {
        footstep_t::LEFT => Side::Left,
        footstep_t::RIGHT => Side::Right,
        side => return Err(PlanMsgError::FootstepSide { footstep: i, side }),
    };
    let q = Quaternion::new(f.quat[0], f.quat[1], f.quat[2], f.quat[3]);
    if (q.norm() - 1.0).abs() > 1e-3 {
        return Err(PlanMsgError::FootstepQuaternion {
            footstep: i,
            norm: q.norm(),
        });
    }
    Ok(PlannedStep {
        footstep: Footstep {
            pose: SolePose {
                position: v3(&f.pos),
                orientation: UnitQuaternion::from_quaternion(q),
            },
            side,
        },
        t_liftoff: f.t_liftoff,
        t_touchdown: f.t_touchdown,
        swing_height: f.swing_height,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use planner::{DcmConfig, PlanStart, StepLimits, WalkRequest};

    fn a_plan() -> Plan {
        let feet = [0.11, -0.11].map(|y| SolePose::flat(Vector3::new(0.2, y, 0.0), 0.1));
        let req = WalkRequest {
            n_steps: 5,
            step_length: 0.2,
            turn: 0.3,
            ..WalkRequest::in_place(0)
        };
        let steps = planner::generate(&feet, &req, &StepLimits::default()).unwrap();
        let com = Vector3::new(0.2, 0.01, 0.7);
        let start = PlanStart {
            com,
            dcm: com,
            dcm_vel: Vector3::zeros(),
            feet,
            transfer: 0.9,
            dz_vrp: 0.7,
        };
        planner::plan(&DcmConfig::default(), &start, &steps)
    }

    #[test]
    fn plan_survives_the_message_and_its_encoding() {
        let p = a_plan();
        let m = to_msg(&p, 12.5, 7, 12_500_000);
        let bytes = lcmtypes::Message::encode(&m).unwrap();
        let back = <plan_t as lcmtypes::Message>::decode(&bytes).unwrap();
        let (q, t0) = from_msg(&back).unwrap();
        assert_eq!(t0, 12.5);
        assert!((q.b - p.b).abs() < 1e-12);
        assert_eq!(q.steps.len(), p.steps.len());
        let mut t = 0.0;
        while t < p.duration() {
            let (a, b) = (p.dcm(t), q.dcm(t));
            assert!((a.0 - b.0).norm() < 1e-12 && (a.1 - b.1).norm() < 1e-12);
            assert!((p.com(t).pos - q.com(t).pos).norm() < 1e-12);
            t += 0.01;
        }
        for (a, b) in p.steps.iter().zip(&q.steps) {
            assert_eq!(a.footstep.side, b.footstep.side);
            assert!((a.footstep.pose.position - b.footstep.pose.position).norm() < 1e-12);
            assert!(
                a.footstep
                    .pose
                    .orientation
                    .angle_to(&b.footstep.pose.orientation)
                    < 1e-9
            );
        }
    }

    #[test]
    fn malformed_plans_are_refused_with_a_reason() {
        let good = to_msg(&a_plan(), 1.0, 1, 1_000_000);
        let mut cases: Vec<(plan_t, &str)> = Vec::new();
        let mut m = good.clone();
        m.omega = f64::NAN;
        cases.push((m, "omega"));
        let mut m = good.clone();
        m.segments[3].dcm_end[1] = f64::INFINITY;
        cases.push((m, "segment 3"));
        let mut m = good.clone();
        m.segments[2].kind = 9;
        cases.push((m, "unknown kind"));
        let mut m = good.clone();
        m.segments[4].t_start += 0.5;
        cases.push((m, "segment 4 starts"));
        let mut m = good.clone();
        m.footsteps[1].side = 5;
        cases.push((m, "unknown side"));
        let mut m = good.clone();
        m.footsteps[0].quat = [2.0, 0.0, 0.0, 0.0];
        cases.push((m, "quaternion"));
        let mut m = good.clone();
        m.footsteps[2].t_touchdown = m.footsteps[2].t_liftoff;
        cases.push((m, "empty swing"));
        let mut m = good;
        m.segments.clear();
        m.n_segments = 0;
        cases.push((m, "no segments"));
        for (m, why) in cases {
            let e = from_msg(&m).unwrap_err().to_string();
            assert!(e.contains(why), "{e:?} should mention {why:?}");
        }
    }
}
