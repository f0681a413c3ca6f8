//! The cycle loop a bring-up run drives (docs/bringup.md): the robot, the command that holds
//! it once armed, the encoder-continuity monitor that watches every cycle, and the last 2 s of
//! cycles for the report of an abort.

use super::robot::{Reading, Robot};
use hw_bridge::{ActuatorCommand, Mode};
use std::collections::VecDeque;

/// Cycles kept for an abort's report (2 s at 1 kHz).
const TRACE_CYCLES: usize = 2000;

/// How far a board's motor encoder (through its ratio) and its absolute sensor may disagree
/// (rad, board side): 25 times the 14-bit absolute sensor's resolution.
pub const ENCODER_AGREEMENT_RAD: f64 = 0.01;

/// One cycle as the report keeps it.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleRecord {
    /// Time (s).
    pub t: f64,
    /// The outputs' mode.
    pub mode: Mode,
    /// Each actuator's reading (board side, rad).
    pub q: Vec<f64>,
    /// Each actuator's position set point sent (rad).
    pub q_des: Vec<f64>,
}

/// An encoder that moved farther in one cycle than its velocity limit allows, or a board whose
/// two encoders disagree (`step` is then the disagreement).
#[derive(Debug, Clone, PartialEq)]
pub struct Discontinuity {
    /// The board.
    pub board: String,
    /// The step in one cycle (rad).
    pub step: f64,
    /// When (s).
    pub t: f64,
}

/// A run in progress.
pub struct Session {
    /// The robot.
    pub robot: Box<dyn Robot>,
    /// What the robot is held with once armed (board side).
    pub hold: Vec<ActuatorCommand>,
    /// Whether the arming step passed.
    pub armed: bool,
    prev_q: Option<Vec<f64>>,
    /// The first encoder discontinuity seen.
    pub discontinuity: Option<Discontinuity>,
    /// The first disagreement of a board's two encoders beyond [`ENCODER_AGREEMENT_RAD`].
    pub disagreement: Option<Discontinuity>,
    trace: VecDeque<CycleRecord>,
    dt: f64,
    /// Cycles so far.
    pub cycles: u64,
    /// Time of the last cycle's reading (s).
    now: f64,
    /// What the sensors at rest found.
    pub offsets: Option<super::ledger::Offsets>,
    /// Where the calibration ledger is kept.
    pub ledger: std::path::PathBuf,
    /// The run's log, when one is asked for.
    pub recording: Option<super::record::Recording>,
    /// Whether the parameters step may write the boards' parameters (`--write-params`).
    pub write_params: bool,
}

impl Session {
    /// A session on `robot`, stepping every `dt` s, its calibration ledger at `ledger`.
    pub fn new(robot: Box<dyn Robot>, dt: f64, ledger: std::path::PathBuf) -> Self {
        let n = robot.map().len();
        Session {
            robot,
            hold: vec![ActuatorCommand::default(); n],
            armed: false,
            prev_q: None,
            discontinuity: None,
            disagreement: None,
            trace: VecDeque::with_capacity(TRACE_CYCLES),
            dt,
            cycles: 0,
            now: 0.0,
            offsets: None,
            ledger,
            recording: None,
            write_params: false,
        }
    }

    /// One cycle: read, let `decide` choose the command from the reading (none: the gate's
    /// own outputs), act. Returns the reading the command answered and the mode.
    pub fn cycle(
        &mut self,
        decide: impl FnOnce(&Reading) -> Option<Vec<ActuatorCommand>>,
    ) -> anyhow::Result<(Reading, Mode)> {
        let r = self.robot.read()?.clone();
        self.now = r.t;
        self.watch_continuity(&r);
        let cmd = decide(&r);
        let mode = self.robot.act(cmd.as_deref())?;
        if let Some(rec) = &mut self.recording {
            rec.cycle(
                self.cycles,
                self.robot.map(),
                &r,
                self.robot.outputs(),
                mode,
            )?;
        }
        if self.trace.len() == TRACE_CYCLES {
            self.trace.pop_front();
        }
        self.trace.push_back(CycleRecord {
            t: r.t,
            mode,
            q: r.actuators.iter().map(|a| a.q).collect(),
            q_des: self.robot.outputs().iter().map(|o| o.q).collect(),
        });
        self.cycles += 1;
        Ok((r, mode))
    }

    /// Cycles for `duration` s with the hold command (once armed) or none.
    pub fn hold_for(&mut self, duration: f64) -> anyhow::Result<()> {
        let n = (duration / self.dt).round() as usize;
        for _ in 0..n {
            if self.tripped() {
                break;
            }
            let hold = self.armed.then(|| self.hold.clone());
            self.cycle(|_| hold)?;
        }
        Ok(())
    }

    /// Each encoder's step against its velocity limit: a step more than twice what the limit
    /// allows in one cycle (plus 1 mrad of noise) is a jump, not a motion.
    fn watch_continuity(&mut self, r: &Reading) {
        if self.disagreement.is_none() {
            let pairs = r.actuators.iter().zip(&r.motor).enumerate();
            if let Some((a, d)) = pairs
                .map(|(a, (abs, mot))| (a, (abs.q - mot.q).abs()))
                .find(|(_, d)| *d > ENCODER_AGREEMENT_RAD)
            {
                self.disagreement = Some(Discontinuity {
                    board: self.robot.map().names()[a].clone(),
                    step: d,
                    t: r.t,
                });
            }
        }
        let q: Vec<f64> = r.actuators.iter().map(|a| a.q).collect();
        if let (Some(prev), None) = (&self.prev_q, &self.discontinuity) {
            let limits = &self.robot.gate().config().limits;
            for (a, ((now, before), l)) in q.iter().zip(prev).zip(limits).enumerate() {
                let step = (now - before).abs();
                if step > 2.0 * l.velocity * self.dt + 1e-3 {
                    self.discontinuity = Some(Discontinuity {
                        board: self.robot.map().names()[a].clone(),
                        step,
                        t: r.t,
                    });
                    break;
                }
            }
        }
        self.prev_q = Some(q);
    }

    /// The cycle's period (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Time of the last cycle's reading (s; 0 before the first): the robot is read only by
    /// [`Session::cycle`], once per cycle.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// Whether a monitor has tripped (an encoder jumped or disagreed, or the gate latched a
    /// bus fault): the step in progress ends at once.
    pub fn tripped(&self) -> bool {
        self.discontinuity.is_some()
            || self.disagreement.is_some()
            || self.robot.gate().stats().faults > 0
    }

    /// The last 2 s of cycles.
    pub fn trace(&self) -> impl Iterator<Item = &CycleRecord> {
        self.trace.iter()
    }

    /// Damping now, then off (the gate's e-stop): what a failed step leaves the robot in.
    pub fn stop(&mut self) -> anyhow::Result<()> {
        self.robot.press_estop();
        if self.robot.pre_op().is_some() {
            // a bus still in PRE-OP has no outputs: nothing can move, and it stays there
            return Ok(());
        }
        self.armed = false;
        self.cycle(|_| None)?;
        Ok(())
    }
}
