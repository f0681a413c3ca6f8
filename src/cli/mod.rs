//! Subcommands of the `draco` CLI.

pub mod bench;
pub mod bench_sim;
pub mod bringup;
pub mod campaign;
pub mod cii;
pub mod cmd;
pub mod est_eval;
pub mod flood;
pub mod hw;
pub mod log;
pub mod model;
pub mod node;
pub mod plant;
pub mod reach;
pub mod replay;
pub mod selftest;
pub mod sim;
pub mod spy;
pub mod terrain;
pub mod types;

/// Lower-case hex of bytes.
pub fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

/// Bytes of a hex string.
pub fn unhex(s: &str) -> anyhow::Result<Vec<u8>> {
    let s = s.trim();
    anyhow::ensure!(s.len().is_multiple_of(2), "odd-length hex");
    (0..s.len())
        .step_by(2)
        .map(|i| Ok(u8::from_str_radix(&s[i..i + 2], 16)?))
        .collect()
}
