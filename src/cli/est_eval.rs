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
    feet: [usize; 2],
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

/// Runs `draco est-eval`.
pub fn run(a: EstEvalArgs) -> anyhow::Result<()> {
    let base = match &a.config {
        Some(p) => EstimatorConfig::load(p),
        None => EstimatorConfig::draco3(crate::robot::dir()?),
    }
    .map_err(anyhow::Error::msg)?;
    let kinds = [("kinematic", Kind::Kinematic), ("kf", Kind::Kf)];
    let mut ests = Vec::new();
    for (_, k) in kinds {
        let m = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
        let cfg = EstimatorConfig {
            kind: k,
            ..base.clone()
        };
        ests.push((Estimator::new(m, cfg)?, Accuracy::default()));
    }
    let mut geo = SoleGeometry::new(&base)?;
    let reader = lcm::log::LogReader::open(&a.log)
        .with_context(|| format!("opening {}", a.log.display()))?;
    // seq of the last sensor sample: the bridge publishes a step's truth right after it
    let mut last_seq: Option<i64> = None;
    let (mut n_sensors, mut n_truth, mut bad, mut paired) = (0u64, 0u64, 0u64, 0u64);
    let mut stance = StanceRequests::new(base.controller_stance);
    for ev in reader {
        if ev.channel == channels::WBC {
            // the controller's stance choice, applied as the estimator node does
            if let Some(st) = wbc_t::decode(&ev.data).ok().and_then(|w| stance.on_wbc(&w)) {
                for (e, _) in ests.iter_mut() {
                    e.set_stance(st);
                }
            }
        } else if ev.channel == channels::SENSORS {
            let Ok(s) = sensors_t::decode(&ev.data) else {
                bad += 1;
                continue;
            };
            n_sensors += 1;
            let sample = sample_of(&s);
            for (e, _) in ests.iter_mut() {
                e.update(&sample);
            }
            last_seq = Some(s.seq);
        } else if ev.channel == channels::SIM_TRUTH {
            let Ok(m) = sim_truth_t::decode(&ev.data) else {
                bad += 1;
                continue;
            };
            n_truth += 1;
            if last_seq == Some(m.seq) {
                paired += 1;
                let tr = truth_of(&m, &mut geo);
                if tr.t >= a.from {
                    for (e, acc) in ests.iter_mut() {
                        acc.add(e.estimate(), &tr, a.truth_force, a.truth_ground_tol);
                    }
                }
            }
        }
    }
    anyhow::ensure!(
        paired > 0,
        "{} has {n_sensors} DRACO_SENSORS and {n_truth} DRACO_SIM_TRUTH messages and none of the samples pairs with its truth; record a run with draco sim --log",
        a.log.display()
    );
    let mut out = Map::new();
    for ((name, _), (_, acc)) in kinds.iter().zip(&ests) {
        out.insert(name.to_string(), report(acc));
    }
    out.insert("distance_m".into(), json!(ests[0].1.distance_m));
    out.insert("undecodable".into(), json!(bad));
    let v = Value::Object(out);
    if a.json {
        println!("{v}");
    } else {
        println!("{} ({} sensor samples)", a.log.display(), n_sensors);
        for (name, _) in kinds {
            println!("  {name}");
            for (k, x) in v[name].as_object().expect("object") {
                println!("    {k:<26} {x}");
            }
        }
        println!("  distance walked            {:.3} m", ests[0].1.distance_m);
    }
    Ok(())
}
