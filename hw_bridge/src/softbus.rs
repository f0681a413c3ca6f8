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
    for (s, v) in [id.vendor, id.product, id.revision, id.serial]
        .iter()
        .enumerate()
    {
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

/// The identities the software boards of `bus` report, in ring order: the description's
/// vendor, the board kind's product code, revision 1 and serial 1000 + position.
pub fn identities(bus: &BusConfig, io: &BusIo) -> Vec<Identity> {
    bus.subdevice
        .iter()
        .enumerate()
        .map(|(i, s)| Identity {
            vendor: bus.vendor_id,
            product: product_code(&io.boards[i]),
            revision: 1,
            serial: 1000 + i as u32,
            name: s.name.clone(),
            description: format!("DRACO 3 {} (software SubDevice)", s.name),
        })
        .collect()
}

/// The software SubDevice of entry `i` of `bus` (its process-data layout and object
/// dictionary), identifying itself as `id`, with a distributed clock.
pub fn build_one(bus: &BusConfig, io: &BusIo, i: usize, id: Identity) -> SoftSubDevice {
    let od = dictionary(bus, io, i, &id);
    let pdo = io.pdo(i);
    let mut d = SoftSubDevice::new(id, pdo.outputs.len(), pdo.inputs.len(), od);
    d.enable_dc();
    d
}

/// The software SubDevices of `bus`, in ring order.
pub fn build(bus: &BusConfig, io: &BusIo) -> Vec<SoftSubDevice> {
    identities(bus, io)
        .into_iter()
        .enumerate()
        .map(|(i, id)| build_one(bus, io, i, id))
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

/// A board's wiring or configuration fault, for fault-injection runs: its torque's sign (−1:
/// reversed) and its configured gear ratio over the real one (its loop's motor encoder reads
/// each motion from power-up times this; the joint-side reading it reports stays right).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActuatorFault {
    /// +1, or −1 for a reversed board.
    pub torque_sign: f64,
    /// 1 when right.
    pub ratio: f64,
    /// The torque the motor gives per unit of the torque the board commands and reports (a
    /// wrong torque constant in its parameters); 1 when right.
    pub torque_gain: f64,
}

/// The winding temperature every software board reports (°C): no thermal model, the motor
/// at rest in a warm lab.
pub const WINDING_AT_REST_C: f64 = 30.0;

impl Default for ActuatorFault {
    fn default() -> Self {
        ActuatorFault {
            torque_sign: 1.0,
            ratio: 1.0,
            torque_gain: 1.0,
        }
    }
}

/// The boards' side of a hardware-in-the-loop cycle: the firmware of every software actuator
/// turns its outputs into a torque on the plant's state ([`board_torque`], limits and damping
/// from its downloaded parameters, else the URDF's), and reports the plant back as inputs.
pub struct BoardSide {
    io: BusIo,
    faults: Vec<ActuatorFault>,
    /// Each actuator's state when the boards first ran (where its motor encoder was zeroed).
    zero: Option<Vec<ActuatorState>>,
    map: crate::mapping::ActuationMap,
    effort_idx: Option<u16>,
    damping_idx: Option<u16>,
    limits: Vec<model::JointLimits>,
    act_state: Vec<ActuatorState>,
    tau_act: Vec<f64>,
}

impl BoardSide {
    /// The boards of `bus` on `model`.
    pub fn new(bus: &BusConfig, model: &model::Model) -> Result<Self, crate::bus::BusError> {
        let io = BusIo::new(bus, &model.joint_names)?;
        let map = crate::mapping::ActuationMap::new(bus, model)?;
        let n = map.len();
        Ok(BoardSide {
            faults: vec![ActuatorFault::default(); n],
            zero: None,
            limits: map.limits(model),
            io,
            map,
            effort_idx: param_index(bus, "Limits__Effort__Max"),
            damping_idx: param_index(bus, "Damping__Kd"),
            act_state: vec![ActuatorState::default(); n],
            tau_act: vec![0.0; n],
        })
    }

    /// Gives actuator `a` (ring order of the actuators) the fault `f`.
    pub fn set_fault(&mut self, a: usize, f: ActuatorFault) {
        self.faults[a] = f;
    }

    /// Joint torques (model order) the boards apply given their outputs and the plant's
    /// joint state; boards not in OP apply none.
    pub fn torques(&mut self, ring: &Ring, joints: &crate::JointState, tau: &mut [f64]) {
        self.map.actuator_state(joints, &mut self.act_state);
        let zero = self.zero.get_or_insert_with(|| self.act_state.clone());
        for ((s, z), f) in self.act_state.iter_mut().zip(zero.iter()).zip(&self.faults) {
            // the loop runs on the motor encoder, through the configured ratio
            if f.ratio != 1.0 {
                s.q = z.q + f.ratio * (s.q - z.q);
                s.qd *= f.ratio;
            }
        }
        let mut a = 0;
        for (i, d) in ring.devices.iter().enumerate() {
            if !matches!(self.io.boards[i], Board::Joint(_) | Board::RollingKnee(..)) {
                continue;
            }
            let param = |idx: Option<u16>| idx.and_then(|x| d.od.value(x, 0)).filter(|v| *v > 0.0);
            let effort = param(self.effort_idx).unwrap_or(self.limits[a].effort);
            let damp = param(self.damping_idx).unwrap_or(0.0);
            self.tau_act[a] = if d.state() == crate::esc::al::OP && ring.plugged(i) {
                board_torque(
                    &self.io.actuator_outputs(d.outputs()),
                    &self.act_state[a],
                    effort,
                    damp,
                )
            } else {
                0.0
            } * self.faults[a].torque_sign
                * self.faults[a].torque_gain;
            a += 1;
        }
        self.map.joint_torques(&self.tau_act, tau);
    }

    /// Writes the plant's state into every board's inputs.
    pub fn fill_inputs(
        &mut self,
        ring: &mut Ring,
        joints: &crate::JointState,
        sensors: &crate::io::SensillumInputs,
    ) {
        self.map.actuator_state(joints, &mut self.act_state);
        let mut a = 0;
        for (i, d) in ring.devices.iter_mut().enumerate() {
            match self.io.boards[i] {
                Board::Joint(_) | Board::RollingKnee(..) => {
                    let enabled = self.io.actuator_outputs(d.outputs()).control_word & CW_ENABLE;
                    let v = crate::io::ActuatorInputs {
                        status_word: enabled,
                        fault_bits: 0,
                        state: self.act_state[a],
                        motor_current: 0.0,
                        temperature: WINDING_AT_REST_C,
                    };
                    self.io.put_actuator_inputs(d.inputs_mut(), &v);
                    a += 1;
                }
                Board::Sensillum => self.io.put_sensillum_inputs(d.inputs_mut(), sensors),
                Board::Medulla => {
                    let m = crate::io::MedullaInputs {
                        status_word: 1,
                        estop: false,
                        bus_voltage: 48.0,
                    };
                    self.io.put_medulla_inputs(d.inputs_mut(), &m)
                }
            }
        }
    }
}

/// Loopback firmware for bring-up rehearsals and tests: each actuator reports its set points
/// back (q ← q*, q̇ ← q̇*, τ ← τ_ff, current ← kp, temperature ← kd, status ← mode, faults ←
/// control word); the Sensillum counts cycles in its force, gyro and accelerometer fields.
pub fn loopback(io: BusIo) -> crate::transport::Firmware {
    let mut n = 0u32;
    Box::new(move |ring: &mut Ring| {
        n += 1;
        for (i, d) in ring.devices.iter_mut().enumerate() {
            match io.boards[i] {
                Board::Joint(_) | Board::RollingKnee(..) => {
                    let o = io.actuator_outputs(d.outputs());
                    let v = crate::io::ActuatorInputs {
                        status_word: o.mode as u16,
                        fault_bits: o.control_word,
                        state: ActuatorState {
                            q: o.cmd.q,
                            qd: o.cmd.qd,
                            tau: o.cmd.tau,
                        },
                        motor_current: o.cmd.kp,
                        temperature: o.cmd.kd,
                    };
                    io.put_actuator_inputs(d.inputs_mut(), &v);
                }
                Board::Sensillum => {
                    let x = n as f64;
                    let v = crate::io::SensillumInputs {
                        status_word: (n % 65536) as u16,
                        force_z: [x, -x],
                        imu_quat: [1.0, x, 0.5, -0.5],
                        imu_gyro: [x, 2.0 * x, 3.0 * x],
                        imu_accel: [0.0, 0.0, x],
                    };
                    io.put_sensillum_inputs(d.inputs_mut(), &v);
                }
                Board::Medulla => {}
            }
        }
    })
}
