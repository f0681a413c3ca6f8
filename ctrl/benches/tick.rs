//! `cargo bench -p ctrl --bench tick`: WBC tick latency p50 / p99 over 10,000 ticks in double
//! and single support, and the TSID peer (C++, same URDF, same task set) when it can be built
//! (`ctrl/bench/build_tsid_tick.sh`).

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let model = model::draco3(model::BaseKind::Floating).unwrap();
    let config = ctrl::config::WbcConfig::draco3().unwrap();
    for (name, single) in [("double_support", false), ("single_support", true)] {
        let l = ctrl::bench::tick_latency(&model, &config, single, 10_000).unwrap();
        println!(
            "{name:<15} p50 {:>7.1} us  p99 {:>7.1} us  max {:>7.1} us",
            l.p50_us, l.p99_us, l.max_us
        );
    }
}
