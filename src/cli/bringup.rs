//! `draco bringup check SCRIPT` and `draco bringup run SCRIPT --target sim` (docs/bringup.md).

use crate::bringup::{self, check, faults::Fault, report, script::Script, target::Target};
use std::path::PathBuf;

#[derive(clap::Subcommand)]
pub enum BringupCmd {
    /// Prove a script before anything moves: every step reachable, every actuator tested,
    /// every motion and gain inside the safety gate (exit 1 when not).
    Check {
        /// The script (robots/draco3/bringup.toml).
        script: PathBuf,
    },
    /// Run a script: each step's gates decide; a failed step leaves the robot in damping and
    /// exits 1, naming it.
    Run(RunArgs),
}

#[derive(clap::Args)]
pub struct RunArgs {
    /// The script (robots/draco3/bringup.toml).
    script: PathBuf,
    /// Where it runs.
    #[arg(long, value_enum)]
    target: Target,
    /// The robot's EtherCAT interface (`--target hw`; raw frames, CAP_NET_RAW).
    #[arg(long)]
    iface: Option<String>,
    /// Resume at this step (safety steps and the arming always run).
    #[arg(long)]
    from: Option<String>,
    /// Inject FAULT[:BOARD][=VALUE] (repeatable): polarity, gear, stuck_encoder,
    /// encoder_jump, zero_offset, imu_freeze, imu_flip, foot_offset, torque_constant, overheat
    /// on sim; the bus faults (product,
    /// revision, swap, missing, extra, param, drop_frames, frame_loss, delay) need hil or hw.
    #[arg(long = "inject")]
    faults: Vec<Fault>,
    /// The calibration ledger (default beside the robot directory: draco3-calibration-TARGET.toml, on hw draco3-calibration.toml).
    #[arg(long)]
    ledger: Option<PathBuf>,
    /// Seed of the sensor noise (default: sensors.toml's).
    #[arg(long)]
    noise_seed: Option<u64>,
    /// Record every cycle (DRACO_SENSORS, DRACO_COMMAND, DRACO_BRIDGE_STATUS) to this .lcmlog.
    #[arg(long)]
    log: Option<PathBuf>,
    /// Write the run for the rerun viewer to this .rrd (from its recording: with no --log, the
    /// .lcmlog is written beside it).
    #[arg(long)]
    rrd: Option<PathBuf>,
    /// Write report.json and report.md here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Let the parameters step write each board's .params file before reading it back (each
    /// write is logged); without it the boards' parameters are only read.
    #[arg(long)]
    write_params: bool,
    /// Print the JSON report instead of the Markdown.
    #[arg(long)]
    json: bool,
}

/// The 3-D scene's rate in a bring-up's .rrd (Hz of robot time; the plots have every cycle),
/// as `draco log to-rrd`'s default.
const VIZ_RATE_HZ: f64 = 60.0;

/// Runs `draco bringup`; `Ok(false)` when the script or the robot failed.
pub fn run(c: BringupCmd) -> anyhow::Result<bool> {
    match c {
        BringupCmd::Check { script } => check_script(&script),
        BringupCmd::Run(a) => run_script(a),
    }
}

fn check_script(path: &std::path::Path) -> anyhow::Result<bool> {
    let script = Script::load(path)?;
    let dir = crate::robot::dir()?;
    let model = model::draco3(dir, model::BaseKind::Floating)?;
    let bus = hw_bridge::BusConfig::load(dir.ethercat_toml())?;
    let map = hw_bridge::ActuationMap::new(&bus, &model)?;
    let gate = hw_bridge::SafetyConfig::new(&bus, &map, map.limits(&model));
    let r = check::check(&script, &gate, map.names());
    for f in &r.findings {
        println!("{}: {}", f.step, f.problem);
    }
    println!(
        "{}: {} steps, the joint test covers {} of {} actuators: {}",
        path.display(),
        script.step.len(),
        r.covered.len(),
        map.len(),
        if r.ok() { "ok" } else { "REFUSED" }
    );
    Ok(r.ok())
}

fn run_script(a: RunArgs) -> anyhow::Result<bool> {
    let script = Script::load(&a.script)?;
    if !check_script(&a.script)? {
        anyhow::bail!(
            "{}: the script does not pass draco bringup check",
            a.script.display()
        );
    }
    let ledger = match &a.ledger {
        Some(p) => p.clone(),
        None => bringup::ledger::Ledger::default_path(crate::robot::dir()?, a.target),
    };
    let mut session = match a.target {
        Target::Sim => bringup::target::sim_session(&a.faults, a.noise_seed, ledger)?,
        Target::Hil => bringup::target::hil_session(&a.faults, a.noise_seed, ledger)?,
        Target::Hw => {
            let iface = a.iface.as_deref().ok_or_else(|| {
                anyhow::anyhow!("--target hw needs --iface IF (the robot's EtherCAT port)")
            })?;
            bringup::target::hw_session(iface, &a.faults, ledger)?
        }
    };
    session.write_params = a.write_params;
    let log = a
        .log
        .clone()
        .or_else(|| a.rrd.as_ref().map(|r| r.with_extension("lcmlog")));
    if let Some(path) = &log {
        let joints = session.robot.model().njoints();
        session.recording = Some(bringup::record::Recording::create(path, joints)?);
    }
    let run = bringup::run(&script, session, a.from.as_deref())?;
    if let (Some(log), Some(rrd)) = (&log, &a.rrd) {
        crate::cli::log::lcmlog_to_rrd(log, rrd, VIZ_RATE_HZ, (0.0, f64::INFINITY))?;
    }
    let header = report::Header {
        script: &a.script.display().to_string(),
        target: a.target.name(),
        faults: a.faults.iter().map(|f| f.text.clone()).collect(),
        log: log.as_ref().map(|p| p.display().to_string()),
        rrd: a.rrd.as_ref().map(|p| p.display().to_string()),
    };
    let json = report::json(&header, &run);
    let md = report::markdown(&header, &run);
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir)?;
        std::fs::write(
            dir.join("report.json"),
            serde_json::to_string_pretty(&json)?,
        )?;
        std::fs::write(dir.join("report.md"), &md)?;
    }
    if a.json {
        println!("{json}");
    } else {
        print!("{md}");
    }
    if let Some(s) = run.failed_step() {
        let what: Vec<String> = s.measurements.failed().map(|m| m.key.clone()).collect();
        eprintln!("draco bringup: step {} failed: {}", s.name, what.join(", "));
    }
    Ok(run.passed())
}
