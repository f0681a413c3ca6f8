//! Tick-latency measurement of the WBC (used by `cargo bench -p ctrl --bench tick` and
//! `draco bench wbc`): p50 / p99 of one full tick — model terms, tasks, condensed QP, the
//! limits' certification (and their bounded QP where one binds), eq. 9 torques, integrator —
//! over states that change every tick like a standing robot's.

use crate::config::WbcConfig;
use crate::ihwbc::WbcError;
use crate::wbc::{UnsupportedModel, Wbc, FEET};
use model::Model;
use nalgebra::{UnitQuaternion, Vector2};
use std::time::Instant;

/// Latency percentiles (µs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Latency {
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// Worst tick.
    pub max_us: f64,
    /// Ticks measured.
    pub ticks: usize,
    /// Ticks whose condensed solution broke a limit, so the bounded QP ran.
    pub bounded_ticks: usize,
    /// `torque_fraction` the case ran with.
    pub torque_fraction: f64,
}

/// One benchmark case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Case {
    /// Right foot lifted 5 cm (a swing task) instead of both feet in contact.
    pub single_support: bool,
    /// Torque bounds lowered to 80 % of the largest actuator torque of the nominal state, so
    /// the limit rows bind every tick and the bounded QP is what is timed.
    pub limits_binding: bool,
}

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// The model does not suit the WBC.
    #[error(transparent)]
    Model(#[from] UnsupportedModel),
    /// A tick failed.
    #[error("a tick failed: {0}")]
    Tick(#[from] WbcError),
    /// The configuration names a joint or frame the model lacks.
    #[error("the model lacks {0}")]
    Missing(String),
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i]
}

/// The WBC at the nominal standing posture with its references where the robot is.
fn standing(
    model: &Model,
    config: &WbcConfig,
    single: bool,
) -> Result<(Wbc, Vec<f64>), BenchError> {
    let mut w = Wbc::new(model.clone(), config.clone())?;
    let m = model;
    let missing = |n: &str| BenchError::Missing(n.to_string());
    let mut q = m.neutral();
    q[2] = 0.75;
    let oq = m.q_offset();
    let posture = config
        .behavior
        .nominal_posture(m)
        .map_err(|e| BenchError::Missing(e.joint))?;
    q[oq..].copy_from_slice(&posture);
    let v0 = vec![0.0; m.nv];
    w.update_tasks(&q, &v0);
    let d = w.data();
    let com = Vector2::new(d.com.x, d.com.y);
    let soles = FEET
        .iter()
        .map(|n| m.frame_id(n).map(|f| d.o_m_f[f]).ok_or_else(|| missing(n)))
        .collect::<Result<Vec<_>, _>>()?;
    let t = w.tasks_mut();
    t.com.com_des = com;
    t.com.z_des = config.behavior.base_height;
    for (k, sole) in soles.iter().enumerate() {
        t.foot_pos[k].pos_des = sole.translation;
        let r = nalgebra::Rotation3::from_matrix_unchecked(sole.rotation);
        t.foot_ori[k].rot_des = UnitQuaternion::from_rotation_matrix(&r);
    }
    if single {
        w.remove_contact(1);
        w.tasks_mut().foot_pos[1].pos_des.z += 0.05;
    }
    let (ov, n) = (m.v_offset(), m.njoints());
    w.reset_integrator(&q[oq..oq + n], &v0[ov..ov + n]);
    Ok((w, q))
}

/// Times `ticks` WBC ticks of `case` after 200 warm-up ticks.
pub fn tick_latency(
    model: &Model,
    config: &WbcConfig,
    case: Case,
    ticks: usize,
) -> Result<Latency, BenchError> {
    let mut config = config.clone();
    if case.limits_binding {
        let (mut w, q) = standing(model, &config, case.single_support)?;
        w.update(&q, &vec![0.0; model.nv])?;
        config.limits.torque_fraction *= 0.8 * w.output().limit.tau_ratio_max;
    }
    let (mut w, q) = standing(model, &config, case.single_support)?;
    let (oq, ov) = (model.q_offset(), model.v_offset());
    let mut v = vec![0.0; model.nv];
    let mut qk = q.clone();
    let mut times = Vec::with_capacity(ticks);
    let mut bounded_ticks = 0;
    for k in 0..ticks + 200 {
        // a slow, smooth sway of every coordinate so no two ticks see the same state
        let s = (k as f64 * 0.01).sin();
        for (j, x) in qk[oq..].iter_mut().enumerate() {
            *x = q[oq + j] + 0.01 * s * ((j % 5) as f64 - 2.0) / 2.0;
        }
        for (j, x) in v.iter_mut().enumerate() {
            *x = 0.05 * s * ((j % 7) as f64 - 3.0) / 3.0;
        }
        // the joint set-points where the joints are, as on a robot that tracks them (the
        // sway alone would otherwise wind the integrator up into the torque limits)
        w.reset_integrator(&qk[oq..], &v[ov..]);
        let t0 = Instant::now();
        w.update(&qk, &v)?;
        let dt = t0.elapsed().as_secs_f64() * 1e6;
        if k >= 200 {
            times.push(dt);
            bounded_ticks += w.output().limit.bounded as usize;
        }
    }
    times.sort_by(f64::total_cmp);
    Ok(Latency {
        p50_us: percentile(&times, 0.5),
        p99_us: percentile(&times, 0.99),
        max_us: *times.last().unwrap_or(&0.0),
        ticks,
        bounded_ticks,
        torque_fraction: config.limits.torque_fraction,
    })
}

/// The benchmark's cases with their names (the keys of `draco bench wbc --json`).
pub const CASES: [(&str, Case); 4] = [
    (
        "double_support",
        Case {
            single_support: false,
            limits_binding: false,
        },
    ),
    (
        "single_support",
        Case {
            single_support: true,
            limits_binding: false,
        },
    ),
    (
        "double_support_limited",
        Case {
            single_support: false,
            limits_binding: true,
        },
    ),
    (
        "single_support_limited",
        Case {
            single_support: true,
            limits_binding: true,
        },
    ),
];
