use ::model::*;
use std::time::Instant;
fn main() {
    let m = draco3(BaseKind::Floating).unwrap();
    let mut d = Data::new(&m);
    let q = m.neutral();
    let mut j = nalgebra::Matrix6xX::zeros(m.nv);
    let n = 100000;
    let t = Instant::now();
    for _ in 0..n { compute_joint_jacobians(&m, &mut d, &q); }
    println!("cjj {:.1}", t.elapsed().as_nanos() as f64 / n as f64);
    let t = Instant::now();
    for _ in 0..n { update_frame_placements(&m, &mut d); }
    println!("ufp {:.1}", t.elapsed().as_nanos() as f64 / n as f64);
    let t = Instant::now();
    for _ in 0..n { for f in 0..m.frames.len() { frame_jacobian(&m, &d, f, ReferenceFrame::LocalWorldAligned, &mut j); } }
    println!("fj {:.1}", t.elapsed().as_nanos() as f64 / n as f64);
    let t = Instant::now();
    for _ in 0..n { forward_kinematics(&m, &mut d, &q); }
    println!("fk {:.1}", t.elapsed().as_nanos() as f64 / n as f64);
}
