//! The DRACO 3 controller: a state machine of behaviours (PnC `DracoControlArchitecture`;
//! docs/architecture.md "Controller behaviours") that sets the WBC's references and contacts,
//! runs one [`Wbc`] tick and produces joint-impedance commands. Invalid input (NaN, out-of-range
//! state) or a failed QP sends the robot to damping.
//!
//! Each behaviour is a type of its own under `controller/`; [`Behaviour`] holds the current one.
//! A behaviour changes only through [`Controller::transition`]: on a request admitted by the
//! table in `admission.rs`, when a behaviour's `step` ends it, or on a fault.

use crate::config::{SafetyConfig, WbcConfig};
use crate::wbc::Wbc;
use model::Model;
use planner::{Plan, Side};

mod admission;
mod balance;
mod behaviour;
mod command;
mod gantry;
mod initialize;
mod input_check;
mod lean;
mod one_leg;
mod reach;
mod refusal;
mod request;
mod shared;
mod squat;
mod standup;
mod state_id;
mod sway;
mod walking;

use behaviour::{Behaviour, Drive, Transition};
pub use command::{JointCommand, Mode};
use gantry::Gantry;
pub use input_check::{Breach, NamedBreach};
pub use refusal::Refused;
pub use request::Request;
use shared::Shared;
pub use state_id::{StateId, UnknownValue};
use walking::{PlanStore, Walking};

/// Why the controller went to damping.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Fault {
    /// The state estimate had a NaN or infinite entry.
    NonFinite,
    /// The state was outside the range `[safety]` accepts (joint limits plus a margin, rates
    /// up to a multiple of the velocity limit, a unit quaternion).
    OutOfRange,
    /// The QP or the torque solve failed.
    Wbc,
}

/// The controller.
pub struct Controller {
    wbc: Wbc,
    behaviour: Behaviour,
    /// Whether the behaviour has yet to run its first tick.
    fresh: bool,
    shared: Shared,
    plans: PlanStore,
    gantry: Gantry,
    /// The joint-impedance gains of every command but the fixed-base ones.
    kp: Vec<f64>,
    kd: Vec<f64>,
    safety: SafetyConfig,
    fault: Option<Fault>,
    /// What was out of range, when the last fault was `OutOfRange`.
    breach: Option<Breach>,
    rate_runs: input_check::RateRuns,
    fault_count: u64,
}

fn is_finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

impl Controller {
    /// A controller for `model` (floating base) with `config`.
    pub fn new(model: Model, config: WbcConfig) -> Result<Self, crate::wbc::UnsupportedModel> {
        let n = model.njoints();
        let q_nominal = config.behavior.nominal_posture(&model).map_err(|e| {
            crate::wbc::UnsupportedModel::MissingJoint(format!("{} ({})", e.joint, e.key))
        })?;
        let (kp, kd): (Vec<f64>, Vec<f64>) = model
            .joint_names
            .iter()
            .map(|name| config.impedance_of(name))
            .unzip();
        let shared = Shared {
            t: 0.0,
            t_enter: 0.0,
            qj: vec![0.0; n],
            q_start: vec![0.0; n],
            q_nominal,
            zeros: vec![0.0; n],
            behavior: config.behavior.clone(),
            walking: config.walking,
            stepping: config.stepping,
            cmd: JointCommand::off(n, kp.clone(), kd.clone()),
            wbc_start: 0.0,
        };
        let safety = config.safety;
        let rate_runs = input_check::RateRuns::new(&model);
        let wbc = Wbc::new(model, config)?;
        Ok(Controller {
            gantry: Gantry::new(&wbc),
            wbc,
            behaviour: Behaviour::Idle,
            fresh: false,
            shared,
            plans: PlanStore::new(),
            kp,
            kd,
            safety,
            fault: None,
            breach: None,
            rate_runs,
            fault_count: 0,
        })
    }

    /// The current state.
    pub fn state(&self) -> StateId {
        self.behaviour.id()
    }

    /// The last fault, if any.
    pub fn fault(&self) -> Option<Fault> {
        self.fault
    }

    /// What was out of range when the last fault was [`Fault::OutOfRange`] (the first joint
    /// found past its bound), else `None`.
    pub fn breach(&self) -> Option<Breach> {
        self.breach
    }

    /// Faults counted since start.
    pub fn fault_count(&self) -> u64 {
        self.fault_count
    }

    /// The command of the last tick.
    pub fn command(&self) -> &JointCommand {
        &self.shared.cmd
    }

    /// The whole-body controller (its model, configuration, tasks and last output).
    pub fn wbc(&self) -> &Wbc {
        &self.wbc
    }

    /// Handles a behaviour request at the current time; a request the current state does
    /// not admit leaves the state as it is and says why ([`Refused`]).
    pub fn request(&mut self, r: Request) -> Result<(), Refused> {
        let next = self.admit(&r)?;
        self.transition(next);
        Ok(())
    }

    /// Hands the controller a DCM plan whose time 0 is robot time `t0`. From Balance it starts
    /// the walk; while walking it replaces the plan (at once in double support or when it
    /// moves the step being unloaded, else at the next touchdown). Copies into storage
    /// reserved at construction.
    pub fn set_plan(&mut self, plan: &Plan, t0: f64) {
        match &mut self.behaviour {
            Behaviour::Walking(w) => {
                let now = w.take_replan(plan, &self.plans);
                self.plans.replan(plan, t0, now);
            }
            Behaviour::Balance(_) if !plan.segments.is_empty() => {
                self.plans.start(plan, t0);
                self.transition(Behaviour::Walking(Walking::new()));
            }
            _ => {}
        }
    }

    /// Whether a walk is in progress.
    pub fn walking(&self) -> bool {
        matches!(self.behaviour, Behaviour::Walking(_))
    }

    /// The sole normal forces (N) the early-touchdown check reads.
    pub fn set_foot_forces(&mut self, f: [f64; 2]) {
        self.plans.foot_force = f;
    }

    /// The stance foot the controller wants the estimator to anchor on (set at each
    /// unloading; `None` before the first).
    pub fn stance_request(&self) -> Option<Side> {
        self.plans.stance
    }

    /// The one place the behaviour changes: it starts now, and runs its `enter` on its first
    /// tick.
    fn transition(&mut self, next: Behaviour) {
        self.behaviour = next;
        self.shared.t_enter = self.shared.t;
        self.fresh = true;
    }

    fn go_damping(&mut self, f: Fault, breach: Option<Breach>) {
        self.fault = Some(f);
        self.breach = breach;
        self.fault_count += 1;
        self.transition(Behaviour::Damping);
    }

    /// One control tick at time `t` (s) with the estimated state `(q, v)` (the model's nq, nv).
    pub fn tick(&mut self, t: f64, q: &[f64], v: &[f64]) -> &JointCommand {
        self.shared.t = t;
        if let Some(r) =
            input_check::check(self.wbc.model(), &self.safety, &mut self.rate_runs, q, v)
        {
            if self.behaviour != Behaviour::Damping || self.fault != Some(r.fault()) {
                self.go_damping(r.fault(), r.breach());
            }
        }
        let m = self.wbc.model();
        if q.len() == m.nq {
            let measured = &q[m.q_offset()..m.q_offset() + m.njoints()];
            for (qj, &x) in self.shared.qj.iter_mut().zip(measured) {
                *qj = if x.is_finite() { x } else { 0.0 };
            }
        }
        self.shared.cmd.knee_int_force = [0.0; 2];
        let fresh = std::mem::take(&mut self.fresh);
        match self.behaviour.drive() {
            Drive::Passive => self.passive_tick(),
            Drive::JointSpace => self.joint_space_tick(fresh),
            Drive::FixedBase => self.fixed_base_tick(fresh, q, v),
            Drive::WholeBody => self.whole_body_tick(fresh, q, v),
        }
        if self.behaviour.drive() != Drive::FixedBase {
            self.shared.cmd.kp.copy_from_slice(&self.kp);
            self.shared.cmd.kd.copy_from_slice(&self.kd);
        }
        &self.shared.cmd
    }

    fn passive_tick(&mut self) {
        let mode = if self.behaviour == Behaviour::Idle {
            Mode::Off
        } else {
            Mode::Damping
        };
        self.shared.cmd.passive(mode, &self.shared.qj);
    }

    fn joint_space_tick(&mut self, fresh: bool) {
        if let Behaviour::Initialize(i) = &mut self.behaviour {
            if fresh {
                i.enter(&mut self.shared);
            }
            i.step(&mut self.shared);
        }
    }

    fn fixed_base_tick(&mut self, fresh: bool, q: &[f64], v: &[f64]) {
        let (g, s, wbc) = (&mut self.gantry, &mut self.shared, &mut self.wbc);
        g.hold_base(q, v);
        let solved = match &mut self.behaviour {
            Behaviour::GravComp(b) => b.step(g, wbc),
            Behaviour::FootOsc(b) => {
                if fresh {
                    b.enter(s, g, wbc);
                }
                b.step(s, g, wbc)
            }
            _ => return,
        };
        match solved {
            Ok(()) => s.torque_output(wbc.output()),
            Err(_) => self.go_damping(Fault::Wbc, None),
        }
    }

    fn whole_body_tick(&mut self, fresh: bool, q: &[f64], v: &[f64]) {
        let (s, wbc) = (&mut self.shared, &mut self.wbc);
        let step = match &mut self.behaviour {
            Behaviour::Standup(b) => {
                if fresh {
                    b.enter(s, wbc, q, v);
                }
                b.step(s, wbc)
            }
            Behaviour::Balance(b) => {
                b.step(s, wbc);
                Transition::Stay
            }
            Behaviour::Sway(b) => {
                b.step(s, wbc);
                Transition::Stay
            }
            Behaviour::Squat(b) => {
                b.step(s, wbc);
                Transition::Stay
            }
            Behaviour::OneLeg(b) => b.step(s, wbc),
            Behaviour::Walking(b) => b.step(s, &mut self.plans, wbc),
            Behaviour::Reach(b) => {
                if fresh {
                    b.enter(s, wbc);
                }
                b.step(s, wbc)
            }
            _ => Transition::Stay,
        };
        if let Transition::To(next) = step {
            self.transition(next);
        }
        if self.wbc.update_at(self.shared.t, q, v).is_err() {
            self.go_damping(Fault::Wbc, None);
            self.shared.cmd.passive(Mode::Damping, &self.shared.qj);
            return;
        }
        self.shared.blend_whole_body_output(self.wbc.output());
    }
}
