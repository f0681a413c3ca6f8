//! The EtherCAT master on ethercrab 0.7: bring-up INIT → PRE-OP (identity check against the
//! bus description, firmware parameters by SDO download) → SAFE-OP → OP, then the cyclic
//! process-data exchange with working-counter and state checks (ETG1000.4 §5.4; ethercrab's
//! `MainDevice` / `SubDeviceGroup` API).

use crate::params::ParamSet;
use crate::transport::{self, Firmware, SharedRing};
use ethercrab::subdevice_group::Op;
use ethercrab::{
    std::ethercat_now, DefaultLock, MainDevice, MainDeviceConfig, PduStorage, SubDeviceGroup,
    Timeouts,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Most SubDevices on the bus.
pub const MAX_SUBDEVICES: usize = 32;
/// Most bytes of process data (inputs + outputs).
pub const MAX_PDI: usize = 2048;
const MAX_FRAMES: usize = 16;
// frames of at most 1500 bytes in all: ethercrab's raw-socket task receives into an
// MTU-sized buffer, so a longer reply would be cut short
const FRAME_DATA: usize = PduStorage::element_size(1472);

/// The group type once in OP.
pub type OpGroup = SubDeviceGroup<MAX_SUBDEVICES, MAX_PDI, DefaultLock, Op>;

/// Where the master's frames go.
pub enum Link {
    /// A network interface (raw socket, CAP_NET_RAW).
    Interface(String),
    /// The in-process software SubDevices, served from a thread with this firmware.
    InProcess(SharedRing, Firmware),
}

/// Bring-up or cycle failures.
#[derive(Debug, thiserror::Error)]
pub enum MasterError {
    /// ethercrab reported an error.
    #[error("EtherCAT: {0}")]
    Ethercat(String),
    /// The bus does not match its description.
    #[error("bus mismatch: {0}")]
    Mismatch(String),
    /// The link could not be opened.
    #[error("link: {0}")]
    Link(#[from] std::io::Error),
}

fn ec(what: &str) -> impl Fn(ethercrab::error::Error) -> MasterError + '_ {
    move |e| MasterError::Ethercat(format!("{what}: {e}"))
}

/// Outcome of one cyclic exchange.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleResult {
    /// Working counter summed over the process-data datagrams.
    pub wkc: u16,
    /// The working counter every SubDevice answering gives.
    pub expected_wkc: u16,
    /// SubDevices that reported OP in this cycle's state checks.
    pub in_op: usize,
}

impl CycleResult {
    /// Every SubDevice exchanged data and is in OP.
    pub fn healthy(&self, n: usize) -> bool {
        self.wkc == self.expected_wkc && self.in_op == n
    }
}

/// A master with its group in OP.
pub struct Master {
    md: Arc<MainDevice<'static>>,
    group: OpGroup,
    names: Vec<String>,
    expected_wkc: u16,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
}

/// The PDU storage lives as long as the process (ethercrab splits a storage only once; each
/// master gets its own).
fn storage() -> &'static PduStorage<MAX_FRAMES, FRAME_DATA> {
    Box::leak(Box::new(PduStorage::new()))
}

impl Master {
    /// Brings the bus on `link` to OP. `expected` is the ring order by name; each SubDevice
    /// gets its `params` (if any) by SDO download in PRE-OP.
    pub fn bring_up(
        link: Link,
        expected: &[String],
        params: &[Option<ParamSet>],
    ) -> Result<Self, MasterError> {
        let (tx, rx, pdu_loop) = storage()
            .try_split()
            .map_err(|_| MasterError::Ethercat("PDU storage already split".into()))?;
        let timeouts = Timeouts {
            wait_loop_delay: Duration::from_micros(200),
            mailbox_response: Duration::from_millis(500),
            ..Timeouts::default()
        };
        let md = Arc::new(MainDevice::new(
            pdu_loop,
            timeouts,
            MainDeviceConfig::default(),
        ));
        let stop = Arc::new(AtomicBool::new(false));
        let mut threads = Vec::new();
        match link {
            Link::InProcess(ring, fw) => {
                threads.push(transport::spawn_in_process(tx, rx, ring, fw, stop.clone()))
            }
            Link::Interface(iface) => {
                let task = ethercrab::std::tx_rx_task(&iface, tx, rx)?;
                threads.push(std::thread::Builder::new().name("ecat-txrx".into()).spawn(
                    move || {
                        let _ = async_io::block_on(task);
                    },
                )?);
            }
        }
        let group =
            async_io::block_on(md.init_single_group::<MAX_SUBDEVICES, MAX_PDI>(ethercat_now))
                .map_err(ec("INIT → PRE-OP"))?;
        let names: Vec<String> = group.iter(&md).map(|s| s.name().to_string()).collect();
        if names != expected {
            return Err(MasterError::Mismatch(format!(
                "found {} SubDevices {:?}, the description has {} {:?}",
                names.len(),
                names,
                expected.len(),
                expected
            )));
        }
        for (sd, p) in group.iter(&md).zip(params) {
            let Some(p) = p else { continue };
            for (index, v) in p.entries() {
                let r = match v {
                    crate::params::Value::U32(x) => async_io::block_on(sd.sdo_write(index, 0, x)),
                    crate::params::Value::I32(x) => async_io::block_on(sd.sdo_write(index, 0, x)),
                    crate::params::Value::F32(x) => {
                        async_io::block_on(sd.sdo_write(index, 0, x.to_bits()))
                    }
                };
                r.map_err(|e| {
                    MasterError::Ethercat(format!("{}: SDO {index:#06x}: {e}", sd.name()))
                })?;
            }
        }
        let group = async_io::block_on(group.into_op(&md)).map_err(ec("PRE-OP → OP"))?;
        let expected_wkc = group
            .iter(&md)
            .map(|s| {
                let io = s.io_raw();
                (!io.inputs().is_empty()) as u16 + 2 * (!io.outputs().is_empty()) as u16
            })
            .sum();
        Ok(Master {
            md,
            group,
            names,
            expected_wkc,
            stop,
            threads,
        })
    }

    /// SubDevice names in ring order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// One process-data exchange (LRW plus the AL-status checks).
    pub fn cycle(&mut self) -> Result<CycleResult, MasterError> {
        let r = async_io::block_on(self.group.tx_rx(&self.md)).map_err(ec("cycle"))?;
        let in_op = r
            .subdevice_states
            .iter()
            .filter(|s| **s == ethercrab::SubDeviceState::Op)
            .count();
        Ok(CycleResult {
            wkc: r.working_counter,
            expected_wkc: self.expected_wkc,
            in_op,
        })
    }

    /// Calls `f(i, inputs, outputs)` for each SubDevice's process data.
    pub fn with_io(&self, mut f: impl FnMut(usize, &[u8], &mut [u8])) {
        let mut scratch = [0u8; 256];
        for (i, sd) in self.group.iter(&self.md).enumerate() {
            let mut io = sd.io_raw_mut();
            let n = io.inputs().len().min(scratch.len());
            scratch[..n].copy_from_slice(&io.inputs()[..n]);
            f(i, &scratch[..n], io.outputs());
        }
    }

    /// Reads an object from SubDevice `i` (diagnostics).
    pub fn sdo_read_u32(&self, i: usize, index: u16, sub: u8) -> Result<u32, MasterError> {
        let sd = self
            .group
            .subdevice(&self.md, i)
            .map_err(ec("SubDevice index"))?;
        async_io::block_on(sd.sdo_read::<u32>(index, sub)).map_err(ec("SDO read"))
    }
}

impl Drop for Master {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for t in self.threads.drain(..) {
            if t.thread().name() == Some("ecat-inproc") {
                let _ = t.join();
            }
        }
    }
}
