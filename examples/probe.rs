use ctrl::controller::{Controller, Request};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use sim_bridge::{Plant, PlantConfig};
fn main() {
    let m = model::draco3(model::BaseKind::Floating).unwrap();
    let cfg = ctrl::config::WbcConfig::draco3().unwrap();
    let mut q0 = vec![0.0; 27];
    for (n, v) in &cfg.behavior.ini_joint_pos { q0[m.joint_id(n).unwrap()] = *v; }
    let mut d = model::Data::new(&m);
    let mut qf = m.neutral(); qf[7..].copy_from_slice(&q0);
    model::forward_kinematics(&m, &mut d, &qf);
    let sole = model::frame_placement(&m, &d, m.frame_id("l_foot_contact").unwrap()).translation;
    let mut p = Plant::new(&m, PlantConfig::draco3()).unwrap();
    p.reset([0.0, 0.0, -sole.z + 0.002], [1.0, 0.0, 0.0, 0.0], &q0).unwrap();
    let mut c = Controller::new(m.clone(), cfg).unwrap();
    c.request(Request::Stand);
    let mut q = m.neutral(); let mut v = vec![0.0; 33];
    let use_truth = std::env::args().nth(1).is_none();
    for k in 0..3000 {
        let s = p.state.clone();
        let r = UnitQuaternion::from_quaternion(Quaternion::new(s.base_quat[0], s.base_quat[1], s.base_quat[2], s.base_quat[3]));
        q[..3].copy_from_slice(&s.base_pos); q[3..7].copy_from_slice(r.quaternion().coords.as_slice()); q[7..].copy_from_slice(&s.q);
        let vl = r.inverse() * Vector3::from(s.base_lin_vel); let wl = r.inverse() * Vector3::from(s.base_ang_vel);
        v[..3].copy_from_slice(vl.as_slice()); v[3..6].copy_from_slice(wl.as_slice()); v[6..].copy_from_slice(&s.qd);
        let _ = use_truth;
        let cmd = c.tick(s.t, &q, &v).clone();
        let tau: Vec<f64> = (0..27).map(|j| cmd.tau_ff[j] + cmd.kp[j] * (cmd.q_des[j] - s.q[j]) + cmd.kd[j] * (cmd.qd_des[j] - s.qd[j])).collect();
        p.set_torques(&tau);
        p.step().unwrap();
        if k % 100 == 0 {
            let jd = m.joint_id("l_knee_fe_jd").unwrap(); let hf = m.joint_id("l_hip_fe").unwrap(); let af = m.joint_id("l_ankle_fe").unwrap();
            println!("t {:.2} {:?} z {:.3} Fz {:.0} {:.0} tauff knee {:.1} hip {:.1} ank {:.1} | qknee {:.3} qhip {:.3} | wbc F z {:.0} {:.0}", s.t, c.state, s.base_pos[2], s.foot_force_z[0], s.foot_force_z[1], cmd.tau_ff[jd], cmd.tau_ff[hf], cmd.tau_ff[af], s.q[jd], s.q[hf], c.wbc.out.wrench[0][2], c.wbc.out.wrench[1][2]);
        }
    }
}
