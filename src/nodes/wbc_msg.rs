//! The controller's tick -> `draco.wbc_t` (DRACO_WBC), the one conversion of the WBC's
//! telemetry to the wire: the snapshot of [`ctrl::wbc::Wbc::telemetry`] plus the state
//! machine's state, stance request and fault.

use ctrl::controller::Controller;
use ctrl::wbc::{LimitActivity, WbcTelemetry, TASK_NAMES};
use lcmtypes::draco::wbc_t;

/// The wire's limit mode of what the limits did (`draco.wbc_t.LIMIT_*`).
pub fn limit_mode(l: &LimitActivity) -> i8 {
    match (l.bounded, l.accel_dropped, l.infeasible) {
        (_, _, true) => wbc_t::LIMIT_INFEASIBLE,
        (_, true, _) => wbc_t::LIMIT_ACCEL_DROPPED,
        (true, _, _) => wbc_t::LIMIT_BOUNDED,
        _ => wbc_t::LIMIT_WITHIN,
    }
}

/// Writes the WBC's snapshot into `m` (its task arrays sized on the first call).
pub fn write_snapshot(w: &WbcTelemetry, m: &mut wbc_t) {
    let xy0 = |p: [f64; 2]| [p[0], p[1], 0.0];
    m.com_des = w.com_des;
    m.com_act = w.com_act;
    m.icp_des = xy0(w.icp_des);
    m.icp_act = xy0(w.icp_act);
    m.cmp_des = xy0(w.cmp_des);
    m.base_height_des = w.base_height_des;
    m.base_height_act = w.base_height_act;
    m.torso_quat_des = w.torso_quat_des;
    m.torso_quat_act = w.torso_quat_act;
    [m.lfoot_wrench, m.rfoot_wrench] = w.foot_wrench;
    m.rf_z_max = w.rf_z_max;
    m.qdd.copy_from_slice(w.qdd);
    if m.task_names.len() != TASK_NAMES.len() {
        m.task_names = TASK_NAMES.iter().map(|s| s.to_string()).collect();
        m.n_tasks = m.task_names.len() as i32;
        m.task_weights = vec![0.0; m.task_names.len()];
        m.task_errors = vec![0.0; m.task_names.len()];
    }
    m.task_weights.copy_from_slice(&w.task_weight);
    m.task_errors.copy_from_slice(&w.task_error);
    m.qp_iterations = w.qp_iterations as i32;
    m.limit_mode = limit_mode(&w.limit);
    m.torque_limits_active = w.limit.torque_active as i32;
    m.accel_limits_active = w.limit.accel_active as i32;
    m.tau_ratio_max = w.limit.tau_ratio_max;
}

/// Writes the controller's tick answering the sample stamped `utime`, `seq` into `m`;
/// `tick_us` is the tick's wall time.
pub fn write_wbc(ctrl: &Controller, utime: i64, seq: i64, tick_us: f64, m: &mut wbc_t) {
    m.utime = utime;
    m.seq = seq;
    let state = ctrl.state();
    if m.state != state.id() as i32 || m.state_name.is_empty() {
        use std::fmt::Write;
        m.state_name.clear();
        let _ = write!(m.state_name, "{state:?}");
    }
    m.state = state.id() as i32;
    m.stance_request = ctrl.stance_request().map_or(-1, |s| s.index() as i8);
    write_snapshot(&ctrl.wbc().telemetry(), m);
    m.tau_cmd.copy_from_slice(&ctrl.command().tau_ff);
    m.qp_status = if ctrl.fault().is_some() { 1 } else { 0 };
    m.tick_time_us = tick_us;
}

#[cfg(test)]
mod tests {
    use super::*;
    use ctrl::wbc::N_TASKS;

    fn snapshot(qdd: &[f64]) -> WbcTelemetry<'_> {
        WbcTelemetry {
            com_des: [0.1, 0.2, 0.8],
            com_act: [0.11, 0.21, 0.79],
            icp_des: [0.3, 0.4],
            icp_act: [0.31, 0.41],
            cmp_des: [0.5, 0.6],
            base_height_des: 0.9,
            base_height_act: 0.89,
            torso_quat_des: [1.0, 0.0, 0.0, 0.0],
            torso_quat_act: [0.0, 1.0, 0.0, 0.0],
            foot_wrench: [
                [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                [7.0, 8.0, 9.0, 10.0, 11.0, 12.0],
            ],
            rf_z_max: [1000.0, 0.0],
            qdd,
            task_weight: std::array::from_fn(|i| i as f64),
            task_error: std::array::from_fn(|i| 0.5 * i as f64),
            qp_iterations: 7,
            limit: LimitActivity {
                bounded: true,
                tau_ratio_max: 0.97,
                torque_active: 2,
                ..Default::default()
            },
        }
    }

    #[test]
    fn every_field_reaches_its_wire_field() {
        let mut m = wbc_t::default();
        let qdd: Vec<f64> = (0..m.qdd.len()).map(|i| i as f64 * 0.25).collect();
        write_snapshot(&snapshot(&qdd), &mut m);
        assert_eq!(
            (m.com_des, m.com_act),
            ([0.1, 0.2, 0.8], [0.11, 0.21, 0.79])
        );
        assert_eq!(
            (m.icp_des, m.icp_act, m.cmp_des),
            ([0.3, 0.4, 0.0], [0.31, 0.41, 0.0], [0.5, 0.6, 0.0])
        );
        assert_eq!((m.base_height_des, m.base_height_act), (0.9, 0.89));
        assert_eq!(m.torso_quat_act, [0.0, 1.0, 0.0, 0.0]);
        assert_eq!(m.rfoot_wrench, [7.0, 8.0, 9.0, 10.0, 11.0, 12.0]);
        assert_eq!(m.rf_z_max, [1000.0, 0.0]);
        assert_eq!(&m.qdd[..], &qdd[..]);
        assert_eq!(m.n_tasks as usize, N_TASKS);
        assert_eq!(m.task_names[3], "lfoot_pos");
        assert_eq!((m.task_weights[4], m.task_errors[4]), (4.0, 2.0));
        assert_eq!((m.qp_iterations, m.limit_mode), (7, wbc_t::LIMIT_BOUNDED));
        assert_eq!((m.torque_limits_active, m.tau_ratio_max), (2, 0.97));
    }

    #[test]
    fn an_infeasible_tick_says_so_whatever_else_happened() {
        let all = LimitActivity {
            bounded: true,
            accel_dropped: true,
            infeasible: true,
            ..Default::default()
        };
        assert_eq!(limit_mode(&all), wbc_t::LIMIT_INFEASIBLE);
        let dropped = LimitActivity {
            infeasible: false,
            ..all
        };
        assert_eq!(limit_mode(&dropped), wbc_t::LIMIT_ACCEL_DROPPED);
        assert_eq!(limit_mode(&LimitActivity::default()), wbc_t::LIMIT_WITHIN);
    }
}
