//! The rolling-contact knee's internal constraint `q̇_jp = q̇_jd` (Bang et al. 2023 eq. 1c;
//! PnC `DracoRollingJointConstraint`): one row `+1` at `*_knee_fe_jp`, `-1` at `*_knee_fe_jd`
//! per leg, and `J̇_int q̇ = 0`.

use model::description::KNEES;
use model::Model;
use nalgebra::DMatrix;

/// `J_int` (2 x nv) for `model`.
pub fn rolling_knee_jacobian(model: &Model) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(KNEES.len(), model.nv);
    for (r, knee) in KNEES.iter().enumerate() {
        let (p, d) = (knee.proximal, knee.distal);
        let jp = model
            .joint_id(p)
            .unwrap_or_else(|| panic!("model lacks {p}"));
        let jd = model
            .joint_id(d)
            .unwrap_or_else(|| panic!("model lacks {d}"));
        j[(r, model.v_index(jp))] = 1.0;
        j[(r, model.v_index(jd))] = -1.0;
    }
    j
}
