//! `draco sim --in-process`: every node on one `memq://` bus in this thread, polled in the
//! order that makes a run deterministic (estimator, scenario driver and planner, ctrl, recorder,
//! sim; docs/architecture.md "Lockstep and real time"), with the wall time of each part.

use super::{Setup, SimArgs};
use crate::nodes::recorder::Stamps;
use crate::nodes::{self, Node};
use std::time::Instant;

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

/// The nodes of the stack, each by name.
struct InProcessStack {
    estimator: nodes::estimator::EstimatorNode,
    planner: nodes::planner::PlannerNode,
    ctrl: nodes::ctrl::CtrlNode,
    sim: nodes::sim::SimNode,
}

impl InProcessStack {
    fn new(a: &SimArgs, s: &Setup) -> anyhow::Result<Self> {
        let sim = nodes::sim::SimNode::new(nodes::sim::SimOptions {
            duration: Some(s.duration),
            drop_height: s.drop_height,
            solver_iterations: a.solver_iterations,
            solver_residual: a.solver_residual,
            noise: a.plant.noise(a.no_noise)?,
            perturbation: a.plant.perturbation(),
            plant_urdf: s.plant_urdf.clone(),
            terrain: a.terrain.terrain(),
            pipelined: a.pipeline,
            ..Default::default()
        })?;
        let mut planner = nodes::planner::PlannerNode::new(a.config.as_deref())?
            .with_terrain(a.terrain.terrain());
        if a.no_capture_step {
            planner = planner.without_capture();
        }
        Ok(InProcessStack {
            estimator: nodes::estimator::EstimatorNode::new(None, s.estimator)?,
            ctrl: nodes::ctrl::CtrlNode::new(a.config.as_deref())?,
            planner,
            sim,
        })
    }

    /// One pass over the nodes, dispatching what each published before the next; false once
    /// the sim has finished.
    fn step(
        &mut self,
        lcm: &mut lcm::Lcm,
        driver: &mut super::Driver,
        recorder: &mut Option<nodes::recorder::Recorder>,
        wall: &mut WallTimes,
    ) -> anyhow::Result<bool> {
        let dispatch = |lcm: &mut lcm::Lcm| lcm.handle_pending();
        let mut t = Instant::now();
        dispatch(lcm)?;
        wall.lap(&mut t, Part::Dispatch);
        self.estimator.poll(lcm)?;
        wall.lap(&mut t, Part::Estimator);
        dispatch(lcm)?;
        wall.lap(&mut t, Part::Dispatch);
        driver.poll(lcm)?;
        self.planner.poll(lcm)?;
        wall.lap(&mut t, Part::PlannerDriver);
        dispatch(lcm)?;
        wall.lap(&mut t, Part::Dispatch);
        self.ctrl.poll(lcm)?;
        wall.lap(&mut t, Part::Ctrl);
        dispatch(lcm)?;
        wall.lap(&mut t, Part::Dispatch);
        if let Some(r) = recorder {
            r.poll()?;
        }
        wall.lap(&mut t, Part::Recorder);
        let more = self.sim.poll(lcm)?;
        wall.lap(&mut t, Part::Sim);
        Ok(more)
    }
}

/// Runs the scenario in this process; the recorder's report when it recorded, and the
/// summary's in-process entries into `extra`.
pub(super) fn run(
    a: &SimArgs,
    s: &mut Setup,
    log: Option<lcm::log::LogWriter>,
    extra: &mut serde_json::Map<String, serde_json::Value>,
) -> anyhow::Result<Option<nodes::recorder::RecordReport>> {
    let mut lcm = lcm::Lcm::new(Some("memq://"))?;
    let mut stack = InProcessStack::new(a, s)?;
    s.driver.attach(&mut lcm)?;
    // the .lcmlog and the rerun recording are written on a thread of their own
    let logger = match &a.rrd {
        Some(p) => Some(viz::Logger::new(
            viz::Sink::Save(p.clone()).open()?,
            viz::LoggerOptions {
                terrain: nodes::sim::terrain_in_the_world(&a.terrain.terrain())?
                    .blocks()
                    .to_vec(),
                ..viz::LoggerOptions::draco3(crate::robot::dir()?)
            },
        )?),
        None => None,
    };
    let mut recorder = nodes::recorder::Recorder::start(&mut lcm, log, logger, Stamps::Simulated)?;
    stack.estimator.attach(&mut lcm)?;
    stack.planner.attach(&mut lcm)?;
    stack.ctrl.attach(&mut lcm)?;
    stack.sim.attach(&mut lcm)?;
    // wall time per part of the loop: where the real-time factor goes
    let mut wall = WallTimes::default();
    while stack.step(&mut lcm, &mut s.driver, &mut recorder, &mut wall)? {}
    lcm.handle_pending()?;
    let mut report = None;
    if let Some(r) = recorder {
        let rep = r.finish(&mut lcm)?;
        if let Some(v) = &rep.viz {
            eprintln!("{}", nodes::viz::summary(v));
        }
        report = Some(rep);
    }
    let (sim, pln, ctl) = (&stack.sim, &stack.planner, &stack.ctrl);
    let mut put = |k: &str, v: serde_json::Value| extra.insert(k.into(), v);
    put(
        "lockstep_timeouts",
        serde_json::json!(sim.lockstep_timeouts()),
    );
    put("mode", serde_json::json!("in-process"));
    put("wall_s", wall.summary(sim.plant_wall_s()));
    put("plans_published", serde_json::json!(pln.published));
    put("plans_refused", serde_json::json!(pln.refused.count));
    put(
        "ctrl_plans_refused",
        serde_json::json!(ctl.plans_refused.count),
    );
    Ok(report)
}
