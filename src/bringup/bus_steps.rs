//! The steps of the bus (docs/bringup.md, "Steps"): the ring against the robot's manifest and
//! each board's parameters against its file, both in PRE-OP where nothing can move; then the
//! exchanges' health over a few seconds of cycles with the outputs off.

use super::measure::Measurements;
use super::script::{BusHealthStep, Identity, Parameters};
use super::session::Session;
use crate::checks::Bound;
use hw_bridge::master::FoundSubDevice;
use hw_bridge::params::Value;
use serde::Deserialize;
use std::path::Path;

/// The robot's ring as it was built: one entry per board, in ring order (docs/bringup.md,
/// "Manifest"; `draco hw manifest` writes one from a ring that is known good).
#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// The boards, as each should identify itself.
    pub board: Vec<FoundSubDevice>,
}

impl Manifest {
    /// Reads the manifest at `path`.
    pub fn load(path: &Path) -> Result<Self, super::toml_file::TomlFileError> {
        super::toml_file::load(path)
    }

    /// The manifest's TOML for the ring `found` (what `draco hw manifest` writes).
    pub fn text(found: &[FoundSubDevice]) -> String {
        let mut s = String::from(
            "# The ring as this robot was built, board by board in ring order: the identity step of\n\
             # `draco bringup` refuses a ring that differs (docs/bringup.md, \"Manifest\").\n",
        );
        for b in found {
            s += &format!(
                "\n[[board]]\nposition = {}\nname = \"{}\"\nvendor = 0x{:08X}\nproduct = 0x{:08X}\nrevision = {}\nserial = {}\n",
                b.position, b.name, b.vendor, b.product, b.revision, b.serial
            );
        }
        s
    }
}

/// The differences between the ring `found` and the manifest, one line each: a board missing,
/// one extra, boards out of order (after those), and each field of a board's identity that is
/// not the manifest's (boards matched by name).
pub fn ring_differences(found: &[FoundSubDevice], manifest: &Manifest) -> Vec<String> {
    let mut out = Vec::new();
    let in_found = |n: &str| found.iter().any(|f| f.name == n);
    let in_manifest = |n: &str| manifest.board.iter().any(|b| b.name == n);
    for b in manifest.board.iter().filter(|b| !in_found(&b.name)) {
        out.push(format!(
            "missing: {} (position {} in the manifest)",
            b.name, b.position
        ));
    }
    for f in found.iter().filter(|f| !in_manifest(&f.name)) {
        out.push(format!("extra: {} at position {}", f.name, f.position));
    }
    let common_found = found.iter().filter(|f| in_manifest(&f.name));
    let common_manifest = manifest.board.iter().filter(|b| in_found(&b.name));
    for (f, b) in common_found.zip(common_manifest) {
        if f.name != b.name {
            out.push(format!(
                "order: {} at position {}, where the manifest has {}",
                f.name, f.position, b.name
            ));
        }
    }
    for b in &manifest.board {
        let Some(f) = found.iter().find(|f| f.name == b.name) else {
            continue;
        };
        let fields = [
            ("vendor", f.vendor, b.vendor),
            ("product", f.product, b.product),
            ("revision", f.revision, b.revision),
            ("serial", f.serial, b.serial),
        ];
        for (field, got, want) in fields {
            if got != want {
                out.push(format!(
                    "{}: {field} {}, the manifest has {}",
                    b.name,
                    hex(got),
                    hex(want)
                ));
            }
        }
    }
    out
}

fn hex(v: u32) -> String {
    format!("0x{v:08X}")
}

/// The identity step: the ring read in PRE-OP against the manifest; each difference is a failed
/// measurement naming it.
pub fn identity(s: &mut Session, p: &Identity) -> anyhow::Result<Measurements> {
    let manifest = Manifest::load(&crate::robot::dir()?.draco3(&p.manifest))?;
    let mut m = Measurements::default();
    let Some(bus) = s.robot.pre_op() else {
        m.add("bus_in_pre_op", 0.0, Bound::AtLeast(1.0));
        return Ok(m);
    };
    let found = bus.found();
    let diffs = ring_differences(&found, &manifest);
    m.add(
        "boards_found",
        found.len() as f64,
        Bound::Within {
            target: manifest.board.len() as f64,
            tolerance: 0.0,
        },
    );
    for d in &diffs {
        m.add(format!("ring_difference[{d}]"), 1.0, Bound::AtMost(0.0));
    }
    m.add("ring_differences", diffs.len() as f64, Bound::AtMost(0.0));
    Ok(m)
}

/// FNV-1a, 32 bits (Fowler, Noll & Vo), over each parameter's index and value bits in file
/// order: one number per board that changes with any value.
fn params_hash(entries: impl Iterator<Item = (u16, Value)>) -> u32 {
    let mut h: u32 = 0x811c_9dc5;
    for (index, v) in entries {
        let bits = match v {
            Value::U32(x) => x,
            Value::I32(x) => x as u32,
            Value::F32(x) => x.to_bits(),
        };
        for b in index.to_le_bytes().into_iter().chain(bits.to_le_bytes()) {
            h ^= b as u32;
            h = h.wrapping_mul(0x0100_0193);
        }
    }
    h
}

/// The parameters step: every board's parameters read back by SDO in PRE-OP against its
/// `.params` file, value by value and by hash. With `--write-params` the file is downloaded
/// first, and each write is logged.
pub fn parameters(s: &mut Session, _p: &Parameters) -> anyhow::Result<Measurements> {
    let bus_cfg = hw_bridge::BusConfig::load(crate::robot::dir()?.ethercat_toml())?;
    let files = bus_cfg.load_params()?;
    let write = s.write_params;
    let mut m = Measurements::default();
    let Some(bus) = s.robot.pre_op() else {
        m.add("bus_in_pre_op", 0.0, Bound::AtLeast(1.0));
        return Ok(m);
    };
    let (mut checked, mut written, mut wrong) = (0.0, 0.0, 0.0);
    for (i, file) in files.iter().enumerate() {
        let Some(file) = file else { continue };
        let name = &bus_cfg.subdevice[i].name;
        if write {
            eprintln!(
                "bringup: writing {} parameters to {name} (its .params file)",
                file.entries().count()
            );
            for (index, v) in file.entries() {
                bus.sdo_write(i, index, v)?;
                written += 1.0;
            }
        }
        let mut read = Vec::new();
        for (index, v) in file.entries() {
            let got = bus.sdo_read(i, index, v)?;
            checked += 1.0;
            if got != v {
                wrong += 1.0;
                m.add(
                    format!(
                        "param[{name} {index:#06x}: board {}, file {}]",
                        got.as_f64(),
                        v.as_f64()
                    ),
                    1.0,
                    Bound::AtMost(0.0),
                );
            }
            read.push((index, got));
        }
        let (hf, hb) = (params_hash(file.entries()), params_hash(read.into_iter()));
        if hf != hb {
            m.add(
                format!("params_hash[{name}: board {}, file {}]", hex(hb), hex(hf)),
                1.0,
                Bound::AtMost(0.0),
            );
        }
    }
    m.add("parameters_checked", checked, Bound::AtLeast(1.0));
    m.add("parameters_written", written, Bound::AtLeast(0.0));
    m.add("parameters_wrong", wrong, Bound::AtMost(0.0));
    Ok(m)
}

/// The bus-health step: `duration_s` of cycles at the bus rate with the outputs off, every
/// exchange's round trip timed; lost exchanges and a slow bus fail it. A lost exchange latches the gate's bus
/// fault (damping) in the next cycle, and the step ends there.
pub fn bus_health(s: &mut Session, p: &BusHealthStep) -> anyhow::Result<Measurements> {
    let mut m = Measurements::default();
    s.robot.bus_health();
    // at the bus rate, as the robot's bus runs: each exchange's round trip is the bus's alone
    s.robot.pace(true);
    let cycles = (p.duration_s / s.dt()).round() as usize;
    for _ in 0..cycles {
        if s.tripped() {
            break;
        }
        s.cycle(|_, _| false)?;
    }
    s.robot.pace(false);
    let Some(h) = s.robot.bus_health() else {
        m.add("bus", 0.0, Bound::AtLeast(1.0));
        return Ok(m);
    };
    m.add(
        "exchanges",
        h.exchanges as f64,
        Bound::AtLeast(cycles as f64),
    );
    m.add("exchanges_lost", h.lost as f64, Bound::AtMost(0.0));
    m.add(
        "round_trip_p50_ms",
        h.round_trip_p50_ms,
        Bound::AtMost(p.round_trip_p50_max_ms),
    );
    m.add(
        "round_trip_p99_ms",
        h.round_trip_p99_ms,
        Bound::AtLeast(0.0),
    );
    m.add(
        "round_trip_max_ms",
        h.round_trip_max_ms,
        Bound::AtLeast(0.0),
    );
    super::steps::monitors(s, &mut m);
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(names: &[&str]) -> Vec<FoundSubDevice> {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| FoundSubDevice {
                position: i,
                name: n.to_string(),
                vendor: 7,
                product: 1,
                revision: 1,
                serial: 100 + n.len() as u32,
            })
            .collect()
    }

    fn manifest(names: &[&str]) -> Manifest {
        Manifest { board: ring(names) }
    }

    #[test]
    fn each_ring_fault_is_one_named_difference() {
        let m = manifest(&["A", "BB", "CCC", "DDDD"]);
        assert!(ring_differences(&ring(&["A", "BB", "CCC", "DDDD"]), &m).is_empty());
        assert_eq!(
            ring_differences(&ring(&["A", "CCC", "DDDD"]), &m),
            ["missing: BB (position 1 in the manifest)"]
        );
        assert_eq!(
            ring_differences(&ring(&["A", "BB", "CCC", "DDDD", "E"]), &m),
            ["extra: E at position 4"]
        );
        assert_eq!(
            ring_differences(&ring(&["A", "CCC", "BB", "DDDD"]), &m),
            [
                "order: CCC at position 1, where the manifest has BB",
                "order: BB at position 2, where the manifest has CCC"
            ]
        );
        let mut r = ring(&["A", "BB", "CCC", "DDDD"]);
        r[2].product = 0x101;
        assert_eq!(
            ring_differences(&r, &m),
            ["CCC: product 0x00000101, the manifest has 0x00000001"]
        );
    }

    #[test]
    fn the_hash_changes_with_any_value_and_the_manifest_reads_back() {
        let a = [(0x2000u16, Value::F32(1.0)), (0x2010, Value::U32(3))];
        let b = [(0x2000u16, Value::F32(1.0)), (0x2010, Value::U32(4))];
        assert_ne!(params_hash(a.into_iter()), params_hash(b.into_iter()));
        assert_eq!(params_hash(a.into_iter()), params_hash(a.into_iter()));
        let text = Manifest::text(&ring(&["A", "BB"]));
        assert_eq!(
            toml::from_str::<Manifest>(&text).unwrap(),
            manifest(&["A", "BB"])
        );
    }
}
