//! `cargo bench -p ctrl --bench tick`: WBC tick latency p50 / p99 over 10,000 ticks in double
//! and single support, and the TSID peer (C++, same URDF, same task set) when it can be built
//! (`ctrl/bench/build_tsid_tick.sh`).

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    cholesky_peer();
    let model = model::draco3(&robot_dir(), model::BaseKind::Floating).unwrap();
    let config = ctrl::config::WbcConfig::draco3(&robot_dir()).unwrap();
    for (name, case) in ctrl::bench::CASES {
        let l = ctrl::bench::tick_latency(&model, &config, case, 10_000).unwrap();
        println!(
            "{name:<23} p50 {:>7.1} us  p99 {:>7.1} us  max {:>7.1} us  bounded {}/{}",
            l.p50_us, l.p99_us, l.max_us, l.bounded_ticks, l.ticks
        );
    }
}

/// Our small-matrix Cholesky factor against faer's `cholesky_in_place` on the WBC's reduced
/// Hessian size (n = 31), same matrix, warm loop.
fn cholesky_peer() {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
    let n = 31;
    let m = nalgebra::DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0);
    let a = &m * m.transpose() + nalgebra::DMatrix::identity(n, n);
    let iters = 20_000;
    let mut l = a.clone();
    let mut ours = ctrl::dense::Cholesky::new(n);
    let t = std::time::Instant::now();
    for _ in 0..iters {
        l.copy_from(&a);
        ours.factor(&mut l).unwrap();
    }
    let t_ours = t.elapsed().as_secs_f64() * 1e6 / iters as f64;
    let mut buf = MemBuffer::new(cholesky_in_place_scratch::<f64>(
        n,
        faer::Par::Seq,
        Default::default(),
    ));
    let t = std::time::Instant::now();
    for _ in 0..iters {
        l.copy_from(&a);
        let v = faer::MatMut::from_column_major_slice_mut(l.as_mut_slice(), n, n);
        cholesky_in_place(
            v,
            Default::default(),
            faer::Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .unwrap();
    }
    let t_faer = t.elapsed().as_secs_f64() * 1e6 / iters as f64;
    println!(
        "cholesky n={n}: ours {t_ours:.2} us, faer {t_faer:.2} us, ratio {:.2}",
        t_ours / t_faer
    );
}

/// The source tree's robot directory.
fn robot_dir() -> model::RobotDir {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../robots");
    model::RobotDir::new(root, model::RobotDirSource::SourceTree).unwrap()
}
