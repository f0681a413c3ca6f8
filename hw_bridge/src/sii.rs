//! The SubDevice Information Interface (SII) EEPROM image of a software SubDevice, laid out as
//! ETG2010 (SII specification) §2: the fixed words 0x00–0x3F (identity, default mailboxes,
//! protocols) followed by categories (strings 10, general 30, FMMU 40, SyncManager 41, end).

/// Physical address and size of the mailbox the master writes (SM0).
pub const MBX_OUT: (u16, u16) = (0x1000, 128);
/// Physical address and size of the mailbox the master reads (SM1).
pub const MBX_IN: (u16, u16) = (0x1080, 128);
/// Physical address of the outputs buffer (SM2).
pub const PD_OUT: u16 = 0x1100;
/// Physical address of the inputs buffer (SM3).
pub const PD_IN: u16 = 0x1200;

/// Identity object contents (CoE 0x1018, SII words 0x08–0x0F).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Identity {
    /// Vendor ID.
    pub vendor: u32,
    /// Product code.
    pub product: u32,
    /// Revision number.
    pub revision: u32,
    /// Serial number.
    pub serial: u32,
    /// Short name (the board name: `L_Hip_IE`, …).
    pub name: String,
    /// Long description.
    pub description: String,
}

fn category(out: &mut Vec<u8>, ty: u16, mut data: Vec<u8>) {
    if data.len() % 2 == 1 {
        data.push(0);
    }
    out.extend_from_slice(&ty.to_le_bytes());
    out.extend_from_slice(&((data.len() / 2) as u16).to_le_bytes());
    out.extend_from_slice(&data);
}

/// SyncManager category entry (ETG2010 Table 8): start, length, control, status, enable, type.
fn sm(start: u16, len: u16, control: u8, ty: u8) -> [u8; 8] {
    let [s0, s1] = start.to_le_bytes();
    let [l0, l1] = len.to_le_bytes();
    [s0, s1, l0, l1, control, 0, 0x01, ty]
}

/// The EEPROM image (bytes; the SII is word-addressed) of a SubDevice with CoE mailboxes and
/// `out_len` / `in_len` bytes of process data.
pub fn image(id: &Identity, out_len: u16, in_len: u16) -> Vec<u8> {
    let mut w = vec![0u8; 0x80];
    let put32 = |w: &mut Vec<u8>, word: usize, v: u32| {
        w[word * 2..word * 2 + 4].copy_from_slice(&v.to_le_bytes())
    };
    let put16 = |w: &mut Vec<u8>, word: usize, v: u16| {
        w[word * 2..word * 2 + 2].copy_from_slice(&v.to_le_bytes())
    };
    put32(&mut w, 0x08, id.vendor);
    put32(&mut w, 0x0A, id.product);
    put32(&mut w, 0x0C, id.revision);
    put32(&mut w, 0x0E, id.serial);
    put16(&mut w, 0x18, MBX_OUT.0);
    put16(&mut w, 0x19, MBX_OUT.1);
    put16(&mut w, 0x1A, MBX_IN.0);
    put16(&mut w, 0x1B, MBX_IN.1);
    put16(&mut w, 0x1C, 0x0004); // CoE
    put16(&mut w, 0x3E, 0x0007); // 8 kbit − 1 (ETG2010: size in kbit minus one)
    put16(&mut w, 0x3F, 0x0001);
    // strings: 1 = name, 2 = description, 3 = group
    let mut s = vec![3u8];
    for t in [&id.name, &id.description, &"DRACO3".to_string()] {
        s.push(t.len() as u8);
        s.extend_from_slice(t.as_bytes());
    }
    category(&mut w, 10, s);
    // general (ETG2010 Table 5): group 3, image 0, order 1, name 1; CoE: SDO + PDO assign
    let mut g = vec![0u8; 32];
    g[0] = 3;
    g[2] = 1;
    g[3] = 1;
    g[5] = 0x01 | 0x04;
    g[14] = 0x0F; // ports 0 and 1: MII
    category(&mut w, 30, g);
    category(&mut w, 40, vec![0x01, 0x02]); // FMMU0 outputs, FMMU1 inputs
    let mut sms = Vec::new();
    sms.extend_from_slice(&sm(MBX_OUT.0, MBX_OUT.1, 0x26, 1));
    sms.extend_from_slice(&sm(MBX_IN.0, MBX_IN.1, 0x22, 2));
    sms.extend_from_slice(&sm(PD_OUT, out_len, 0x64, 3));
    sms.extend_from_slice(&sm(PD_IN, in_len, 0x20, 4));
    category(&mut w, 41, sms);
    w.extend_from_slice(&0xFFFFu16.to_le_bytes());
    w.resize(1024, 0xFF);
    w
}
