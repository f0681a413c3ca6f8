//! Where a simulated run starts: the robot in its nominal posture above the ground, and the
//! URDF the plant loads.

use super::SimOptions;
use nalgebra::Vector3;
use sim_bridge::{Plant, PlantConfig, Start};

/// FNV-1a 64 of the URDF the node loaded, as hex (so tools can tell models apart).
pub(super) fn urdf_hash(path: &std::path::Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_default();
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    format!("fnv1a64:{h:016x}")
}

/// The start of every scenario: the Initialize posture (`ini_joint_pos` of wbc.toml) with the
/// torso upright and the soles `drop_height` above the ground; returns the joint positions
/// (model order) and the torso_link position.
pub fn standing_start(
    model: &model::Model,
    drop_height: f64,
) -> anyhow::Result<(Vec<f64>, [f64; 3])> {
    let wbc = ctrl::config::WbcConfig::draco3(crate::robot::dir()?)?;
    let q0 = wbc.behavior.nominal_posture(model)?;
    let base = base_for(model, &q0, drop_height)?;
    Ok((q0, base))
}

/// The sole positions (left, right) of an upright robot with joint positions `q` and its
/// torso_link at `base`.
fn soles_at(model: &model::Model, q: &[f64], base: [f64; 3]) -> anyhow::Result<[Vector3<f64>; 2]> {
    let mut data = model::Data::new(model);
    let mut qf = model.neutral();
    qf[..3].copy_from_slice(&base);
    qf[7..].copy_from_slice(q);
    model::forward_kinematics(model, &mut data, &qf);
    let sole = |foot: &str| {
        model
            .frame_id(foot)
            .map(|f| model::frame_placement(model, &data, f).translation)
            .ok_or_else(|| anyhow::anyhow!("the model has no frame {foot}"))
    };
    let [l, r] = model::description::FEET;
    Ok([sole(l)?, sole(r)?])
}

/// The torso_link position that puts the soles of an upright robot with joint positions `q`
/// `drop_height` above the ground.
pub fn base_for(model: &model::Model, q: &[f64], drop_height: f64) -> anyhow::Result<[f64; 3]> {
    let z = soles_at(model, q, [0.0; 3])?[0].z;
    Ok([0.0, 0.0, -z + drop_height])
}

/// `terrain` in the world of a run of DRACO 3 from [`standing_start`] (the viz draws it, the
/// scenario monitor measures the soles above it).
pub fn terrain_in_the_world(terrain: &planner::Terrain) -> anyhow::Result<planner::Terrain> {
    let model = model::draco3(crate::robot::dir()?, model::BaseKind::Floating)?;
    let (q0, base) = standing_start(&model, 0.0)?;
    terrain_in_world(terrain, &model, &q0, base)
}

/// `terrain` in the world: its frame at the ground under the mid-foot of the robot
/// with joint positions `q` and its torso_link at `base` (upright, facing +x).
fn terrain_in_world(
    terrain: &planner::Terrain,
    model: &model::Model,
    q: &[f64],
    base: [f64; 3],
) -> anyhow::Result<planner::Terrain> {
    let [l, r] = soles_at(model, q, base)?;
    let o = Vector3::new((l.x + r.x) / 2.0, (l.y + r.y) / 2.0, 0.0);
    Ok(terrain.translated(o))
}

/// The plant a run loads, and where it starts.
pub(super) struct Loaded {
    /// The plant, reset to the start and (with `opts.gantry`) on the gantry.
    pub plant: Plant,
    /// The plant's own model: the truth's CoM is the perturbed robot's.
    pub model: model::Model,
    /// The URDF it loaded (the perturbed copy when masses differ from the model's).
    pub urdf: std::path::PathBuf,
    /// Where it starts, and where a reset returns.
    pub start: Start,
}

/// Loads the plant of `opts`: the robot directory's URDF, or its perturbed copy, in Bullet
/// with the options' solver, friction and joint friction, at the standing start.
pub(super) fn load_plant(opts: &SimOptions) -> anyhow::Result<Loaded> {
    let dir = crate::robot::dir()?;
    let pert = &opts.perturbation;
    let urdf = if pert.changes_urdf() {
        let out = opts
            .plant_urdf
            .clone()
            .unwrap_or_else(|| sim_bridge::perturb::Perturbation::default_urdf_path(None));
        pert.write_urdf(&dir.urdf(), &out)?
    } else {
        pert.validate(&[])?;
        dir.urdf()
    };
    let model = model::Model::from_urdf_file(&urdf, model::BaseKind::Floating)?;
    let (q0, base) = standing_start(&model, opts.drop_height)?;
    let mut c = PlantConfig::draco3(dir);
    if let Some(r) = opts.solver_residual {
        c.solver_residual_threshold = r;
    }
    if let Some(n) = opts.solver_iterations {
        c.solver_iterations = n;
    }
    c.urdf = urdf.clone();
    c.friction = pert.friction.unwrap_or(c.friction);
    c.joint_friction = pert.joint_friction;
    c.terrain = terrain_in_world(&opts.terrain, &model, &q0, base)?
        .blocks()
        .to_vec();
    let mut plant = Plant::new(&model, c)?;
    plant.reset(base, [1.0, 0.0, 0.0, 0.0], &q0)?;
    if opts.gantry {
        plant.set_gantry(true)?;
    }
    Ok(Loaded {
        plant,
        model,
        urdf,
        start: Start { q: q0, base },
    })
}
