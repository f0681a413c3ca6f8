//! The software DRACO 3 bus: one [`SoftSubDevice`] per entry of the bus description, with the
//! SII and CoE objects a real board would carry (identity 0x1018, SM types 0x1C00, PDO
//! assignment 0x1C12/0x1C13, mappings 0x1600/0x1A00 over objects 0x7000/0x6000 — ETG1000.6
//! §5.6.7), and the firmware's own law for HIL: joint impedance, damping or off, clamped to
//! the parameters downloaded at bring-up.

use crate::bus::{Board, BusConfig};
use crate::coe::{ObjType, ObjectDictionary};
use crate::esc::SoftSubDevice;
use crate::io::{ActuatorOutputs, BusIo};
use crate::mapping::ActuatorState;
use crate::pdo::{Layout, WireType, CW_ENABLE, MODE_DAMPING, MODE_IMPEDANCE};
use crate::ring::Ring;
use crate::sii::Identity;

/// Product codes of the board kinds (our emulation's; real boards report their own).
pub fn product_code(b: &Board) -> u32 {
    match b {
        Board::Joint(_) | Board::RollingKnee(..) => 0x0000_0001,
        Board::Medulla => 0x0000_0002,
        Board::Sensillum => 0x0000_0003,
    }
}

fn mapping(od: &mut ObjectDictionary, pdo: u16, obj: u16, l: &Layout) {
    od.insert(pdo, 0, ObjType::U8, l.fields().count() as f64, true);
    od.preop_only(pdo, 0);
    for (k, (f, _)) in l.fields().enumerate() {
        let bits = 8 * f.ty.bytes() as u32;
        let v = ((obj as u32) << 16) | (((k + 1) as u32) << 8) | bits;
        od.insert(pdo, (k + 1) as u8, ObjType::U32, v as f64, true);
        od.preop_only(pdo, (k + 1) as u8);
        let ty = match f.ty {
            WireType::U8 => ObjType::U8,
            WireType::U16 | WireType::I16 => ObjType::U16,
            WireType::I32 => ObjType::I32,
            WireType::F32 => ObjType::F32,
        };
        od.insert(obj, (k + 1) as u8, ty, 0.0, false);
    }
}

/// The object dictionary of SubDevice `i`.
fn dictionary(bus: &BusConfig, io: &BusIo, i: usize, id: &Identity) -> ObjectDictionary {
    let mut od = ObjectDictionary::default();
    od.insert(0x1000, 0, ObjType::U32, 0.0, false);
    od.insert(0x1018, 0, ObjType::U8, 4.0, false);
    for (s, v) in [id.vendor, id.product, id.revision, id.serial].iter().enumerate() {
        od.insert(0x1018, (s + 1) as u8, ObjType::U32, *v as f64, false);
    }
    od.insert(0x1C00, 0, ObjType::U8, 4.0, false);
    for s in 1..=4u8 {
        od.insert(0x1C00, s, ObjType::U8, s as f64, false);
    }
    let pdo = io.pdo(i);
    for (sm, map) in [(0x1C12u16, 0x1600u16), (0x1C13, 0x1A00)] {
        od.insert(sm, 0, ObjType::U8, 1.0, true);
        od.insert(sm, 1, ObjType::U16, map as f64, true);
        od.preop_only(sm, 0);
        od.preop_only(sm, 1);
    }
    mapping(&mut od, 0x1600, 0x7000, &pdo.outputs);
    mapping(&mut od, 0x1A00, 0x6000, &pdo.inputs);
    for p in &bus.param {
        let ty = match p.ty.as_str() {
            "u32" => ObjType::U32,
            "i32" => ObjType::I32,
            _ => ObjType::F32,
        };
        od.insert(p.index, 0, ty, 0.0, true);
    }
    od
}

/// The software SubDevices of `bus`, in ring order.
pub fn build(bus: &BusConfig, io: &BusIo) -> Vec<SoftSubDevice> {
    bus.subdevice
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let id = Identity {
                vendor: bus.vendor_id,
                product: product_code(&io.boards[i]),
                revision: 1,
                serial: 1000 + i as u32,
                name: s.name.clone(),
                description: format!("DRACO 3 {} (software SubDevice)", s.name),
            };
            let od = dictionary(bus, io, i, &id);
            let pdo = io.pdo(i);
            SoftSubDevice::new(id, pdo.outputs.len(), pdo.inputs.len(), od)
        })
        .collect()
}

/// A ring of the software bus.
pub fn ring(bus: &BusConfig, io: &BusIo) -> Ring {
    Ring::new(build(bus, io))
}

/// Index of a parameter key in the description's table.
pub fn param_index(bus: &BusConfig, key: &str) -> Option<u16> {
    bus.param.iter().find(|p| p.key == key).map(|p| p.index)
}

/// The boards' torque law on their own side: in OP with the enable bit, joint impedance
/// τ = τ_ff + kp (q* − q) + kd (q̇* − q̇) or damping −d q̇; otherwise none. Clamped to
/// `effort_max`, and 0 for a non-finite result.
pub fn board_torque(o: &ActuatorOutputs, s: &ActuatorState, effort_max: f64, d: f64) -> f64 {
    if o.control_word & CW_ENABLE == 0 {
        return 0.0;
    }
    let c = &o.cmd;
    let t = match o.mode {
        MODE_IMPEDANCE => c.tau + c.kp * (c.q - s.q) + c.kd * (c.qd - s.qd),
        MODE_DAMPING => -d * s.qd,
        _ => 0.0,
    };
    if t.is_finite() {
        t.clamp(-effort_max, effort_max)
    } else {
        0.0
    }
}
