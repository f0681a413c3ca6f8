//! The assembled whole-body controller for one tick: model terms, the DRACO 3 task set and
//! contacts, the IHWBC QP, eq. 9 torques and the joint integrator. The state machine sets
//! references, weights and contacts; [`Wbc::update`] turns a state estimate into joint commands.

use crate::config::WbcConfig;
use crate::contact::SurfaceContact;
use crate::ihwbc::{ActiveContact, Dynamics, Ihwbc, QpForm, WbcError};
use crate::integrator::JointIntegrator;
use crate::internal::rolling_knee_jacobian;
use crate::task::{TaskContext, TaskRows};
use crate::torque::TorqueSolver;
use model::description::KNEES;
use model::{compute_all_terms, frame_jacobian, BaseKind, Data, Model, ReferenceFrame};
use nalgebra::{DMatrix, DVector, Matrix6xX, Rotation3, UnitQuaternion};

/// The part of the support rectangle (per axis) a contact's centre of pressure stays in while
/// its references follow the sole ([`Wbc::follow_contact_soles`]; docs/ihwbc.md, "Contact
/// references": with 0.5 a balance after an IMU alignment missed its drift check, without the
/// gate a held forward push fell).
pub const FLAT_COP_FRACTION: f64 = 0.7;

mod limits;
mod reach;
mod tasks;
mod telemetry;
mod transitions;

pub use limits::LimitActivity;
pub use tasks::Tasks;
pub use telemetry::WbcTelemetry;

/// Feet, in the order of the wrench arrays: left, right.
pub use model::description::FEET;

/// Index of each task in the WBC's task table (its rows, weight and telemetry slot).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(usize)]
pub enum TaskId {
    /// ICP / CoM xy + base height.
    Com = 0,
    /// Torso orientation.
    TorsoOri,
    /// Upper-body posture.
    UpperBody,
    /// Left foot position.
    LFootPos,
    /// Left foot orientation.
    LFootOri,
    /// Right foot position.
    RFootPos,
    /// Right foot orientation.
    RFootOri,
    /// Left hand position (weight 0 unless a behaviour raises it).
    LHandPos,
    /// Left hand orientation.
    LHandOri,
    /// Right hand position.
    RHandPos,
    /// Right hand orientation.
    RHandOri,
}

impl TaskId {
    /// Every task, in the order of the task table.
    pub const ALL: [TaskId; 11] = [
        TaskId::Com,
        TaskId::TorsoOri,
        TaskId::UpperBody,
        TaskId::LFootPos,
        TaskId::LFootOri,
        TaskId::RFootPos,
        TaskId::RFootOri,
        TaskId::LHandPos,
        TaskId::LHandOri,
        TaskId::RHandPos,
        TaskId::RHandOri,
    ];

    /// The task's name in telemetry (`draco.wbc_t.task_names`).
    pub const fn name(self) -> &'static str {
        match self {
            TaskId::Com => "com",
            TaskId::TorsoOri => "torso_ori",
            TaskId::UpperBody => "upper_body",
            TaskId::LFootPos => "lfoot_pos",
            TaskId::LFootOri => "lfoot_ori",
            TaskId::RFootPos => "rfoot_pos",
            TaskId::RFootOri => "rfoot_ori",
            TaskId::LHandPos => "lhand_pos",
            TaskId::LHandOri => "lhand_ori",
            TaskId::RHandPos => "rhand_pos",
            TaskId::RHandOri => "rhand_ori",
        }
    }
}

/// Number of tasks.
pub const N_TASKS: usize = TaskId::ALL.len();

/// Task names, indexed by [`TaskId`] (telemetry).
pub const TASK_NAMES: [&str; N_TASKS] = {
    let mut names = [""; N_TASKS];
    let mut i = 0;
    while i < N_TASKS {
        names[i] = TaskId::ALL[i].name();
        i += 1;
    }
    names
};

/// A model the whole-body controller cannot run on.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UnsupportedModel {
    /// The model has a fixed base.
    #[error("the WBC needs the floating-base model")]
    FixedBase,
    /// A frame a task or contact needs is missing.
    #[error("the model lacks frame {0}")]
    MissingFrame(String),
    /// A joint the configuration names is missing.
    #[error("the model lacks joint {0}")]
    MissingJoint(String),
}

/// Outputs of a tick.
#[derive(Clone, Debug)]
pub struct WbcOutput {
    /// Joint accelerations from the QP (nv).
    pub qdd: DVector<f64>,
    /// Contact wrench per foot (left, right), `[f; τ]` in the foot frame; zero if inactive.
    pub wrench: [[f64; 6]; 2],
    /// Feed-forward torque per model joint (27; zero at the passive `*_knee_fe_jp`).
    pub tau: Vec<f64>,
    /// Rolling-knee internal forces (left, right).
    pub f_int: [f64; 2],
    /// Position set-points per model joint.
    pub q_des: Vec<f64>,
    /// Velocity set-points per model joint.
    pub qd_des: Vec<f64>,
    /// QP interior-point iterations.
    pub qp_iterations: u32,
    /// What the torque and acceleration limits did.
    pub limit: LimitActivity,
}

/// The controller's tick machinery: the tasks, the foot contacts and the IHWBC QP over them, the
/// torque solver and the joint integrator (docs/ihwbc.md). Behaviours drive it through its
/// methods: task references through [`Wbc::tasks_mut`], weights through [`Wbc::set_weight`],
/// the contact set through the transitions (`add_contact`, `release_contact`, ...); what a
/// tick computed is [`Wbc::output`] and [`Wbc::telemetry`].
pub struct Wbc {
    /// Robot model (floating base).
    model: Model,
    /// Model workspace.
    data: Data,
    /// Configuration.
    config: WbcConfig,
    /// The tasks.
    tasks: Tasks,
    /// Rows of each task, indexed by [`TaskId`].
    rows: Vec<TaskRows>,
    /// Foot contacts (left, right).
    contacts: [SurfaceContact; 2],
    /// Whether each foot is in the QP's contact set.
    in_contact: [bool; 2],
    /// QP form used by `update`.
    form: QpForm,
    jc: [Matrix6xX<f64>; 2],
    j_int: DMatrix<f64>,
    qp: Ihwbc,
    torque: TorqueSolver,
    /// Joint integrator.
    integrator: JointIntegrator,
    scratch: Matrix6xX<f64>,
    joint_qdd: Vec<f64>,
    joint_q: Vec<f64>,
    state_q: Vec<f64>,
    state_v: Vec<f64>,
    limits: limits::LimitRows,
    /// A limit was active in the last tick's solution, so this tick solves the bounded form
    /// without the condensed one first.
    limits_bound: bool,
    transitions: transitions::ContactTransitions,
    reach: reach::ReachWeights,
    /// Outputs of the last tick.
    out: WbcOutput,
}

impl WbcOutput {
    /// The output before any tick, for `nv` velocities and `n` joints.
    fn zeros(nv: usize, n: usize) -> Self {
        WbcOutput {
            qdd: DVector::zeros(nv),
            wrench: [[0.0; 6]; 2],
            tau: vec![0.0; n],
            f_int: [0.0; 2],
            q_des: vec![0.0; n],
            qd_des: vec![0.0; n],
            qp_iterations: 0,
            limit: LimitActivity::default(),
        }
    }
}

/// The joint integrator of `[integrator]` within the model's position and velocity limits.
fn joint_integrator(model: &Model, c: &WbcConfig) -> JointIntegrator {
    JointIntegrator::new(
        c.dt,
        c.integrator.vel_cutoff_hz,
        c.integrator.pos_cutoff_hz,
        c.integrator.velocity_leak,
        model
            .joint_names
            .iter()
            .map(|j| c.integrator.max_pos_err_of(j))
            .collect(),
        model.limits.iter().map(|l| (l.lower, l.upper)).collect(),
        model.limits.iter().map(|l| l.velocity).collect(),
    )
}

impl Wbc {
    /// Builds the controller for `model` (floating base) with `config`.
    pub fn new(model: Model, config: WbcConfig) -> Result<Self, UnsupportedModel> {
        if model.base != BaseKind::Floating {
            return Err(UnsupportedModel::FixedBase);
        }
        let fid = |n: &str| {
            model
                .frame_id(n)
                .ok_or_else(|| UnsupportedModel::MissingFrame(n.into()))
        };
        let jid = |n: &str| {
            model
                .joint_id(n)
                .ok_or_else(|| UnsupportedModel::MissingJoint(n.into()))
        };
        let nv = model.nv;
        let c = &config;
        let foot = |f: model::FrameId| SurfaceContact {
            frame: f,
            half_length: c.qp.foot_half_length,
            half_width: c.qp.foot_half_width,
            mu: c.qp.mu,
            rf_z_max: c.qp.rf_z_max,
        };
        let (lf, rf) = (fid(FEET[0])?, fid(FEET[1])?);
        let tasks = Tasks::new(&model, c)?;
        let rows = tasks.rows(c, nv);
        let jp_index = [jid(KNEES[0].proximal)?, jid(KNEES[1].proximal)?];
        let actuated: Vec<usize> = model
            .joint_ids()
            .filter(|j| !jp_index.contains(j))
            .map(|j| model.v_index(j))
            .collect();
        let n = model.njoints();
        let integrator = joint_integrator(&model, c);
        let j_int = rolling_knee_jacobian(&model);
        let actuated_joints: Vec<usize> = actuated.iter().map(|a| a - model.v_offset()).collect();
        let limit_rows =
            limits::LimitRows::new(&model, &actuated_joints, &c.limits, |n| c.impedance_of(n));
        let mut qp = Ihwbc::new(nv, j_int.nrows(), c.qp.lambda_qddot);
        if c.limits.any() {
            qp.enable_bounds(limit_rows.rows());
        }
        Ok(Wbc {
            data: Data::new(&model),
            tasks,
            rows,
            contacts: [foot(lf), foot(rf)],
            in_contact: [true, true],
            form: QpForm::Condensed,
            jc: [Matrix6xX::zeros(nv), Matrix6xX::zeros(nv)],
            qp,
            torque: TorqueSolver::new(nv, actuated, j_int.nrows()),
            j_int,
            integrator,
            scratch: Matrix6xX::zeros(nv),
            joint_qdd: vec![0.0; n],
            joint_q: vec![0.0; n],
            state_q: vec![0.0; n],
            state_v: vec![0.0; n],
            limits: limit_rows,
            limits_bound: false,
            transitions: transitions::ContactTransitions::new(c),
            reach: reach::ReachWeights::new(c),
            out: WbcOutput::zeros(nv, n),
            model,
            config,
        })
    }

    /// The robot model (floating base).
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The model workspace at the last update: frame placements, CoM, Jacobians.
    pub fn data(&self) -> &Data {
        &self.data
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &WbcConfig {
        &self.config
    }

    /// The tasks (their references, gains and last errors).
    pub fn tasks(&self) -> &Tasks {
        &self.tasks
    }

    /// The tasks, to set references from a curve sample (each task's `set_*` and `*_des`).
    pub fn tasks_mut(&mut self) -> &mut Tasks {
        &mut self.tasks
    }

    /// The diagonal weight `W_t` of `task`, one entry per row.
    pub fn weight(&self, task: TaskId) -> &DVector<f64> {
        &self.rows[task as usize].w
    }

    /// Sets every row of `task`'s weight `W_t` to `w` (from the next solve on). The feet's and
    /// the upper body's weights follow the contact transitions, which set them again at each
    /// [`Wbc::update_at`].
    pub fn set_weight(&mut self, task: TaskId, w: f64) {
        self.rows[task as usize].w.fill(w);
    }

    /// `‖J_t q̈ + J̇_t q̇ - ẍ_t,des‖`: how far the last solution's q̈ is from `task`'s commanded
    /// acceleration (the task's term of eq. 1a before its weight).
    pub fn task_residual(&self, task: TaskId) -> f64 {
        let r = &self.rows[task as usize];
        let mut sum = 0.0;
        for i in 0..r.j.nrows() {
            let jq: f64 =
                r.j.row(i)
                    .iter()
                    .zip(self.out.qdd.iter())
                    .map(|(a, b)| a * b)
                    .sum();
            let e = jq + r.jdqd[i] - r.acc[i];
            sum += e * e;
        }
        sum.sqrt()
    }

    /// The frame of foot `side`'s contact (0 left, 1 right).
    pub fn contact_frame(&self, side: usize) -> model::FrameId {
        self.contacts[side].frame
    }

    /// The contact surface of foot `side`: frame, sole size, friction, normal-force bound.
    pub fn contact(&self, side: usize) -> &SurfaceContact {
        &self.contacts[side]
    }

    /// Whether each foot (left, right) is in the QP's contact set.
    pub fn in_contact(&self) -> [bool; 2] {
        self.in_contact
    }

    /// The QP form `update` solves.
    pub fn form(&self) -> QpForm {
        self.form
    }

    /// Chooses the QP form `update` solves (condensed or full; the same minimiser).
    pub fn set_form(&mut self, form: QpForm) {
        self.form = form;
    }

    /// The joint integrator (q̈ to position and velocity set-points).
    pub fn integrator(&self) -> &JointIntegrator {
        &self.integrator
    }

    /// Restarts the joint integrator at the measured joint positions and velocities.
    pub fn reset_integrator(&mut self, q: &[f64], qd: &[f64]) {
        self.integrator.reset(q, qd);
    }

    /// The model and its workspace, for the fixed-base solvers of the gantry behaviours, which
    /// evaluate the model at their own state.
    pub(crate) fn model_and_data(&mut self) -> (&Model, &mut Data) {
        (&self.model, &mut self.data)
    }

    /// The outputs of the last tick.
    pub fn output(&self) -> &WbcOutput {
        &self.out
    }

    /// Internal-constraint Jacobian.
    pub fn j_int(&self) -> &DMatrix<f64> {
        &self.j_int
    }

    /// The torque solver (for inspection).
    pub fn torque_solver(&self) -> &TorqueSolver {
        &self.torque
    }

    /// The underlying QP (for inspection and export).
    pub fn qp(&self) -> &Ihwbc {
        &self.qp
    }

    /// The underlying QP, mutable (solver choice, λ_q̈).
    pub fn qp_mut(&mut self) -> &mut Ihwbc {
        &mut self.qp
    }

    /// LOCAL Jacobian of foot `k` from the last update.
    pub fn foot_jacobian(&self, k: usize) -> &Matrix6xX<f64> {
        &self.jc[k]
    }

    /// The limits of each actuated joint the QP enforces (torque-solver order).
    pub fn actuated_limits(&self) -> &[crate::limits::ActuatedJoint] {
        self.limits.joints()
    }

    /// The actuator torques the last tick predicts, feed-forward plus joint-impedance feedback
    /// (torque-solver order; docs/ihwbc.md, "Limits").
    pub fn actuator_torques(&self) -> impl Iterator<Item = f64> + '_ {
        let (ov, n) = (self.model.v_offset(), self.model.njoints());
        self.limits
            .actuator_torques(&self.out.tau, &self.out.qdd.as_slice()[ov..ov + n])
    }

    /// The limit rows of the last bounded solve (`G_q̈ q̈ + G_F F >= h`; docs/ihwbc.md,
    /// "Limits"), for outside solvers.
    pub fn limit_rows(&self) -> crate::ihwbc::QpBounds<'_> {
        self.limits.last_rows()
    }

    /// Evaluates the model and every task at `(q, v)` (no QP).
    pub fn update_tasks(&mut self, q: &[f64], v: &[f64]) {
        let (oq, ov, n) = (
            self.model.q_offset(),
            self.model.v_offset(),
            self.model.njoints(),
        );
        self.state_q.copy_from_slice(&q[oq..oq + n]);
        self.state_v.copy_from_slice(&v[ov..ov + n]);
        compute_all_terms(&self.model, &mut self.data, q, v);
        let mut ctx = TaskContext {
            model: &self.model,
            data: &self.data,
            q,
            v,
            dt: self.config.dt,
            scratch: &mut self.scratch,
        };
        for id in TaskId::ALL {
            self.tasks
                .get_mut(id)
                .update(&mut ctx, &mut self.rows[id as usize]);
        }
        if self.config.stepping.modified_swing_jacobian {
            // PnC `use_modified_swing_jac`: a swing foot's task acts on the leg joints only
            let swing_rows = [
                [TaskId::LFootPos, TaskId::LFootOri],
                [TaskId::RFootPos, TaskId::RFootOri],
            ];
            for k in 0..2 {
                if !self.in_contact[k] {
                    for id in swing_rows[k] {
                        self.rows[id as usize].j.columns_mut(0, 6).fill(0.0);
                    }
                }
            }
        }
        for k in 0..2 {
            frame_jacobian(
                &self.model,
                &self.data,
                self.contacts[k].frame,
                ReferenceFrame::Local,
                &mut self.jc[k],
            );
        }
    }

    /// Moves each contact foot's position and orientation references toward its sole pose
    /// of the last update, `r ← r + α (m − r)` (slerp for the orientation), `α = dt / (T +
    /// dt)` with `T` = `qp.contact_follow_time`; nothing when that is absent, and not for a
    /// foot being released (its swing starts from its references). A loaded sole is
    /// where the ground holds it, so a reference it cannot reach is a task error the contact
    /// absorbs, which the joint integrator turns into impedance torque outside the QP
    /// (docs/ihwbc.md, "Contact references"). Balance, Sway, Squat and walking call it every
    /// tick.
    pub fn follow_contact_soles(&mut self) {
        let Some(follow) = self.config.qp.contact_follow_time else {
            return;
        };
        let alpha = self.config.dt / (follow + self.config.dt);
        for k in 0..2 {
            if !self.in_contact[k] || self.releasing(k) || !self.pressed_flat(k) {
                continue;
            }
            let sole = &self.data.o_m_f[self.contacts[k].frame];
            let measured = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
                sole.rotation,
            ));
            let (fp, fo) = (&mut self.tasks.foot_pos[k], &mut self.tasks.foot_ori[k]);
            fp.pos_des += (sole.translation - fp.pos_des) * alpha;
            fo.rot_des = fo
                .rot_des
                .try_slerp(&measured, alpha, 1e-9)
                .unwrap_or(measured);
        }
    }

    /// Whether foot `k`'s last contact wrench has its centre of pressure within
    /// [`FLAT_COP_FRACTION`] of the support rectangle on each axis (`p = (−τ_y, τ_x) / f_z` in
    /// the foot frame): a sole pressed so is flat on the ground; one with its centre of
    /// pressure toward an edge may be about to rock.
    pub fn pressed_flat(&self, k: usize) -> bool {
        let w = &self.out.wrench[k];
        let fz = w[2];
        if fz <= 1.0 {
            return false;
        }
        let (hl, hw) = (
            self.config.qp.foot_half_length,
            self.config.qp.foot_half_width,
        );
        (w[4] / fz).abs() < FLAT_COP_FRACTION * hl && (w[3] / fz).abs() < FLAT_COP_FRACTION * hw
    }

    /// One tick: tasks, QP, torques, integrator. `q`, `v` are the estimated full state.
    pub fn update(&mut self, q: &[f64], v: &[f64]) -> Result<&WbcOutput, WbcError> {
        self.update_tasks(q, v);
        self.solve_qp()?;
        self.finish(q);
        Ok(&self.out)
    }

    /// One tick at time `t` (s): the contact transitions sampled at `t` into the feet's
    /// weights and force bounds ([`Wbc::add_contact`], [`Wbc::release_contact`]), then
    /// [`Wbc::update`].
    pub fn update_at(&mut self, t: f64, q: &[f64], v: &[f64]) -> Result<&WbcOutput, WbcError> {
        self.apply_contact_transitions(t);
        self.apply_reach_weights(t);
        self.update(q, v)
    }

    /// QP and torques for the tasks evaluated by [`Wbc::update_tasks`], within the torque and
    /// acceleration limits when `[limits]` enables them.
    pub fn solve_qp(&mut self) -> Result<(), WbcError> {
        let (set, n) = contact_set(self.in_contact);
        if self.limits_bound && self.form == QpForm::Condensed && self.config.limits.any() {
            // a limit was active at the last tick: the bounded form first (docs/ihwbc.md,
            // "Limits")
            self.set_up_qp(false)?;
            self.torque.prepare(&self.data.m, &self.j_int)?;
            self.update_limit_rows();
            if self.solve_within_limits()? {
                return Ok(());
            }
            self.set_up_qp(true)?;
            self.store_solution(set, n);
            self.keep_unlimited();
            return Ok(());
        }
        self.set_up_qp(true)?;
        self.torque.prepare(&self.data.m, &self.j_int)?;
        self.store_solution(set, n);
        if self.config.limits.any() {
            self.enforce_limits()?;
        }
        Ok(())
    }

    /// The tick's QP (tasks, dynamics, the contact set) into the solver, and solved in the
    /// WBC's form when `solve`.
    fn set_up_qp(&mut self, solve: bool) -> Result<(), WbcError> {
        let dynamics = Dynamics {
            mass: &self.data.m,
            nle: &self.data.nle,
            j_int: &self.j_int,
        };
        let rows: [&TaskRows; N_TASKS] = std::array::from_fn(|i| &self.rows[i]);
        let (set, n) = contact_set(self.in_contact);
        let active = active_contacts(&self.contacts, &self.jc, self.config.qp.lambda_rf, set);
        if solve {
            self.qp.solve(&dynamics, &rows, &active[..n], self.form)?;
        } else {
            self.qp.prepare(&dynamics, &rows, &active[..n])?;
        }
        Ok(())
    }

    /// The QP's last solution into `out` (q̈, wrenches per foot of `set[..n]`) and its eq. 9
    /// torques and internal forces (the torque solver prepared at this tick's state).
    fn store_solution(&mut self, set: [usize; 2], n: usize) {
        let sol = self.qp.solution();
        self.out.qdd.copy_from(&sol.qdd);
        self.out.qp_iterations = sol.iterations;
        self.out.wrench = [[0.0; 6]; 2];
        for (i, &foot) in set[..n].iter().enumerate() {
            self.out.wrench[foot].copy_from_slice(&sol.wrench[6 * i..6 * i + 6]);
        }
        let wr = self.out.wrench;
        let cs: [(&Matrix6xX<f64>, &[f64]); 2] = [
            (&self.jc[set[0]], &wr[set[0]]),
            (&self.jc[set[1]], &wr[set[1]]),
        ];
        self.torque
            .evaluate(&self.data.m, &self.data.nle, &self.out.qdd, &cs[..n]);
        self.store_torques();
    }

    /// The torque solver's actuated torques and internal forces into `out`.
    fn store_torques(&mut self) {
        let ov = self.model.v_offset();
        self.out.tau.fill(0.0);
        for (k, &a) in self.torque.actuated().iter().enumerate() {
            self.out.tau[a - ov] = self.torque.tau[k];
        }
        self.out.f_int = [self.torque.f_int[0], self.torque.f_int[1]];
    }

    /// eq. 9 torques for `qdd` with no contacts into `out.tau` and `out.f_int` (model terms
    /// already evaluated); used by the base-fixed modes.
    pub fn joint_torques(&mut self, qdd: &DVector<f64>) -> Result<(), crate::dense::FactorError> {
        self.torque
            .compute(&self.data.m, &self.data.nle, &self.j_int, qdd, &[])?;
        self.store_torques();
        self.out.qdd.copy_from(qdd);
        Ok(())
    }

    /// Joint integrator step into `q_des`, `qd_des`.
    fn finish(&mut self, q: &[f64]) {
        let (oq, ov) = (self.model.q_offset(), self.model.v_offset());
        for j in 0..self.model.njoints() {
            self.joint_qdd[j] = self.out.qdd[ov + j];
            self.joint_q[j] = q[oq + j];
        }
        self.integrator
            .step(&self.joint_qdd, &self.joint_q, &self.state_v);
        self.out.q_des.copy_from_slice(&self.integrator.pos);
        self.out.qd_des.copy_from_slice(&self.integrator.vel);
    }
}

/// The active feet, as indices into the foot arrays, and how many: both, one, or none.
fn contact_set(in_contact: [bool; 2]) -> ([usize; 2], usize) {
    match in_contact {
        [true, true] => ([0, 1], 2),
        [true, false] => ([0, 0], 1),
        [false, true] => ([1, 1], 1),
        [false, false] => ([0, 0], 0),
    }
}

/// The QP's contacts for the feet `set` (the first `n` of them are used).
fn active_contacts<'a>(
    contacts: &'a [SurfaceContact; 2],
    jc: &'a [Matrix6xX<f64>; 2],
    w_rf: [f64; 6],
    set: [usize; 2],
) -> [ActiveContact<'a>; 2] {
    std::array::from_fn(|i| ActiveContact {
        contact: &contacts[set[i]],
        jacobian: &jc[set[i]],
        w_rf,
    })
}
