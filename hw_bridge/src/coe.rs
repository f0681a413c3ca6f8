//! CANopen over EtherCAT for the software SubDevice: an object dictionary and an SDO server for
//! expedited and normal (≤ 4 byte) transfers (ETG1000.6 §5.6.2; mailbox header ETG1000.4
//! §5.6.1). Enough for ethercrab's PDO-assignment reads (0x1C1n, 0x16xx/0x1Axx) and the
//! firmware-parameter downloads of the bring-up.

use std::collections::BTreeMap;

/// Type of an object dictionary entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjType {
    /// UNSIGNED8.
    U8,
    /// UNSIGNED16.
    U16,
    /// UNSIGNED32.
    U32,
    /// INTEGER32.
    I32,
    /// REAL32.
    F32,
}

impl ObjType {
    /// Size in bytes.
    pub fn bytes(self) -> usize {
        match self {
            ObjType::U8 => 1,
            ObjType::U16 => 2,
            _ => 4,
        }
    }
}

/// One entry (index, sub-index).
#[derive(Debug, Clone)]
pub struct Entry {
    /// Type.
    pub ty: ObjType,
    /// Little-endian value, `ty.bytes()` long.
    pub value: [u8; 4],
    /// Writable by SDO download.
    pub writable: bool,
    /// Writable only in PRE-OP (PDO assignment and mapping, ETG1000.6 §5.6.7.4).
    pub preop_only: bool,
}

/// SDO abort codes used here (ETG1000.6 Table 41).
pub mod abort {
    /// Client/server command specifier not valid or unknown.
    pub const COMMAND: u32 = 0x0504_0001;
    /// Attempt to write a read-only object.
    pub const READ_ONLY: u32 = 0x0601_0002;
    /// Object does not exist in the object dictionary.
    pub const NO_OBJECT: u32 = 0x0602_0000;
    /// Data type does not match, length of service parameter does not match.
    pub const LENGTH: u32 = 0x0607_0010;
    /// Data cannot be transferred because of the present device state.
    pub const STATE: u32 = 0x0800_0022;
}

/// The object dictionary.
#[derive(Debug, Clone, Default)]
pub struct ObjectDictionary {
    entries: BTreeMap<(u16, u8), Entry>,
}

impl ObjectDictionary {
    /// Adds (or replaces) an entry holding `v`.
    pub fn insert(&mut self, index: u16, sub: u8, ty: ObjType, v: f64, writable: bool) {
        let mut e = Entry {
            ty,
            value: [0; 4],
            writable,
            preop_only: false,
        };
        encode(&mut e, v);
        self.entries.insert((index, sub), e);
    }

    /// Marks an entry writable in PRE-OP only.
    pub fn preop_only(&mut self, index: u16, sub: u8) {
        if let Some(e) = self.entries.get_mut(&(index, sub)) {
            e.preop_only = true;
        }
    }

    /// The entry, if present.
    pub fn get(&self, index: u16, sub: u8) -> Option<&Entry> {
        self.entries.get(&(index, sub))
    }

    /// Value of an entry as a number.
    pub fn value(&self, index: u16, sub: u8) -> Option<f64> {
        self.get(index, sub).map(decode)
    }

    /// Sets an entry's value from the device side (e.g. mirrored process data).
    pub fn set(&mut self, index: u16, sub: u8, v: f64) {
        if let Some(e) = self.entries.get_mut(&(index, sub)) {
            encode(e, v);
        }
    }

    /// Serves one mailbox request (`req`, the whole SM0 buffer) in AL state `preop` or later;
    /// writes the reply into `resp` (the SM1 buffer) and returns whether there is one.
    pub fn serve(&mut self, req: &[u8], resp: &mut [u8], in_preop: bool) -> bool {
        if req.len() < 16 || req[5] & 0x0F != 0x03 || req[7] >> 4 != 0x02 {
            return false; // not a CoE SDO request: no reply
        }
        let counter = req[5] & 0x70;
        let cmd = req[8];
        let index = u16::from_le_bytes([req[9], req[10]]);
        let sub = req[11];
        resp.fill(0);
        resp[0..2].copy_from_slice(&10u16.to_le_bytes());
        resp[5] = 0x03 | counter;
        resp[7] = 0x03 << 4; // SDO response
        resp[9..11].copy_from_slice(&index.to_le_bytes());
        resp[11] = sub;
        let result = match cmd >> 5 {
            2 if cmd & 0x10 == 0 => self.upload(index, sub, resp),
            1 if cmd & 0x10 == 0 => {
                let (n, data) = if cmd & 0x02 != 0 {
                    let n = if cmd & 0x01 != 0 {
                        4 - ((cmd >> 2) & 3) as usize
                    } else {
                        4
                    };
                    (n, &req[12..16])
                } else {
                    let n = u32::from_le_bytes([req[12], req[13], req[14], req[15]]) as usize;
                    (n, req.get(16..16 + n.min(4)).unwrap_or(&[]))
                };
                self.download(index, sub, n, data, in_preop).map(|_| {
                    resp[8] = 0x60;
                })
            }
            _ => Err(abort::COMMAND),
        };
        if let Err(code) = result {
            resp[8] = 0x80;
            resp[12..16].copy_from_slice(&code.to_le_bytes());
        }
        true
    }

    fn upload(&self, index: u16, sub: u8, resp: &mut [u8]) -> Result<(), u32> {
        let e = self.get(index, sub).ok_or(abort::NO_OBJECT)?;
        let n = e.ty.bytes();
        resp[8] = 0x40 | 0x02 | 0x01 | (((4 - n) as u8) << 2);
        resp[12..12 + n].copy_from_slice(&e.value[..n]);
        Ok(())
    }

    fn download(
        &mut self,
        index: u16,
        sub: u8,
        n: usize,
        data: &[u8],
        in_preop: bool,
    ) -> Result<(), u32> {
        let e = self
            .entries
            .get_mut(&(index, sub))
            .ok_or(abort::NO_OBJECT)?;
        if !e.writable {
            return Err(abort::READ_ONLY);
        }
        if e.preop_only && !in_preop {
            return Err(abort::STATE);
        }
        if n != e.ty.bytes() || data.len() < n {
            return Err(abort::LENGTH);
        }
        e.value = [0; 4];
        e.value[..n].copy_from_slice(&data[..n]);
        Ok(())
    }
}

fn encode(e: &mut Entry, v: f64) {
    e.value = match e.ty {
        ObjType::U8 => [v as u8, 0, 0, 0],
        ObjType::U16 => {
            let [a, b] = (v as u16).to_le_bytes();
            [a, b, 0, 0]
        }
        ObjType::U32 => (v as u32).to_le_bytes(),
        ObjType::I32 => (v as i32).to_le_bytes(),
        ObjType::F32 => (v as f32).to_le_bytes(),
    };
}

fn decode(e: &Entry) -> f64 {
    let v = e.value;
    match e.ty {
        ObjType::U8 => v[0] as f64,
        ObjType::U16 => u16::from_le_bytes([v[0], v[1]]) as f64,
        ObjType::U32 => u32::from_le_bytes(v) as f64,
        ObjType::I32 => i32::from_le_bytes(v) as f64,
        ObjType::F32 => f32::from_le_bytes(v) as f64,
    }
}
