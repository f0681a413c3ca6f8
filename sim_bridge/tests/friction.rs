//! `--friction MU` is the soles' Coulomb coefficient: Bullet combines the two bodies' lateral
//! frictions by their product, and with the robot's links at 1 a sole meets the ground at the
//! ground's own coefficient (sim_bridge/src/plant.rs, `ROBOT_LATERAL_FRICTION`).

use model::{BaseKind, RobotDir, RobotDirSource};
use sim_bridge::plant::{Plant, PlantConfig};

#[test]
fn a_sole_on_the_ground_has_the_configured_friction_coefficient() {
    let dir = RobotDir::new(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"),
        RobotDirSource::SourceTree,
    )
    .unwrap();
    let model = model::draco3(&dir, BaseKind::Floating).unwrap();
    for mu in [1.0, 0.4, 0.25] {
        let cfg = PlantConfig {
            friction: mu,
            ..PlantConfig::draco3(&dir)
        };
        let mut plant = Plant::new(&model, cfg).unwrap();
        let soles = plant.sole_friction().unwrap().expect("flat ground");
        for c in soles {
            assert!(
                (c - mu).abs() < 1e-9,
                "mu {mu}: a sole meets the ground at {c}"
            );
        }
    }
}
