//! `draco sim --scenario NAME`: DRACO 3 in Bullet with the estimator and the WBC, as separate
//! processes on LCM (default) or on one `memq://` bus in this process (`--in-process`); drives
//! the scenario through DRACO_USER_CMD and DRACO_SIM_CTRL, records an `.lcmlog` (`--log`) and
//! prints a summary computed from DRACO_SIM_TRUTH (`--json`).

use crate::nodes::{self, Node};
use crate::scenario::{self, Action, Monitor, PushSpec};
use anyhow::{bail, Context};
use lcmtypes::channels;
use lcmtypes::draco::{sim_truth_t, wbc_t};
use serde_json::Value;
use std::cell::RefCell;
use std::path::PathBuf;
use std::process::{Child, Command};
use std::rc::Rc;
use std::time::{Duration, Instant};

#[derive(clap::Args)]
pub struct SimArgs {
    /// The scenario (`--help` describes each).
    #[arg(long, value_enum, default_value = "balance")]
    pub scenario: scenario::ScenarioKind,
    /// Run every node in this process on memq:// instead of separate processes.
    #[arg(long)]
    pub in_process: bool,
    /// Record every channel to this .lcmlog.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Write a rerun .rrd of the run (the viz node's recording).
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Simulated duration (s); default: the scenario's.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Push: T,FX,FY,FZ,DURATION (world force at the torso CoM from time T). Repeatable.
    #[arg(long, value_name = "T,FX,FY,FZ,DURATION", allow_hyphen_values = true)]
    pub push: Vec<String>,
    /// Footsteps of `--scenario walk` (and the other walking scenarios).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Step length (m) of the walking scenarios.
    #[arg(long, allow_hyphen_values = true)]
    pub step_length: Option<f64>,
    /// Total turn (rad) of the walking scenarios.
    #[arg(long, allow_hyphen_values = true)]
    pub turn: Option<f64>,
    /// Total strafe (m) of the walking scenarios.
    #[arg(long, allow_hyphen_values = true)]
    pub strafe: Option<f64>,
    /// Send STOP this many seconds after the walking scenario's request.
    #[arg(long)]
    pub stop_after: Option<f64>,
    /// Controller and walking configuration for the ctrl and planner nodes (default
    /// robots/draco3/wbc.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Estimator: kinematic or kf (default: robots/draco3/estimator.toml's `kind`).
    #[arg(long)]
    pub estimator: Option<String>,
    /// Perfect sensors (default: the noise of robots/draco3/sensors.toml).
    #[arg(long)]
    pub no_noise: bool,
    /// LCM URL for the separate-process mode.
    #[arg(long)]
    pub lcm_url: Option<String>,
    /// Hardware in the loop: the sim serves the robot as software EtherCAT SubDevices on a
    /// veth pair and `draco node hw` drives them (lockstep), so the controller reaches Bullet
    /// through the real bridge path. Needs CAP_NET_ADMIN and CAP_NET_RAW (root in a private
    /// network namespace).
    #[arg(long, conflicts_with = "in_process")]
    pub via_ethercat: bool,
    /// Bullet constraint-solver iterations per step (default 50; fewer is faster and softer).
    #[arg(long)]
    pub solver_iterations: Option<usize>,
    /// Bullet solver residual threshold (m²/s², default Bullet's 1e-7): the solver stops
    /// iterating below it. 1e-4 is faster (see `draco bench sim`) but moves touchdown timing.
    #[arg(long)]
    pub solver_residual: Option<f64>,
    /// How the plant differs from the model the estimator and controller use.
    #[command(flatten)]
    pub plant: crate::cli::plant::PlantArgs,
}

/// The parts of the in-process loop.
#[derive(Clone, Copy)]
enum Part {
    Dispatch,
    Estimator,
    PlannerDriver,
    Ctrl,
    Recorder,
    Sim,
}

/// Wall time of each part of the in-process loop (s).
#[derive(Default)]
struct WallTimes([f64; 6]);

impl WallTimes {
    /// Adds the time since `t` to `part` and restarts `t`.
    fn lap(&mut self, t: &mut Instant, part: Part) {
        let now = Instant::now();
        self.0[part as usize] += (now - *t).as_secs_f64();
        *t = now;
    }

    /// `wall_s` of the summary; `plant` is the sim node's time in the plant (Bullet's step
    /// and the state read), the rest of `sim` is its sensor model and publishing. `recorder`
    /// is only the check on the recorder thread: copying messages to it, and waiting when its
    /// queue is full, count as `lcm_dispatch`.
    fn summary(&self, plant: f64) -> serde_json::Value {
        let w = &self.0;
        serde_json::json!({
            "lcm_dispatch": w[Part::Dispatch as usize],
            "estimator": w[Part::Estimator as usize],
            "planner_and_driver": w[Part::PlannerDriver as usize],
            "ctrl": w[Part::Ctrl as usize],
            "recorder": w[Part::Recorder as usize],
            "sim_plant": plant,
            "sim_rest": w[Part::Sim as usize] - plant,
        })
    }
}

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

fn parse_push(s: &str) -> anyhow::Result<PushSpec> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .with_context(|| format!("--push {s}"))?;
    if v.len() != 5 || v.iter().any(|x| !x.is_finite()) || v[4] < 0.0 {
        bail!("--push takes T,FX,FY,FZ,DURATION (5 finite numbers, DURATION >= 0), got {s}");
    }
    Ok(PushSpec {
        t: v[0],
        force: [v[1], v[2], v[3]],
        duration: v[4],
    })
}

/// A push driver and the force it wants applied next, shared with the truth subscription.
type SharedRamp = Rc<RefCell<(scenario::PushRamp, Option<f64>)>>;

/// The scenario driver and recorder, on its own subscriptions.
struct Driver {
    scenario: scenario::Scenario,
    next: usize,
    cmd_id: i64,
    monitor: Rc<RefCell<Monitor>>,
    wall_start: Option<Instant>,
    ramp: Option<SharedRamp>,
}

impl Driver {
    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let m = self.monitor.clone();
        let ramp = self.ramp.clone();
        lcm.subscribe::<sim_truth_t, _>(channels::SIM_TRUTH, 256, move |_, s| {
            m.borrow_mut().on_truth(&s);
            if let Some(r) = &ramp {
                let mut r = r.borrow_mut();
                if let Some(f) = r.0.on_truth(&s) {
                    r.1 = Some(f);
                }
            }
        })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        let m = self.monitor.clone();
        // the monitor takes the estimate in order, as the nodes do (docs/safety.md)
        let mut order = nodes::admission::SeqGuard::stream();
        lcm.subscribe::<lcmtypes::draco::state_t, _>(channels::STATE, 256, move |_, st| {
            use nodes::admission::Stamped;
            if order.admit(st.stamp()).is_ok() {
                m.borrow_mut().on_state(&st)
            }
        })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        let m = self.monitor.clone();
        lcm.subscribe::<lcmtypes::draco::plan_t, _>(channels::PLAN, 16, move |_, p| {
            m.borrow_mut().on_plan(&p)
        })
        .map_err(|e| anyhow::anyhow!("{e}"))?;
        let m = self.monitor.clone();
        lcm.subscribe::<wbc_t, _>(channels::WBC, 256, move |_, w| m.borrow_mut().on_wbc(w))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        Ok(())
    }

    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let t = self.monitor.borrow().t;
        if let Some(r) = &self.ramp {
            let next = r.borrow_mut().1.take();
            if let Some(f) = next {
                let c = lcmtypes::draco::sim_ctrl_t {
                    utime: nodes::utime(t),
                    action: lcmtypes::draco::sim_ctrl_t::PUSH,
                    force: [0.0, f, 0.0],
                    duration: r.borrow().0.push_duration(),
                    ..Default::default()
                };
                lcm.publish(channels::SIM_CTRL, &c)
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
            }
        }
        if self.wall_start.is_none() && t > 0.0 {
            self.wall_start = Some(Instant::now());
        }
        while self.next < self.scenario.events.len() && self.scenario.events[self.next].0 <= t {
            match &self.scenario.events[self.next].1 {
                Action::User(c) => {
                    let mut c = c.clone();
                    self.cmd_id += 1;
                    c.cmd_id = self.cmd_id;
                    c.utime = nodes::utime(t);
                    lcm.publish(channels::USER_CMD, &c)
                        .map_err(|e| anyhow::anyhow!("{e}"))?;
                }
                Action::Sim(c) => {
                    let mut c = c.clone();
                    c.utime = nodes::utime(t);
                    lcm.publish(channels::SIM_CTRL, &c)
                        .map_err(|e| anyhow::anyhow!("{e}"))?;
                }
            }
            self.next += 1;
        }
        Ok(())
    }

    fn rtf(&self) -> f64 {
        let t = self.monitor.borrow().t;
        self.wall_start
            .map_or(0.0, |w| t / w.elapsed().as_secs_f64().max(1e-9))
    }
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
    fn start(exe: &std::path::Path, rrd: &std::path::Path, url: &str) -> anyhow::Result<Self> {
        let mut cmd = Command::new(exe);
        cmd.args(["node", "viz", "--lcm-url", url, "--save"])
            .arg(rrd);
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

/// Runs the scenario and prints its summary; `Ok(false)` when the robot fell or a check of
/// the scenario failed (`crate::checks`), named in the summary's `failed`.
pub fn run(a: SimArgs) -> anyhow::Result<bool> {
    let kind = a
        .estimator
        .as_deref()
        .map(crate::cli::node::parse_kind)
        .transpose()?;
    let pushes = a
        .push
        .iter()
        .map(|s| parse_push(s))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let walk = scenario::WalkSpec {
        config: a.config.clone(),
        steps: a.steps,
        step_length: a.step_length,
        turn: a.turn,
        strafe: a.strafe,
        stop_after: a.stop_after,
    };
    let sc = scenario::build(a.scenario, a.duration, &pushes, &walk)?;
    let perturbation = a.plant.perturbation();
    // the perturbed URDF goes beside the run's log (or into the temporary directory)
    let plant_urdf = perturbation.changes_urdf().then(|| {
        a.plant.plant_urdf.clone().unwrap_or_else(|| {
            sim_bridge::perturb::Perturbation::default_urdf_path(a.log.as_deref())
        })
    });
    let duration = sc.duration;
    let drop_height = sc.drop_height;
    let monitor = Rc::new(RefCell::new(Monitor::new(sc.kind)?));
    let impulse = sc.kind == scenario::ScenarioKind::PushImpulse;
    let ramp = (impulse || sc.kind == scenario::ScenarioKind::PushConst).then(|| {
        Rc::new(RefCell::new((
            scenario::PushRamp {
                impulse,
                ..Default::default()
            },
            None,
        )))
    });
    let mut driver = Driver {
        scenario: sc,
        next: 0,
        cmd_id: 0,
        monitor: monitor.clone(),
        wall_start: None,
        ramp: ramp.clone(),
    };
    let log = a
        .log
        .as_ref()
        .map(|p| {
            lcm::log::LogWriter::create(p).with_context(|| format!("creating {}", p.display()))
        })
        .transpose()?;
    let mut report = None;
    let mut extra = serde_json::Map::new();
    extra.insert(
        "plant".into(),
        plant_summary(&perturbation, plant_urdf.as_deref()),
    );
    if a.in_process {
        let mut lcm = lcm::Lcm::new(Some("memq://")).map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut sim = nodes::sim::SimNode::new(nodes::sim::SimOptions {
            duration: Some(duration),
            drop_height,
            solver_iterations: a.solver_iterations,
            solver_residual: a.solver_residual,
            noise: a.plant.noise(a.no_noise)?,
            perturbation: a.plant.perturbation(),
            plant_urdf: plant_urdf.clone(),
            ..Default::default()
        })?;
        let mut est = nodes::estimator::EstimatorNode::new(None, kind)?;
        let mut ctl = nodes::ctrl::CtrlNode::new(a.config.as_deref())?;
        let mut pln = nodes::planner::PlannerNode::new(a.config.as_deref())?;
        driver.attach(&mut lcm)?;
        // the .lcmlog and the rerun recording are written on a thread of their own
        let logger = match &a.rrd {
            Some(p) => Some(viz::Logger::new(
                viz::Sink::Save(p.clone()).open()?,
                viz::LoggerOptions::draco3(crate::robot::dir()?),
            )?),
            None => None,
        };
        let mut recorder = nodes::recorder::Recorder::start(&mut lcm, log, logger)?;
        est.attach(&mut lcm)?;
        pln.attach(&mut lcm)?;
        ctl.attach(&mut lcm)?;
        sim.attach(&mut lcm)?;
        // wall time per part of the loop: where the real-time factor goes
        let mut wall = WallTimes::default();
        loop {
            let mut t = Instant::now();
            lcm.handle_pending().map_err(|e| anyhow::anyhow!("{e}"))?;
            wall.lap(&mut t, Part::Dispatch);
            est.poll(&mut lcm)?;
            wall.lap(&mut t, Part::Estimator);
            lcm.handle_pending().map_err(|e| anyhow::anyhow!("{e}"))?;
            wall.lap(&mut t, Part::Dispatch);
            driver.poll(&mut lcm)?;
            pln.poll(&mut lcm)?;
            wall.lap(&mut t, Part::PlannerDriver);
            lcm.handle_pending().map_err(|e| anyhow::anyhow!("{e}"))?;
            wall.lap(&mut t, Part::Dispatch);
            ctl.poll(&mut lcm)?;
            wall.lap(&mut t, Part::Ctrl);
            lcm.handle_pending().map_err(|e| anyhow::anyhow!("{e}"))?;
            wall.lap(&mut t, Part::Dispatch);
            if let Some(r) = &mut recorder {
                r.poll()?;
            }
            wall.lap(&mut t, Part::Recorder);
            let more = sim.poll(&mut lcm)?;
            wall.lap(&mut t, Part::Sim);
            if !more {
                break;
            }
        }
        lcm.handle_pending().map_err(|e| anyhow::anyhow!("{e}"))?;
        if let Some(r) = recorder {
            let rep = r.finish(&mut lcm)?;
            if let Some(v) = &rep.viz {
                eprintln!("{}", nodes::viz::summary(v));
            }
            report = Some(rep);
        }
        extra.insert(
            "lockstep_timeouts".into(),
            serde_json::json!(sim.lockstep_timeouts()),
        );
        extra.insert("mode".into(), serde_json::json!("in-process"));
        extra.insert("wall_s".into(), wall.summary(sim.plant_wall_s()));
        extra.insert("plans_published".into(), serde_json::json!(pln.published));
        extra.insert("plans_refused".into(), serde_json::json!(pln.refused.0));
        extra.insert(
            "ctrl_plans_refused".into(),
            serde_json::json!(ctl.plans_refused.0),
        );
    } else {
        let exe = std::env::current_exe()?;
        let url = a
            .lcm_url
            .clone()
            .or_else(|| std::env::var("LCM_DEFAULT_URL").ok())
            .unwrap_or_else(|| channels::DEFAULT_URL.into());
        // the recorder and monitor, like the viz, must not lose messages in a stall
        let mut lcm = lcm::Lcm::new(Some(&crate::cli::node::with_receive_buffer(&url)))
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        driver.attach(&mut lcm)?;
        let mut recorder = nodes::recorder::Recorder::start(&mut lcm, log, None)?;
        let config: Vec<String> = a
            .config
            .iter()
            .flat_map(|p| ["--config".to_string(), p.display().to_string()])
            .collect();
        let spawn = |args: &[&str], with_config: bool| -> anyhow::Result<Child> {
            Command::new(&exe)
                .args(args)
                .args(if with_config { &config[..] } else { &[] })
                .args(["--lcm-url", &url])
                .spawn()
                .with_context(|| format!("starting draco {}", args.join(" ")))
        };
        // the viz first, and only once it listens, so it sees every message the log does
        let mut viewer = match &a.rrd {
            Some(p) => Some(VizChild::start(&exe, p, &url)?),
            None => None,
        };
        let mut stack = Stack::default();
        let est_args = [
            &["node", "estimator"][..],
            &a.estimator
                .as_deref()
                .map(|k| vec!["--estimator", k])
                .unwrap_or_default()[..],
        ]
        .concat();
        stack.add("estimator", spawn(&est_args, false)?);
        stack.add("ctrl", spawn(&["node", "ctrl"], true)?);
        stack.add("planner", spawn(&["node", "planner"], true)?);
        std::thread::sleep(Duration::from_millis(300));
        let (d, h) = (format!("{duration}"), format!("{drop_height}"));
        let mut sim_args = vec!["node", "sim", "--duration", &d, "--drop-height", &h];
        if a.no_noise {
            sim_args.push("--no-noise");
        }
        let iters = a.solver_iterations.map(|n| n.to_string());
        if let Some(n) = &iters {
            sim_args.extend(["--solver-iterations", n]);
        }
        let residual = a.solver_residual.map(|r| r.to_string());
        if let Some(r) = &residual {
            sim_args.extend(["--solver-residual", r]);
        }
        let plant_args = crate::cli::plant::PlantArgs {
            plant_urdf: plant_urdf.clone(),
            ..a.plant.clone()
        }
        .to_args();
        sim_args.extend(plant_args.iter().map(String::as_str));
        let (master_end, device_end) = crate::cli::hw::VETH;
        if a.via_ethercat {
            hw_bridge::transport::create_veth(master_end, device_end)
                .context("--via-ethercat makes a veth pair: run as root in a network namespace")?;
            sim_args.extend(["--ethercat", device_end]);
            let mut cmd = Command::new(&exe);
            cmd.args(&sim_args).args(["--lcm-url", &url]);
            stack.add(
                "sim",
                spawn_ready(cmd, "draco node sim", "sim: SubDevices")?,
            );
        } else {
            stack.add("sim", spawn(&sim_args, false)?);
        }
        if a.via_ethercat {
            let mut cmd = Command::new(&exe);
            cmd.args([
                "node",
                "hw",
                "--iface",
                master_end,
                "--arm",
                "--lockstep-ms",
                "200",
                // the software SubDevices are a user-space process: a loaded machine can
                // stall a frame past ethercrab's 30 ms default
                "--pdu-timeout-ms",
                "250",
            ])
            .args(["--lcm-url", &url]);
            stack.add("hw", spawn_ready(cmd, "draco node hw", "hw: OP")?);
        }
        loop {
            lcm.handle_timeout(5).map_err(|e| anyhow::anyhow!("{e}"))?;
            lcm.handle_pending().map_err(|e| anyhow::anyhow!("{e}"))?;
            driver.poll(&mut lcm)?;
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
        if let Some(r) = recorder {
            report = Some(r.finish(&mut lcm)?);
        }
        let mode = if a.via_ethercat {
            "processes via EtherCAT"
        } else {
            "processes"
        };
        extra.insert("mode".into(), serde_json::json!(mode));
    }
    if let Some(r) = &ramp {
        let r = &r.borrow().0;
        let key = if r.impulse {
            "impulse_max_ns"
        } else {
            "push_max_held_n"
        };
        extra.insert(key.into(), serde_json::json!(r.max_held));
    }
    // a recording that lost messages must say so, not end as if it were whole
    let (lost, first) = report.map(|r| r.log_errors).unwrap_or_default();
    if let (Some(path), Some(e)) = (&a.log, first) {
        bail!(
            "{}: {lost} messages could not be written (first: {e})",
            path.display()
        );
    }
    let mut summary = monitor.borrow().summary(driver.rtf(), extra);
    let passed = crate::checks::judge(a.scenario, &mut summary);
    if a.json {
        println!("{summary}");
    } else {
        println!("scenario {} ({} s simulated)", a.scenario.name(), duration);
        for (k, v) in summary.as_object().unwrap() {
            println!("  {k:<20} {v}");
        }
        if let Some(l) = &a.log {
            println!("  log                  {}", l.display());
        }
    }
    if !passed {
        eprintln!(
            "draco sim: scenario {} failed: {}",
            a.scenario.name(),
            summary["failed"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join("; ")
        );
    }
    Ok(passed)
}

/// The summary's `plant`: how the simulated robot differed from the model, and the URDF it
/// was loaded from when its masses did.
fn plant_summary(
    p: &sim_bridge::perturb::Perturbation,
    urdf: Option<&std::path::Path>,
) -> serde_json::Value {
    serde_json::json!({
        "urdf": urdf.map(|u| u.display().to_string()),
        "mass_scale": p.mass_scale,
        "link_mass": p.link_mass,
        "torso_com_offset_m": p.torso_com_offset,
        "friction": p.friction,
        "joint_friction_nm": p.joint_friction,
        "actuation_delay_steps": p.actuation_delay_steps,
        "sensor_delay_steps": p.sensor_delay_steps,
        "imu_tilt_rad": p.imu_tilt,
        "encoder_offset_rad": p.encoder_offset,
    })
}
