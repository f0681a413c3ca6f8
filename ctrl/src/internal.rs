//! The rolling-contact knee's internal constraint `q̇_jp = q̇_jd` (Bang et al. 2023 eq. 1c;
//! PnC `DracoRollingJointConstraint`): one row `+1` at `*_knee_fe_jp`, `-1` at `*_knee_fe_jd`
//! per leg, and `J̇_int q̇ = 0`.

use model::Model;
use nalgebra::DMatrix;

/// Names of the (proximal, distal) joint pairs tied by a rolling contact.
pub const ROLLING_KNEES: [(&str, &str); 2] = [
    ("l_knee_fe_jp", "l_knee_fe_jd"),
    ("r_knee_fe_jp", "r_knee_fe_jd"),
];

/// `J_int` (2 x nv) for `model`.
pub fn rolling_knee_jacobian(model: &Model) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(ROLLING_KNEES.len(), model.nv);
    for (r, (p, d)) in ROLLING_KNEES.iter().enumerate() {
        let jp = model
            .joint_id(p)
            .unwrap_or_else(|| panic!("model lacks {p}"));
        let jd = model
            .joint_id(d)
            .unwrap_or_else(|| panic!("model lacks {d}"));
        j[(r, model.v_offset() + jp)] = 1.0;
        j[(r, model.v_offset() + jd)] = -1.0;
    }
    j
}
