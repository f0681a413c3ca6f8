//! The cycle loop a bring-up run drives (docs/bringup.md): the robot, the command that holds
//! it once armed, the encoder-continuity monitor that watches every cycle, and the last 2 s of
//! cycles for the report of an abort.

use super::robot::{Reading, Robot};
use hw_bridge::{ActuatorCommand, Mode};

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
    /// This cycle's reading.
    reading: Reading,
    /// The command offered this cycle; it starts each cycle as [`Session::hold`].
    cmd: Vec<ActuatorCommand>,
    /// Each encoder's reading the cycle before (none before the first).
    prev_q: Option<Vec<f64>>,
    /// The first encoder discontinuity seen.
    pub discontinuity: Option<Discontinuity>,
    /// The first disagreement of a board's two encoders beyond [`ENCODER_AGREEMENT_RAD`].
    pub disagreement: Option<Discontinuity>,
    trace: Trace,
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
            reading: Reading::zero(n, robot.model().njoints()),
            cmd: vec![ActuatorCommand::default(); n],
            trace: Trace::new(n),
            robot,
            hold: vec![ActuatorCommand::default(); n],
            armed: false,
            prev_q: None,
            discontinuity: None,
            disagreement: None,
            dt,
            cycles: 0,
            now: 0.0,
            offsets: None,
            ledger,
            recording: None,
            write_params: false,
        }
    }

    /// One cycle: read, let `decide` choose the command from the reading (it is given the
    /// command buffer filled with [`Session::hold`], and returns whether to offer it; not
    /// offering leaves the gate's own outputs), act. Returns the outputs' mode; the reading the
    /// command answered is [`Session::reading`]. Nothing is allocated.
    pub fn cycle(
        &mut self,
        decide: impl FnOnce(&Reading, &mut [ActuatorCommand]) -> bool,
    ) -> anyhow::Result<Mode> {
        self.reading.copy_from(self.robot.read()?);
        self.now = self.reading.t;
        self.watch_continuity();
        self.cmd.copy_from_slice(&self.hold);
        let offer = decide(&self.reading, &mut self.cmd);
        let mode = self.robot.act(offer.then_some(self.cmd.as_slice()))?;
        if let Some(rec) = &mut self.recording {
            rec.cycle(
                self.cycles,
                self.robot.map(),
                &self.reading,
                self.robot.outputs(),
                mode,
            )?;
        }
        self.trace.push(&self.reading, mode, self.robot.outputs());
        self.cycles += 1;
        Ok(mode)
    }

    /// The reading of the last cycle.
    pub fn reading(&self) -> &Reading {
        &self.reading
    }

    /// Cycles for `duration` s with the hold command (once armed) or none.
    pub fn hold_for(&mut self, duration: f64) -> anyhow::Result<()> {
        let n = (duration / self.dt).round() as usize;
        for _ in 0..n {
            if self.tripped() {
                break;
            }
            let armed = self.armed;
            self.cycle(|_, _| armed)?;
        }
        Ok(())
    }

    /// Each encoder's step against its velocity limit: a step more than twice what the limit
    /// allows in one cycle (plus 1 mrad of noise) is a jump, not a motion.
    fn watch_continuity(&mut self) {
        let r = &self.reading;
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
        let prev = self
            .prev_q
            .get_or_insert_with(|| r.actuators.iter().map(|a| a.q).collect());
        if self.discontinuity.is_none() {
            let limits = &self.robot.gate().config().limits;
            let steps = r.actuators.iter().zip(prev.iter()).zip(limits);
            for (a, ((now, before), l)) in steps.enumerate() {
                let step = (now.q - before).abs();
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
        for (p, a) in prev.iter_mut().zip(&r.actuators) {
            *p = a.q;
        }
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

    /// The last 2 s of cycles, oldest first.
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
        self.cycle(|_, _| false)?;
        Ok(())
    }
}

/// The last [`TRACE_CYCLES`] cycles, in records allocated once: a ring whose oldest record is
/// overwritten.
struct Trace {
    records: Vec<CycleRecord>,
    /// The next record to write.
    next: usize,
    /// Records written so far, up to the ring's size.
    filled: usize,
}

impl Trace {
    fn new(actuators: usize) -> Self {
        let record = CycleRecord {
            t: 0.0,
            mode: Mode::Off,
            q: vec![0.0; actuators],
            q_des: vec![0.0; actuators],
        };
        Trace {
            records: vec![record; TRACE_CYCLES],
            next: 0,
            filled: 0,
        }
    }

    fn push(&mut self, r: &Reading, mode: Mode, outputs: &[ActuatorCommand]) {
        let rec = &mut self.records[self.next];
        (rec.t, rec.mode) = (r.t, mode);
        for (q, a) in rec.q.iter_mut().zip(&r.actuators) {
            *q = a.q;
        }
        for (q, o) in rec.q_des.iter_mut().zip(outputs) {
            *q = o.q;
        }
        self.next = (self.next + 1) % TRACE_CYCLES;
        self.filled = (self.filled + 1).min(TRACE_CYCLES);
    }

    fn iter(&self) -> impl Iterator<Item = &CycleRecord> {
        let start = (self.next + TRACE_CYCLES - self.filled) % TRACE_CYCLES;
        (0..self.filled).map(move |k| &self.records[(start + k) % TRACE_CYCLES])
    }
}
