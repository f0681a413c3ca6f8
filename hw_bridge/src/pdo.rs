//! Process-data layouts: which fields each board kind exchanges every cycle, in what order and
//! with what wire type (ETG1000.6 §5.6.7: RxPDO = master outputs, TxPDO = master inputs; all
//! little-endian). Read from the `[pdo.*]` tables of the bus description, so a user can match
//! the real firmware's mapping without touching code.

use crate::bus::BusError;
use serde::Deserialize;

/// Wire type of one process-data entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WireType {
    /// Unsigned 8 bit.
    U8,
    /// Unsigned 16 bit.
    U16,
    /// Signed 16 bit.
    I16,
    /// Signed 32 bit.
    I32,
    /// IEEE-754 single.
    F32,
}

impl WireType {
    /// Size in bytes.
    pub fn bytes(self) -> usize {
        match self {
            WireType::U8 => 1,
            WireType::U16 | WireType::I16 => 2,
            WireType::I32 | WireType::F32 => 4,
        }
    }
}

/// One process-data entry as written in the TOML.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldSpec {
    /// Field name (see [`ActuatorFields`] and friends for the names the bridge uses).
    pub name: String,
    /// Wire type.
    #[serde(rename = "type")]
    pub ty: WireType,
    /// Value in SI units = raw × scale (integer types only; default 1).
    #[serde(default)]
    pub scale: Option<f64>,
}

/// One direction of one board kind.
#[derive(Debug, Clone)]
pub struct Layout {
    fields: Vec<(FieldSpec, usize)>,
    len: usize,
}

impl Layout {
    /// Packs `specs` back to back (byte-aligned, as ethercrab maps them).
    pub fn new(specs: &[FieldSpec]) -> Self {
        let mut off = 0;
        let fields = specs
            .iter()
            .map(|s| {
                let f = (s.clone(), off);
                off += s.ty.bytes();
                f
            })
            .collect();
        Layout { fields, len: off }
    }

    /// Bytes of process data.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the layout carries nothing.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The entries in order, with their byte offsets.
    pub fn fields(&self) -> impl Iterator<Item = (&FieldSpec, usize)> {
        self.fields.iter().map(|(f, o)| (f, *o))
    }

    /// Index of the entry `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.fields.iter().position(|(f, _)| f.name == name)
    }

    /// Value of entry `i` in `buf` (SI units).
    pub fn get(&self, buf: &[u8], i: usize) -> f64 {
        let (f, o) = &self.fields[i];
        let b = &buf[*o..*o + f.ty.bytes()];
        let raw = match f.ty {
            WireType::U8 => b[0] as f64,
            WireType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
            WireType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
            WireType::I32 => i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
            WireType::F32 => return f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        };
        raw * f.scale.unwrap_or(1.0)
    }

    /// Writes `v` (SI units) as entry `i` of `buf`; integers round to nearest and saturate.
    pub fn set(&self, buf: &mut [u8], i: usize, v: f64) {
        let (f, o) = &self.fields[i];
        let b = &mut buf[*o..*o + f.ty.bytes()];
        let raw = v / f.scale.unwrap_or(1.0);
        match f.ty {
            WireType::U8 => b[0] = raw.round() as u8,
            WireType::U16 => b.copy_from_slice(&(raw.round() as u16).to_le_bytes()),
            WireType::I16 => b.copy_from_slice(&(raw.round() as i16).to_le_bytes()),
            WireType::I32 => b.copy_from_slice(&(raw.round() as i32).to_le_bytes()),
            WireType::F32 => b.copy_from_slice(&(v as f32).to_le_bytes()),
        }
    }

    /// Entry `name`'s index, or an error naming the board kind.
    fn require(&self, kind: &'static str, name: &str) -> Result<usize, BusError> {
        self.find(name).ok_or_else(|| BusError::MissingField {
            kind,
            field: name.into(),
        })
    }
}

/// The `[pdo]` table: inputs and outputs of each board kind.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdoSpecs {
    /// Actuator boards.
    pub actuator: DirSpecs,
    /// The power / e-stop board.
    pub medulla: DirSpecs,
    /// The foot-sensor (and IMU) board.
    pub sensillum: DirSpecs,
}

/// Inputs (TxPDO, SubDevice → master) and outputs (RxPDO, master → SubDevice).
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirSpecs {
    /// SubDevice → master.
    pub inputs: Vec<FieldSpec>,
    /// Master → SubDevice.
    pub outputs: Vec<FieldSpec>,
}

/// Both directions of one board kind.
#[derive(Debug, Clone)]
pub struct Pdo {
    /// SubDevice → master.
    pub inputs: Layout,
    /// Master → SubDevice.
    pub outputs: Layout,
}

impl From<&DirSpecs> for Pdo {
    fn from(d: &DirSpecs) -> Self {
        Pdo {
            inputs: Layout::new(&d.inputs),
            outputs: Layout::new(&d.outputs),
        }
    }
}

/// Control word bit: the board drives its output stage (CiA 402 "enable operation" in spirit).
pub const CW_ENABLE: u16 = 0x0001;
/// Control word bit: clear latched faults.
pub const CW_CLEAR_FAULTS: u16 = 0x0080;
/// Board mode: no torque.
pub const MODE_OFF: u8 = 0;
/// Board mode: damping with the board's own gain.
pub const MODE_DAMPING: u8 = 1;
/// Board mode: joint impedance τ = τ_ff + kp (q* − q) + kd (q̇* − q̇).
pub const MODE_IMPEDANCE: u8 = 2;

/// Entry indices of an actuator board's process data.
#[derive(Debug, Clone, Copy)]
pub struct ActuatorFields {
    /// Output: control word.
    pub control_word: usize,
    /// Output: mode (`MODE_*`).
    pub mode: usize,
    /// Output: position set point.
    pub q_des: usize,
    /// Output: velocity set point.
    pub qd_des: usize,
    /// Output: feed-forward torque.
    pub tau_ff: usize,
    /// Output: stiffness.
    pub kp: usize,
    /// Output: damping.
    pub kd: usize,
    /// Output: motor current limit [A].
    pub current_limit: usize,
    /// Input: status word.
    pub status_word: usize,
    /// Input: latched fault bits.
    pub fault_bits: usize,
    /// Input: position.
    pub q: usize,
    /// Input: velocity.
    pub qd: usize,
    /// Input: torque.
    pub tau: usize,
    /// Input: motor current [A].
    pub motor_current: usize,
    /// Input: winding temperature [°C].
    pub temperature: usize,
}

impl ActuatorFields {
    /// Resolves the names once (so the cycle does no string search).
    pub fn resolve(p: &Pdo) -> Result<Self, BusError> {
        let (o, i) = (&p.outputs, &p.inputs);
        let k = "actuator";
        Ok(ActuatorFields {
            control_word: o.require(k, "control_word")?,
            mode: o.require(k, "mode")?,
            q_des: o.require(k, "q_des")?,
            qd_des: o.require(k, "qd_des")?,
            tau_ff: o.require(k, "tau_ff")?,
            kp: o.require(k, "kp")?,
            kd: o.require(k, "kd")?,
            current_limit: o.require(k, "current_limit")?,
            status_word: i.require(k, "status_word")?,
            fault_bits: i.require(k, "fault_bits")?,
            q: i.require(k, "q")?,
            qd: i.require(k, "qd")?,
            tau: i.require(k, "tau")?,
            motor_current: i.require(k, "motor_current")?,
            temperature: i.require(k, "temperature")?,
        })
    }
}

/// Entry indices of the Medulla's process data.
#[derive(Debug, Clone, Copy)]
pub struct MedullaFields {
    /// Output: control word.
    pub control_word: usize,
    /// Input: status word.
    pub status_word: usize,
    /// Input: e-stop pressed (non-zero).
    pub estop: usize,
    /// Input: bus voltage [V].
    pub bus_voltage: usize,
}

impl MedullaFields {
    /// Resolves the names once.
    pub fn resolve(p: &Pdo) -> Result<Self, BusError> {
        let k = "medulla";
        Ok(MedullaFields {
            control_word: p.outputs.require(k, "control_word")?,
            status_word: p.inputs.require(k, "status_word")?,
            estop: p.inputs.require(k, "estop")?,
            bus_voltage: p.inputs.require(k, "bus_voltage")?,
        })
    }
}

/// Entry indices of the Sensillum's process data (foot forces and the torso IMU).
#[derive(Debug, Clone, Copy)]
pub struct SensillumFields {
    /// Output: control word.
    pub control_word: usize,
    /// Input: status word.
    pub status_word: usize,
    /// Input: left and right foot normal forces [N].
    pub force_z: [usize; 2],
    /// Input: IMU orientation quaternion (w, x, y, z).
    pub imu_quat: [usize; 4],
    /// Input: IMU angular velocity [rad/s], `torso_imu` frame.
    pub imu_gyro: [usize; 3],
    /// Input: IMU specific force [m/s²], `torso_imu` frame.
    pub imu_accel: [usize; 3],
}

impl SensillumFields {
    /// Resolves the names once.
    pub fn resolve(p: &Pdo) -> Result<Self, BusError> {
        let k = "sensillum";
        let i = &p.inputs;
        let r = |n: &str| i.require(k, n);
        Ok(SensillumFields {
            control_word: p.outputs.require(k, "control_word")?,
            status_word: r("status_word")?,
            force_z: [r("l_force_z")?, r("r_force_z")?],
            imu_quat: [r("imu_qw")?, r("imu_qx")?, r("imu_qy")?, r("imu_qz")?],
            imu_gyro: [r("imu_gx")?, r("imu_gy")?, r("imu_gz")?],
            imu_accel: [r("imu_ax")?, r("imu_ay")?, r("imu_az")?],
        })
    }
}
