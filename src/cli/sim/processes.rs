//! `draco sim` as separate processes on LCM (UDP multicast by default): the estimator, ctrl,
//! planner and sim nodes (and, `--via-ethercat`, the hw node driving the sim's software
//! SubDevices over a veth pair), each a child known by its name; this process drives the
//! scenario, records the log and watches the sim until it finishes.

use super::machine_probe::MachineProbe;
use super::{Setup, SimArgs};
use crate::nodes;
use crate::nodes::recorder::Stamps;
use anyhow::{bail, Context};
use lcmtypes::channels;
use std::path::Path;
use std::process::{Child, Command};
use std::time::Duration;

/// A child node that says a line (`viz: ready`, `hw: OP…`) once it is up.
fn spawn_ready(mut cmd: Command, what: &str, prefix: &str) -> anyhow::Result<Child> {
    use std::io::BufRead;
    let mut c = cmd
        .stdout(std::process::Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {what}"))?;
    let mut out = std::io::BufReader::new(c.stdout.take().expect("piped stdout"));
    let mut line = String::new();
    out.read_line(&mut line)?;
    if !line.starts_with(prefix) {
        let _ = c.kill();
        let st = c.wait()?;
        bail!("{what} did not start ({st}): {line}");
    }
    // keep draining its stdout so it never blocks on a full pipe
    std::thread::spawn(move || {
        let mut sink = String::new();
        while out.read_line(&mut sink).is_ok_and(|n| n > 0) {
            sink.clear();
        }
    });
    Ok(c)
}

/// One process of the stack, by name.
struct Proc {
    name: &'static str,
    child: Child,
}

/// The stack's processes (`draco sim` as processes), each known by its name. Dropping it
/// stops them as an operator would (SIGTERM: each prints its counters), killing any that
/// has not stopped within 3 s.
#[derive(Default)]
struct Stack(Vec<Proc>);

impl Stack {
    fn add(&mut self, name: &'static str, child: Child) {
        self.0.push(Proc { name, child });
    }

    /// Whether process `main` has finished (an error if it failed, or if any other process
    /// exited before it).
    fn main_finished(&mut self, main: &str) -> anyhow::Result<bool> {
        for p in &mut self.0 {
            let Some(st) = p.child.try_wait()? else {
                continue;
            };
            if p.name != main {
                bail!("the {} node exited early: {st}", p.name);
            }
            anyhow::ensure!(st.success(), "the {main} node failed: {st}");
            return Ok(true);
        }
        Ok(false)
    }
}

impl Drop for Stack {
    fn drop(&mut self) {
        for p in &mut self.0 {
            if let Ok(None) = p.child.try_wait() {
                // SAFETY: kill(2) on our own child's pid
                unsafe {
                    crate::c_kill(p.child.id() as i32, 15);
                }
            }
        }
        let deadline = std::time::Instant::now() + Duration::from_secs(3);
        for p in &mut self.0 {
            while matches!(p.child.try_wait(), Ok(None)) && std::time::Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = p.child.kill();
            let _ = p.child.wait();
        }
    }
}

/// The viz node as a child process: started before the other nodes, told to finish with
/// SIGTERM (it then drains the bus and flushes its .rrd).
struct VizChild(Child);

impl VizChild {
    fn start(exe: &Path, rrd: &Path, url: &str, terrain: &[String]) -> anyhow::Result<Self> {
        let mut cmd = Command::new(exe);
        cmd.args(["node", "viz", "--lcm-url", url, "--save"])
            .arg(rrd)
            .args(terrain);
        Ok(VizChild(spawn_ready(cmd, "draco node viz", "viz: ready")?))
    }

    fn finish(mut self) -> anyhow::Result<()> {
        // SAFETY: kill(2) on our own child's pid
        unsafe {
            crate::c_kill(self.0.id() as i32, 15);
        }
        let st = self.0.wait()?;
        anyhow::ensure!(st.success(), "the viz node failed: {st}");
        Ok(())
    }
}

impl Drop for VizChild {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

/// How a child node is started: this executable, the bus URL, and the controller
/// configuration for the nodes that take one.
struct Launcher {
    exe: std::path::PathBuf,
    url: String,
    config: Vec<String>,
}

impl Launcher {
    fn command(&self, args: &[&str], with_config: bool) -> Command {
        let mut cmd = Command::new(&self.exe);
        cmd.args(args)
            .args(if with_config { &self.config[..] } else { &[] })
            .args(["--lcm-url", &self.url]);
        cmd
    }

    fn spawn(&self, args: &[&str], with_config: bool) -> anyhow::Result<Child> {
        self.command(args, with_config)
            .spawn()
            .with_context(|| format!("starting draco {}", args.join(" ")))
    }
}

/// The sim node's arguments: the scenario's duration and drop height, the solver and the
/// plant's perturbations.
fn sim_node_args(a: &SimArgs, s: &Setup) -> Vec<String> {
    let mut args: Vec<String> = ["node", "sim", "--duration"].map(String::from).to_vec();
    args.extend([
        s.duration.to_string(),
        "--drop-height".into(),
        s.drop_height.to_string(),
    ]);
    if a.no_noise {
        args.push("--no-noise".into());
    }
    if let Some(n) = a.solver_iterations {
        args.extend(["--solver-iterations".into(), n.to_string()]);
    }
    if let Some(r) = a.solver_residual {
        args.extend(["--solver-residual".into(), r.to_string()]);
    }
    let plant = crate::cli::plant::PlantArgs {
        plant_urdf: s.plant_urdf.clone(),
        ..a.plant.clone()
    };
    args.extend(plant.to_args());
    args.extend(a.terrain.to_args());
    if a.pipeline {
        args.push("--pipeline".into());
    }
    args
}

/// Starts the nodes: estimator, ctrl, planner, then the sim (and the hw node).
fn start_stack(a: &SimArgs, s: &Setup, l: &Launcher) -> anyhow::Result<Stack> {
    let mut stack = Stack::default();
    let mut est_args = vec!["node", "estimator"];
    if let Some(k) = a.estimator.as_deref() {
        est_args.extend(["--estimator", k]);
    }
    stack.add("estimator", l.spawn(&est_args, false)?);
    stack.add("ctrl", l.spawn(&["node", "ctrl"], true)?);
    let terrain = a.terrain.to_args();
    let mut planner_args = vec!["node", "planner"];
    if a.no_capture_step {
        planner_args.push("--no-capture-step");
    }
    planner_args.extend(terrain.iter().map(String::as_str));
    stack.add("planner", l.spawn(&planner_args, true)?);
    std::thread::sleep(Duration::from_millis(300));
    let sim_args = sim_node_args(a, s);
    let mut sim_args: Vec<&str> = sim_args.iter().map(String::as_str).collect();
    if !a.via_ethercat {
        stack.add("sim", l.spawn(&sim_args, false)?);
        return Ok(stack);
    }
    let (master_end, device_end) = crate::cli::hw::VETH;
    hw_bridge::transport::create_veth(master_end, device_end)
        .context("--via-ethercat makes a veth pair: run as root in a network namespace")?;
    sim_args.extend(["--ethercat", device_end]);
    if a.realtime {
        // the plant steps after each reply, beside the controller, not inside the round trip
        sim_args.push("--latched");
    }
    let sim = l.command(&sim_args, false);
    stack.add(
        "sim",
        spawn_ready(sim, "draco node sim", "sim: SubDevices")?,
    );
    let mut hw_args = vec![
        "node",
        "hw",
        "--iface",
        master_end,
        "--arm",
        // the software SubDevices are a user-space process: a loaded machine can stall a
        // frame past ethercrab's 30 ms default
        "--pdu-timeout-ms",
        "250",
    ];
    if !a.realtime {
        hw_args.extend(["--lockstep-ms", "200"]);
    }
    let hw = l.command(&hw_args, false);
    stack.add("hw", spawn_ready(hw, "draco node hw", "hw: OP")?);
    Ok(stack)
}

/// Seconds of probe wakes beyond the scenario's duration the probe's buffers hold (stand-up
/// and shutdown).
const PROBE_MARGIN_S: f64 = 30.0;

/// What a real-time run watches (docs/architecture.md, "Lockstep and real time"): the
/// deadlines and the bridges on the bus, and the machine through its probe.
struct RealTimeWatch {
    deadlines: super::deadlines::Deadlines,
    probe: MachineProbe,
    period_us: f64,
    watchdog_us: f64,
}

impl RealTimeWatch {
    /// Starts the probe one priority above the stack, then puts this thread at the stack's
    /// SCHED_FIFO priority for the stack to inherit, and subscribes the watcher.
    fn start(a: &SimArgs, s: &Setup, lcm: &mut lcm::Lcm) -> anyhow::Result<Self> {
        let bus = hw_bridge::BusConfig::load(crate::robot::dir()?.ethercat_toml())?;
        let period = Duration::from_secs_f64(1.0 / bus.cycle_hz);
        let wakes = ((s.duration + PROBE_MARGIN_S) * bus.cycle_hz) as usize;
        let watchdog = Duration::from_secs_f64(bus.watchdog_ms * 1e-3);
        let probe = MachineProbe::start(a.rt_priority + 1, period, wakes, watchdog)?;
        fifo(a.rt_priority)?;
        Ok(RealTimeWatch {
            deadlines: super::deadlines::Deadlines::attach(lcm)?,
            probe,
            period_us: period.as_secs_f64() * 1e6,
            watchdog_us: watchdog.as_secs_f64() * 1e6,
        })
    }

    /// The summary's `deadlines`, `bridge_*` and `machine` (times on the probe's clock), into
    /// `extra`; says on stderr when the machine stalled past the watchdog.
    fn finish(self, extra: &mut serde_json::Map<String, serde_json::Value>) -> anyhow::Result<()> {
        extra.insert(
            "deadlines".into(),
            self.deadlines.summary(self.period_us, self.watchdog_us),
        );
        self.deadlines.bridge_summary(self.probe.started, extra);
        let mut report = self.probe.finish()?;
        if let Some(first) = report.first_stalls().first() {
            eprintln!(
                "draco sim: the machine stalled past the bridge's watchdog {} times (first on CPU \
                 {} at {:.3} s of the probe's clock, {:.1} ms late): a watchdog trip then is the \
                 machine's",
                report.stall_count(),
                first.cpu,
                first.at_s,
                first.late_ms
            );
        }
        extra.insert("machine".into(), report.summary());
        Ok(())
    }
}

/// Puts the calling thread at SCHED_FIFO `priority`, saying what needs the capability.
fn fifo(priority: i32) -> anyhow::Result<()> {
    hw_bridge::timing::set_fifo(priority)
        .with_context(|| format!("--realtime runs at SCHED_FIFO {priority}: needs CAP_SYS_NICE"))
}

/// Runs the scenario as processes; the recorder's report when it recorded, and the mode into
/// `extra`.
pub(super) fn run(
    a: &SimArgs,
    s: &mut Setup,
    log: Option<lcm::log::LogWriter>,
    extra: &mut serde_json::Map<String, serde_json::Value>,
) -> anyhow::Result<Option<nodes::recorder::RecordReport>> {
    let url = a
        .lcm_url
        .clone()
        .or_else(|| std::env::var("LCM_DEFAULT_URL").ok())
        .unwrap_or_else(|| channels::DEFAULT_URL.into());
    // the recorder and monitor, like the viz, must not lose messages in a stall
    let mut lcm = lcm::Lcm::new(Some(&crate::cli::node::with_receive_buffer(&url)))?;
    s.driver.attach(&mut lcm)?;
    let mut recorder = nodes::recorder::Recorder::start(&mut lcm, log, None, Stamps::Simulated)?;
    let launcher = Launcher {
        exe: std::env::current_exe()?,
        url,
        config: a
            .config
            .iter()
            .flat_map(|p| ["--config".to_string(), p.display().to_string()])
            .collect(),
    };
    // the viz first, and only once it listens, so it sees every message the log does
    let mut viewer = match &a.rrd {
        Some(p) => Some(VizChild::start(
            &launcher.exe,
            p,
            &launcher.url,
            &a.terrain.to_args(),
        )?),
        None => None,
    };
    // the stack's processes inherit the policy this thread takes here
    let watch = a
        .realtime
        .then(|| RealTimeWatch::start(a, s, &mut lcm))
        .transpose()?;
    let mut stack = start_stack(a, s, &launcher)?;
    if watch.is_some() {
        // The stack has its policy; this observer (recorder, deadlines, scenario driver), like
        // the viz, runs under time sharing, below the whole stack. Measured on the two-core VM
        // (balance, 15 s, 8 runs each), runs in which the machine probe saw a stall past the
        // watchdog and the watchdog tripped: this thread left at the stack's FIFO priority, 3
        // (13-100 ms); at FIFO 1, 3 (50 ms once a second); under time sharing, none
        // (docs/architecture.md, "Lockstep and real time").
        hw_bridge::timing::set_time_sharing().context("back to SCHED_OTHER")?;
    }
    loop {
        lcm.handle_timeout(5)?;
        lcm.handle_pending()?;
        s.driver.poll(&mut lcm)?;
        if let Some(r) = &mut recorder {
            r.poll()?;
        }
        if stack.main_finished("sim")? {
            break;
        }
    }
    drop(stack);
    if let Some(v) = viewer.take() {
        v.finish()?;
    }
    let report = recorder.map(|r| r.finish(&mut lcm)).transpose()?;
    let mode = match (a.via_ethercat, a.realtime) {
        (true, true) => "processes via EtherCAT, real time",
        (true, false) => "processes via EtherCAT",
        _ => "processes",
    };
    if let Some(w) = watch {
        w.finish(extra)?;
    }
    extra.insert("mode".into(), serde_json::json!(mode));
    Ok(report)
}
