//! Benchmark: encode + decode of DRACO_SENSORS and DRACO_COMMAND, ns per round trip, ours
//! against the C code Debian's lcm-gen 1.3.1 generates (built here with gcc -O2 and run in the
//! same process tree, on the same message bytes). Prints the ratio ours / C (goal <= 1.0).
//!
//! Run: `cargo bench -p lcmtypes --bench codec`

use lcmtypes::codec::{Introspect, SampleRng};
use lcmtypes::draco::{command_t, sensors_t};
use lcmtypes::Message;
use std::hint::black_box;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

const ITERS: u64 = 2_000_000;
const REPEATS: usize = 5;

fn rust_ns<T: Message>(msg: &T) -> f64 {
    let mut buf = vec![0u8; msg.encoded_size()];
    let mut best = f64::MAX;
    for _ in 0..REPEATS {
        let t = Instant::now();
        for _ in 0..ITERS {
            let n = black_box(msg).encode_into(&mut buf).unwrap();
            let m = T::decode(black_box(&buf[..n])).unwrap();
            black_box(m);
        }
        best = best.min(t.elapsed().as_nanos() as f64 / ITERS as f64);
    }
    best
}

fn c_program(dir: &Path) -> std::path::PathBuf {
    let lcm = Path::new(env!("CARGO_MANIFEST_DIR")).join("lcm/draco");
    let d = dir.to_str().unwrap();
    let st = Command::new("lcm-gen")
        .args(["-c", "--c-cpath", d, "--c-hpath", d])
        .arg(lcm.join("sensors_t.lcm"))
        .arg(lcm.join("command_t.lcm"))
        .status()
        .expect("lcm-gen");
    assert!(st.success());
    let main = format!(
        r#"#include <stdio.h>
#include <stdint.h>
#include <stdlib.h>
#include <time.h>
#include "draco_sensors_t.h"
#include "draco_command_t.h"
static double now(void) {{ struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }}
static int unhex(const char *s, uint8_t *o) {{ int n = 0; unsigned v; while (sscanf(s, "%2x", &v) == 1) {{ o[n++] = v; s += 2; }} return n; }}
#define BENCH(T, hex) do {{ \
    static uint8_t in[4096], buf[4096]; int len = unhex(hex, in); T m; T##_decode(in, 0, len, &m); \
    double best = 1e30; \
    for (int r = 0; r < {REPEATS}; r++) {{ double t0 = now(); \
        for (long i = 0; i < {ITERS}L; i++) {{ \
            int n = T##_encode(buf, 0, sizeof buf, &m); T out; T##_decode(buf, 0, n, &out); \
            __asm__ volatile("" : : "r"(&out) : "memory"); }} \
        double ns = (now() - t0) / {ITERS}.0; if (ns < best) best = ns; }} \
    printf(#T " %.2f\n", best); }} while (0)
int main(int argc, char **argv) {{ BENCH(draco_sensors_t, argv[1]); BENCH(draco_command_t, argv[2]); return 0; }}
"#
    );
    std::fs::write(dir.join("bench.c"), main).unwrap();
    let exe = dir.join("bench_c");
    let st = Command::new("gcc")
        .args(["-O2", "-I", d, "-o"])
        .arg(&exe)
        .arg(dir.join("bench.c"))
        .arg(dir.join("draco_sensors_t.c"))
        .arg(dir.join("draco_command_t.c"))
        .arg("-llcm")
        .status()
        .unwrap();
    assert!(st.success(), "gcc");
    exe
}

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

fn main() {
    let mut rng = SampleRng::new(2026);
    let sensors = sensors_t::sample(&mut rng);
    let command = command_t::sample(&mut rng);
    let dir = std::env::temp_dir().join(format!("draco-codec-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = c_program(&dir);
    let out = Command::new(&exe)
        .arg(hex(&sensors.encode().unwrap()))
        .arg(hex(&command.encode().unwrap()))
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let c: Vec<f64> = text
        .lines()
        .map(|l| l.split_whitespace().nth(1).unwrap().parse().unwrap())
        .collect();
    let ours = [rust_ns(&sensors), rust_ns(&command)];
    println!("encode+decode, ns per round trip (best of {REPEATS} x {ITERS})");
    println!(
        "{:<18} {:>9} {:>9} {:>7}",
        "message", "ours", "lcm-gen C", "ratio"
    );
    for (i, name) in ["DRACO_SENSORS", "DRACO_COMMAND"].iter().enumerate() {
        println!(
            "{name:<18} {:>9.1} {:>9.1} {:>7.2}",
            ours[i],
            c[i],
            ours[i] / c[i]
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
