//! A software EtherCAT SubDevice at register level (ETG1000.4 §6 ESC memory, §6.4 AL state
//! machine; SII access ETG1000.4 §6.4.4; SyncManagers §6.7, FMMUs §6.6): what the master sees
//! of one board, for tests and hardware-in-the-loop. The "application" side (firmware) reads
//! the outputs buffer and fills the inputs buffer through [`SoftSubDevice::outputs`] and
//! [`SoftSubDevice::inputs_mut`].

use crate::coe::ObjectDictionary;
use crate::sii::{self, Identity};

/// AL states (ETG1000.6 §6.4.1).
pub mod al {
    /// INIT.
    pub const INIT: u8 = 1;
    /// PRE-OP.
    pub const PREOP: u8 = 2;
    /// BOOT.
    pub const BOOT: u8 = 3;
    /// SAFE-OP.
    pub const SAFEOP: u8 = 4;
    /// OP.
    pub const OP: u8 = 8;
}

/// AL status codes used here (ETG1000.6 Table 11).
pub mod al_code {
    /// Invalid requested state change.
    pub const INVALID_CHANGE: u16 = 0x0011;
    /// Bootstrap not supported.
    pub const NO_BOOT: u16 = 0x0013;
    /// Invalid mailbox configuration (PRE-OP).
    pub const MAILBOX_CONFIG: u16 = 0x0016;
    /// Invalid output configuration.
    pub const OUTPUT_CONFIG: u16 = 0x001D;
    /// Invalid input configuration.
    pub const INPUT_CONFIG: u16 = 0x001E;
}

const AL_CONTROL: usize = 0x0120;
const AL_STATUS: usize = 0x0130;
const AL_CODE: usize = 0x0134;
const SII_CONTROL: usize = 0x0502;
const SII_IDLE: u16 = 0x00C0; // 8-byte reads, 2-byte addresses
const FMMU: usize = 0x0600;
const DC_PORT_TIMES: usize = 0x0900;
const DC_SYSTEM_TIME: usize = 0x0910;
const DC_RECEIVE_TIME: usize = 0x0918;
const DC_OFFSET: usize = 0x0920;
const DC_DELAY: usize = 0x0928;
const DC_DIFFERENCE: usize = 0x092C;

/// Wall time since the process-wide epoch of every software SubDevice's local clock [ns].
pub(crate) fn epoch_ns() -> u64 {
    static E: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    E.get_or_init(std::time::Instant::now).elapsed().as_nanos() as u64
}
const SM: usize = 0x0800;

/// Registers the master cannot write (ESC information, DL status, AL status).
fn read_only(a: usize) -> bool {
    a < 0x0010
        || (0x0110..0x0112).contains(&a)
        || (AL_STATUS..0x0140).contains(&a)
        || ((SM..SM + 16 * 8).contains(&a) && (a - SM) % 8 == 5)
}

/// One software SubDevice.
pub struct SoftSubDevice {
    mem: Vec<u8>,
    sii: Vec<u8>,
    /// Its CoE object dictionary.
    pub od: ObjectDictionary,
    out_len: usize,
    in_len: usize,
    identity: Identity,
    dc: bool,
    /// Local clock at the epoch [ns] (each board's clock starts elsewhere).
    clock_base: u64,
    /// Time a frame takes to come back from the SubDevices after this one [ns].
    downstream_ns: u64,
    /// When the frame being processed reached this SubDevice (since the epoch) [ns]: an ESC
    /// latches and compares times at the frame's arrival, however long software takes over it.
    arrival_ns: u64,
}

impl SoftSubDevice {
    /// A SubDevice in INIT with `out_len` / `in_len` bytes of process data; `last` says whether
    /// port 1 is open (end of the line).
    pub fn new(identity: Identity, out_len: usize, in_len: usize, od: ObjectDictionary) -> Self {
        let mut mem = vec![0u8; 0x10000];
        mem[0x0000] = 0x11; // type
        mem[0x0001] = 0x01; // revision
        mem[0x0004] = 8; // FMMUs
        mem[0x0005] = 8; // SyncManagers
        mem[0x0006] = 8; // RAM [KiB]
        mem[0x0007] = 0x0F; // ports 0 and 1: MII
        mem[0x0008] = 0x01; // FMMU bit operations; no DC
        let sii = sii::image(&identity, out_len as u16, in_len as u16);
        let mut d = SoftSubDevice {
            mem,
            sii,
            od,
            out_len,
            in_len,
            clock_base: 1_000_000_000 * (3 + identity.serial as u64 % 17),
            identity,
            dc: false,
            downstream_ns: 0,
            arrival_ns: 0,
        };
        d.set_u16(SII_CONTROL, SII_IDLE);
        d.set_links(true);
        d.set_state(al::INIT, None);
        d
    }

    /// Gives the SubDevice a distributed clock (ETG1000.4 §9: 64-bit local time, port receive
    /// times latched by a write to 0x0900, system-time offset 0x0920 and delay 0x0928, and
    /// the time-control loop on writes of 0x0910, settled at once here).
    pub fn enable_dc(&mut self) {
        self.dc = true;
        self.mem[0x0008] |= 0x0C;
    }

    /// Sets how long a frame takes to return from the SubDevices after this one.
    pub fn set_downstream_delay(&mut self, ns: u64) {
        self.downstream_ns = ns;
    }

    /// Marks the arrival of a frame at `t_ns` since the epoch ([`Ring`](crate::ring::Ring)
    /// calls this for each frame, with the hops before this SubDevice included).
    pub fn set_arrival(&mut self, t_ns: u64) {
        self.arrival_ns = t_ns;
    }

    /// The local clock at the current frame's arrival.
    fn local_ns(&self) -> u64 {
        self.clock_base + self.arrival_ns
    }

    fn u64_at(&self, a: usize) -> u64 {
        u64::from_le_bytes(self.mem[a..a + 8].try_into().unwrap())
    }

    fn system_ns(&self) -> u64 {
        self.system_time_at(self.arrival_ns)
    }

    /// Its identity (SII and CoE 0x1018).
    pub fn identity(&self) -> &Identity {
        &self.identity
    }

    /// DL status: link on port 0, and on port 1 unless it is the end of the line.
    pub fn set_links(&mut self, last: bool) {
        let v: u16 = if last { 0x0613 } else { 0x0A33 };
        self.set_u16(0x0110, v);
    }

    fn u16_at(&self, a: usize) -> u16 {
        u16::from_le_bytes([self.mem[a], self.mem[a + 1]])
    }

    fn set_u16(&mut self, a: usize, v: u16) {
        self.mem[a..a + 2].copy_from_slice(&v.to_le_bytes());
    }

    /// Configured station address (register 0x0010).
    pub fn station_address(&self) -> u16 {
        self.u16_at(0x0010)
    }

    /// Station alias (register 0x0012).
    pub fn alias(&self) -> u16 {
        self.u16_at(0x0012)
    }

    /// Current AL state (`al::*`).
    pub fn state(&self) -> u8 {
        self.mem[AL_STATUS] & 0x0F
    }

    /// `len` bytes of ESC memory at `addr`, without side effects (diagnostics).
    pub fn peek(&self, addr: u16, len: usize) -> &[u8] {
        &self.mem[addr as usize..addr as usize + len]
    }

    /// AL status code (register 0x0134; 0 without an error).
    pub fn al_status_code(&self) -> u16 {
        self.u16_at(AL_CODE)
    }

    fn set_state(&mut self, s: u8, error: Option<u16>) {
        let err = error.is_some() as u8;
        self.mem[AL_STATUS] = s | (err << 4);
        self.set_u16(AL_CODE, error.unwrap_or(0));
    }

    /// The outputs buffer (SM2), as the firmware sees it.
    pub fn outputs(&self) -> &[u8] {
        let a = sii::PD_OUT as usize;
        &self.mem[a..a + self.out_len]
    }

    /// The inputs buffer (SM3), for the firmware to fill.
    pub fn inputs_mut(&mut self) -> &mut [u8] {
        let a = sii::PD_IN as usize;
        &mut self.mem[a..a + self.in_len]
    }

    /// SyncManager `n`: (physical start, length, enabled).
    fn sm(&self, n: usize) -> (usize, usize, bool) {
        let b = SM + 8 * n;
        (
            self.u16_at(b) as usize,
            self.u16_at(b + 2) as usize,
            self.mem[b + 6] & 1 != 0,
        )
    }

    /// Physical read with side effects (a read of the last byte of a full read-mailbox empties
    /// it). Returns true (an ESC always answers a register read).
    pub fn read(&mut self, ado: u16, out: &mut [u8]) -> bool {
        let a = ado as usize;
        let end = (a + out.len()).min(self.mem.len());
        if self.dc && a < DC_SYSTEM_TIME + 8 && end > DC_SYSTEM_TIME {
            let t = self.system_ns();
            self.mem[DC_SYSTEM_TIME..DC_SYSTEM_TIME + 8].copy_from_slice(&t.to_le_bytes());
        }
        out[..end - a].copy_from_slice(&self.mem[a..end]);
        let (start, len, en) = self.sm(1);
        if en && len > 0 && a < start + len && end >= start + len {
            self.mem[SM + 8 + 5] &= !0x08;
        }
        true
    }

    /// Physical write with side effects: AL control, SII commands, mailbox receipt.
    pub fn write(&mut self, ado: u16, data: &[u8]) -> bool {
        let a = ado as usize;
        let end = (a + data.len()).min(self.mem.len());
        for (i, b) in data[..end - a].iter().enumerate() {
            if !read_only(a + i) {
                self.mem[a + i] = *b;
            }
        }
        let covers = |r: usize| a <= r && r < end;
        if self.dc && covers(DC_PORT_TIMES) {
            self.latch_receive_times();
        }
        if self.dc && covers(DC_SYSTEM_TIME) && end >= DC_SYSTEM_TIME + 4 {
            self.time_control(end - DC_SYSTEM_TIME);
        }
        if covers(AL_CONTROL) {
            self.al_control();
        }
        if covers(SII_CONTROL) || covers(SII_CONTROL + 1) {
            self.sii_command();
        }
        let (start, len, en) = self.sm(0);
        if en && len > 0 && a < start + len && end >= start + len {
            self.mailbox();
        }
        true
    }

    /// A write of 0x0900 latches the local time of the frame at each port: port 0 now, port 1
    /// when it comes back from downstream (open ports keep 0).
    fn latch_receive_times(&mut self) {
        let t = self.local_ns();
        let last = self.u16_at(0x0110) & 0x0020 == 0;
        self.mem[DC_PORT_TIMES..DC_PORT_TIMES + 4].copy_from_slice(&(t as u32).to_le_bytes());
        let p1 = if last {
            0
        } else {
            (t + self.downstream_ns) as u32
        };
        self.mem[DC_PORT_TIMES + 4..DC_PORT_TIMES + 8].copy_from_slice(&p1.to_le_bytes());
        self.mem[DC_RECEIVE_TIME..DC_RECEIVE_TIME + 8].copy_from_slice(&t.to_le_bytes());
    }

    /// A write of the system time (`len` bytes of 0x0910, e.g. FRMW from the reference clock):
    /// the difference to this clock (plus the propagation delay) is recorded in 0x092C and the
    /// offset corrected by it.
    fn time_control(&mut self, len: usize) {
        let own = self.system_ns();
        let mut w = [0u8; 8];
        w[..len.min(8)].copy_from_slice(&self.mem[DC_SYSTEM_TIME..DC_SYSTEM_TIME + len.min(8)]);
        let mut written = u64::from_le_bytes(w);
        if len < 8 {
            written |= own & !0xFFFF_FFFF; // 32-bit write: the upper half is this clock's
        }
        let delay = u32::from_le_bytes(self.mem[DC_DELAY..DC_DELAY + 4].try_into().unwrap());
        let diff = written.wrapping_add(delay as u64).wrapping_sub(own) as i64;
        let mag = diff.unsigned_abs().min(0x7FFF_FFFF) as u32 | ((diff < 0) as u32) << 31;
        self.mem[DC_DIFFERENCE..DC_DIFFERENCE + 4].copy_from_slice(&mag.to_le_bytes());
        let off = self.u64_at(DC_OFFSET).wrapping_add(diff as u64);
        self.mem[DC_OFFSET..DC_OFFSET + 8].copy_from_slice(&off.to_le_bytes());
    }

    /// System-time difference register (0x092C) as a signed number of ns.
    pub fn dc_difference_ns(&self) -> i64 {
        let v = u32::from_le_bytes(
            self.mem[DC_DIFFERENCE..DC_DIFFERENCE + 4]
                .try_into()
                .unwrap(),
        );
        let m = (v & 0x7FFF_FFFF) as i64;
        if v >> 31 == 1 {
            -m
        } else {
            m
        }
    }

    /// The SubDevice's system time [ns] (local clock plus offset) at `t_ns` since the epoch.
    pub fn system_time_at(&self, t_ns: u64) -> u64 {
        (self.clock_base + t_ns).wrapping_add(self.u64_at(DC_OFFSET))
    }

    fn al_control(&mut self) {
        let ctl = self.u16_at(AL_CONTROL);
        let (req, ack) = ((ctl & 0x0F) as u8, ctl & 0x10 != 0);
        let cur = self.state();
        let in_error = self.mem[AL_STATUS] & 0x10 != 0;
        if in_error && !ack && req != al::INIT {
            return; // an error must be acknowledged first
        }
        let next = match (cur, req) {
            (_, al::INIT) => Ok(al::INIT),
            (_, al::BOOT) => Err(al_code::NO_BOOT),
            (al::INIT, al::PREOP) => {
                let (m0, m1) = (self.sm(0), self.sm(1));
                if m0.2 && m1.2 && m0.1 > 0 && m1.1 > 0 {
                    Ok(al::PREOP)
                } else {
                    Err(al_code::MAILBOX_CONFIG)
                }
            }
            (al::PREOP | al::SAFEOP | al::OP, al::PREOP) => Ok(al::PREOP),
            (al::PREOP | al::SAFEOP | al::OP, al::SAFEOP) => self.check_pd(),
            (al::SAFEOP | al::OP, al::OP) => Ok(al::OP),
            _ => Err(al_code::INVALID_CHANGE),
        };
        match next {
            Ok(s) => self.set_state(s, None),
            // ETG1000.6 §6.4.1.4: a refused transition leaves the device where it was, with
            // the error flag and code set
            Err(code) => self.set_state(cur, Some(code)),
        }
    }

    /// The process-data SyncManagers must match this device's layout to leave PRE-OP.
    fn check_pd(&self) -> Result<u8, u16> {
        let (o, i) = (self.sm(2), self.sm(3));
        let ok = |sm: (usize, usize, bool), len: usize, addr: u16| {
            (len == 0 && !sm.2) || (sm.2 && sm.1 == len && sm.0 == addr as usize)
        };
        if !ok(o, self.out_len, sii::PD_OUT) {
            Err(al_code::OUTPUT_CONFIG)
        } else if !ok(i, self.in_len, sii::PD_IN) {
            Err(al_code::INPUT_CONFIG)
        } else {
            Ok(al::SAFEOP)
        }
    }

    fn sii_command(&mut self) {
        let ctl = self.u16_at(SII_CONTROL);
        let word = u32::from_le_bytes(self.mem[0x0504..0x0508].try_into().unwrap()) as usize;
        let mut err = 0u16;
        if ctl & 0x0100 != 0 {
            for k in 0..8 {
                self.mem[0x0508 + k] = *self.sii.get(word * 2 + k).unwrap_or(&0xFF);
            }
        } else if ctl & 0x0200 != 0 {
            if ctl & 0x0001 != 0 && word * 2 + 2 <= self.sii.len() {
                self.sii[word * 2] = self.mem[0x0508];
                self.sii[word * 2 + 1] = self.mem[0x0509];
            } else {
                err = 0x2000; // command error
            }
        }
        self.set_u16(SII_CONTROL, SII_IDLE | err);
    }

    fn mailbox(&mut self) {
        let (s0, l0, _) = self.sm(0);
        let (s1, l1, en1) = self.sm(1);
        if !en1 || self.mem[SM + 8 + 5] & 0x08 != 0 || s1 + l1 > self.mem.len() {
            return;
        }
        let req = self.mem[s0..s0 + l0].to_vec();
        let in_preop = self.state() == al::PREOP;
        let mut resp = vec![0u8; l1];
        if self.od.serve(&req, &mut resp, in_preop) {
            self.mem[s1..s1 + l1].copy_from_slice(&resp);
            self.mem[SM + 8 + 5] |= 0x08;
        }
    }

    /// FMMU `n`: (logical start, length, physical start, read, write, enabled).
    fn fmmu(&self, n: usize) -> (u32, usize, usize, bool, bool, bool) {
        let b = FMMU + 16 * n;
        let m = &self.mem;
        (
            u32::from_le_bytes(m[b..b + 4].try_into().unwrap()),
            self.u16_at(b + 4) as usize,
            self.u16_at(b + 8) as usize,
            m[b + 11] & 1 != 0,
            m[b + 11] & 2 != 0,
            m[b + 12] & 1 != 0,
        )
    }

    /// Overlap of `[laddr, laddr + len)` with FMMU `n`: (offset in data, physical start, bytes).
    fn overlap(&self, n: usize, laddr: u32, len: usize) -> Option<(usize, usize, usize)> {
        let (ls, fl, ps, ..) = self.fmmu(n);
        let (a0, a1) = (laddr as u64, laddr as u64 + len as u64);
        let (f0, f1) = (ls as u64, ls as u64 + fl as u64);
        let (lo, hi) = (a0.max(f0), a1.min(f1));
        (lo < hi).then(|| {
            (
                (lo - a0) as usize,
                ps + (lo - f0) as usize,
                (hi - lo) as usize,
            )
        })
    }

    /// The write half of LWR/LRW: data → outputs through write FMMUs (SAFE-OP and OP).
    pub fn logical_write(&mut self, laddr: u32, data: &[u8]) -> bool {
        if self.state() < al::SAFEOP {
            return false;
        }
        let mut hit = false;
        for n in 0..8 {
            let f = self.fmmu(n);
            if !(f.5 && f.4) {
                continue;
            }
            if let Some((d, p, k)) = self.overlap(n, laddr, data.len()) {
                self.mem[p..p + k].copy_from_slice(&data[d..d + k]);
                hit = true;
            }
        }
        hit
    }

    /// The read half of LRD/LRW: inputs → data through read FMMUs (SAFE-OP and OP).
    pub fn logical_read(&mut self, laddr: u32, data: &mut [u8]) -> bool {
        if self.state() < al::SAFEOP {
            return false;
        }
        let mut hit = false;
        for n in 0..8 {
            let f = self.fmmu(n);
            if !(f.5 && f.3) {
                continue;
            }
            if let Some((d, p, k)) = self.overlap(n, laddr, data.len()) {
                data[d..d + k].copy_from_slice(&self.mem[p..p + k]);
                hit = true;
            }
        }
        hit
    }
}
