//! `draco bringup`: scripted hardware bring-up with a numeric verdict at every step
//! (docs/bringup.md). A script ([`script`]) lists the steps; [`check`] proves it before
//! anything moves; a run drives the target one cycle at a time ([`session`]) through the steps
//! ([`steps`]) and writes a report ([`report`]). A failed step leaves the robot in damping and
//! ends the run.

pub mod boards;
pub mod bus_robot;
pub mod bus_steps;
pub mod check;
pub mod faults;
pub mod gantry_dynamics;
pub mod ledger;
pub mod measure;
pub mod operator;
pub mod record;
pub mod report;
pub mod robot;
pub mod script;
pub mod session;
pub mod sim_robot;
pub mod standing;
pub mod steps;
pub mod target;
pub mod toml_file;

use measure::Measurements;
use script::{Script, StepKind};
use session::Session;

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Every gate held.
    Passed,
    /// A gate failed: damping, and the run stopped.
    Failed,
    /// Skipped by `--from` (never a safety step).
    Skipped,
    /// A step of the bus on a target without one (`sim`).
    NotApplicable,
    /// Not reached: an earlier step failed.
    NotRun,
}

/// One step's part of the report.
#[derive(Debug, Clone)]
pub struct StepReport {
    /// Its name.
    pub name: String,
    /// Its kind.
    pub kind: &'static str,
    /// How it ended.
    pub outcome: Outcome,
    /// Its measurements against its gates.
    pub measurements: Measurements,
    /// Simulated time at its start and end (s).
    pub t: [f64; 2],
}

/// A whole run.
#[derive(Debug, Clone)]
pub struct Run {
    /// Every step, in order.
    pub steps: Vec<StepReport>,
    /// The gate's counters at the end.
    pub gate: hw_bridge::SafetyStats,
    /// The last 2 s of cycles when a step failed.
    pub trace: Vec<session::CycleRecord>,
    /// Cycles run.
    pub cycles: u64,
}

impl Run {
    /// Whether every step that ran passed.
    pub fn passed(&self) -> bool {
        self.steps.iter().all(|s| s.outcome != Outcome::Failed)
    }

    /// The step that failed.
    pub fn failed_step(&self) -> Option<&StepReport> {
        self.steps.iter().find(|s| s.outcome == Outcome::Failed)
    }
}

fn run_step(s: &mut Session, kind: &StepKind) -> anyhow::Result<Measurements> {
    match kind {
        StepKind::Identity(p) => bus_steps::identity(s, p),
        StepKind::Parameters(p) => bus_steps::parameters(s, p),
        StepKind::BusHealth(p) => bus_steps::bus_health(s, p),
        StepKind::EstopProof(p) => steps::estop_proof(s, p),
        StepKind::SensorsAtRest(p) => steps::sensors_at_rest(s, p),
        StepKind::Calibration(p) => steps::calibration(s, p),
        StepKind::Arming(p) => steps::arming(s, p),
        StepKind::JointTest(p) => steps::joint_test(s, p),
        StepKind::GravityHold(p) => steps::gravity_hold(s, p),
        StepKind::LowerAndStand(p) => standing::lower_and_stand(s, p),
    }
}

/// Runs `script` on `session`. With `from`, the steps before the named one are skipped, except
/// the safety steps and the arming (which the steps after it need).
pub fn run(script: &Script, mut session: Session, from: Option<&str>) -> anyhow::Result<Run> {
    let start = match from {
        Some(name) => script
            .step
            .iter()
            .position(|s| s.name == name)
            .ok_or_else(|| anyhow::anyhow!("--from {name}: the script has no such step"))?,
        None => 0,
    };
    let mut reports = Vec::new();
    let mut failed = false;
    for (i, step) in script.step.iter().enumerate() {
        let t0 = session.now();
        let needed = step.kind.is_safety() || matches!(step.kind, StepKind::Arming(_));
        let (outcome, measurements) = if failed {
            (Outcome::NotRun, Measurements::default())
        } else if i < start && !needed {
            (Outcome::Skipped, Measurements::default())
        } else if step.kind.needs_bus() && !session.robot.has_bus() {
            (Outcome::NotApplicable, Measurements::default())
        } else {
            let m = run_step(&mut session, &step.kind)?;
            if m.pass() {
                (Outcome::Passed, m)
            } else {
                failed = true;
                session.stop()?;
                (Outcome::Failed, m)
            }
        };
        reports.push(StepReport {
            name: step.name.clone(),
            kind: step.kind.name(),
            outcome,
            measurements,
            t: [t0, session.now()],
        });
    }
    Ok(Run {
        steps: reports,
        gate: session.robot.gate().stats(),
        trace: if failed {
            session.trace().cloned().collect()
        } else {
            Vec::new()
        },
        cycles: session.cycles,
    })
}
