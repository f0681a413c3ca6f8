//! Tick-latency measurement of the WBC (used by `cargo bench -p ctrl --bench tick` and
//! `draco bench wbc`): p50 / p99 of one full tick — model terms, tasks, condensed QP, eq. 9
//! torques, integrator — over states that change every tick like a standing robot's.

use crate::config::WbcConfig;
use crate::wbc::{Wbc, FEET};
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
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((sorted.len() as f64 - 1.0) * p).round() as usize;
    sorted[i]
}

/// Times `ticks` WBC ticks in double (`single_support = false`) or single support (right
/// foot lifted), after 200 warm-up ticks.
pub fn tick_latency(
    model: &Model,
    config: &WbcConfig,
    single_support: bool,
    ticks: usize,
) -> Result<Latency, String> {
    let mut w = Wbc::new(model.clone(), config.clone()).map_err(|e| e.to_string())?;
    let m = model;
    let mut q = m.neutral();
    q[2] = 0.75;
    for (name, v) in &config.behavior.ini_joint_pos {
        q[7 + m.joint_id(name).ok_or("joint")?] = *v;
    }
    let v0 = vec![0.0; m.nv];
    w.update_tasks(&q, &v0);
    let d = &w.data;
    w.com.com_des = Vector2::new(d.com.x, d.com.y);
    w.com.z_des = config.behavior.base_height;
    for k in 0..2 {
        let f = m.frame_id(FEET[k]).ok_or("foot")?;
        w.foot_pos[k].pos_des = d.o_m_f[f].translation;
        let r = nalgebra::Rotation3::from_matrix_unchecked(d.o_m_f[f].rotation);
        w.foot_ori[k].rot_des = UnitQuaternion::from_rotation_matrix(&r);
    }
    w.in_contact = [true, !single_support];
    if single_support {
        w.foot_pos[1].pos_des.z += 0.05;
    }
    w.integrator.reset(&q[7..], &v0[6..]);
    let mut v = v0.clone();
    let mut times = Vec::with_capacity(ticks);
    for k in 0..ticks + 200 {
        // a slow, smooth sway of every coordinate so no two ticks see the same state
        let s = (k as f64 * 0.01).sin();
        let mut qk = q.clone();
        for (j, x) in qk[7..].iter_mut().enumerate() {
            *x += 0.01 * s * ((j % 5) as f64 - 2.0) / 2.0;
        }
        for (j, x) in v.iter_mut().enumerate() {
            *x = 0.05 * s * ((j % 7) as f64 - 3.0) / 3.0;
        }
        let t0 = Instant::now();
        w.update(&qk, &v).map_err(|e| e.to_string())?;
        let dt = t0.elapsed().as_secs_f64() * 1e6;
        if k >= 200 {
            times.push(dt);
        }
    }
    times.sort_by(f64::total_cmp);
    Ok(Latency {
        p50_us: percentile(&times, 0.5),
        p99_us: percentile(&times, 0.99),
        max_us: *times.last().unwrap_or(&0.0),
        ticks,
    })
}
