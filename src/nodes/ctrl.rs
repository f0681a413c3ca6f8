//! `draco node ctrl`: DRACO_SENSORS + DRACO_STATE + DRACO_USER_CMD -> the controller ->
//! DRACO_COMMAND (answering the sensor sample's seq) and DRACO_WBC telemetry.

use super::base_msg::{self, QuatInput};
use super::command_msg::write_command;
use super::wbc_msg::write_wbc;
use super::{dropped, inbox, ordered_inbox, Inbox, Node, OrderedInbox};
use ctrl::config::WbcConfig;
use ctrl::controller::{Controller, Request};
use lcmtypes::channels;
use lcmtypes::draco::{command_t, plan_t, sensors_t, state_t, user_cmd_t, wbc_t};
use model::description::Side;
use std::collections::VecDeque;
use std::time::Instant;

/// The controller node.
pub struct CtrlNode {
    ctrl: Controller,
    sensors: Option<OrderedInbox<sensors_t>>,
    states: Option<OrderedInbox<state_t>>,
    cmds: Option<Inbox<user_cmd_t>>,
    plans: Option<Inbox<plan_t>>,
    /// Plans refused as malformed, with the last reason.
    pub plans_refused: super::Refusals<super::plan_msg::PlanMsgError>,
    pending: VecDeque<sensors_t>,
    q: Vec<f64>,
    v: Vec<f64>,
    out: command_t,
    wbc: wbc_t,
    last_cmd_id: i64,
    /// Sensor samples answered with a command.
    answered: u64,
}

/// The behaviour request a `DRACO_USER_CMD` carries.
pub fn request_of(c: &user_cmd_t) -> Option<Request> {
    Some(match c.behavior {
        user_cmd_t::INITIALIZE => Request::Initialize,
        user_cmd_t::STAND => Request::Stand,
        user_cmd_t::BALANCE => Request::Balance,
        user_cmd_t::SWAY => Request::Sway {
            axis: [c.axis[0], c.axis[1]],
            amplitude: c.amplitude,
            frequency: c.frequency,
        },
        user_cmd_t::SQUAT => Request::Squat {
            amplitude: c.amplitude,
            frequency: c.frequency,
        },
        user_cmd_t::ONE_LEG => Request::OneLeg {
            swing: Side::from_index(c.side.clamp(0, 1) as usize),
            height: c.height,
            duration: c.duration,
        },
        user_cmd_t::REACH => Request::Reach {
            hand: Side::from_index(c.side.clamp(0, 1) as usize),
            target: c.axis,
            duration: c.duration,
        },
        user_cmd_t::STOP => Request::Stop,
        user_cmd_t::DAMP => Request::Damp,
        user_cmd_t::ESTOP => Request::EStop,
        user_cmd_t::GRAVCOMP => Request::GravComp,
        user_cmd_t::FOOT_OSC => Request::FootOsc {
            foot: Side::from_index(c.side.clamp(0, 1) as usize),
            amplitude: c.amplitude,
            frequency: c.frequency,
        },
        _ => return None,
    })
}

impl CtrlNode {
    /// With the DRACO 3 model and `robots/draco3/wbc.toml` (or `config`).
    pub fn new(config: Option<&std::path::Path>) -> anyhow::Result<Self> {
        let m = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
        let cfg = match config {
            Some(p) => WbcConfig::load(p)?,
            None => WbcConfig::draco3(crate::robot::dir()?)?,
        };
        let (nq, nv) = (m.nq, m.nv);
        Ok(CtrlNode {
            ctrl: Controller::new(m, cfg)?,
            sensors: None,
            states: None,
            cmds: None,
            plans: None,
            plans_refused: Default::default(),
            pending: VecDeque::new(),
            q: vec![0.0; nq],
            v: vec![0.0; nv],
            out: command_t::default(),
            wbc: wbc_t::default(),
            last_cmd_id: -1,
            answered: 0,
        })
    }

    fn answer(&mut self, s: &sensors_t, st: &state_t, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        let t0 = Instant::now();
        base_msg::set_q_v(
            &st.into(),
            (&s.q[..], &s.qd[..]),
            QuatInput::Normalized,
            &mut self.q,
            &mut self.v,
        );
        let t = s.utime as f64 * 1e-6;
        self.ctrl.set_foot_forces(s.foot_force_z);
        let faults = self.ctrl.fault_count();
        self.ctrl.tick(t, &self.q, &self.v);
        if self.ctrl.fault_count() != faults {
            self.report_fault(t);
        }
        write_command(self.ctrl.command(), s.utime, s.seq, &mut self.out)?;
        self.answered += 1;
        lcm.publish(channels::COMMAND, &self.out)?;
        self.telemetry(s, t0.elapsed().as_secs_f64() * 1e6, lcm)
    }

    /// Says on stderr why the controller went to damping, naming what was out of range.
    fn report_fault(&self, t: f64) {
        let names = &self.ctrl.wbc().model().joint_names;
        let Some(fault) = self.ctrl.fault() else {
            return;
        };
        match self.ctrl.breach() {
            Some(b) => eprintln!(
                "ctrl: t {t:.3} s: fault {fault:?} ({}), damping",
                b.named(names)
            ),
            None => eprintln!("ctrl: t {t:.3} s: fault {fault:?}, damping"),
        }
    }

    fn telemetry(&mut self, s: &sensors_t, tick_us: f64, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        write_wbc(&self.ctrl, s.utime, s.seq, tick_us, &mut self.wbc);
        Ok(lcm.publish(channels::WBC, &self.wbc)?)
    }
}

impl Node for CtrlNode {
    fn counters(&self) -> Vec<(&'static str, u64)> {
        vec![
            ("samples answered", self.answered),
            ("faults", self.ctrl.fault_count()),
            ("plans refused", self.plans_refused.count),
            ("samples dropped (out of order)", dropped(&self.sensors)),
            ("states dropped (out of order)", dropped(&self.states)),
        ]
    }

    fn attach(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<()> {
        self.sensors = Some(ordered_inbox(lcm, channels::SENSORS, 64)?);
        self.states = Some(ordered_inbox(lcm, channels::STATE, 64)?);
        self.cmds = Some(inbox(lcm, channels::USER_CMD, 16)?);
        self.plans = Some(inbox(lcm, channels::PLAN, 8)?);
        Ok(())
    }

    fn poll(&mut self, lcm: &mut lcm::Lcm) -> anyhow::Result<bool> {
        let cmds = self.cmds.as_ref().expect("attached").clone();
        while let Some(c) = cmds.borrow_mut().pop_front() {
            if c.cmd_id != self.last_cmd_id {
                self.last_cmd_id = c.cmd_id;
                if let Some(r) = request_of(&c) {
                    let outcome = self.ctrl.request(r);
                    if let Err(e) = &outcome {
                        eprintln!("ctrl: {e}");
                    }
                    let reply =
                        super::reply_msg::ctrl_reply(&c, &r, &outcome, &self.ctrl, self.out.utime);
                    lcm.publish(channels::REPLY, &reply)?;
                }
            }
        }
        let plans = self.plans.as_ref().expect("attached").clone();
        while let Some(p) = plans.borrow_mut().pop_front() {
            match super::plan_msg::from_msg(&p) {
                Ok((plan, t0)) => self.ctrl.set_plan(&plan, t0),
                Err(e) => {
                    eprintln!("ctrl: plan {} refused: {e}", p.plan_id);
                    self.plans_refused.record(e);
                }
            }
        }
        let sens = self.sensors.as_ref().expect("attached").queue();
        while let Some(s) = sens.borrow_mut().pop_front() {
            self.pending.push_back(s);
            if self.pending.len() > 64 {
                self.pending.pop_front();
            }
        }
        let states = self.states.as_ref().expect("attached").queue();
        while let Some(st) = states.borrow_mut().pop_front() {
            while self.pending.front().is_some_and(|s| s.seq < st.seq) {
                self.pending.pop_front();
            }
            if let Some(s) = self.pending.front().filter(|s| s.seq == st.seq).cloned() {
                self.pending.pop_front();
                self.answer(&s, &st, lcm)?;
            }
        }
        Ok(true)
    }
}
