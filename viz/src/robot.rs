//! The robot in the 3-D view: URDF geometry logged once, then the base pose and every joint
//! angle as named-frame `Transform3D`s (rerun's URDF importer convention: a transform whose
//! parent/child frames are the URDF link names moves that joint).

use crate::paths;
use anyhow::Context;
use rerun::external::re_importer::UrdfTree;
use rerun::external::urdf_rs::Joint;
use rerun::RecordingStream;
use std::path::Path;

/// One posed copy of the robot.
pub struct RobotFrames {
    tree: UrdfTree,
    /// URDF joints in the model's joint order.
    joints: Vec<Joint>,
    /// Entity the per-frame transforms go to.
    entity: &'static str,
    /// Frame of the world the base hangs from.
    world_frame: String,
    /// The root link's frame id (prefixed).
    root_frame: String,
}

impl RobotFrames {
    /// Log the URDF geometry for the estimated robot (`log_file_from_path`, static, under
    /// `world/`) and prepare its per-frame transforms. `joint_names` is the model's order.
    pub fn estimated(
        rec: &RecordingStream,
        urdf: &Path,
        joint_names: &[String],
    ) -> anyhow::Result<Self> {
        rec.log_file_from_path(urdf, Some(paths::WORLD.into()), true)
            .with_context(|| format!("logging {}", urdf.display()))?;
        let tree = UrdfTree::from_file_path(urdf, Some(paths::WORLD.into()))?;
        Self::new(tree, joint_names, paths::TF_ESTIMATED)
    }

    /// A second copy, posed on the simulator's truth: same URDF, frames prefixed
    /// [`paths::TRUTH_PREFIX`], geometry under [`paths::TRUTH_ROBOT`].
    pub fn truth(
        rec: &RecordingStream,
        urdf: &Path,
        joint_names: &[String],
    ) -> anyhow::Result<Self> {
        let tree = UrdfTree::from_file_path(urdf, Some(paths::TRUTH_ROBOT.into()))?
            .with_frame_prefix(paths::TRUTH_PREFIX)
            .with_static_transform_entity(paths::TF_STATIC_TRUTH);
        tree.emit(
            &mut |chunk| rec.send_chunk(chunk),
            &rerun::TimePoint::default(),
            true,
        )?;
        Self::new(tree, joint_names, paths::TF_TRUTH)
    }

    fn new(tree: UrdfTree, joint_names: &[String], entity: &'static str) -> anyhow::Result<Self> {
        let joints = joint_names
            .iter()
            .map(|n| {
                tree.get_joint_by_name(n)
                    .cloned()
                    .with_context(|| format!("joint {n} not in the URDF"))
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        Ok(RobotFrames {
            root_frame: tree.apply_frame_prefix(&tree.root().name),
            world_frame: format!("tf#/{}", paths::WORLD),
            tree,
            joints,
            entity,
        })
    }

    /// Pose the robot: base (`torso_link` origin, quaternion w x y z) in the world and the
    /// joint angles in model order.
    pub fn log(
        &self,
        rec: &RecordingStream,
        base_pos: &[f64; 3],
        base_quat_wxyz: &[f64; 4],
        q: &[f64],
    ) -> anyhow::Result<()> {
        let [w, x, y, z] = base_quat_wxyz.map(|v| v as f32);
        rec.log(
            self.entity,
            &rerun::Transform3D::from_translation_rotation(
                base_pos.map(|v| v as f32),
                rerun::Quaternion::from_xyzw([x, y, z, w]),
            )
            .with_parent_frame(self.world_frame.as_str())
            .with_child_frame(self.root_frame.as_str()),
        )?;
        for (j, &angle) in self.joints.iter().zip(q) {
            let t = self.tree.compute_joint_transform(j, angle, false)?;
            rec.log(self.entity, &t)?;
        }
        Ok(())
    }
}
