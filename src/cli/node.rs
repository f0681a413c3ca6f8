//! `draco node NAME`: run one node of the stack in this process.

use crate::nodes::{self, Node};
use std::sync::atomic::AtomicBool;

#[derive(clap::Subcommand)]
pub enum NodeCmd {
    /// The Bullet simulation bridge.
    Sim(SimNodeArgs),
    /// The state estimator (kinematic or Kalman filter).
    Estimator(EstimatorNodeArgs),
    /// The whole-body controller.
    Ctrl(CtrlNodeArgs),
    /// The DCM footstep planner.
    Planner(PlannerNodeArgs),
    /// rerun visualisation of every channel (prints `viz: ready` once subscribed).
    Viz(VizNodeArgs),
    /// The EtherCAT hardware bridge (prints `hw: OP` once the bus is up).
    Hw(HwNodeArgs),
}

#[derive(clap::Args)]
pub struct HwNodeArgs {
    #[command(flatten)]
    pub url: UrlArg,
    #[command(flatten)]
    pub bus: crate::cli::hw::BusArgs,
    /// Allow torque: the controller's commands reach the boards (gains ramped in); after a
    /// watchdog trip, e-stop or fault only `draco cmd arm` resumes.
    #[arg(long)]
    pub arm: bool,
    /// Lockstep with the controller (hardware in the loop on software SubDevices): the next
    /// cycle waits for the command answering the last sample, at most this many ms.
    #[arg(long)]
    pub lockstep_ms: Option<u64>,
}

/// Sink and rate of the viz node.
#[derive(clap::Args)]
pub struct VizSinkArgs {
    /// Write the recording to this .rrd file.
    #[arg(long, conflicts_with_all = ["connect", "spawn"])]
    pub save: Option<std::path::PathBuf>,
    /// Stream to a rerun viewer over gRPC (default rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, num_args = 0..=1, default_missing_value = "rerun+http://127.0.0.1:9876/proxy")]
    pub connect: Option<String>,
    /// Start the `rerun` viewer in PATH and stream to it.
    #[arg(long)]
    pub spawn: bool,
    /// Rate of the 3-D scene (robot poses, points, arrows) in robot time [Hz].
    #[arg(long, default_value_t = 60.0)]
    pub rate: f64,
}

impl VizSinkArgs {
    /// The sink asked for (`--save`, `--connect` or `--spawn`).
    pub fn sink(&self) -> anyhow::Result<viz::Sink> {
        Ok(match (&self.save, &self.connect, self.spawn) {
            (Some(p), _, _) => viz::Sink::Save(p.clone()),
            (_, Some(u), _) => viz::Sink::Connect(u.clone()),
            (_, _, true) => viz::Sink::Spawn,
            _ => anyhow::bail!("the viz needs a sink: --save FILE.rrd, --connect [URL] or --spawn"),
        })
    }

    /// Logger options from these flags.
    pub fn options(&self) -> anyhow::Result<viz::LoggerOptions> {
        anyhow::ensure!(
            self.rate.is_finite() && self.rate > 0.0,
            "--rate must be a positive number of Hz, not {}",
            self.rate
        );
        Ok(viz::LoggerOptions {
            frame_rate_hz: self.rate,
            ..viz::LoggerOptions::draco3(crate::robot::dir()?)
        })
    }
}

#[derive(clap::Args)]
pub struct VizNodeArgs {
    #[command(flatten)]
    pub url: UrlArg,
    #[command(flatten)]
    pub sink: VizSinkArgs,
    #[command(flatten)]
    pub terrain: crate::cli::terrain::TerrainArg,
}

#[derive(clap::Args)]
pub struct UrlArg {
    /// LCM URL (default: LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0).
    #[arg(long)]
    pub lcm_url: Option<String>,
}

impl UrlArg {
    /// The URL a node opens: `--lcm-url`, else LCM_DEFAULT_URL, else
    /// [`lcmtypes::channels::DEFAULT_URL`], with [`NODE_RECV_BUF`] of receive buffer on udpm
    /// (docs/architecture.md, "Receive buffers").
    pub fn bus_url(&self) -> String {
        with_receive_buffer(
            &self
                .lcm_url
                .clone()
                .or_else(|| std::env::var("LCM_DEFAULT_URL").ok())
                .unwrap_or_else(|| lcmtypes::channels::DEFAULT_URL.to_string()),
        )
    }
}

#[derive(clap::Args)]
pub struct SimNodeArgs {
    #[command(flatten)]
    pub url: UrlArg,
    /// Step on the wall clock (no lockstep).
    #[arg(long)]
    pub realtime: bool,
    /// Start without the gantry.
    #[arg(long)]
    pub no_gantry: bool,
    /// Stop after this much simulated time (s).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Initial height of the soles above the ground (m).
    #[arg(long, default_value_t = 0.005)]
    pub drop_height: f64,
    /// Perfect sensors (no noise from robots/draco3/sensors.toml).
    #[arg(long)]
    pub no_noise: bool,
    /// Lockstep timeout (ms of wall time) before a step is taken in damping.
    #[arg(long, default_value_t = 200)]
    pub lockstep_timeout_ms: u64,
    /// Serve the robot as software EtherCAT SubDevices on this interface (for `draco node
    /// hw`), instead of DRACO_SENSORS / DRACO_COMMAND.
    #[arg(long)]
    pub ethercat: Option<String>,
    /// With --ethercat: answer each frame at once with the inputs latched after the last step
    /// and apply its outputs after the reply (one cycle of delay, as boards sampling at SYNC0);
    /// for a real-time bridge, whose round trip then does not include the plant's step.
    #[arg(long, requires = "ethercat")]
    pub latched: bool,
    /// Bullet constraint-solver iterations per step (default 50).
    #[arg(long)]
    pub solver_iterations: Option<usize>,
    /// Bullet solver residual threshold (m²/s², default Bullet's 1e-7).
    #[arg(long)]
    pub solver_residual: Option<f64>,
    #[command(flatten)]
    pub plant: crate::cli::plant::PlantArgs,
    /// Bullet steps on a thread of its own while the stack computes: the command answering
    /// each sample acts one step later (docs/architecture.md "Pipelined runs"). Lockstep on
    /// LCM only.
    #[arg(long, conflicts_with_all = ["realtime", "ethercat"])]
    pub pipeline: bool,
    #[command(flatten)]
    pub terrain: crate::cli::terrain::TerrainArg,
}

#[derive(clap::Args)]
pub struct EstimatorNodeArgs {
    #[command(flatten)]
    pub url: UrlArg,
    /// Estimator configuration (default robots/draco3/estimator.toml).
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
    /// kinematic or kf (overrides the configuration's `kind`).
    #[arg(long)]
    pub estimator: Option<String>,
}

/// `kinematic` or `kf`.
pub fn parse_kind(s: &str) -> anyhow::Result<estimator::Kind> {
    match s {
        "kinematic" => Ok(estimator::Kind::Kinematic),
        "kf" => Ok(estimator::Kind::Kf),
        o => anyhow::bail!("--estimator is kinematic or kf, not {o}"),
    }
}

#[derive(clap::Args)]
pub struct CtrlNodeArgs {
    #[command(flatten)]
    pub url: UrlArg,
    /// Controller configuration (default robots/draco3/wbc.toml).
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
}

#[derive(clap::Args)]
pub struct PlannerNodeArgs {
    #[command(flatten)]
    pub node: CtrlNodeArgs,
    /// Take no capture step when a push sends the ICP out of the support polygon, whatever
    /// the configuration's `[capture]` says.
    #[arg(long)]
    pub no_capture_step: bool,
    #[command(flatten)]
    pub terrain: crate::cli::terrain::TerrainArg,
}

/// Stops the node on SIGINT/SIGTERM.
fn stop_flag() -> &'static AtomicBool {
    static STOP: AtomicBool = AtomicBool::new(false);
    extern "C" fn on_signal(_: i32) {
        STOP.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    let handler = on_signal as extern "C" fn(i32) as usize;
    unsafe {
        crate::c_signal(2, handler);
        crate::c_signal(15, handler);
    }
    &STOP
}

pub fn run(c: NodeCmd) -> anyhow::Result<()> {
    let stop = stop_flag();
    match c {
        NodeCmd::Sim(a) => {
            let opts = nodes::sim::SimOptions {
                realtime: a.realtime,
                gantry: !a.no_gantry,
                duration: a.duration,
                lockstep_timeout: std::time::Duration::from_millis(a.lockstep_timeout_ms),
                drop_height: a.drop_height,
                noise: a.plant.noise(a.no_noise)?,
                ethercat: a.ethercat,
                ethercat_latched: a.latched,
                solver_iterations: a.solver_iterations,
                solver_residual: a.solver_residual,
                perturbation: a.plant.perturbation(),
                plant_urdf: a.plant.plant_urdf.clone(),
                terrain: a.terrain.terrain(),
                pipelined: a.pipeline,
                ..Default::default()
            };
            let ecat = opts.ethercat.clone();
            let mut n = nodes::sim::SimNode::new(opts)?;
            if let Some(i) = ecat {
                use std::io::Write;
                println!("sim: SubDevices on {i}");
                std::io::stdout().flush()?;
            }
            nodes::run_alone("sim", &mut n as &mut dyn Node, Some(&a.url.bus_url()), stop)
        }
        NodeCmd::Estimator(a) => {
            let kind = a.estimator.as_deref().map(parse_kind).transpose()?;
            let mut n = nodes::estimator::EstimatorNode::new(a.config.as_deref(), kind)?;
            nodes::run_alone("estimator", &mut n, Some(&a.url.bus_url()), stop)
        }
        NodeCmd::Ctrl(a) => {
            let mut n = nodes::ctrl::CtrlNode::new(a.config.as_deref())?;
            nodes::run_alone("ctrl", &mut n, Some(&a.url.bus_url()), stop)
        }
        NodeCmd::Planner(a) => {
            let mut n = nodes::planner::PlannerNode::new(a.node.config.as_deref())?
                .with_terrain(a.terrain.terrain());
            if a.no_capture_step {
                n = n.without_capture();
            }
            nodes::run_alone("planner", &mut n, Some(&a.node.url.bus_url()), stop)
        }
        NodeCmd::Viz(a) => viz_node(a, stop),
        NodeCmd::Hw(a) => hw_node(a, stop),
    }
}

/// The hw node: bring the bus to OP, say `hw: OP`, cycle until SIGINT/SIGTERM.
fn hw_node(a: HwNodeArgs, stop: &AtomicBool) -> anyhow::Result<()> {
    use std::io::Write;
    let bus = a.bus.load()?;
    let master = a.bus.bring_up(&bus)?;
    let pacing = match a.lockstep_ms {
        Some(ms) => nodes::hw::Pacing::Lockstep(std::time::Duration::from_millis(ms)),
        None => nodes::hw::Pacing::Realtime,
    };
    let n = master.names().len();
    let mut node = nodes::hw::HwNode::new(master, &bus, pacing, a.arm)?;
    let mut lcm = lcm::Lcm::new(Some(&a.url.bus_url()))?;
    a.bus.realtime()?;
    node.attach(&mut lcm)?;
    println!(
        "hw: OP, {n} SubDevices{}",
        if a.arm { ", armed" } else { "" }
    );
    std::io::stdout().flush()?;
    let wait = if a.lockstep_ms.is_some() { 1 } else { 0 };
    while !stop.load(std::sync::atomic::Ordering::Relaxed) {
        match lcm.handle_timeout(wait).and_then(|_| lcm.handle_pending()) {
            Err(_) if stop.load(std::sync::atomic::Ordering::Relaxed) => break,
            r => r?,
        };
        node.poll(&mut lcm)?;
    }
    let (cycles, bad) = node.counts();
    eprintln!("hw: {cycles} cycles, {bad} with a bus error");
    Ok(())
}

/// The viz node: subscribe, say `viz: ready`, log until SIGINT/SIGTERM, then take what is
/// still queued, flush the sink and print the message counts.
fn viz_node(a: VizNodeArgs, stop: &AtomicBool) -> anyhow::Result<()> {
    use std::io::Write;
    let rec = a.sink.sink()?.open()?;
    let opts = viz::LoggerOptions {
        terrain: nodes::sim::terrain_in_the_world(&a.terrain.terrain())?
            .blocks()
            .to_vec(),
        ..a.sink.options()?
    };
    let mut n = nodes::viz::VizNode::new(rec, opts)?;
    let mut lcm = lcm::Lcm::new(Some(&a.url.bus_url()))?;
    n.attach(&mut lcm)?;
    println!("viz: ready");
    std::io::stdout().flush()?;
    let t0 = std::time::Instant::now();
    let cpu0 = nodes::viz::cpu_seconds();
    let stopped = || stop.load(std::sync::atomic::Ordering::Relaxed);
    while !stopped() {
        // the stop signal interrupts a waiting lcm_handle: that is not an error
        match lcm.handle_timeout(50).and_then(|_| lcm.handle_pending()) {
            Err(_) if stopped() => break,
            r => r?,
        };
        n.poll(&mut lcm)?;
    }
    // what is already on the socket still counts
    while lcm.handle_timeout(100)? {
        lcm.handle_pending()?;
    }
    n.poll(&mut lcm)?;
    let wall = t0.elapsed().as_secs_f64();
    let cpu = nodes::viz::cpu_seconds() - cpu0;
    n.flush()?;
    eprintln!(
        "{}; CPU {:.1} s over {:.1} s ({:.0} % of one core)",
        n.summary(),
        cpu,
        wall,
        100.0 * cpu / wall.max(1e-9)
    );
    Ok(())
}

/// Socket receive buffer every node (and `draco sim`'s recorder) asks for on udpm (4 MiB,
/// capped by `net.core.rmem_max`): an LCM socket receives every channel of the group, five
/// 1 kHz streams of ~7 MB/s, and the default 208 KiB overflows in a 30 ms stall
/// (docs/architecture.md, "Receive buffers").
pub const NODE_RECV_BUF: usize = 4 << 20;

/// `url` with `recv_buf_size=NODE_RECV_BUF` added when it is udpm and does not set one.
pub fn with_receive_buffer(url: &str) -> String {
    if !url.starts_with("udpm://") || url.contains("recv_buf_size") {
        return url.to_string();
    }
    let sep = if url.contains('?') { '&' } else { '?' };
    format!("{url}{sep}recv_buf_size={NODE_RECV_BUF}")
}

#[cfg(test)]
mod tests {
    use super::with_receive_buffer;

    #[test]
    fn a_node_url_gets_a_receive_buffer_once() {
        assert_eq!(
            with_receive_buffer("udpm://239.255.76.67:7667?ttl=0"),
            "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
        );
        assert_eq!(
            with_receive_buffer("udpm://239.255.76.67:7667"),
            "udpm://239.255.76.67:7667?recv_buf_size=4194304"
        );
        let set = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=1000";
        assert_eq!(with_receive_buffer(set), set);
        assert_eq!(with_receive_buffer("memq://"), "memq://");
    }
}
