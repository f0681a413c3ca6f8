//! A line of software SubDevices processing EtherCAT frames as the wire does (ETG1000.4 §5.4
//! datagram commands and working-counter rules): every datagram passes every SubDevice in
//! order; auto-increment addresses count up on the way; the reply leaves with the locally
//! administered bit set in the source MAC (as real ESCs do, and as ethercrab expects).
//!
//! Logical datagrams are processed in two halves around the firmware hook: all SubDevices take
//! their outputs first, the hook runs (the firmware reacts within the frame), then they put
//! their inputs. A SubDevice can be unplugged: it then passes frames through untouched, as if
//! its neighbours had closed the ring around it.

use crate::esc::SoftSubDevice;

/// EtherType of EtherCAT frames.
pub const ETHERTYPE: u16 = 0x88A4;
const ETH_HDR: usize = 14;
const DG_HDR: usize = 10;
/// One hop of the line (cable plus the ESC's forwarding) [ns], for the DC receive times.
pub const HOP_NS: u64 = 150;

/// EtherCAT command codes (ETG1000.4 Table 13).
mod cmd {
    pub const APRD: u8 = 1;
    pub const APWR: u8 = 2;
    pub const APRW: u8 = 3;
    pub const FPRD: u8 = 4;
    pub const FPWR: u8 = 5;
    pub const FPRW: u8 = 6;
    pub const BRD: u8 = 7;
    pub const BWR: u8 = 8;
    pub const BRW: u8 = 9;
    pub const LRD: u8 = 10;
    pub const LWR: u8 = 11;
    pub const LRW: u8 = 12;
    pub const ARMW: u8 = 13;
    pub const FRMW: u8 = 14;
}

/// Counters of what the ring has seen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RingStats {
    /// Frames processed.
    pub frames: u64,
    /// Frames dropped as malformed (not EtherCAT, truncated datagrams).
    pub malformed: u64,
    /// Frames that carried process data (LRD/LWR/LRW).
    pub cyclic: u64,
}

/// The line of SubDevices.
pub struct Ring {
    /// The SubDevices in ring order.
    pub devices: Vec<SoftSubDevice>,
    plugged: Vec<bool>,
    /// Counters.
    pub stats: RingStats,
}

/// One datagram's place in the frame.
#[derive(Clone, Copy)]
struct Datagram {
    cmd: u8,
    start: usize,
    len: usize,
}

impl Ring {
    /// A ring of `devices`, all plugged in.
    pub fn new(mut devices: Vec<SoftSubDevice>) -> Self {
        let n = devices.len();
        for (i, d) in devices.iter_mut().enumerate() {
            d.set_links(i + 1 == n);
            d.set_downstream_delay(2 * HOP_NS * (n - 1 - i) as u64);
        }
        Ring {
            plugged: vec![true; n],
            devices,
            stats: RingStats::default(),
        }
    }

    /// Unplugs (false) or re-plugs (true) SubDevice `i`.
    pub fn set_plugged(&mut self, i: usize, on: bool) {
        self.plugged[i] = on;
        let last = self.plugged.iter().rposition(|p| *p);
        for (k, d) in self.devices.iter_mut().enumerate() {
            d.set_links(Some(k) == last);
        }
    }

    /// Every SubDevice's system time at one instant [ns], in ring order (the spread is what
    /// distributed-clock alignment leaves).
    pub fn system_times_ns(&self) -> Vec<u64> {
        let t = crate::esc::epoch_ns();
        self.devices.iter().map(|d| d.system_time_at(t)).collect()
    }

    /// Whether SubDevice `i` is on the ring.
    pub fn plugged(&self, i: usize) -> bool {
        self.plugged[i]
    }

    fn parse(frame: &[u8]) -> Option<Vec<Datagram>> {
        if frame.len() < ETH_HDR + 2 || u16::from_be_bytes([frame[12], frame[13]]) != ETHERTYPE {
            return None;
        }
        let hdr = u16::from_le_bytes([frame[14], frame[15]]);
        if hdr >> 12 != 1 {
            return None;
        }
        let end = (ETH_HDR + 2 + (hdr & 0x07FF) as usize).min(frame.len());
        let mut out = Vec::with_capacity(4);
        let mut p = ETH_HDR + 2;
        loop {
            if p + DG_HDR + 2 > end {
                return None;
            }
            let lf = u16::from_le_bytes([frame[p + 6], frame[p + 7]]);
            let len = (lf & 0x07FF) as usize;
            if p + DG_HDR + len + 2 > end {
                return None;
            }
            out.push(Datagram {
                cmd: frame[p],
                start: p,
                len,
            });
            p += DG_HDR + len + 2;
            if lf & 0x8000 == 0 {
                return Some(out);
            }
        }
    }

    /// Processes one Ethernet frame in place, calling `firmware(ring)` between the output and
    /// input halves of its process data. Returns false (and leaves it) if it is not a valid
    /// EtherCAT frame.
    pub fn process(&mut self, frame: &mut [u8], firmware: &mut dyn FnMut(&mut Ring)) -> bool {
        let Some(dgs) = Self::parse(frame) else {
            self.stats.malformed += 1;
            return false;
        };
        self.stats.frames += 1;
        let t0 = crate::esc::epoch_ns();
        for (i, d) in self.devices.iter_mut().enumerate() {
            d.set_arrival(t0 + HOP_NS * i as u64);
        }
        let logical = |c: u8| matches!(c, cmd::LRD | cmd::LWR | cmd::LRW);
        let cyclic = dgs.iter().any(|d| logical(d.cmd));
        for i in 0..self.devices.len() {
            if self.plugged[i] {
                for d in &dgs {
                    self.datagram(i, frame, *d, true);
                }
            }
        }
        if cyclic {
            self.stats.cyclic += 1;
            firmware(self);
            for i in 0..self.devices.len() {
                if self.plugged[i] {
                    for d in dgs.iter().filter(|d| logical(d.cmd)) {
                        self.datagram(i, frame, *d, false);
                    }
                }
            }
        }
        frame[6] |= 0x02; // reply: locally administered source MAC
        true
    }

    /// Datagram `d` through device `i`. `first`: the physical commands and the output half of
    /// logical ones; otherwise the input half of logical ones.
    fn datagram(&mut self, i: usize, frame: &mut [u8], d: Datagram, first: bool) {
        let (h, data_at) = (d.start, d.start + DG_HDR);
        let wkc_at = data_at + d.len;
        let adp = u16::from_le_bytes([frame[h + 2], frame[h + 3]]);
        let ado = u16::from_le_bytes([frame[h + 4], frame[h + 5]]);
        let laddr = u32::from_le_bytes([frame[h + 2], frame[h + 3], frame[h + 4], frame[h + 5]]);
        let dev = &mut self.devices[i];
        let data = &mut frame[data_at..wkc_at];
        let mut inc = 0u16;
        let fixed = adp == dev.station_address() || (adp != 0 && adp == dev.alias());
        match d.cmd {
            cmd::APRD | cmd::APWR | cmd::APRW | cmd::ARMW if first => {
                let me = adp == 0;
                frame[h + 2..h + 4].copy_from_slice(&adp.wrapping_add(1).to_le_bytes());
                let data = &mut frame[data_at..wkc_at];
                inc = Self::physical(dev, d.cmd, me, ado, data);
            }
            cmd::FPRD | cmd::FPWR | cmd::FPRW | cmd::FRMW if first => {
                inc = Self::physical(dev, d.cmd, fixed, ado, data);
            }
            cmd::BRD if first => {
                let mut tmp = vec![0u8; data.len()];
                dev.read(ado, &mut tmp);
                data.iter_mut().zip(&tmp).for_each(|(o, t)| *o |= t);
                inc = 1;
            }
            cmd::BWR if first => inc = dev.write(ado, data) as u16,
            cmd::BRW if first => {
                let mut tmp = vec![0u8; data.len()];
                dev.read(ado, &mut tmp);
                dev.write(ado, data);
                data.iter_mut().zip(&tmp).for_each(|(o, t)| *o |= t);
                inc = 3;
            }
            cmd::LWR | cmd::LRW if first => inc = 2 * dev.logical_write(laddr, data) as u16,
            cmd::LRD | cmd::LRW if !first => inc = dev.logical_read(laddr, data) as u16,
            _ => {}
        }
        if inc > 0 {
            let w = u16::from_le_bytes([frame[wkc_at], frame[wkc_at + 1]]).wrapping_add(inc);
            frame[wkc_at..wkc_at + 2].copy_from_slice(&w.to_le_bytes());
        }
    }

    /// A physically addressed datagram; `me`: this device is the one addressed.
    fn physical(dev: &mut SoftSubDevice, c: u8, me: bool, ado: u16, data: &mut [u8]) -> u16 {
        match c {
            cmd::APRD | cmd::FPRD if me => dev.read(ado, data) as u16,
            cmd::APWR | cmd::FPWR if me => dev.write(ado, data) as u16,
            cmd::APRW | cmd::FPRW if me => {
                let mut tmp = vec![0u8; data.len()];
                dev.read(ado, &mut tmp);
                dev.write(ado, data);
                data.copy_from_slice(&tmp);
                3
            }
            // read-multiple-write: the addressed device reads, every other one writes
            cmd::ARMW | cmd::FRMW if me => dev.read(ado, data) as u16,
            cmd::ARMW | cmd::FRMW => dev.write(ado, data) as u16,
            _ => 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coe::ObjectDictionary;
    use crate::sii::Identity;

    fn ring(n: usize) -> Ring {
        let dev = |i: u32| {
            let id = Identity {
                vendor: 1,
                product: 2,
                revision: 3,
                serial: i,
                name: format!("D{i}"),
                description: String::new(),
            };
            SoftSubDevice::new(id, 4, 4, ObjectDictionary::default())
        };
        Ring::new((0..n as u32).map(dev).collect())
    }

    /// An Ethernet frame with one datagram `cmd` at (adp, ado) carrying `len` zero bytes.
    fn frame(cmd: u8, adp: u16, ado: u16, len: usize) -> Vec<u8> {
        let mut f = vec![0xFF; 6];
        f.extend_from_slice(&[0x10; 6]);
        f.extend_from_slice(&ETHERTYPE.to_be_bytes());
        let body = (DG_HDR + len + 2) as u16;
        f.extend_from_slice(&(body | 0x1000).to_le_bytes());
        f.extend_from_slice(&[cmd, 0]);
        f.extend_from_slice(&adp.to_le_bytes());
        f.extend_from_slice(&ado.to_le_bytes());
        f.extend_from_slice(&(len as u16).to_le_bytes());
        f.extend_from_slice(&[0, 0]);
        f.extend(std::iter::repeat_n(0u8, len + 2));
        f
    }

    fn wkc(f: &[u8]) -> u16 {
        u16::from_le_bytes([f[f.len() - 2], f[f.len() - 1]])
    }

    #[test]
    fn working_counters_follow_the_command_rules() {
        let mut r = ring(3);
        let mut none = |_: &mut Ring| {};
        // BRD of the type register: every device answers, data ORed
        let mut f = frame(cmd::BRD, 0, 0x0000, 1);
        assert!(r.process(&mut f, &mut none));
        assert_eq!((wkc(&f), f[ETH_HDR + 2 + DG_HDR]), (3, 0x11));
        assert_eq!(f[6] & 0x02, 0x02, "reply marked as locally administered");
        // APWR at position 1 (ADP = -1): only the second device takes the address
        let mut f = frame(cmd::APWR, 0xFFFF, 0x0010, 2);
        f[ETH_HDR + 2 + DG_HDR..ETH_HDR + 2 + DG_HDR + 2].copy_from_slice(&0x1234u16.to_le_bytes());
        assert!(r.process(&mut f, &mut none));
        assert_eq!(wkc(&f), 1);
        assert_eq!(r.devices[1].station_address(), 0x1234);
        assert_eq!(r.devices[0].station_address(), 0);
        // FPRD of an address nobody has: wkc 0
        let mut f = frame(cmd::FPRD, 0x4321, 0x0130, 2);
        assert!(r.process(&mut f, &mut none));
        assert_eq!(wkc(&f), 0);
        // a write of AL status is ignored (read-only register)
        let mut f = frame(cmd::BWR, 0, 0x0130, 2);
        f[ETH_HDR + 2 + DG_HDR] = 0x08;
        r.process(&mut f, &mut none);
        assert_eq!(r.devices[2].state(), crate::esc::al::INIT);
    }

    #[test]
    fn malformed_frames_are_counted_and_left_alone() {
        let mut r = ring(2);
        let mut none = |_: &mut Ring| {};
        let good = frame(cmd::BRD, 0, 0, 2);
        for bad in [
            good[..good.len() - 3].to_vec(), // datagram cut short
            {
                let mut f = good.clone();
                f[12] = 0x08; // IPv4, not EtherCAT
                f
            },
            {
                let mut f = good.clone();
                f[15] = 0x50; // EtherCAT header type 5
                f
            },
            good[..10].to_vec(),
        ] {
            let mut f = bad.clone();
            assert!(!r.process(&mut f, &mut none));
            assert_eq!(f, bad);
        }
        assert_eq!(r.stats.malformed, 4);
        assert_eq!(r.stats.frames, 0);
    }
}
