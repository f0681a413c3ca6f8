//! The static robot description (Pinocchio's `Model`): a kinematic tree of rigid bodies, one
//! revolute degree of freedom per body after the root, built from a URDF.
//!
//! Fixed joints are merged: a link attached by a fixed joint adds its inertia to the moving
//! body it hangs from and becomes a [`Frame`] of that body (as Pinocchio's URDF parser does).

use crate::ids::{BodyId, FrameId, JointId};
use crate::spatial::{rpy_to_matrix, Inertia, Se3};
use nalgebra::{Matrix3, Vector3};
use std::path::Path;

/// Errors while building a [`Model`].
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The URDF could not be read or parsed.
    #[error("URDF: {0}")]
    Urdf(#[from] urdf_rs::UrdfError),
    /// The URDF has a structure this model does not support.
    #[error("unsupported URDF: {0}")]
    Unsupported(String),
}

/// How the root body is attached to the world.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BaseKind {
    /// Free-flyer root: `q` starts with position (3) and unit quaternion x y z w (4); `v` starts
    /// with the base twist in the base frame, linear then angular (Pinocchio `JointModelFreeFlyer`).
    Floating,
    /// Root welded to the world at the identity.
    Fixed,
}

/// One body of the tree. Body 0 is the root; body `k >= 1` is moved by revolute joint `k - 1`.
#[derive(Clone, Debug)]
pub struct Body {
    /// Name of the URDF link that defines the body frame.
    pub link: String,
    /// Parent body (none for the root).
    pub parent: Option<usize>,
    /// Joint frame at zero angle, in the parent body frame (for the root: identity).
    pub placement: Se3,
    /// Unit joint axis in the body frame (zero for the root).
    pub axis: Vector3<f64>,
    /// The axis as a signed basis vector when it is one (for a cheaper joint transform).
    pub axis_kind: AxisKind,
    /// Inertia of the body and every link fixed to it, in the body frame.
    pub inertia: Inertia,
}

/// Shape of a joint axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AxisKind {
    /// `sign * e_i` for basis index `i`.
    Basis(usize, f64),
    /// Any other unit axis.
    General,
}

impl AxisKind {
    /// Classifies a unit axis.
    pub fn of(axis: &Vector3<f64>) -> AxisKind {
        for i in 0..3 {
            let others = (0..3).filter(|&j| j != i).all(|j| axis[j] == 0.0);
            if others && axis[i].abs() == 1.0 {
                return AxisKind::Basis(i, axis[i]);
            }
        }
        AxisKind::General
    }
}

/// A named frame rigidly attached to a body: every URDF link has one.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Frame name (the URDF link name).
    pub name: String,
    /// Body the frame is attached to.
    pub body: BodyId,
    /// Placement of the frame in the body frame.
    pub placement: Se3,
}

/// Limits of one revolute joint, from the URDF `<limit>` tag.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    /// Lower position limit (rad).
    pub lower: f64,
    /// Upper position limit (rad).
    pub upper: f64,
    /// Effort limit (N m).
    pub effort: f64,
    /// Velocity limit (rad/s).
    pub velocity: f64,
}

/// Static robot model: topology, placements, inertias, limits, frames.
#[derive(Clone, Debug)]
pub struct Model {
    /// Robot name from the URDF.
    pub name: String,
    /// Floating or fixed base.
    pub base: BaseKind,
    /// Configuration size (`7 + n` floating, `n` fixed).
    pub nq: usize,
    /// Velocity size (`6 + n` floating, `n` fixed).
    pub nv: usize,
    /// Bodies, parents before children.
    pub bodies: Vec<Body>,
    /// Revolute joint names, in model order (the URDF's order, parents first).
    pub joint_names: Vec<String>,
    /// Limits of each revolute joint.
    pub limits: Vec<JointLimits>,
    /// Frames, one per URDF link.
    pub frames: Vec<Frame>,
    /// Gravity acceleration in the world frame (m/s^2).
    pub gravity: Vector3<f64>,
    /// For each body, its ancestors from the root down to itself.
    pub supports: Vec<Vec<usize>>,
}

impl Model {
    /// Loads a URDF file.
    pub fn from_urdf_file(path: impl AsRef<Path>, base: BaseKind) -> Result<Model, ModelError> {
        let robot = urdf_rs::read_file(path)?;
        Model::from_urdf(&robot, base)
    }

    /// Builds the model from URDF text.
    pub fn from_urdf_str(text: &str, base: BaseKind) -> Result<Model, ModelError> {
        let robot = urdf_rs::read_from_string(text)?;
        Model::from_urdf(&robot, base)
    }

    /// Builds the model from a parsed URDF.
    pub fn from_urdf(robot: &urdf_rs::Robot, base: BaseKind) -> Result<Model, ModelError> {
        let children: std::collections::HashSet<&str> =
            robot.joints.iter().map(|j| j.child.link.as_str()).collect();
        let roots: Vec<&urdf_rs::Link> = robot
            .links
            .iter()
            .filter(|l| !children.contains(l.name.as_str()))
            .collect();
        if roots.len() != 1 {
            return Err(ModelError::Unsupported(format!(
                "expected one root link, found {}",
                roots.len()
            )));
        }
        let root = roots[0];
        // link name -> (body, placement of the link frame in the body frame)
        let mut link_at: std::collections::HashMap<String, (usize, Se3)> = Default::default();
        link_at.insert(root.name.clone(), (0, Se3::identity()));
        let mut bodies = vec![Body {
            link: root.name.clone(),
            parent: None,
            placement: Se3::identity(),
            axis: Vector3::zeros(),
            axis_kind: AxisKind::General,
            inertia: Inertia::zero(),
        }];
        let mut frames = vec![Frame {
            name: root.name.clone(),
            body: BodyId::new(0),
            placement: Se3::identity(),
        }];
        let mut joint_names = Vec::new();
        let mut limits = Vec::new();
        // Place joints in document order, each once its parent link is placed.
        let mut pending: Vec<&urdf_rs::Joint> = robot.joints.iter().collect();
        while !pending.is_empty() {
            let before = pending.len();
            let mut rest = Vec::new();
            for j in pending {
                let Some(&(pbody, plink)) = link_at.get(&j.parent.link) else {
                    rest.push(j);
                    continue;
                };
                let origin = pose_to_se3(&j.origin);
                let at_parent = plink.mul(&origin);
                match j.joint_type {
                    urdf_rs::JointType::Fixed => {
                        link_at.insert(j.child.link.clone(), (pbody, at_parent));
                        frames.push(Frame {
                            name: j.child.link.clone(),
                            body: BodyId::new(pbody),
                            placement: at_parent,
                        });
                    }
                    urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                        let a = Vector3::from(j.axis.xyz.0);
                        let n = a.norm();
                        if n < 1e-12 {
                            return Err(ModelError::Unsupported(format!(
                                "joint {}: zero axis",
                                j.name
                            )));
                        }
                        let k = bodies.len();
                        bodies.push(Body {
                            link: j.child.link.clone(),
                            parent: Some(pbody),
                            placement: at_parent,
                            axis: a / n,
                            axis_kind: AxisKind::of(&(a / n)),
                            inertia: Inertia::zero(),
                        });
                        link_at.insert(j.child.link.clone(), (k, Se3::identity()));
                        frames.push(Frame {
                            name: j.child.link.clone(),
                            body: BodyId::new(k),
                            placement: Se3::identity(),
                        });
                        joint_names.push(j.name.clone());
                        let continuous = j.joint_type == urdf_rs::JointType::Continuous;
                        limits.push(JointLimits {
                            lower: if continuous {
                                f64::NEG_INFINITY
                            } else {
                                j.limit.lower
                            },
                            upper: if continuous {
                                f64::INFINITY
                            } else {
                                j.limit.upper
                            },
                            effort: j.limit.effort,
                            velocity: j.limit.velocity,
                        });
                    }
                    ref other => {
                        return Err(ModelError::Unsupported(format!(
                            "joint {}: type {other:?}",
                            j.name
                        )));
                    }
                }
            }
            if rest.len() == before {
                return Err(ModelError::Unsupported(format!(
                    "joint {} hangs from unknown link {}",
                    rest[0].name, rest[0].parent.link
                )));
            }
            pending = rest;
        }
        for link in &robot.links {
            let (body, at) = link_at[&link.name];
            let y = link_inertia(&link.inertial);
            bodies[body].inertia = bodies[body].inertia.add(&at.act_inertia(&y));
        }
        let supports = (0..bodies.len())
            .map(|k| {
                let mut chain = vec![k];
                let mut b = k;
                while let Some(p) = bodies[b].parent {
                    chain.push(p);
                    b = p;
                }
                chain.reverse();
                chain
            })
            .collect();
        let n = joint_names.len();
        let (nq, nv) = match base {
            BaseKind::Floating => (7 + n, 6 + n),
            BaseKind::Fixed => (n, n),
        };
        Ok(Model {
            name: robot.name.clone(),
            base,
            nq,
            nv,
            bodies,
            joint_names,
            limits,
            frames,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            supports,
        })
    }

    /// Number of revolute joints.
    pub fn njoints(&self) -> usize {
        self.joint_names.len()
    }

    /// Offset of the first joint coordinate in `q` (7 floating, 0 fixed).
    pub fn q_offset(&self) -> usize {
        self.nq - self.njoints()
    }

    /// Offset of the first joint rate in `v` (6 floating, 0 fixed).
    pub fn v_offset(&self) -> usize {
        self.nv - self.njoints()
    }

    /// Index in `v` of the dof of body `k >= 1`.
    #[inline]
    pub fn idx_v(&self, k: usize) -> usize {
        self.v_offset() + k - 1
    }

    /// Index in `q` of the coordinate of body `k >= 1`.
    #[inline]
    pub fn idx_q(&self, k: usize) -> usize {
        self.q_offset() + k - 1
    }

    /// The joint with this name.
    pub fn joint_id(&self, name: &str) -> Option<JointId> {
        self.joint_names
            .iter()
            .position(|n| n == name)
            .map(JointId::new)
    }

    /// The frame with this name.
    pub fn frame_id(&self, name: &str) -> Option<FrameId> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .map(FrameId::new)
    }

    /// The body joint `j` moves (body `k >= 1` is moved by joint `k - 1`).
    pub fn joint_body(&self, j: JointId) -> BodyId {
        BodyId::new(j.index() + 1)
    }

    /// Every frame, in model order.
    pub fn frame_ids(&self) -> impl Iterator<Item = FrameId> {
        (0..self.frames.len()).map(FrameId::new)
    }

    /// Every joint, in model order.
    pub fn joint_ids(&self) -> impl Iterator<Item = JointId> {
        (0..self.njoints()).map(JointId::new)
    }

    /// Index in `q` of joint `j`'s coordinate.
    #[inline]
    pub fn q_index(&self, j: JointId) -> usize {
        self.q_offset() + j.index()
    }

    /// Index in `v` of joint `j`'s rate.
    #[inline]
    pub fn v_index(&self, j: JointId) -> usize {
        self.v_offset() + j.index()
    }

    /// Total mass (kg).
    pub fn total_mass(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass).sum()
    }

    /// Neutral configuration: base at the origin with identity orientation, joints at zero.
    pub fn neutral(&self) -> Vec<f64> {
        let mut q = vec![0.0; self.nq];
        if self.base == BaseKind::Floating {
            q[6] = 1.0;
        }
        q
    }
}

fn pose_to_se3(p: &urdf_rs::Pose) -> Se3 {
    Se3::new(
        rpy_to_matrix(p.rpy.0[0], p.rpy.0[1], p.rpy.0[2]),
        Vector3::from(p.xyz.0),
    )
}

fn link_inertia(i: &urdf_rs::Inertial) -> Inertia {
    let t = &i.inertia;
    let local = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let about_com = Inertia {
        mass: i.mass.value,
        lever: Vector3::zeros(),
        rotational: local,
    };
    pose_to_se3(&i.origin).act_inertia(&about_com)
}
