//! A pipelined step (Bullet on the stepping thread, docs/architecture.md "Pipelined runs") is
//! the same step: two plants given the same torques and pushes, one stepped with `step`, the
//! other with `begin_step` / `finish_step`, agree to the bit; and nothing else reaches Bullet
//! while a step is in flight.

use model::{BaseKind, Model, RobotDir, RobotDirSource};
use sim_bridge::plant::{Plant, PlantConfig, PlantError, Push};

fn robot() -> (Model, PlantConfig) {
    let dir = RobotDir::new(
        concat!(env!("CARGO_MANIFEST_DIR"), "/../robots"),
        RobotDirSource::SourceTree,
    )
    .unwrap();
    let model = model::draco3(&dir, BaseKind::Floating).unwrap();
    (model, PlantConfig::draco3(&dir))
}

/// A plant with the joints at zero and the torso 1.05 m up: the soles land within the run.
fn plant(model: &Model, cfg: &PlantConfig) -> Plant {
    let mut p = Plant::new(model, cfg.clone()).unwrap();
    p.reset(
        [0.0, 0.0, 1.05],
        [1.0, 0.0, 0.0, 0.0],
        &vec![0.0; model.njoints()],
    )
    .unwrap();
    p
}

#[test]
fn a_pipelined_step_is_the_same_step_and_nothing_else_reaches_bullet_meanwhile() {
    let (model, cfg) = robot();
    let (mut plain, mut piped) = (plant(&model, &cfg), plant(&model, &cfg));
    piped.pipeline().unwrap();
    let mut tau = vec![0.0; model.njoints()];
    for k in 0..400 {
        // a joint PD hold from the plain plant's state (the same in both, as checked below)
        for (j, t) in tau.iter_mut().enumerate() {
            *t = -300.0 * plain.state.q[j] - 5.0 * plain.state.qd[j];
        }
        if k == 200 {
            let push = Push {
                force: [40.0, -30.0, 0.0],
                point: [0.0; 3],
                remaining: 0.05,
            };
            plain.push(push);
            piped.push(push);
        }
        plain.set_torques(&tau);
        piped.set_torques(&tau);
        plain.step().unwrap();
        piped.begin_step().unwrap();
        if k == 100 {
            // in flight: refused, and the state is still the last step's
            assert!(matches!(
                piped.set_gantry(true),
                Err(PlantError::Pipeline(_))
            ));
            assert!(matches!(piped.step(), Err(PlantError::Pipeline(_))));
            assert!(piped.state.t < plain.state.t);
        }
        piped.finish_step().unwrap();
        let (a, b) = (&plain.state, &piped.state);
        assert_eq!(a.t, b.t, "step {k}");
        assert_eq!(a.q, b.q, "step {k}");
        assert_eq!(a.qd, b.qd, "step {k}");
        assert_eq!(a.base_pos, b.base_pos, "step {k}");
        assert_eq!(a.base_quat, b.base_quat, "step {k}");
        assert_eq!(a.foot_wrench, b.foot_wrench, "step {k}");
        assert_eq!(a.push_force, b.push_force, "step {k}");
    }
    // the soles landed: the comparison covered contact
    assert!(plain.state.foot_force_z.iter().sum::<f64>() > 100.0);
    assert!(matches!(piped.finish_step(), Err(PlantError::Pipeline(_))));
    // dropped with a step in flight: the plant waits for it
    piped.begin_step().unwrap();
}
