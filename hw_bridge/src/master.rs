//! The EtherCAT master on ethercrab 0.7: bring-up INIT → PRE-OP (identity check against the
//! bus description, firmware parameters by SDO download) → SAFE-OP → OP, then the cyclic
//! process-data exchange with working-counter and state checks (ETG1000.4 §5.4; ethercrab's
//! `MainDevice` / `SubDeviceGroup` API).

use crate::params::{ParamSet, Value};
use crate::transport::{self, Firmware, SharedRing};
use ethercrab::subdevice_group::{DcConfiguration, HasDc, Op, PreOp};
use ethercrab::{
    std::ethercat_now, DcSync, DefaultLock, MainDevice, MainDeviceConfig, PduStorage,
    SubDeviceGroup, Timeouts,
};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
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
/// The group type once in OP with distributed clocks (SYNC0).
pub type OpGroupDc = SubDeviceGroup<MAX_SUBDEVICES, MAX_PDI, DefaultLock, Op, HasDc>;

type PdiRef<'a> = ethercrab::SubDeviceRef<'a, ethercrab::SubDevicePdi<'a, MAX_PDI, DefaultLock>>;

enum Group {
    Plain(OpGroup),
    Dc(OpGroupDc),
}

/// Bring-up options.
#[derive(Debug, Clone, Copy, Default)]
pub struct BringUpOptions {
    /// Distributed clocks: SYNC0 at this period on every SubDevice that has a clock, the
    /// cycle aligned to the reference clock (ETG1020 §22.2); `None`: free-running.
    pub dc_sync0: Option<Duration>,
    /// How long a frame may take to come back (default: 30 ms on an interface, 250 ms in
    /// process). Software SubDevices in a user-space process can be descheduled for longer
    /// than silicon ever is.
    pub pdu_timeout: Option<Duration>,
}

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
    /// With distributed clocks: the reference clock's system time [ns] and how long to wait
    /// for the next cycle to stay aligned with SYNC0.
    pub dc: Option<(u64, Duration)>,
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
    group: Group,
    names: Vec<String>,
    expected_wkc: u16,
    _link: transport::ServingThread,
}

/// The group type in PRE-OP: mailboxes (SDO) work, no process data yet.
pub type PreOpGroup = SubDeviceGroup<MAX_SUBDEVICES, MAX_PDI, DefaultLock, PreOp>;

/// What a SubDevice says it is (its SII identity object, ETG1000.6 §5.6.7.4.5, and its name);
/// also one board of a robot's manifest, which lists them as they should be.
#[derive(Debug, Clone, PartialEq, Eq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FoundSubDevice {
    /// Position on the ring (0 first).
    pub position: usize,
    /// Its SII name.
    pub name: String,
    /// Vendor ID.
    pub vendor: u32,
    /// Product code.
    pub product: u32,
    /// Revision number.
    pub revision: u32,
    /// Serial number.
    pub serial: u32,
}

/// The bus in PRE-OP, after INIT: the ring's SubDevices are known and their mailboxes answer;
/// nothing has process data, so nothing can move. [`PreOpBus::into_op`] goes on to OP.
pub struct PreOpBus {
    md: Arc<MainDevice<'static>>,
    group: PreOpGroup,
    opts: BringUpOptions,
    link: transport::ServingThread,
}

/// The PDU storage lives as long as the process (ethercrab splits a storage only once; each
/// master gets its own).
fn storage() -> &'static PduStorage<MAX_FRAMES, FRAME_DATA> {
    Box::leak(Box::new(PduStorage::new()))
}

/// ethercrab's timeouts for `link`: in process, a reply waits on a thread being scheduled, not
/// on a wire, so allow for a loaded machine (tests run several masters at once); on a wire keep
/// ethercrab's 30 ms.
fn timeouts(link: &Link, opts: &BringUpOptions) -> Timeouts {
    let pdu = opts.pdu_timeout.unwrap_or(match link {
        Link::InProcess(..) => Duration::from_millis(250),
        Link::Interface(_) => Timeouts::default().pdu,
    });
    // ethercrab bounds each SII busy-wait by `eeprom` (10 ms by default) and each mailbox poll
    // by `mailbox_echo`, yet one poll is a full round trip that may itself take up to `pdu`
    Timeouts {
        pdu,
        eeprom: pdu.max(Timeouts::default().eeprom),
        mailbox_echo: pdu.max(Timeouts::default().mailbox_echo),
        wait_loop_delay: Duration::from_micros(200),
        mailbox_response: Duration::from_millis(500),
        ..Timeouts::default()
    }
}

impl Master {
    /// Brings the bus on `link` to OP. `expected` is the ring order by name; each SubDevice
    /// gets its `params` (if any) by SDO download in PRE-OP.
    pub fn bring_up(
        link: Link,
        expected: &[String],
        params: &[Option<ParamSet>],
    ) -> Result<Self, MasterError> {
        Self::bring_up_with(link, expected, params, BringUpOptions::default())
    }

    /// [`Master::bring_up`] with options (distributed clocks).
    pub fn bring_up_with(
        link: Link,
        expected: &[String],
        params: &[Option<ParamSet>],
        opts: BringUpOptions,
    ) -> Result<Self, MasterError> {
        let bus = Self::pre_op(link, opts)?;
        let names: Vec<String> = bus.found().into_iter().map(|s| s.name).collect();
        if names != expected {
            return Err(MasterError::Mismatch(format!(
                "found {} SubDevices {:?}, the description has {} {:?}",
                names.len(),
                names,
                expected.len(),
                expected
            )));
        }
        bus.download(params)?;
        bus.into_op()
    }

    /// INIT → PRE-OP on `link`: the ring is scanned and its mailboxes configured, and the bus
    /// stops there for identity and parameter checks.
    pub fn pre_op(link: Link, opts: BringUpOptions) -> Result<PreOpBus, MasterError> {
        let (tx, rx, pdu_loop) = storage()
            .try_split()
            .map_err(|_| MasterError::Ethercat("PDU storage already split".into()))?;
        let md = Arc::new(MainDevice::new(
            pdu_loop,
            timeouts(&link, &opts),
            MainDeviceConfig {
                dc_static_sync_iterations: 1000,
                ..MainDeviceConfig::default()
            },
        ));
        let stop = Arc::new(AtomicBool::new(false));
        let inproc = match link {
            Link::InProcess(ring, fw) => {
                Some(transport::spawn_in_process(tx, rx, ring, fw, stop.clone()))
            }
            Link::Interface(iface) => {
                // lives as long as the process: the raw-socket task has no stop signal
                let task = ethercrab::std::tx_rx_task(&iface, tx, rx)?;
                std::thread::Builder::new()
                    .name("ecat-txrx".into())
                    .spawn(move || {
                        let _ = async_io::block_on(task);
                    })?;
                None
            }
        };
        let link = transport::ServingThread {
            stop,
            thread: inproc,
        };
        let group =
            async_io::block_on(md.init_single_group::<MAX_SUBDEVICES, MAX_PDI>(ethercat_now))
                .map_err(ec("INIT → PRE-OP"))?;
        Ok(PreOpBus {
            md,
            group,
            opts,
            link,
        })
    }
}

impl PreOpBus {
    /// The SubDevices found, in ring order, as they identify themselves.
    pub fn found(&self) -> Vec<FoundSubDevice> {
        self.group
            .iter(&self.md)
            .enumerate()
            .map(|(position, s)| {
                let id = s.identity();
                FoundSubDevice {
                    position,
                    name: s.name().to_string(),
                    vendor: id.vendor_id,
                    product: id.product_id,
                    revision: id.revision,
                    serial: id.serial,
                }
            })
            .collect()
    }

    fn subdevice(
        &self,
        i: usize,
    ) -> Result<ethercrab::SubDeviceRef<'_, &ethercrab::SubDevice>, MasterError> {
        self.group
            .subdevice(&self.md, i)
            .map_err(ec("SubDevice index"))
    }

    /// Reads parameter `index` (sub-index 0) of SubDevice `i` as the type of `like` (SDO
    /// upload, ETG1000.6 §5.6.2.4).
    pub fn sdo_read(&self, i: usize, index: u16, like: Value) -> Result<Value, MasterError> {
        let sd = self.subdevice(i)?;
        let err = |e| MasterError::Ethercat(format!("{}: SDO {index:#06x} read: {e}", sd.name()));
        Ok(match like {
            Value::U32(_) => {
                Value::U32(async_io::block_on(sd.sdo_read::<u32>(index, 0)).map_err(err)?)
            }
            Value::I32(_) => {
                Value::I32(async_io::block_on(sd.sdo_read::<i32>(index, 0)).map_err(err)?)
            }
            Value::F32(_) => Value::F32(f32::from_bits(
                async_io::block_on(sd.sdo_read::<u32>(index, 0)).map_err(err)?,
            )),
        })
    }

    /// Writes `v` to parameter `index` (sub-index 0) of SubDevice `i` (SDO expedited download,
    /// ETG1000.6 §5.6.2.2).
    pub fn sdo_write(&self, i: usize, index: u16, v: Value) -> Result<(), MasterError> {
        let sd = self.subdevice(i)?;
        let r = match v {
            Value::U32(x) => async_io::block_on(sd.sdo_write(index, 0, x)),
            Value::I32(x) => async_io::block_on(sd.sdo_write(index, 0, x)),
            Value::F32(x) => async_io::block_on(sd.sdo_write(index, 0, x.to_bits())),
        };
        r.map_err(|e| MasterError::Ethercat(format!("{}: SDO {index:#06x}: {e}", sd.name())))
    }

    /// Downloads each SubDevice's `params` (if any), in ring order.
    pub fn download(&self, params: &[Option<ParamSet>]) -> Result<(), MasterError> {
        for (i, p) in params.iter().enumerate() {
            let Some(p) = p else { continue };
            for (index, v) in p.entries() {
                self.sdo_write(i, index, v)?;
            }
        }
        Ok(())
    }

    /// PRE-OP → SAFE-OP → OP (with distributed clocks when the options ask for them).
    pub fn into_op(self) -> Result<Master, MasterError> {
        let PreOpBus {
            md,
            mut group,
            opts,
            link,
        } = self;
        let names: Vec<String> = group.iter(&md).map(|s| s.name().to_string()).collect();
        let wkc = |s: PdiRef<'_>| {
            let io = s.io_raw();
            (!io.inputs().is_empty()) as u16 + 2 * (!io.outputs().is_empty()) as u16
        };
        let (group, expected_wkc) = match opts.dc_sync0 {
            None => {
                let g = async_io::block_on(group.into_op(&md)).map_err(ec("PRE-OP → OP"))?;
                let w = g.iter(&md).map(wkc).sum();
                (Group::Plain(g), w)
            }
            Some(period) => {
                for mut sd in group.iter_mut(&md) {
                    if sd.dc_support().any() {
                        sd.set_dc_sync(DcSync::Sync0);
                    }
                }
                let g = async_io::block_on(async {
                    let g = group.into_pre_op_pdi(&md).await?;
                    let g = g
                        .configure_dc_sync(
                            &md,
                            DcConfiguration {
                                start_delay: Duration::from_millis(50),
                                sync0_period: period,
                                sync0_shift: period / 2,
                            },
                        )
                        .await?;
                    g.into_safe_op(&md).await?.into_op(&md).await
                })
                .map_err(ec("PRE-OP → OP with DC"))?;
                let w = g.iter(&md).map(wkc).sum();
                (Group::Dc(g), w)
            }
        };
        Ok(Master {
            md,
            group,
            names,
            expected_wkc,
            _link: link,
        })
    }
}

impl Master {
    /// SubDevice names in ring order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// One process-data exchange (LRW plus the AL-status checks).
    pub fn cycle(&mut self) -> Result<CycleResult, MasterError> {
        let op = |s: &[ethercrab::SubDeviceState]| {
            s.iter()
                .filter(|s| **s == ethercrab::SubDeviceState::Op)
                .count()
        };
        let md = &self.md;
        Ok(match &self.group {
            Group::Plain(g) => {
                let r = async_io::block_on(g.tx_rx(md)).map_err(ec("cycle"))?;
                CycleResult {
                    wkc: r.working_counter,
                    expected_wkc: self.expected_wkc,
                    in_op: op(&r.subdevice_states),
                    dc: None,
                }
            }
            Group::Dc(g) => {
                let r = async_io::block_on(g.tx_rx_dc(md)).map_err(ec("cycle"))?;
                CycleResult {
                    wkc: r.working_counter,
                    expected_wkc: self.expected_wkc,
                    in_op: op(&r.subdevice_states),
                    dc: Some((r.extra.dc_system_time, r.extra.next_cycle_wait)),
                }
            }
        })
    }

    fn for_each(&self, mut f: impl FnMut(PdiRef<'_>)) {
        match &self.group {
            Group::Plain(g) => g.iter(&self.md).for_each(&mut f),
            Group::Dc(g) => g.iter(&self.md).for_each(&mut f),
        }
    }

    /// Calls `f(i, inputs, outputs)` for each SubDevice's process data.
    pub fn with_io(&self, mut f: impl FnMut(usize, &[u8], &mut [u8])) {
        let mut scratch = [0u8; 256];
        let mut i = 0;
        self.for_each(|sd| {
            let mut io = sd.io_raw_mut();
            let n = io.inputs().len().min(scratch.len());
            scratch[..n].copy_from_slice(&io.inputs()[..n]);
            f(i, &scratch[..n], io.outputs());
            i += 1;
        });
    }

    /// The SubDevices that do not answer a read of their AL status (after a bus fault: which
    /// boards dropped off). One datagram per SubDevice; a silent ring costs a PDU timeout each.
    pub fn absent(&self) -> Vec<String> {
        let mut out = Vec::new();
        let mut i = 0;
        self.for_each(|sd| {
            let r =
                async_io::block_on(sd.register_read::<u16>(ethercrab::RegisterAddress::AlStatus));
            if r.is_err() {
                out.push(self.names[i].clone());
            }
            i += 1;
        });
        out
    }

    /// Reads an object from SubDevice `i` (diagnostics).
    pub fn sdo_read_u32(&self, i: usize, index: u16, sub: u8) -> Result<u32, MasterError> {
        let sd = match &self.group {
            Group::Plain(g) => g.subdevice(&self.md, i),
            Group::Dc(g) => g.subdevice(&self.md, i),
        }
        .map_err(ec("SubDevice index"))?;
        async_io::block_on(sd.sdo_read::<u32>(index, sub)).map_err(ec("SDO read"))
    }
}
