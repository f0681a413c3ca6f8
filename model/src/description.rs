//! DRACO 3's named parts, in one place (docs/draco3.md "Model"): the 27 joints, the feet,
//! hands, torso and IMU frames, and the two joints of each rolling knee. Every crate names
//! them through this module, and [`Parts::resolve`] turns the names into a model's ids once,
//! checking the joint count against the one the LCM messages carry.

use crate::{FrameId, JointId, Model};

/// Joints of DRACO 3 (the length of the joint arrays of `draco.sensors_t` and
/// `draco.command_t`).
pub const JOINT_COUNT: usize = 27;

/// Left or right: a foot, a hand, a knee. Every two-element array of the stack is indexed by
/// it, left first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// Left (index 0).
    Left = 0,
    /// Right (index 1).
    Right = 1,
}

impl Side {
    /// Both, in array order.
    pub const BOTH: [Side; 2] = [Side::Left, Side::Right];

    /// The other side.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// Index 0 (left) or 1 (right).
    pub fn index(self) -> usize {
        self as usize
    }

    /// From an index (0 left, anything else right).
    pub fn from_index(i: usize) -> Side {
        if i == 0 {
            Side::Left
        } else {
            Side::Right
        }
    }

    /// +1 on the left, −1 on the right: the lateral sign of a foot in the frame between the feet.
    pub fn sign(self) -> f64 {
        match self {
            Side::Left => 1.0,
            Side::Right => -1.0,
        }
    }
}

/// The sole frames, left and right (the order of every two-foot array of the stack).
pub const FEET: [&str; 2] = ["l_foot_contact", "r_foot_contact"];

/// The hand frames, left and right.
pub const HANDS: [&str; 2] = ["l_hand_contact", "r_hand_contact"];

/// The torso's centre-of-mass frame (the base-height and torso-orientation tasks' frame).
pub const TORSO: &str = "torso_com_link";

/// The IMU's frame.
pub const IMU: &str = "torso_imu";

/// The two joints of a rolling-contact knee: the proximal one is passive, the distal one
/// carries the knee actuator, and a rolling constraint ties their rates (q̇_jp = q̇_jd).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RollingKnee<T> {
    /// The proximal joint (`*_knee_fe_jp`).
    pub proximal: T,
    /// The distal joint (`*_knee_fe_jd`).
    pub distal: T,
}

/// The knees, left and right.
pub const KNEES: [RollingKnee<&str>; 2] = [
    RollingKnee {
        proximal: "l_knee_fe_jp",
        distal: "l_knee_fe_jd",
    },
    RollingKnee {
        proximal: "r_knee_fe_jp",
        distal: "r_knee_fe_jd",
    },
];

/// A model that is not DRACO 3's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DescriptionError {
    /// A frame the description names is missing.
    #[error("the model has no frame {0}")]
    MissingFrame(&'static str),
    /// A joint the description names is missing.
    #[error("the model has no joint {0}")]
    MissingJoint(&'static str),
    /// The model's joint count is not DRACO 3's.
    #[error("the model has {found} joints; DRACO 3 (and its LCM messages) has {expected}")]
    JointCount {
        /// The model's.
        found: usize,
        /// [`JOINT_COUNT`].
        expected: usize,
    },
}

/// The ids of the named parts in one model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Parts {
    /// Sole frames, left and right.
    pub feet: [FrameId; 2],
    /// Hand frames, left and right.
    pub hands: [FrameId; 2],
    /// Torso centre-of-mass frame.
    pub torso: FrameId,
    /// IMU frame.
    pub imu: FrameId,
    /// Knee joints, left and right.
    pub knees: [RollingKnee<JointId>; 2],
}

impl Parts {
    /// The ids of every named part in `model`, which must have DRACO 3's joint count.
    pub fn resolve(model: &Model) -> Result<Self, DescriptionError> {
        if model.njoints() != JOINT_COUNT {
            return Err(DescriptionError::JointCount {
                found: model.njoints(),
                expected: JOINT_COUNT,
            });
        }
        let frame = |n: &'static str| model.frame_id(n).ok_or(DescriptionError::MissingFrame(n));
        let joint = |n: &'static str| model.joint_id(n).ok_or(DescriptionError::MissingJoint(n));
        let knee = |k: &RollingKnee<&'static str>| {
            Ok(RollingKnee {
                proximal: joint(k.proximal)?,
                distal: joint(k.distal)?,
            })
        };
        Ok(Parts {
            feet: [frame(FEET[0])?, frame(FEET[1])?],
            hands: [frame(HANDS[0])?, frame(HANDS[1])?],
            torso: frame(TORSO)?,
            imu: frame(IMU)?,
            knees: [knee(&KNEES[0])?, knee(&KNEES[1])?],
        })
    }
}
