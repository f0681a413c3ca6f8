//! What each DRACO 3 actuator can give its joint (docs/draco3.md, Model): the effort limit per
//! model joint as the actuators enforce it, shared by the plant's clamp and the WBC's torque
//! constraint (Bang et al. 2023 eq. 1f) so the two never disagree.

use crate::Model;

/// Torque limit of the knee actuator on the total knee angle (N m; docs/draco3.md, Model).
pub const KNEE_ACTUATOR_EFFORT: f64 = 81.7;

/// Suffix of the actuated (distal) joint of a rolling knee.
pub const KNEE_DISTAL_SUFFIX: &str = "knee_fe_jd";

/// Effort limit per model joint (N m). The distal knee joint carries the whole knee actuator:
/// with `q_knee = q_jp + q_jd` and the proximal joint passive, power balance
/// `τ_knee q̇_knee = τ_jd q̇_jd` under the rolling constraint `q̇_jp = q̇_jd` gives
/// `τ_jd = 2 τ_knee`, so `|τ_jd| <= 2 x 81.7 N m` (the URDF's per-joint 40.85 N m is half the
/// actuator's limit, not what the actuator gives the pair). Other joints: the URDF's effort.
pub fn effort_limits(model: &Model) -> Vec<f64> {
    model
        .joint_names
        .iter()
        .zip(&model.limits)
        .map(|(n, l)| {
            if n.ends_with(KNEE_DISTAL_SUFFIX) {
                2.0 * KNEE_ACTUATOR_EFFORT
            } else {
                l.effort
            }
        })
        .collect()
}
