//! DRACO 3 in Bullet through rubullet: loading, the knee gear constraints, torque control,
//! state and sensor read-out, external pushes and the gantry.

use model::description::{FEET, IMU};
use na23::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rubullet::{
    BodyId, ChangeConstraintOptions, ChangeDynamicsOptions, ConstraintId, ControlCommandArray,
    ExternalForceFrame, GeometricCollisionShape, JointType, LoadModelFlags, Mode, MultiBodyOptions,
    PhysicsClient, SetPhysicsEngineParameterOptions, UrdfOptions, VisualId,
};
use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Duration;

/// Errors of the plant.
#[derive(Debug, thiserror::Error)]
pub enum PlantError {
    /// Bullet reported an error.
    #[error("bullet: {0}")]
    Bullet(String),
    /// A call that uses Bullet came while a pipelined step was in flight, or a step was
    /// finished that had not begun.
    #[error("plant: {0}")]
    Pipeline(&'static str),
    /// The URDF does not match the model.
    #[error("model: {0}")]
    Model(String),
}

fn b<T>(r: Result<T, rubullet::Error>) -> Result<T, PlantError> {
    r.map_err(|e| PlantError::Bullet(format!("{e:?}")))
}

/// Simulation settings.
#[derive(Clone, Debug)]
pub struct PlantConfig {
    /// Robot URDF.
    pub urdf: PathBuf,
    /// Ground URDF.
    pub ground_urdf: PathBuf,
    /// Physics step (s).
    pub dt: f64,
    /// Gravity magnitude (m/s²).
    pub gravity: f64,
    /// Coulomb friction coefficient of a sole on the ground or a terrain block.
    pub friction: f64,
    /// Maximum impulse force of each knee gear constraint (N m).
    pub gear_max_force: f64,
    /// Error-reduction parameter of the gear constraint.
    pub gear_erp: f64,
    /// Solver iterations per step (at most: see `solver_residual_threshold`).
    pub solver_iterations: usize,
    /// The solver stops early once the largest squared velocity change of a constraint row
    /// in an iteration is below this (m²/s²; Bullet's `solverResidualThreshold`, 1e-7 by
    /// default, which standing DRACO 3 almost never reaches in 50 iterations).
    pub solver_residual_threshold: f64,
    /// Initial base (torso_link) position (m).
    pub base_position: [f64; 3],
    /// Coulomb friction on every actuated joint (N m): the largest torque of a zero-velocity
    /// motor Bullet keeps on each (0: none).
    pub joint_friction: f64,
    /// Static boxes on the ground (world frame; docs/draco3.md "Terrain"), with the ground's
    /// friction.
    pub terrain: Vec<planner::Block>,
}

impl PlantConfig {
    /// DRACO 3 and the ground of a robot directory, 1 ms steps, Bullet's solver defaults.
    pub fn draco3(dir: &model::RobotDir) -> Self {
        PlantConfig {
            urdf: dir.urdf(),
            ground_urdf: dir.ground_urdf(),
            dt: 0.001,
            gravity: 9.81,
            friction: NOMINAL_FRICTION,
            gear_max_force: 500.0,
            gear_erp: 0.8,
            solver_iterations: 50,
            solver_residual_threshold: 1e-7,
            base_position: [0.0, 0.0, 1.0],
            joint_friction: 0.0,
            terrain: Vec::new(),
        }
    }
}

/// An external push: world-frame force at a point of the torso, for a duration.
#[derive(Clone, Copy, Debug)]
pub struct Push {
    /// Force (N), world frame.
    pub force: [f64; 3],
    /// Application point in the torso_link frame (m).
    pub point: [f64; 3],
    /// Remaining time (s).
    pub remaining: f64,
}

/// Everything the plant measures and knows, after a step.
#[derive(Clone, Debug, Default)]
pub struct PlantState {
    /// Simulated time (s).
    pub t: f64,
    /// Joint positions in model order (27).
    pub q: Vec<f64>,
    /// Joint velocities (27).
    pub qd: Vec<f64>,
    /// Applied joint torques (27).
    pub tau: Vec<f64>,
    /// Joint torques asked for, before the effort clamp (27; 0 at passive joints).
    pub tau_demand: Vec<f64>,
    /// torso_link origin, world (m).
    pub base_pos: [f64; 3],
    /// torso_link orientation (w, x, y, z).
    pub base_quat: [f64; 4],
    /// Velocity of the torso_link origin, world (m/s).
    pub base_lin_vel: [f64; 3],
    /// Base angular velocity, world (rad/s).
    pub base_ang_vel: [f64; 3],
    /// IMU orientation (w, x, y, z) of torso_imu in the world.
    pub imu_quat: [f64; 4],
    /// Gyro, torso_imu frame (rad/s).
    pub imu_gyro: [f64; 3],
    /// Specific force, torso_imu frame (m/s²).
    pub imu_accel: [f64; 3],
    /// Sole normal force (left, right) (N).
    pub foot_force_z: [f64; 2],
    /// Contact wrench on each sole (left, right), world frame, `[τ; f]` about the sole frame origin.
    pub foot_wrench: [[f64; 6]; 2],
    /// Push force applied in this step, world (N).
    pub push_force: [f64; 3],
    /// Largest |q_jp - q_jd| over both knees (rad).
    pub knee_gap: f64,
}

/// The simulated robot.
pub struct Plant {
    client: PhysicsClient,
    robot: BodyId,
    /// The body whose contacts with the robot the soles feel: the ground, or every body when
    /// there is terrain on it.
    contact_body: Option<BodyId>,
    cfg: PlantConfig,
    /// Bullet joint index of each model joint.
    bullet_joint: Vec<usize>,
    /// Effort limits per model joint.
    effort: Vec<f64>,
    passive: Vec<bool>,
    /// Model indices of the actuated joints, their Bullet indices, and a torque buffer.
    actuated: Vec<usize>,
    actuated_bullet: Vec<usize>,
    actuated_torques: Vec<f64>,
    knees: [model::RollingKnee<model::JointId>; 2],
    foot_link: [usize; 2],
    base_inertial: Isometry3<f64>,
    /// The gantry's constraint and where it took hold of the torso.
    gantry: Option<(ConstraintId, Isometry3<f64>)>,
    pushes: Vec<Push>,
    torques: Vec<f64>,
    prev_imu_vel: Option<Vector3<f64>>,
    model: model::Model,
    data: model::Data,
    q_model: Vec<f64>,
    imu_frame: model::FrameId,
    sole_frame: [model::FrameId; 2],
    /// The thread that steps Bullet in pipelined runs, and whether a step is in flight.
    stepper: Option<crate::stepper::Stepper>,
    in_flight: bool,
    /// The push applied in the step being taken (N, world).
    step_push: [f64; 3],
    /// Latest state.
    pub state: PlantState,
}

impl Drop for Plant {
    /// A step in flight ends before the client it uses goes.
    fn drop(&mut self) {
        if let (true, Some(s)) = (self.in_flight, &self.stepper) {
            let _ = s.wait();
        }
    }
}

pub use model::actuation::{effort_limits, KNEE_ACTUATOR_EFFORT};

fn iso_to_arrays(p: &Isometry3<f64>) -> ([f64; 3], [f64; 4]) {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    ([t.x, t.y, t.z], [q.w, q.i, q.j, q.k])
}

/// A Bullet physics client stepping at `cfg.dt` with `cfg`'s solver, and the ground.
fn connect(cfg: &PlantConfig) -> Result<(PhysicsClient, BodyId), PlantError> {
    let mut client = b(PhysicsClient::connect(Mode::Direct))?;
    client.set_physics_engine_parameter(SetPhysicsEngineParameterOptions {
        fixed_time_step: Some(Duration::from_secs_f64(cfg.dt)),
        num_solver_iterations: Some(cfg.solver_iterations),
        num_sub_steps: Some(0),
        solver_residual_threshold: Some(cfg.solver_residual_threshold),
        ..Default::default()
    });
    client.set_gravity([0.0, 0.0, -cfg.gravity]);
    let ground = b(client.load_urdf(
        &cfg.ground_urdf,
        UrdfOptions {
            use_fixed_base: true,
            ..Default::default()
        },
    ))?;
    Ok((client, ground))
}

/// `blocks` as static boxes with `friction`.
fn build_terrain(
    client: &mut PhysicsClient,
    blocks: &[planner::Block],
    friction: f64,
) -> Result<(), PlantError> {
    let v = |v: nalgebra::Vector3<f64>| Vector3::new(v.x, v.y, v.z);
    for block in blocks {
        let shape = b(client.create_collision_shape(
            GeometricCollisionShape::Box {
                half_extents: v(block.half_extents()),
            },
            None,
        ))?;
        let c = v(block.center());
        let body = b(client.create_multi_body(
            shape,
            VisualId::NONE,
            MultiBodyOptions {
                base_mass: 0.0,
                base_pose: Isometry3::translation(c.x, c.y, c.z),
                ..Default::default()
            },
        ))?;
        client.change_dynamics(
            body,
            None,
            ChangeDynamicsOptions {
                lateral_friction: Some(friction),
                ..Default::default()
            },
        );
    }
    Ok(())
}

/// The robot's URDF at `cfg.base_position`, with the URDF's inertias.
fn load_robot(client: &mut PhysicsClient, cfg: &PlantConfig) -> Result<BodyId, PlantError> {
    let [x, y, z] = cfg.base_position;
    // not URDF_MERGE_FIXED_LINKS: it is faster, but the merged bodies do not move like the
    // URDF (gravcomp_osc's foot error went from 1.0 to 10.1 mm)
    b(client.load_urdf(
        &cfg.urdf,
        UrdfOptions {
            base_transform: Isometry3::translation(x, y, z),
            flags: LoadModelFlags::URDF_USE_INERTIA_FROM_FILE,
            ..Default::default()
        },
    ))
}

/// Bullet's joint indices of the robot by joint name and by child-link name.
struct BulletNames {
    joints: HashMap<String, usize>,
    links: HashMap<String, usize>,
}

impl BulletNames {
    fn of(client: &mut PhysicsClient, robot: BodyId, n: usize) -> Self {
        let mut names = BulletNames {
            joints: HashMap::new(),
            links: HashMap::new(),
        };
        for i in 0..n {
            let info = client.get_joint_info(robot, i);
            names.joints.insert(info.joint_name.clone(), i);
            names.links.insert(info.link_name.clone(), i);
        }
        names
    }

    fn find(m: &HashMap<String, usize>, k: &str) -> Result<usize, PlantError> {
        m.get(k)
            .copied()
            .ok_or_else(|| PlantError::Model(format!("bullet body lacks {k}")))
    }

    fn joint(&self, name: &str) -> Result<usize, PlantError> {
        Self::find(&self.joints, name)
    }

    fn link(&self, name: &str) -> Result<usize, PlantError> {
        Self::find(&self.links, name)
    }
}

/// Bullet's default velocity motors off on every joint, or, as Coulomb joint friction, held
/// at zero velocity with at most `friction` (N m) on the actuated ones.
fn set_joint_friction(
    client: &mut PhysicsClient,
    robot: BodyId,
    n: usize,
    actuated_bullet: &[usize],
    friction: f64,
) -> Result<(), PlantError> {
    let all: Vec<usize> = (0..n).collect();
    let mut motor_force = vec![0.0; n];
    for &j in actuated_bullet {
        motor_force[j] = friction;
    }
    b(client.set_joint_motor_control_array(
        robot,
        &all,
        ControlCommandArray::Velocities(&vec![0.0; n]),
        Some(&motor_force),
    ))
}

/// The nominal plant's sole-ground friction coefficient: what Bullet's default link friction
/// (0.5) on a ground of 1 gave before the coefficient was set on the ground alone.
pub const NOMINAL_FRICTION: f64 = 0.5;

/// Lateral friction of every robot link: Bullet's contact uses the product of the two bodies'
/// coefficients (`btManifoldResult::calculateCombinedFriction`), so with 1 on the robot a
/// contact's coefficient is the ground's (or a terrain block's) own.
const ROBOT_LATERAL_FRICTION: f64 = 1.0;

/// No velocity damping (a multibody's damping is set on its base; a link-level call that also
/// carried damping left the link's friction as loaded, measured: the soles kept Bullet's default
/// 0.5, so the friction goes in calls of its own); every robot link's lateral friction at
/// [`ROBOT_LATERAL_FRICTION`] and the ground's at `friction`, so that a sole on the ground has
/// the Coulomb coefficient `friction`.
fn set_contact_friction(
    client: &mut PhysicsClient,
    robot: BodyId,
    ground: BodyId,
    n: usize,
    friction: f64,
) {
    client.change_dynamics(
        robot,
        None,
        ChangeDynamicsOptions {
            linear_damping: Some(0.0),
            angular_damping: Some(0.0),
            lateral_friction: Some(ROBOT_LATERAL_FRICTION),
            ..Default::default()
        },
    );
    for link in 0..n {
        client.change_dynamics(
            robot,
            Some(link),
            ChangeDynamicsOptions {
                lateral_friction: Some(ROBOT_LATERAL_FRICTION),
                ..Default::default()
            },
        );
    }
    client.change_dynamics(
        ground,
        None,
        ChangeDynamicsOptions {
            lateral_friction: Some(friction),
            ..Default::default()
        },
    );
}

/// The rolling knees: a gear constraint of ratio −1 between the links `*_knee_fe_lp` and
/// `*_knee_fe_ld`; returns the model's indices of each knee's two joints.
fn tie_rolling_knees(
    client: &mut PhysicsClient,
    robot: BodyId,
    names: &BulletNames,
    cfg: &PlantConfig,
    model: &model::Model,
) -> Result<[model::RollingKnee<model::JointId>; 2], PlantError> {
    let mut knees = [model::RollingKnee {
        proximal: model::JointId::new(0),
        distal: model::JointId::new(0),
    }; 2];
    for (k, side) in ["l", "r"].iter().enumerate() {
        let lp = names.link(&format!("{side}_knee_fe_lp"))?;
        let ld = names.link(&format!("{side}_knee_fe_ld"))?;
        let c = b(client.create_constraint(
            robot,
            lp,
            robot,
            ld,
            JointType::Gear,
            [0.0, 1.0, 0.0],
            Isometry3::identity(),
            Isometry3::identity(),
        ))?;
        client.change_constraint(
            c,
            ChangeConstraintOptions {
                gear_ratio: Some(-1.0),
                max_force: Some(cfg.gear_max_force),
                erp: Some(cfg.gear_erp),
                ..Default::default()
            },
        );
        let joint = |n: &str| model.joint_id(n).ok_or(PlantError::Model(n.into()));
        let names = model::description::KNEES[k];
        knees[k] = model::RollingKnee {
            proximal: joint(names.proximal)?,
            distal: joint(names.distal)?,
        };
    }
    Ok(knees)
}

impl Plant {
    /// Loads the robot (joint names from `model`) and the ground.
    pub fn new(model: &model::Model, cfg: PlantConfig) -> Result<Self, PlantError> {
        let (mut client, ground) = connect(&cfg)?;
        build_terrain(&mut client, &cfg.terrain, cfg.friction)?;
        let contact_body = cfg.terrain.is_empty().then_some(ground);
        let robot = load_robot(&mut client, &cfg)?;
        let n = client.get_num_joints(robot);
        let names = BulletNames::of(&mut client, robot, n);
        let bullet_joint = model
            .joint_names
            .iter()
            .map(|j| names.joint(j))
            .collect::<Result<Vec<_>, _>>()?;
        let passive: Vec<bool> = model
            .joint_names
            .iter()
            .map(|j| j.ends_with("knee_fe_jp"))
            .collect();
        let actuated: Vec<usize> = (0..passive.len()).filter(|&j| !passive[j]).collect();
        let actuated_bullet: Vec<usize> = actuated.iter().map(|&j| bullet_joint[j]).collect();
        let effort = effort_limits(model);
        set_joint_friction(&mut client, robot, n, &actuated_bullet, cfg.joint_friction)?;
        set_contact_friction(&mut client, robot, ground, n, cfg.friction);
        let knees = tie_rolling_knees(&mut client, robot, &names, &cfg, model)?;
        let base_inertial = b(client.get_dynamics_info(robot, None))?.local_inertial_pose;
        let foot_link = [
            names.link("l_ankle_ie_link")?,
            names.link("r_ankle_ie_link")?,
        ];
        let nj = model.njoints();
        let frame = |n: &str| model.frame_id(n).ok_or(PlantError::Model(n.into()));
        let mut p = Plant {
            client,
            robot,
            contact_body,
            cfg,
            bullet_joint,
            effort,
            passive,
            actuated_torques: vec![0.0; actuated.len()],
            actuated,
            actuated_bullet,
            knees,
            foot_link,
            base_inertial,
            gantry: None,
            pushes: Vec::new(),
            torques: vec![0.0; nj],
            prev_imu_vel: None,
            data: model::Data::new(model),
            q_model: model.neutral(),
            imu_frame: frame(IMU)?,
            sole_frame: [frame(FEET[0])?, frame(FEET[1])?],
            model: model.clone(),
            stepper: None,
            in_flight: false,
            step_push: [0.0; 3],
            state: PlantState {
                q: vec![0.0; nj],
                qd: vec![0.0; nj],
                tau: vec![0.0; nj],
                tau_demand: vec![0.0; nj],
                ..Default::default()
            },
        };
        p.read()?;
        Ok(p)
    }

    /// Physics step (s).
    pub fn dt(&self) -> f64 {
        self.cfg.dt
    }

    /// Places the robot: base (torso_link) pose and joint positions (model order), at rest.
    pub fn reset(
        &mut self,
        base_pos: [f64; 3],
        base_quat_wxyz: [f64; 4],
        q: &[f64],
    ) -> Result<(), PlantError> {
        self.idle()?;
        let [w, x, y, z] = base_quat_wxyz;
        let rot = UnitQuaternion::from_quaternion(na23::Quaternion::new(w, x, y, z));
        let link = Isometry3::from_parts(
            Translation3::new(base_pos[0], base_pos[1], base_pos[2]),
            rot,
        );
        // Bullet places the base's inertial frame
        self.client
            .reset_base_transform(self.robot, link * self.base_inertial);
        self.client
            .reset_base_velocity(self.robot, [0.0; 3], [0.0; 3]);
        for (j, &bj) in self.bullet_joint.iter().enumerate() {
            b(self.client.reset_joint_state(self.robot, bj, q[j], 0.0))?;
        }
        self.prev_imu_vel = None;
        self.pushes.clear();
        self.read()?;
        Ok(())
    }

    /// Holds the torso fixed in the world where it is (a gantry), or releases it.
    pub fn set_gantry(&mut self, hold: bool) -> Result<(), PlantError> {
        self.idle()?;
        match (hold, self.gantry.as_ref().map(|g| g.0)) {
            (true, None) => {
                let base = b(self.client.get_base_transform(self.robot))?;
                let c = b(self.client.create_constraint(
                    self.robot,
                    None,
                    None,
                    None,
                    JointType::Fixed,
                    [0.0; 3],
                    Isometry3::identity(),
                    base,
                ))?;
                self.client.change_constraint(
                    c,
                    ChangeConstraintOptions {
                        max_force: Some(1e5),
                        ..Default::default()
                    },
                );
                self.gantry = Some((c, base));
            }
            (false, Some(c)) => {
                self.client.remove_constraint(c);
                self.gantry = None;
            }
            _ => {}
        }
        Ok(())
    }

    /// Pays the gantry's winch out: its anchor `lowered` m below where it took hold, carrying
    /// at most `max_force` N (the soles take the rest once they touch). Nothing without a
    /// gantry.
    pub fn set_gantry_winch(&mut self, lowered: f64, max_force: f64) -> Result<(), PlantError> {
        self.idle()?;
        let Some((c, anchor)) = &self.gantry else {
            return Ok(());
        };
        let pivot = anchor.translation.vector - Vector3::z() * lowered;
        self.client.change_constraint(
            *c,
            ChangeConstraintOptions {
                joint_child_pivot: Some(pivot),
                max_force: Some(max_force),
                ..Default::default()
            },
        );
        Ok(())
    }

    /// Whether the gantry holds the robot.
    pub fn on_gantry(&self) -> bool {
        self.gantry.is_some()
    }

    /// Adds a push.
    pub fn push(&mut self, p: Push) {
        self.pushes.push(p);
    }

    /// Joint torques to apply at the next steps (model order; passive joints get none).
    pub fn set_torques(&mut self, tau: &[f64]) {
        for j in 0..self.torques.len() {
            let t = if self.passive[j] || !tau[j].is_finite() {
                0.0
            } else {
                tau[j]
            };
            self.state.tau_demand[j] = t;
            self.torques[j] = t.clamp(-self.effort[j], self.effort[j]);
        }
    }

    /// One physics step with the current torques and pushes, then a state read.
    pub fn step(&mut self) -> Result<&PlantState, PlantError> {
        self.idle()?;
        self.apply_inputs()?;
        b(self.client.step_simulation())?;
        self.after_step()
    }

    /// Steps Bullet on a thread of its own from now on ([`Plant::begin_step`] and
    /// [`Plant::finish_step`], docs/architecture.md "Pipelined runs").
    pub fn pipeline(&mut self) -> Result<(), PlantError> {
        if self.stepper.is_none() {
            let s = crate::stepper::Stepper::new()
                .map_err(|_| PlantError::Pipeline("no thread to step Bullet on"))?;
            self.stepper = Some(s);
        }
        Ok(())
    }

    /// The first half of a pipelined step: the current torques and pushes applied, Bullet's
    /// step started on the stepping thread. Until [`Plant::finish_step`] every other call
    /// that uses Bullet is refused; `state` stays the last step's.
    pub fn begin_step(&mut self) -> Result<(), PlantError> {
        self.idle()?;
        self.apply_inputs()?;
        let stepper = self
            .stepper
            .as_ref()
            .ok_or(PlantError::Pipeline("begin_step before pipeline"))?;
        stepper
            .start(&mut self.client)
            .map_err(PlantError::Bullet)?;
        self.in_flight = true;
        Ok(())
    }

    /// The second half: waits for Bullet's step, then reads the state.
    pub fn finish_step(&mut self) -> Result<&PlantState, PlantError> {
        let stepper = self
            .stepper
            .as_ref()
            .filter(|_| self.in_flight)
            .ok_or(PlantError::Pipeline("finish_step with no step in flight"))?;
        let r = stepper.wait();
        self.in_flight = false;
        r.map_err(PlantError::Bullet)?;
        self.after_step()
    }

    /// Whether a pipelined step is in flight.
    pub fn in_flight(&self) -> bool {
        self.in_flight
    }

    /// The Coulomb coefficient Bullet gives each sole's contact with the ground (left, right):
    /// the product of the two bodies' lateral frictions
    /// (`btManifoldResult::calculateCombinedFriction`); `None` on terrain, where a sole meets
    /// several bodies.
    pub fn sole_friction(&mut self) -> Result<Option<[f64; 2]>, PlantError> {
        self.idle()?;
        let Some(ground) = self.contact_body else {
            return Ok(None);
        };
        let g = b(self.client.get_dynamics_info(ground, None))?.lateral_friction;
        let mut mu = [0.0; 2];
        for (m, &foot) in mu.iter_mut().zip(&self.foot_link) {
            let f = b(self.client.get_dynamics_info(self.robot, Some(foot)))?;
            *m = f.lateral_friction * g;
        }
        Ok(Some(mu))
    }

    fn idle(&self) -> Result<(), PlantError> {
        if self.in_flight {
            return Err(PlantError::Pipeline("a step is in flight"));
        }
        Ok(())
    }

    /// The torques and the pushes of the coming step, set in Bullet.
    fn apply_inputs(&mut self) -> Result<(), PlantError> {
        for (k, &j) in self.actuated.iter().enumerate() {
            self.actuated_torques[k] = self.torques[j];
        }
        b(self.client.set_joint_motor_control_array(
            self.robot,
            &self.actuated_bullet,
            ControlCommandArray::Torques(&self.actuated_torques),
            None,
        ))?;
        let mut push_total = [0.0; 3];
        let base = if self.pushes.is_empty() {
            Isometry3::identity()
        } else {
            b(self.client.get_base_transform(self.robot))? * self.base_inertial.inverse()
        };
        for p in &mut self.pushes {
            if p.remaining > 0.0 {
                let at = base * na23::Point3::new(p.point[0], p.point[1], p.point[2]);
                self.client.apply_external_force(
                    self.robot,
                    None,
                    Vector3::new(p.force[0], p.force[1], p.force[2]),
                    at.coords,
                    ExternalForceFrame::WorldFrame,
                );
                for k in 0..3 {
                    push_total[k] += p.force[k];
                }
                p.remaining -= self.cfg.dt;
            }
        }
        self.pushes.retain(|p| p.remaining > 0.0);
        self.step_push = push_total;
        Ok(())
    }

    /// The time, the applied push and torques of the step just taken, and the state read.
    fn after_step(&mut self) -> Result<&PlantState, PlantError> {
        self.state.t += self.cfg.dt;
        self.state.push_force = self.step_push;
        self.state.tau.copy_from_slice(&self.torques);
        self.read()?;
        Ok(&self.state)
    }

    fn read(&mut self) -> Result<(), PlantError> {
        let js = b(self.client.get_joint_states(self.robot, &self.bullet_joint))?;
        for (j, s) in js.iter().enumerate() {
            self.state.q[j] = s.joint_position;
            self.state.qd[j] = s.joint_velocity;
        }
        self.state.knee_gap = self
            .knees
            .iter()
            .map(|k| (self.state.q[k.proximal] - self.state.q[k.distal]).abs())
            .fold(0.0, f64::max);
        let inertial = b(self.client.get_base_transform(self.robot))?;
        let link = inertial * self.base_inertial.inverse();
        (self.state.base_pos, self.state.base_quat) = iso_to_arrays(&link);
        let vel = b(self.client.get_base_velocity(self.robot))?;
        let (vc, w) = (vel.get_linear_velocity(), vel.get_angular_velocity());
        let r = link.translation.vector - inertial.translation.vector;
        let vo = vc + w.cross(&r);
        self.state.base_lin_vel = [vo.x, vo.y, vo.z];
        self.state.base_ang_vel = [w.x, w.y, w.z];
        // the IMU and the soles from our model's kinematics at the true state (the same URDF),
        // instead of three link-state queries to Bullet per step
        model::set_free_flyer_pose(
            &mut self.q_model,
            &self.state.base_pos,
            &self.state.base_quat,
        );
        self.q_model[7..].copy_from_slice(&self.state.q);
        model::forward_kinematics(&self.model, &mut self.data, &self.q_model);
        let imu = model::frame_placement(&self.model, &self.data, self.imu_frame);
        let m3 = na23::Matrix3::from_iterator(imu.rotation.iter().copied());
        let rot = UnitQuaternion::from_rotation_matrix(&na23::Rotation3::from_matrix_unchecked(m3));
        let iq = rot.quaternion();
        self.state.imu_quat = [iq.w, iq.i, iq.j, iq.k];
        let p_imu = Vector3::new(imu.translation.x, imu.translation.y, imu.translation.z);
        let iv = vo + w.cross(&(p_imu - link.translation.vector));
        let gyro = rot.inverse() * w;
        self.state.imu_gyro = [gyro.x, gyro.y, gyro.z];
        let acc = match self.prev_imu_vel {
            Some(p) => (iv - p) / self.cfg.dt,
            None => Vector3::zeros(),
        };
        self.prev_imu_vel = Some(iv);
        let f = rot.inverse() * (acc + Vector3::new(0.0, 0.0, self.cfg.gravity));
        self.state.imu_accel = [f.x, f.y, f.z];
        // sole contact forces
        let cps = b(self
            .client
            .get_contact_points(self.robot, self.contact_body, None, None))?;
        for k in 0..2 {
            let so =
                model::frame_placement(&self.model, &self.data, self.sole_frame[k]).translation;
            let o = Vector3::new(so.x, so.y, so.z);
            let (mut f, mut m, mut fz) = (Vector3::zeros(), Vector3::zeros(), 0.0);
            for c in cps
                .iter()
                .filter(|c| c.link_index_a == Some(self.foot_link[k]))
            {
                let n = c.normal_force.unwrap_or(0.0);
                let fc = c.contact_normal_on_b * n + c.lateral_friction_1 + c.lateral_friction_2;
                f += fc;
                m += (c.position_on_a - o).cross(&fc);
                fz += n * c.contact_normal_on_b.z;
            }
            self.state.foot_force_z[k] = fz;
            self.state.foot_wrench[k] = [m.x, m.y, m.z, f.x, f.y, f.z];
        }
        Ok(())
    }
}
