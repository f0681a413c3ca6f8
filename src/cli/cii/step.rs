//! One recorded step for the CII study (docs/draco3.md, "Studies"): in the simulator's truth of
//! a run, the first swing of a sole after the robot stood on both, from lift-off to touchdown.

/// A sole carries the robot's weight at or above this true normal force (N).
pub const LOADED_N: f64 = 20.0;
/// A sole is off the ground below this true normal force (N); Bullet gives exactly 0 in swing.
pub const UNLOADED_N: f64 = 1.0;
/// How long (s) both soles stay loaded before a lift-off counts as a step: the drop onto the
/// ground at the start of a run unloads them too.
pub const STOOD_S: f64 = 0.5;

/// One swing in a sequence of samples: the sole (0 left, 1 right, as `model::description::FEET`)
/// and the sample indices of its first unloaded and first reloaded sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Swing {
    pub foot: usize,
    pub lift_off: usize,
    pub touchdown: usize,
}

/// The first swing in samples of (time s, [left, right] true sole normal force N): armed once
/// both soles carried [`LOADED_N`] for [`STOOD_S`]; the first sole then below [`UNLOADED_N`]
/// lifts off, and touches down at its next sample carrying [`LOADED_N`] again (a sole that
/// skims the ground at a newton or two as it lifts is still swinging). `None` if no swing ends.
pub fn first_swing(samples: impl IntoIterator<Item = (f64, [f64; 2])>) -> Option<Swing> {
    let mut stood_since: Option<f64> = None;
    let mut armed = false;
    let mut lifted: Option<(usize, usize)> = None;
    for (i, (t, fz)) in samples.into_iter().enumerate() {
        if let Some((foot, lift_off)) = lifted {
            if fz[foot] >= LOADED_N {
                return Some(Swing {
                    foot,
                    lift_off,
                    touchdown: i,
                });
            }
        } else if armed {
            lifted = (0..2).find(|&f| fz[f] < UNLOADED_N).map(|f| (f, i));
        } else if fz.iter().all(|&f| f >= LOADED_N) {
            let since = *stood_since.get_or_insert(t);
            armed = t - since >= STOOD_S;
        } else {
            stood_since = None;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 1 kHz samples: `phases` of (duration s, left N, right N).
    fn samples(phases: &[(f64, f64, f64)]) -> Vec<(f64, [f64; 2])> {
        let mut out = Vec::new();
        for &(d, l, r) in phases {
            for _ in 0..(d * 1000.0).round() as usize {
                out.push((out.len() as f64 * 1e-3, [l, r]));
            }
        }
        out
    }

    #[test]
    fn the_first_swing_after_standing_is_found() {
        // dropped (both unloaded), stands, shifts onto the left, swings the right, lands
        let s = samples(&[
            (0.2, 0.0, 0.0),
            (1.0, 190.0, 190.0),
            (0.3, 370.0, 10.0),
            (0.4, 381.0, 0.0),
            (0.5, 190.0, 190.0),
            (0.4, 0.0, 381.0),
            (0.5, 190.0, 190.0),
        ]);
        let w = first_swing(s).unwrap();
        assert_eq!(
            w,
            Swing {
                foot: 1,
                lift_off: 1500,
                touchdown: 1900
            }
        );
    }

    #[test]
    fn a_sole_skimming_the_ground_as_it_lifts_is_swinging() {
        // the right sole unloads to 0.4 N, touches again at 1.7 N for 5 ms, then swings
        let s = samples(&[
            (1.0, 190.0, 190.0),
            (0.005, 381.0, 0.4),
            (0.005, 379.0, 1.7),
            (0.4, 381.0, 0.0),
            (0.5, 190.0, 190.0),
        ]);
        let w = first_swing(s).unwrap();
        assert_eq!((w.foot, w.lift_off, w.touchdown), (1, 1000, 1410));
    }

    #[test]
    fn the_drop_at_the_start_is_not_a_step() {
        // loaded for less than STOOD_S between two unloaded spells: still not standing
        let s = samples(&[
            (0.2, 0.0, 0.0),
            (0.3, 190.0, 190.0),
            (0.1, 0.0, 0.0),
            (0.3, 190.0, 190.0),
        ]);
        assert_eq!(first_swing(s), None);
    }

    #[test]
    fn a_swing_that_never_lands_is_no_step() {
        let s = samples(&[(1.0, 190.0, 190.0), (0.5, 0.0, 381.0)]);
        assert_eq!(first_swing(s), None);
    }
}
