//! Everything a whole-body controller needs per tick, in one call (Pinocchio `computeAllTerms`).

use crate::centroidal::{
    ccrba_from_jacobian, com_from_state, dhg_from_state, jcom_from_placements,
};
use crate::data::Data;
use crate::dynamics::{crba_from_placements, newton_euler};
use crate::kinematics::{
    fill_world_jacobian, forward_kinematics, update_frame_placements, velocities_from_placements,
};
use crate::model::Model;

/// Fills, for state `(q, v)`: `g`, `nle`, body placements, twists and bias accelerations, frame
/// placements, the world joint Jacobians `j`, `M`, `com`, `vcom`, `j_com`, `A_G`, `h_G`, `I_G`
/// and `Ȧ_G v`. Afterwards [`crate::frame_jacobian`] and
/// [`crate::frame_classical_acceleration`] can be read for any frame.
pub fn compute_all_terms(model: &Model, data: &mut Data, q: &[f64], v: &[f64]) {
    // one set of joint transforms for every pass
    forward_kinematics(model, data, q);
    newton_euler(model, data, q, None, None, true);
    data.g.copy_from(&data.tau);
    newton_euler(model, data, q, Some(v), None, true);
    data.nle.copy_from(&data.tau);
    velocities_from_placements(model, data, v);
    update_frame_placements(model, data);
    fill_world_jacobian(model, data);
    crba_from_placements(model, data);
    jcom_from_placements(model, data);
    com_from_state(model, data);
    ccrba_from_jacobian(model, data, v);
    dhg_from_state(model, data);
}
