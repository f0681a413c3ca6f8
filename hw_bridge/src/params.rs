//! Firmware parameter files (`NAME.params`, one `key=value` per line, `#` comments) and their
//! object-dictionary addresses (`[[param]]` in the bus description). The bring-up downloads
//! them by SDO in PRE-OP (ETG1000.6 §5.6.2.2, expedited download).

use crate::bus::BusError;
use serde::Deserialize;
use std::path::Path;

/// Where one key lives in a board's object dictionary.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamSpec {
    /// Key as written in `.params` files.
    pub key: String,
    /// Object index (sub-index 0).
    pub index: u16,
    /// `u32`, `i32` or `f32`.
    #[serde(rename = "type")]
    pub ty: String,
}

/// A typed parameter value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// UNSIGNED32.
    U32(u32),
    /// INTEGER32.
    I32(i32),
    /// REAL32.
    F32(f32),
}

impl Value {
    /// As a number.
    pub fn as_f64(self) -> f64 {
        match self {
            Value::U32(v) => v as f64,
            Value::I32(v) => v as f64,
            Value::F32(v) => v as f64,
        }
    }
}

/// The parameters of one board, resolved to object indices.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamSet {
    entries: Vec<(u16, Value)>,
}

impl ParamSet {
    /// (index, value) pairs in file order.
    pub fn entries(&self) -> impl Iterator<Item = (u16, Value)> + '_ {
        self.entries.iter().copied()
    }

    /// Parses `text` (named `origin` in errors) against `table`. Unknown keys, malformed lines
    /// and values that do not fit their type are errors naming the line.
    pub fn parse(text: &str, origin: &str, table: &[ParamSpec]) -> Result<Self, BusError> {
        let mut entries = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let line = line.split('#').next().unwrap_or("").trim();
            if line.is_empty() {
                continue;
            }
            let err = |m: &str| BusError::Params {
                file: origin.into(),
                line: n + 1,
                what: m.into(),
            };
            let (k, v) = line
                .split_once('=')
                .ok_or_else(|| err("expected key=value"))?;
            let (k, v) = (k.trim(), v.trim());
            if k == "name" {
                continue;
            }
            let spec = table
                .iter()
                .find(|s| s.key == k)
                .ok_or_else(|| err(&format!("unknown key {k} (add it to [[param]])")))?;
            let val = match spec.ty.as_str() {
                "u32" => v
                    .parse()
                    .map(Value::U32)
                    .map_err(|e| err(&format!("{k}: {e}"))),
                "i32" => v
                    .parse()
                    .map(Value::I32)
                    .map_err(|e| err(&format!("{k}: {e}"))),
                "f32" => v
                    .parse::<f32>()
                    .map_err(|e| err(&format!("{k}: {e}")))
                    .and_then(|x| {
                        x.is_finite()
                            .then_some(Value::F32(x))
                            .ok_or_else(|| err(&format!("{k}: not finite")))
                    }),
                t => Err(err(&format!("{k}: unknown type {t}"))),
            }?;
            entries.push((spec.index, val));
        }
        Ok(ParamSet { entries })
    }

    /// Reads `dir/NAME.params`; a missing file gives `None`.
    pub fn load(dir: &Path, name: &str, table: &[ParamSpec]) -> Result<Option<Self>, BusError> {
        let p = dir.join(format!("{name}.params"));
        match std::fs::read_to_string(&p) {
            Ok(t) => Self::parse(&t, &p.display().to_string(), table).map(Some),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(BusError::Io(p, e)),
        }
    }
}

/// Default parameter files for every board of `bus`, from the model's (URDF) limits on each
/// actuator's side ([`crate::ActuationMap::limits`]) and the description's cycle rate and
/// damping: (board name, file text).
pub fn defaults(
    bus: &crate::BusConfig,
    model: &model::Model,
) -> Result<Vec<(String, String)>, crate::bus::BusError> {
    let map = crate::ActuationMap::new(bus, model)?;
    let limits = map.limits(model);
    let period_ns = (1e9 / bus.cycle_hz).round() as u64;
    let boards = bus.boards(&model.joint_names)?;
    let mut a = 0;
    let mut out = Vec::new();
    for (s, b) in bus.subdevice.iter().zip(&boards) {
        let mut t = format!(
            "# {} firmware parameters (written by `draco hw params`; edit to suit)\nname={}\nECAT_period_ns={period_ns}\n",
            s.name, s.name
        );
        if matches!(b, crate::Board::Joint(_) | crate::Board::RollingKnee(..)) {
            let l = &limits[a];
            a += 1;
            t += &format!(
                "Limits__Position__Min={}\nLimits__Position__Max={}\nLimits__Velocity__Max={}\nLimits__Effort__Max={}\nDamping__Kd={}\nLimits__Motor__Current__Max=20.0\n",
                l.lower as f32, l.upper as f32, l.velocity as f32, l.effort as f32, bus.damping_kd as f32
            );
        }
        out.push((s.name.clone(), t));
    }
    Ok(out)
}
