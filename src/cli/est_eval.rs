//! `draco est-eval RUN.lcmlog`: replays the log's DRACO_SENSORS (and the controller's stance
//! choices in DRACO_WBC, as the estimator node takes them) through both estimators offline and scores each against DRACO_SIM_TRUTH (base position drift, velocity RMSE,
//! orientation error, contact timing). Deterministic: the same log gives the same numbers.

use crate::nodes::estimator::{sample_of, StanceRequests};
use anyhow::Context;
use estimator::eval::{Accuracy, Truth};
use estimator::{Estimator, EstimatorConfig, Kind};
use lcmtypes::draco::{sensors_t, sim_truth_t, wbc_t};
use lcmtypes::{channels, Message};
use model::description::FEET;
use serde_json::{json, Map, Value};

#[derive(clap::Args)]
pub struct EstEvalArgs {
    /// A run recorded with `draco sim --log` (needs DRACO_SENSORS and DRACO_SIM_TRUTH).
    log: std::path::PathBuf,
    /// Print JSON: {"kinematic": {...}, "kf": {...}}.
    #[arg(long)]
    json: bool,
    /// Evaluate from this simulated time on (s); default: once the robot stands (5 s).
    #[arg(long, default_value_t = 5.0)]
    from: f64,
    /// Estimator configuration (default robots/draco3/estimator.toml).
    #[arg(long)]
    config: Option<std::path::PathBuf>,
    /// True sole force above which a sole is in contact (N).
    #[arg(long, default_value_t = 1.0)]
    truth_force: f64,
    /// Height of a true sole corner above the ground that still counts as touching (m).
    #[arg(long, default_value_t = estimator::eval::GROUND_TOL)]
    truth_ground_tol: f64,
}

/// True sole corner heights from our model at the true configuration.
struct SoleGeometry {
    model: model::Model,
    data: model::Data,
    q: Vec<f64>,
    feet: [model::FrameId; 2],
    sole: estimator::contact::ContactConfig,
}

impl SoleGeometry {
    fn new(cfg: &EstimatorConfig) -> anyhow::Result<Self> {
        let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
        let f = |n: &str| {
            model
                .frame_id(n)
                .ok_or_else(|| anyhow::anyhow!("no frame {n}"))
        };
        Ok(SoleGeometry {
            data: model::Data::new(&model),
            q: model.neutral(),
            feet: [f(FEET[0])?, f(FEET[1])?],
            sole: cfg.contact,
            model,
        })
    }

    fn corners(&mut self, m: &sim_truth_t) -> [f64; 2] {
        use crate::nodes::base_msg::{set_q, QuatInput};
        set_q(
            &m.base_pos,
            &m.base_quat,
            &m.q,
            QuatInput::AsSent,
            &mut self.q,
        );
        model::forward_kinematics(&self.model, &mut self.data, &self.q);
        self.feet.map(|f| {
            let p = model::frame_placement(&self.model, &self.data, f);
            estimator::contact::lowest_corner(&self.sole, &p.translation, &p.rotation)
        })
    }
}

fn truth_of(m: &sim_truth_t, geo: &mut SoleGeometry) -> Truth {
    Truth {
        sole_corner_z: geo.corners(m),
        t: m.utime as f64 * 1e-6,
        base_pos: m.base_pos,
        base_quat: m.base_quat,
        base_lin_vel: m.base_lin_vel,
        foot_force_z: [m.lfoot_wrench[5], m.rfoot_wrench[5]],
    }
}

fn report(a: &Accuracy) -> Value {
    let c = a.contact_timing();
    json!({
        "samples": a.samples,
        "pos_drift_m": a.pos_drift_m,
        "pos_err_max_m": a.pos_err_max_m,
        "drift_pct_of_distance": 100.0 * a.pos_drift_m / a.distance_m.max(1e-9),
        "vel_rmse_mps": a.vel_rmse_mps(),
        "ori_err_max_rad": a.ori_err_max_rad,
        "contact_events": c.events,
        "contact_missed": c.missed,
        "contact_timing_err_max_s": c.err_max_s,
    })
}

/// One estimator under evaluation and its score so far.
struct Candidate {
    name: &'static str,
    estimator: Estimator,
    accuracy: Accuracy,
}

/// What the replay of a log read.
#[derive(Default)]
struct Tally {
    sensors: u64,
    truths: u64,
    /// Messages of the three channels that did not decode.
    undecodable: u64,
    /// Truth samples that followed their own sensor sample.
    paired: u64,
}

/// The kinematic estimator and the Kalman filter, each built from `base`.
fn candidates(base: &EstimatorConfig) -> anyhow::Result<Vec<Candidate>> {
    [("kinematic", Kind::Kinematic), ("kf", Kind::Kf)]
        .into_iter()
        .map(|(name, kind)| {
            let m = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
            let cfg = EstimatorConfig {
                kind,
                ..base.clone()
            };
            Ok(Candidate {
                name,
                estimator: Estimator::new(m, cfg)?,
                accuracy: Accuracy::default(),
            })
        })
        .collect()
}

/// Feeds the log's samples (and the controller's stance choices) to every candidate and scores
/// each against the truth that follows its sample.
fn replay(
    a: &EstEvalArgs,
    base: &EstimatorConfig,
    cands: &mut [Candidate],
) -> anyhow::Result<Tally> {
    let mut geo = SoleGeometry::new(base)?;
    let reader = lcm::log::LogReader::open(&a.log)
        .with_context(|| format!("opening {}", a.log.display()))?;
    // seq of the last sensor sample: the bridge publishes a step's truth right after it
    let mut last_seq: Option<i64> = None;
    let mut n = Tally::default();
    let mut stance = StanceRequests::new(base.controller_stance);
    for ev in reader {
        if ev.channel == channels::WBC {
            // the controller's stance choice, applied as the estimator node does
            if let Some(st) = wbc_t::decode(&ev.data).ok().and_then(|w| stance.on_wbc(&w)) {
                cands.iter_mut().for_each(|c| c.estimator.set_stance(st));
            }
        } else if ev.channel == channels::SENSORS {
            let Ok(s) = sensors_t::decode(&ev.data) else {
                n.undecodable += 1;
                continue;
            };
            n.sensors += 1;
            let sample = sample_of(&s);
            for c in cands.iter_mut() {
                c.estimator.update(&sample);
            }
            last_seq = Some(s.seq);
        } else if ev.channel == channels::SIM_TRUTH {
            let Ok(m) = sim_truth_t::decode(&ev.data) else {
                n.undecodable += 1;
                continue;
            };
            n.truths += 1;
            if last_seq == Some(m.seq) {
                n.paired += 1;
                let tr = truth_of(&m, &mut geo);
                if tr.t >= a.from {
                    for c in cands.iter_mut() {
                        let est = c.estimator.estimate();
                        c.accuracy.add(est, &tr, a.truth_force, a.truth_ground_tol);
                    }
                }
            }
        }
    }
    Ok(n)
}

/// Runs `draco est-eval`.
pub fn run(a: EstEvalArgs) -> anyhow::Result<()> {
    let base = match &a.config {
        Some(p) => EstimatorConfig::load(p),
        None => EstimatorConfig::draco3(crate::robot::dir()?),
    }?;
    let mut cands = candidates(&base)?;
    let n = replay(&a, &base, &mut cands)?;
    anyhow::ensure!(
        n.paired > 0,
        "{} has {} DRACO_SENSORS and {} DRACO_SIM_TRUTH messages and none of the samples pairs with its truth; record a run with draco sim --log",
        a.log.display(),
        n.sensors,
        n.truths
    );
    let distance = cands[0].accuracy.distance_m;
    let mut out = Map::new();
    for c in &cands {
        out.insert(c.name.to_string(), report(&c.accuracy));
    }
    out.insert("distance_m".into(), json!(distance));
    out.insert("undecodable".into(), json!(n.undecodable));
    let v = Value::Object(out);
    if a.json {
        println!("{v}");
        return Ok(());
    }
    println!("{} ({} sensor samples)", a.log.display(), n.sensors);
    for c in &cands {
        println!("  {}", c.name);
        for (k, x) in v[c.name].as_object().expect("object") {
            println!("    {k:<26} {x}");
        }
    }
    println!("  distance walked            {distance:.3} m");
    Ok(())
}
