//! The algorithm workspace (Pinocchio's `Data`): every buffer the algorithms write, sized once
//! from a [`Model`] so that no algorithm allocates.

use crate::model::Model;
use crate::spatial::{Force, Inertia, Motion, Se3};
use nalgebra::{DMatrix, DVector, Matrix3xX, Matrix6xX, Vector3};

/// Workspace and results of the algorithms for one [`Model`].
#[derive(Clone, Debug)]
pub struct Data {
    /// Body placement in its parent body frame, `parent_M_k(q)`.
    pub li_m_i: Vec<Se3>,
    /// Body placement in the world, `0_M_k(q)`.
    pub o_m_i: Vec<Se3>,
    /// Frame placement in the world (after `update_frame_placements`).
    pub o_m_f: Vec<Se3>,
    /// Body twist in the body frame.
    pub v: Vec<Motion>,
    /// Body spatial acceleration in the body frame (for `forward_kinematics_vel`: with `q̈ = 0`).
    pub a: Vec<Motion>,
    /// Body forces (RNEA).
    pub f: Vec<Force>,
    /// Composite inertia of each subtree in its body frame (CRBA).
    pub ycrb: Vec<Inertia>,
    /// Composite inertia of each subtree in the world frame (centroidal algorithms).
    pub oycrb: Vec<Inertia>,
    /// World-frame motion subspace of each body's dof (`0_M_k S_k`).
    pub s_world: Vec<Motion>,
    /// Joint-space inertia matrix `M(q)` (nv x nv, full).
    pub m: DMatrix<f64>,
    /// RNEA output `τ = M q̈ + b + g`.
    pub tau: DVector<f64>,
    /// Nonlinear effects `b(q, v) + g(q)`.
    pub nle: DVector<f64>,
    /// Generalized gravity `g(q)`.
    pub g: DVector<f64>,
    /// Stacked joint Jacobians in the WORLD frame (6 x nv): column `i` is the world twist of
    /// dof `i`'s motion subspace.
    pub j: Matrix6xX<f64>,
    /// Centre of mass in the world (m).
    pub com: Vector3<f64>,
    /// Centre-of-mass velocity in the world (m/s).
    pub vcom: Vector3<f64>,
    /// Centre-of-mass Jacobian (3 x nv).
    pub j_com: Matrix3xX<f64>,
    /// Centroidal momentum matrix `A_G` (6 x nv): `h_G = A_G v`, linear rows first, about the
    /// centre of mass, world-aligned.
    pub ag: Matrix6xX<f64>,
    /// Centroidal momentum `h_G` (linear, angular about the CoM).
    pub hg: Force,
    /// `Ȧ_G v` (the centroidal momentum rate at `q̈ = 0`).
    pub dhg: Force,
    /// Composite rigid-body inertia of the whole robot about its CoM, world-aligned.
    pub ig: Inertia,
    /// Subtree mass of each body.
    pub subtree_mass: Vec<f64>,
    /// Subtree first mass moment `Σ m c` of each body, in the world.
    pub subtree_moment: Vec<Vector3<f64>>,
}

impl Data {
    /// Allocates every buffer for `model`.
    pub fn new(model: &Model) -> Data {
        let nb = model.bodies.len();
        let nv = model.nv;
        Data {
            li_m_i: vec![Se3::identity(); nb],
            o_m_i: vec![Se3::identity(); nb],
            o_m_f: vec![Se3::identity(); model.frames.len()],
            v: vec![Motion::zero(); nb],
            a: vec![Motion::zero(); nb],
            f: vec![Force::zero(); nb],
            ycrb: vec![Inertia::zero(); nb],
            oycrb: vec![Inertia::zero(); nb],
            s_world: vec![Motion::zero(); nb],
            m: DMatrix::zeros(nv, nv),
            tau: DVector::zeros(nv),
            nle: DVector::zeros(nv),
            g: DVector::zeros(nv),
            j: Matrix6xX::zeros(nv),
            com: Vector3::zeros(),
            vcom: Vector3::zeros(),
            j_com: Matrix3xX::zeros(nv),
            ag: Matrix6xX::zeros(nv),
            hg: Force::zero(),
            dhg: Force::zero(),
            ig: Inertia::zero(),
            subtree_mass: vec![0.0; nb],
            subtree_moment: vec![Vector3::zeros(); nb],
        }
    }
}
