//! `draco hw`: scripted EtherCAT bring-up — parameter files, a bus scan with cycle timing,
//! and the software DRACO 3 bus served on an interface for rehearsals.

use anyhow::Context;
use hw_bridge::io::BusIo;
use hw_bridge::master::{BringUpOptions, Link, Master};
use hw_bridge::timing::{Pacer, Samples};
use hw_bridge::BusConfig;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

#[derive(clap::Subcommand)]
pub enum HwCmd {
    /// Write each board's default .params file (from the URDF's limits) into a directory.
    Params {
        /// Output directory (the description's `params_dir` is robots/draco3/params).
        #[arg(long)]
        out: PathBuf,
    },
    /// Bring the bus to OP, list the SubDevices and their parameters, run cycles and print
    /// the cycle timing.
    Scan(ScanArgs),
    /// Bring the bus to PRE-OP only and write its ring (position, name, vendor, product,
    /// revision, serial) as the robot's manifest, which the bring-up's identity step checks.
    Manifest(ManifestArgs),
    /// Serve the software DRACO 3 bus (loopback firmware) on an interface until stopped.
    Serve {
        /// Interface (e.g. one end of a veth pair).
        #[arg(long)]
        iface: String,
        /// Bus description (default robots/draco3/ethercat.toml).
        #[arg(long)]
        bus: Option<PathBuf>,
    },
}

/// Bus, interface and real-time options shared by `draco hw scan` and `draco node hw`.
#[derive(clap::Args, Clone)]
pub struct BusArgs {
    /// Bus description (default robots/draco3/ethercat.toml).
    #[arg(long)]
    pub bus: Option<PathBuf>,
    /// Network interface of the bus (raw frames; CAP_NET_RAW).
    #[arg(long)]
    pub iface: Option<String>,
    /// Run the cycle thread in SCHED_FIFO at this priority.
    #[arg(long)]
    pub fifo: Option<i32>,
    /// Pin the cycle thread to this CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// Distributed clocks: SYNC0 at the bus rate, cycles aligned to the reference clock.
    #[arg(long)]
    pub dc: bool,
    /// How long a frame may take to come back [ms] (default 30; raise it for software
    /// SubDevices on a loaded machine).
    #[arg(long)]
    pub pdu_timeout_ms: Option<u64>,
}

impl BusArgs {
    /// The bus description.
    pub fn load(&self) -> anyhow::Result<BusConfig> {
        let path = match &self.bus {
            Some(p) => p.clone(),
            None => crate::robot::dir()?.ethercat_toml(),
        };
        Ok(BusConfig::load(path)?)
    }

    /// Applies `--fifo` / `--cpu` to the calling thread.
    pub fn realtime(&self) -> anyhow::Result<()> {
        if let Some(c) = self.cpu {
            hw_bridge::timing::pin_cpu(c).with_context(|| format!("pinning to CPU {c}"))?;
        }
        if let Some(p) = self.fifo {
            hw_bridge::timing::set_fifo(p).with_context(|| format!("SCHED_FIFO {p}"))?;
        }
        Ok(())
    }

    /// Bring-up options from `--dc` and `--pdu-timeout-ms`.
    pub fn options(&self, bus: &BusConfig) -> BringUpOptions {
        BringUpOptions {
            dc_sync0: self.dc.then(|| Duration::from_secs_f64(1.0 / bus.cycle_hz)),
            pdu_timeout: self.pdu_timeout_ms.map(Duration::from_millis),
        }
    }

    /// Brings the bus up on `--iface` (with the description's parameter files).
    pub fn bring_up(&self, bus: &BusConfig) -> anyhow::Result<Master> {
        let iface = self
            .iface
            .clone()
            .context("--iface is needed (or --veth / --soft)")?;
        self.bring_up_on(Link::Interface(iface), bus)
    }

    /// Brings the bus up on `link`.
    pub fn bring_up_on(&self, link: Link, bus: &BusConfig) -> anyhow::Result<Master> {
        Ok(Master::bring_up_with(
            link,
            &bus.names(),
            &bus.load_params()?,
            self.options(bus),
        )?)
    }
}

/// Instead of `--iface`: the software DRACO 3 bus (loopback firmware), in process or on veth.
#[derive(clap::Args)]
pub struct SoftLink {
    /// The software bus in this process behind PduTx/PduRx (no interface).
    #[arg(long, conflicts_with_all = ["iface", "veth"])]
    pub soft: bool,
    /// Make a veth pair in this network namespace and serve the software bus on its far end.
    #[arg(long, conflicts_with = "iface")]
    pub veth: bool,
}

#[derive(clap::Args)]
pub struct ScanArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    #[command(flatten)]
    pub link: SoftLink,
    /// Cycles to run.
    #[arg(long, default_value_t = 10_000)]
    pub cycles: usize,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
}

#[derive(clap::Args)]
pub struct ManifestArgs {
    #[command(flatten)]
    pub bus: BusArgs,
    #[command(flatten)]
    pub link: SoftLink,
    /// Where to write it (the robot's is robots/draco3/manifest.toml).
    #[arg(long)]
    pub out: PathBuf,
}

/// Names of the veth pair `--veth` makes (master end, SubDevice end).
pub const VETH: (&str, &str) = ("draco-ecat0", "draco-ecat1");

fn model_io(bus: &BusConfig) -> anyhow::Result<BusIo> {
    let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
    Ok(BusIo::new(bus, &model.joint_names)?)
}

/// The link `--soft` (in process), `--veth` (a veth pair made here, the software bus with
/// loopback firmware on its far end until `stop`) or `--iface` asks for.
fn open_link(
    args: &BusArgs,
    soft: &SoftLink,
    bus: &BusConfig,
    io: &BusIo,
    stop: &Arc<AtomicBool>,
) -> anyhow::Result<Link> {
    let ring = || Arc::new(Mutex::new(hw_bridge::softbus::ring(bus, io)));
    if soft.soft {
        return Ok(Link::InProcess(
            ring(),
            hw_bridge::softbus::loopback(io.clone()),
        ));
    }
    if soft.veth {
        hw_bridge::transport::create_veth(VETH.0, VETH.1).context("creating the veth pair")?;
        hw_bridge::transport::spawn_on_interface(
            VETH.1,
            ring(),
            hw_bridge::softbus::loopback(io.clone()),
            stop.clone(),
        )?;
        return Ok(Link::Interface(VETH.0.into()));
    }
    let iface = args
        .iface
        .clone()
        .context("--iface is needed (or --veth / --soft)")?;
    Ok(Link::Interface(iface))
}

/// `draco hw manifest`: the ring in PRE-OP (nothing moves), written as the robot's manifest
/// for the bring-up's identity step.
fn manifest(a: ManifestArgs) -> anyhow::Result<()> {
    let bus = a.bus.load()?;
    let io = model_io(&bus)?;
    let stop = Arc::new(AtomicBool::new(false));
    let link = open_link(&a.bus, &a.link, &bus, &io, &stop)?;
    let pre = Master::pre_op(link, a.bus.options(&bus))?;
    let found = pre.found();
    let text = crate::bringup::bus_steps::Manifest::text(&found);
    std::fs::write(&a.out, text).with_context(|| format!("writing {}", a.out.display()))?;
    println!("{}: {} boards", a.out.display(), found.len());
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    Ok(())
}

fn scan(a: ScanArgs) -> anyhow::Result<()> {
    let bus = a.bus.load()?;
    let io = model_io(&bus)?;
    let stop = Arc::new(AtomicBool::new(false));
    let t_up = Instant::now();
    let link = open_link(&a.bus, &a.link, &bus, &io, &stop)?;
    let mut m = a.bus.bring_up_on(link, &bus)?;
    let bring_up_s = t_up.elapsed().as_secs_f64();
    if !a.json {
        println!("OP: {} SubDevices in {bring_up_s:.2} s", m.names().len());
        for (i, n) in m.names().iter().enumerate() {
            let vendor = m.sdo_read_u32(i, 0x1018, 1).unwrap_or(0);
            println!("  {i:2} {n:<14} vendor {vendor:#010x}");
        }
    }
    a.bus.realtime()?;
    let period = Duration::from_secs_f64(1.0 / bus.cycle_hz);
    let mut pacer = Pacer::new(period);
    let (mut late, mut exch, mut per) = (
        Samples::with_capacity(a.cycles),
        Samples::with_capacity(a.cycles),
        Samples::with_capacity(a.cycles),
    );
    let mut bad = 0usize;
    let mut last = None::<Instant>;
    for _ in 0..a.cycles {
        late.push(pacer.wait());
        let t0 = Instant::now();
        if let Some(l) = last {
            per.push(t0 - l);
        }
        last = Some(t0);
        let r = m.cycle()?;
        exch.push(t0.elapsed());
        if let Some((_, wait)) = r.dc {
            pacer.align(wait.saturating_sub(t0.elapsed()));
        }
        bad += !r.healthy(m.names().len()) as usize;
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let (l, e, p) = (late.percentiles(), exch.percentiles(), per.percentiles());
    let j = serde_json::json!({
        "subdevices": m.names().len(),
        "bring_up_s": bring_up_s,
        "cycles": a.cycles,
        "cycle_hz": bus.cycle_hz,
        "dc": a.bus.dc,
        "wkc_errors": bad,
        "wake_late_us": {"p50": l.p50, "p99": l.p99, "max": l.max},
        "period_us": {"p50": p.p50, "p99": p.p99, "max": p.max},
        "exchange_us": {"p50": e.p50, "p99": e.p99, "max": e.max},
    });
    if a.json {
        println!("{j}");
    } else {
        println!("{}", serde_json::to_string_pretty(&j)?);
    }
    anyhow::ensure!(
        bad == 0,
        "{bad} cycles with a working-counter or state error"
    );
    Ok(())
}

/// Runs a `draco hw` subcommand.
pub fn run(c: HwCmd) -> anyhow::Result<()> {
    match c {
        HwCmd::Params { out } => {
            let bus = BusConfig::load(crate::robot::dir()?.ethercat_toml())?;
            let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
            std::fs::create_dir_all(&out)?;
            for (name, text) in hw_bridge::params::defaults(&bus, &model)? {
                let p = out.join(format!("{name}.params"));
                std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))?;
            }
            println!("wrote {} files to {}", bus.subdevice.len(), out.display());
            Ok(())
        }
        HwCmd::Scan(a) => scan(a),
        HwCmd::Manifest(a) => manifest(a),
        HwCmd::Serve { iface, bus } => {
            let bus = match bus {
                Some(p) => BusConfig::load(p)?,
                None => BusConfig::load(crate::robot::dir()?.ethercat_toml())?,
            };
            let io = model_io(&bus)?;
            let stop = Arc::new(AtomicBool::new(false));
            let ring = Arc::new(Mutex::new(hw_bridge::softbus::ring(&bus, &io)));
            let h = hw_bridge::transport::spawn_on_interface(
                &iface,
                ring,
                hw_bridge::softbus::loopback(io),
                stop,
            )?;
            println!(
                "serving {} software SubDevices on {iface}",
                bus.subdevice.len()
            );
            let _ = h.join();
            Ok(())
        }
    }
}
