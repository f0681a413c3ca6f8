//! `draco sim --scenario NAME`: DRACO 3 in Bullet with the estimator and the WBC, as separate
//! processes on LCM (default) or on one `memq://` bus in this process (`--in-process`); drives
//! the scenario through DRACO_USER_CMD and DRACO_SIM_CTRL, records an `.lcmlog` (`--log`) and
//! prints a summary computed from DRACO_SIM_TRUTH (`--json`).

use crate::nodes;
use crate::scenario::{self, Action, Monitor, PushSpec};
use anyhow::{bail, Context};
use lcmtypes::channels;
use lcmtypes::draco::{sim_truth_t, wbc_t};
use serde_json::Value;
mod deadlines;
mod in_process;
mod machine_probe;
mod processes;

use std::cell::RefCell;
use std::path::PathBuf;
use std::rc::Rc;
use std::time::Instant;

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
    /// Swing height (m) of the walking scenarios (default: the robot's `walking.swing_height`).
    #[arg(long)]
    pub swing_height: Option<f64>,
    /// Step time (s) of the walking scenarios: one double plus one single support, split as the
    /// robot's `walking.t_ds` and `t_ss` are (default: their sum).
    #[arg(long)]
    pub step_time: Option<f64>,
    /// Total turn (rad) of the walking scenarios.
    #[arg(long, allow_hyphen_values = true)]
    pub turn: Option<f64>,
    /// Total strafe (m) of the walking scenarios.
    #[arg(long, allow_hyphen_values = true)]
    pub strafe: Option<f64>,
    /// Send STOP this many seconds after the walking scenario's request.
    #[arg(long)]
    pub stop_after: Option<f64>,
    /// The reach scenario's target X,Y,Z (m): forward of the soles' midpoint, left of it,
    /// above the ground (default 0.4,0.3,0.8).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub reach_target: Option<String>,
    /// Controller and walking configuration for the ctrl and planner nodes (default
    /// robots/draco3/wbc.toml).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Direction of push_impulse's and push_step's impulses (default: lateral for push_impulse,
    /// forward for push_step).
    #[arg(long, value_enum)]
    pub push_axis: Option<scenario::PushAxis>,
    /// The largest impulse (N s) push_impulse and push_step try (default 20); past 20 give a
    /// `--duration` long enough for the levels, 3 s each after 6 s.
    #[arg(long)]
    pub impulse_cap: Option<f64>,
    /// Take no capture step when a push sends the ICP out of the support polygon (the
    /// planner's `--no-capture-step`): the ankle and the lean alone hold the robot.
    #[arg(long)]
    pub no_capture_step: bool,
    #[command(flatten)]
    pub terrain: crate::cli::terrain::TerrainArg,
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
    /// With --via-ethercat: the bridge paces the bus at 1 kHz on the wall clock (its watchdog
    /// in wall time) instead of waiting for each command; the summary's `deadlines` counts the
    /// samples the controller answered too late.
    #[arg(long, requires = "via_ethercat")]
    pub realtime: bool,
    /// With --realtime: the SCHED_FIFO priority every process of the stack runs at (needs
    /// CAP_SYS_NICE; the recorder and viz run at 1, below it, the machine probe one above).
    /// Under the default scheduler, on two cores, 28-57 % of the deadlines were missed and the
    /// robot fell; at FIFO 10, 2 of 15,000.
    #[arg(long, default_value_t = 10, requires = "realtime",
          value_parser = clap::value_parser!(i32).range(2..=98))]
    pub rt_priority: i32,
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
    /// Bullet steps on a thread of its own while the stack computes, so the command answering
    /// each sample acts one step later (1 ms of actuation delay, stated in the summary as
    /// `pipeline`; docs/architecture.md "Pipelined runs"). Not with --via-ethercat.
    #[arg(long, conflicts_with = "via_ethercat")]
    pub pipeline: bool,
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

/// A scenario's impulse levels with the `--impulse-cap` asked for, if any.
fn impulse_levels(
    levels: scenario::ImpulseLevels,
    cap: Option<f64>,
) -> anyhow::Result<scenario::ImpulseLevels> {
    match cap {
        None => Ok(levels),
        Some(c) if c.is_finite() && c >= levels.first => {
            Ok(scenario::ImpulseLevels { cap: c, ..levels })
        }
        Some(c) => bail!(
            "--impulse-cap {c}: the scenario's impulses start at {} N s",
            levels.first
        ),
    }
}

/// The push ramps and the force they want applied next, shared with the truth subscription.
/// A `--reach-target` that is not three finite numbers.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--reach-target {0:?}: expected X,Y,Z, three finite numbers (m)")]
pub struct ReachTargetError(String);

fn parse_target(s: &str) -> Result<[f64; 3], ReachTargetError> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| ReachTargetError(s.into()))?;
    match <[f64; 3]>::try_from(v) {
        Ok(t) if t.iter().all(|x| x.is_finite()) => Ok(t),
        _ => Err(ReachTargetError(s.into())),
    }
}

type SharedRamp = Rc<RefCell<scenario::PushDrive>>;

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
                r.borrow_mut().on_truth(&s, &m.borrow().true_soles());
            }
        })?;
        let m = self.monitor.clone();
        // the monitor takes the estimate in order, as the nodes do (docs/safety.md)
        let mut order = nodes::admission::SeqGuard::stream();
        lcm.subscribe::<lcmtypes::draco::state_t, _>(channels::STATE, 256, move |_, st| {
            use nodes::admission::Stamped;
            if order.admit(st.stamp()).is_ok() {
                m.borrow_mut().on_state(&st)
            }
        })?;
        let m = self.monitor.clone();
        lcm.subscribe::<lcmtypes::draco::plan_t, _>(channels::PLAN, 16, move |_, p| {
            m.borrow_mut().on_plan(&p)
        })?;
        let m = self.monitor.clone();
        lcm.subscribe::<wbc_t, _>(channels::WBC, 256, move |_, w| m.borrow_mut().on_wbc(w))?;
        Ok(())
    }

    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let t = self.monitor.borrow().t;
        if let Some(r) = &self.ramp {
            let next = std::mem::take(&mut r.borrow_mut().pending);
            for p in next {
                let c = lcmtypes::draco::sim_ctrl_t {
                    utime: nodes::utime(t),
                    action: lcmtypes::draco::sim_ctrl_t::PUSH,
                    force: p.force,
                    duration: p.duration,
                    ..Default::default()
                };
                lcm.publish(channels::SIM_CTRL, &c)?;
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
                    lcm.publish(channels::USER_CMD, &c)?;
                }
                Action::Sim(c) => {
                    let mut c = c.clone();
                    c.utime = nodes::utime(t);
                    lcm.publish(channels::SIM_CTRL, &c)?;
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

/// What a run of the scenario needs, made from the arguments before any node starts.
pub(super) struct Setup {
    duration: f64,
    drop_height: f64,
    /// Where the perturbed URDF goes when the plant's masses differ from the model's.
    plant_urdf: Option<PathBuf>,
    estimator: Option<estimator::Kind>,
    driver: Driver,
    monitor: Rc<RefCell<Monitor>>,
    ramp: Option<SharedRamp>,
}

fn setup(a: &SimArgs) -> anyhow::Result<Setup> {
    let estimator = a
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
        swing_height: a.swing_height,
        step_time: a.step_time,
        turn: a.turn,
        strafe: a.strafe,
        stop_after: a.stop_after,
    };
    let target = a.reach_target.as_deref().map(parse_target).transpose()?;
    let sc = scenario::build(a.scenario, a.duration, &pushes, &walk, target)?;
    // the perturbed URDF goes beside the run's log (or into the temporary directory)
    let plant_urdf = a.plant.perturbation().changes_urdf().then(|| {
        a.plant.plant_urdf.clone().unwrap_or_else(|| {
            sim_bridge::perturb::Perturbation::default_urdf_path(a.log.as_deref())
        })
    });
    let mut m = Monitor::new(sc.kind)?;
    let terrain = a.terrain.terrain();
    if !terrain.is_flat() {
        m.on_terrain(crate::nodes::sim::terrain_in_the_world(&terrain)?);
    }
    if let Some(r) = &sc.reach {
        m.watch_reach(r);
    }
    let monitor = Rc::new(RefCell::new(m));
    let ramp = match sc.kind {
        scenario::ScenarioKind::PushImpulse => Some(scenario::PushDrive::impulses(
            a.push_axis.unwrap_or(scenario::PushAxis::Lateral),
            impulse_levels(scenario::ImpulseLevels::ANKLE, a.impulse_cap)?,
        )),
        scenario::ScenarioKind::PushStep => Some(scenario::PushDrive::impulses(
            a.push_axis.unwrap_or(scenario::PushAxis::Forward),
            impulse_levels(scenario::ImpulseLevels::STEPPING, a.impulse_cap)?,
        )),
        scenario::ScenarioKind::PushConst => Some(scenario::PushDrive::held()),
        _ => None,
    }
    .map(|d| Rc::new(RefCell::new(d)));
    Ok(Setup {
        duration: sc.duration,
        drop_height: sc.drop_height,
        plant_urdf,
        estimator,
        driver: Driver {
            scenario: sc,
            next: 0,
            cmd_id: 0,
            monitor: monitor.clone(),
            wall_start: None,
            ramp: ramp.clone(),
        },
        monitor,
        ramp,
    })
}

/// Runs the scenario and prints its summary; `Ok(false)` when the robot fell or a check of
/// the scenario failed (`crate::checks`), named in the summary's `failed`.
pub fn run(a: SimArgs) -> anyhow::Result<bool> {
    let mut s = setup(&a)?;
    let log = a
        .log
        .as_ref()
        .map(|p| {
            lcm::log::LogWriter::create(p).with_context(|| format!("creating {}", p.display()))
        })
        .transpose()?;
    let mut extra = serde_json::Map::new();
    extra.insert(
        "plant".into(),
        plant_summary(&a.plant.perturbation(), s.plant_urdf.as_deref()),
    );
    // a pipelined run's commands act one step later than they would in lockstep
    extra.insert(
        "pipeline".into(),
        serde_json::json!({"enabled": a.pipeline, "actuation_delay_steps": u8::from(a.pipeline)}),
    );
    let report = if a.in_process {
        in_process::run(&a, &mut s, log, &mut extra)?
    } else {
        processes::run(&a, &mut s, log, &mut extra)?
    };
    if let Some(r) = &s.ramp {
        for (key, held) in r.borrow().summary() {
            extra.insert(key.into(), serde_json::json!(held));
        }
        if let Some(first) = r.borrow().ramps.first().filter(|r| r.impulse) {
            extra.insert("push_axis".into(), serde_json::json!(first.axis.name()));
            extra.insert("capture_step".into(), serde_json::json!(!a.no_capture_step));
            if let Some((max, total)) = r.borrow().steps() {
                extra.insert("recovery_steps_max".into(), serde_json::json!(max));
                extra.insert("recovery_steps".into(), serde_json::json!(total));
            }
        }
    }
    // a recording that lost messages must say so, not end as if it were whole
    let (lost, first) = report.map(|r| r.log_errors).unwrap_or_default();
    if let (Some(path), Some(e)) = (&a.log, first) {
        bail!(
            "{}: {lost} messages could not be written (first: {e})",
            path.display()
        );
    }
    let mut summary = s.monitor.borrow().summary(s.driver.rtf(), extra);
    let passed = crate::checks::judge(a.scenario, &mut summary);
    print_summary(&a, &summary, s.duration);
    if !passed {
        let failed: Vec<&str> = summary["failed"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(Value::as_str)
            .collect();
        eprintln!(
            "draco sim: scenario {} failed: {}",
            a.scenario.name(),
            failed.join("; ")
        );
    }
    Ok(passed)
}

/// The summary as JSON (`--json`) or one line per entry.
fn print_summary(a: &SimArgs, summary: &Value, duration: f64) {
    if a.json {
        println!("{summary}");
        return;
    }
    println!("scenario {} ({} s simulated)", a.scenario.name(), duration);
    for (k, v) in summary.as_object().into_iter().flatten() {
        println!("  {k:<20} {v}");
    }
    if let Some(l) = &a.log {
        println!("  log                  {}", l.display());
    }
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
