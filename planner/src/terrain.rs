//! Known terrain (docs/draco3.md "Terrain"): flat levels along the walking direction, built of
//! axis-aligned blocks, in the terrain frame — x forward from the mid-foot of the stance the
//! first walk starts from, y to its left, z up from the ground it stands on. The footstep
//! planner takes its footholds from it (a sole lands whole on one level) and raises each swing
//! above the higher of its two levels; the simulator builds the same blocks in Bullet and the
//! viz draws them.

use crate::dcm::PlannedStep;
use crate::footstep::{Footstep, SolePose};
use nalgebra::Vector3;
use serde::Deserialize;
use std::str::FromStr;

/// How footholds are taken from the terrain (`[footholds]` of the robot's `wbc.toml`).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FootholdConfig {
    /// Half the sole's length, from its frame to its toe or heel (m): the collision box's.
    pub sole_half_length: f64,
    /// Least distance from the sole to a level's edge where the next level is lower (m).
    pub edge_margin: f64,
    /// Least distance from the sole to the riser of a higher next level (m): room for the heel
    /// or toe to come down or leave beside the face without catching its edge.
    pub face_margin: f64,
}

/// Half the width of a stair's blocks across the walking direction (m).
pub const STAIR_HALF_WIDTH: f64 = 1.0;
/// Length of the landing at the top of a flight (m).
pub const LANDING_LENGTH: f64 = 1.5;
/// First riser's distance ahead of the start when the spec gives none (m).
pub const DEFAULT_STAIR_START: f64 = 0.3;
/// A footstep this close behind a riser counts as on it (m): footsteps planned a whole number
/// of treads ahead land on risers up to rounding.
pub const ON_RISER: f64 = 1e-6;

/// A solid axis-aligned box of the terrain (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Block {
    /// Lowest corner.
    pub min: Vector3<f64>,
    /// Highest corner.
    pub max: Vector3<f64>,
}

impl Block {
    /// The box's centre.
    pub fn center(&self) -> Vector3<f64> {
        (self.min + self.max) / 2.0
    }
    /// Half its extent along each axis.
    pub fn half_extents(&self) -> Vector3<f64> {
        (self.max - self.min) / 2.0
    }
}

/// A stretch of constant height along x: `[x0, x1)` at height `z` (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level {
    /// Where it starts (−∞ for the ground before the first block).
    pub x0: f64,
    /// Where it ends (+∞ for the ground after the last block).
    pub x1: f64,
    /// Its height.
    pub z: f64,
}

/// A flight of `count` steps up, a landing [`LANDING_LENGTH`] long, and `count` steps down.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stairs {
    /// Height of each riser (m).
    pub rise: f64,
    /// Depth of each tread (m).
    pub run: f64,
    /// Risers up (and as many down).
    pub count: usize,
    /// The first riser's distance ahead of the start (m).
    pub start: f64,
}

/// Why a terrain spec or a foothold cannot be used.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TerrainError {
    /// The spec does not parse.
    #[error("terrain `{spec}`: {why} (expected flat or stairs:rise=R,run=D,count=N[,start=X])")]
    Spec {
        /// What was given.
        spec: String,
        /// What is wrong.
        why: String,
    },
    /// No place on the footstep's level holds the whole sole.
    #[error("footstep {step}: the level [{x0:.3}, {x1:.3}) m is too short for the sole")]
    NoFoothold {
        /// Index of the footstep.
        step: usize,
        /// The level's start (terrain frame, m).
        x0: f64,
        /// Its end.
        x1: f64,
    },
}

/// The terrain: its blocks and the levels they make along x.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Terrain {
    blocks: Vec<Block>,
    levels: Vec<Level>,
}

impl Terrain {
    /// Flat ground at z = 0.
    pub fn flat() -> Self {
        Terrain {
            blocks: Vec::new(),
            levels: vec![Level {
                x0: f64::NEG_INFINITY,
                x1: f64::INFINITY,
                z: 0.0,
            }],
        }
    }

    /// Whether there is nothing but the ground.
    pub fn is_flat(&self) -> bool {
        self.blocks.is_empty()
    }

    /// `s`'s flight: treads of height `i · rise` for `i = 1..count`, the landing at
    /// `count · rise`, then the treads down; each tread a block from the ground up.
    pub fn stairs(s: &Stairs) -> Self {
        let n = s.count;
        let mut tops = Vec::with_capacity(2 * n);
        let mut x = s.start;
        for i in 1..=n {
            let len = if i == n { LANDING_LENGTH } else { s.run };
            tops.push((x, x + len, i as f64 * s.rise));
            x += len;
        }
        for i in (1..n).rev() {
            tops.push((x, x + s.run, i as f64 * s.rise));
            x += s.run;
        }
        let w = STAIR_HALF_WIDTH;
        let blocks = tops
            .iter()
            .map(|&(x0, x1, z)| Block {
                min: Vector3::new(x0, -w, 0.0),
                max: Vector3::new(x1, w, z),
            })
            .collect();
        let mut levels = Vec::with_capacity(tops.len() + 2);
        let ground = |x0, x1| Level { x0, x1, z: 0.0 };
        levels.push(ground(f64::NEG_INFINITY, s.start));
        levels.extend(tops.iter().map(|&(x0, x1, z)| Level { x0, x1, z }));
        levels.push(ground(x, f64::INFINITY));
        Terrain { blocks, levels }
    }

    /// The blocks.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// The level under `x` (half-open: a point on a riser belongs to the level ahead).
    pub fn level_at(&self, x: f64) -> Level {
        self.neighbourhood(x).1
    }

    /// The heights of the levels before and after the one under `x` (the one's own at the
    /// ends), and that level.
    fn neighbourhood(&self, x: f64) -> (f64, Level, f64) {
        let i = self.levels.iter().position(|l| x >= l.x0 && x < l.x1);
        let Some(i) = i else {
            let ground = Level {
                x0: f64::NEG_INFINITY,
                x1: f64::INFINITY,
                z: 0.0,
            };
            return (0.0, ground, 0.0);
        };
        let l = self.levels[i];
        let z = |j: Option<usize>| j.and_then(|j| self.levels.get(j)).map_or(l.z, |n| n.z);
        (z(i.checked_sub(1)), l, z(Some(i + 1)))
    }

    /// Height of the ground at `(x, y)`: the top of the highest block there, else 0 (m).
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        let inside = |b: &Block| x >= b.min.x && x < b.max.x && y >= b.min.y && y <= b.max.y;
        self.blocks
            .iter()
            .filter(|b| inside(b))
            .fold(0.0, |z, b| z.max(b.max.z))
    }

    /// The same terrain moved by `o` (its frame's origin at `o`, axes unchanged).
    pub fn translated(&self, o: Vector3<f64>) -> Terrain {
        Terrain {
            blocks: self
                .blocks
                .iter()
                .map(|b| Block {
                    min: b.min + o,
                    max: b.max + o,
                })
                .collect(),
            levels: self
                .levels
                .iter()
                .map(|l| Level {
                    x0: l.x0 + o.x,
                    x1: l.x1 + o.x,
                    z: l.z + o.z,
                })
                .collect(),
        }
    }

    /// Where a sole whose centre was meant for `x` lands on the level under `x` (or ahead of
    /// `x`, within [`ON_RISER`] of its riser): at the point nearest `x` that keeps the sole
    /// `cfg.edge_margin` from an end beyond which the ground drops and `cfg.face_margin` from
    /// the riser of a higher level. Returns the sole centre's x and the level's height.
    pub fn foothold(
        &self,
        x: f64,
        cfg: &FootholdConfig,
        step: usize,
    ) -> Result<(f64, f64), TerrainError> {
        let (before, l, after) = self.neighbourhood(x + ON_RISER);
        let reach = |next: f64| {
            let margin = if next > l.z {
                cfg.face_margin
            } else {
                cfg.edge_margin
            };
            cfg.sole_half_length + margin
        };
        let (lo, hi) = (l.x0 + reach(before), l.x1 - reach(after));
        if lo > hi {
            return Err(TerrainError::NoFoothold {
                step,
                x0: l.x0,
                x1: l.x1,
            });
        }
        Ok((x.clamp(lo, hi), l.z))
    }
}

/// Moves each of `steps` in turn onto its foothold ([`Terrain::foothold`]) on `terrain`, whose
/// frame is `origin` in the world (flat: x along its heading), the steps after it moved along x
/// by as much (so the step lengths stay as planned where the terrain allows); positions and
/// heights in the world.
pub fn place_footsteps(
    terrain: &Terrain,
    origin: &SolePose,
    steps: &mut [Footstep],
    cfg: &FootholdConfig,
) -> Result<(), TerrainError> {
    let to_terrain = origin.orientation.inverse();
    let mut shift = 0.0;
    for (k, f) in steps.iter_mut().enumerate() {
        let local = to_terrain * (f.pose.position - origin.position);
        let meant = local.x + shift;
        let (x, z) = terrain.foothold(meant, cfg, k)?;
        shift += x - meant;
        f.pose.position = origin.position + origin.orientation * Vector3::new(x, local.y, z);
    }
    Ok(())
}

/// Raises each swing of `steps`, from the soles `feet` (`[left, right]`), to its apex over the
/// levels it leaves and lands on ([`apex_over_levels`] of the planned height).
pub fn raise_swings(steps: &mut [PlannedStep], feet: &[SolePose; 2]) {
    let mut z = feet.map(|f| f.position.z);
    for s in steps {
        let k = s.footstep.side.index();
        let z1 = s.footstep.pose.position.z;
        s.swing_height = apex_over_levels(z[k], z1, s.swing_height);
        z[k] = z1;
    }
}

/// The swing apex above the mid-foot (as [`crate::SwingTrajectory::new`] takes it) that puts it
/// `height` above the higher of the lift-off height `z0` and the landing height `z1`.
pub fn apex_over_levels(z0: f64, z1: f64, height: f64) -> f64 {
    height + (z1 - z0).abs() / 2.0
}

fn spec_error(spec: &str, why: impl Into<String>) -> TerrainError {
    TerrainError::Spec {
        spec: spec.into(),
        why: why.into(),
    }
}

impl FromStr for Stairs {
    type Err = TerrainError;

    /// `rise=R,run=D,count=N[,start=X]`.
    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        let (mut rise, mut run, mut count, mut start) = (None, None, None, DEFAULT_STAIR_START);
        for kv in spec.split(',') {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| spec_error(spec, format!("`{kv}` is not key=value")))?;
            let num = |v: &str| -> Result<f64, TerrainError> {
                v.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x >= 0.0)
                    .ok_or_else(|| spec_error(spec, format!("{k}={v} is not a length ≥ 0")))
            };
            match k.trim() {
                "rise" => rise = Some(num(v)?),
                "run" => run = Some(num(v)?),
                "start" => start = num(v)?,
                "count" => {
                    count = Some(v.trim().parse::<usize>().map_err(|_| {
                        spec_error(spec, format!("count={v} is not a whole number"))
                    })?)
                }
                other => return Err(spec_error(spec, format!("unknown key `{other}`"))),
            }
        }
        let need =
            |x: Option<f64>, k: &str| x.ok_or_else(|| spec_error(spec, format!("{k} missing")));
        let s = Stairs {
            rise: need(rise, "rise")?,
            run: need(run, "run")?,
            count: count.ok_or_else(|| spec_error(spec, "count missing"))?,
            start,
        };
        if s.count == 0 || s.run <= 0.0 || s.rise <= 0.0 {
            return Err(spec_error(spec, "rise, run and count must be > 0"));
        }
        Ok(s)
    }
}

impl FromStr for Terrain {
    type Err = TerrainError;

    /// `flat` or `stairs:rise=R,run=D,count=N[,start=X]`.
    fn from_str(spec: &str) -> Result<Self, Self::Err> {
        match spec.split_once(':') {
            None if spec.trim() == "flat" => Ok(Terrain::flat()),
            Some(("stairs", rest)) => Ok(Terrain::stairs(&rest.parse().map_err(
                |e: TerrainError| match e {
                    TerrainError::Spec { why, .. } => spec_error(spec, why),
                    other => other,
                },
            )?)),
            _ => Err(spec_error(spec, "unknown terrain")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn five() -> Terrain {
        "stairs:rise=0.15,run=0.30,count=5".parse().unwrap()
    }

    const SOLE: FootholdConfig = FootholdConfig {
        sole_half_length: 0.11,
        edge_margin: 0.02,
        face_margin: 0.05,
    };

    #[test]
    fn a_flight_goes_up_count_risers_across_the_landing_and_down_again() {
        let t = five();
        // the first riser 0.3 m ahead, the landing at 5 × 0.15 from 1.5 to 3.0 m
        assert_eq!(t.height_at(0.29, 0.0), 0.0);
        assert!((t.height_at(0.3, 0.0) - 0.15).abs() < 1e-12);
        assert!((t.height_at(1.49, 0.0) - 0.60).abs() < 1e-12);
        assert!((t.height_at(1.5, 0.0) - 0.75).abs() < 1e-12);
        assert!((t.height_at(2.99, 0.0) - 0.75).abs() < 1e-12);
        assert!((t.height_at(3.0, 0.0) - 0.60).abs() < 1e-12);
        assert!((t.height_at(4.19, 0.0) - 0.15).abs() < 1e-12);
        assert_eq!(t.height_at(4.2, 0.0), 0.0);
        assert_eq!(t.height_at(2.0, 1.2), 0.0);
        assert_eq!(t.blocks().len(), 9);
        // the levels are the blocks' tops
        for b in t.blocks() {
            let c = b.center();
            assert!((t.level_at(c.x).z - b.max.z).abs() < 1e-12);
        }
        // moved, it is the same terrain elsewhere
        let o = Vector3::new(0.05, 0.1, 0.0);
        let m = t.translated(o);
        assert!((m.height_at(0.35, 0.1) - 0.15).abs() < 1e-12);
        assert_eq!(m.height_at(0.34, 0.1), 0.0);
    }

    #[test]
    fn a_footstep_on_a_riser_lands_on_the_tread_ahead_its_heel_off_the_edge() {
        let t = five();
        // the heel (0.11 behind the centre) 2 cm ahead of the riser
        let (x, z) = t.foothold(0.3, &SOLE, 0).unwrap();
        assert!((x - 0.43).abs() < 1e-12 && (z - 0.15).abs() < 1e-12);
        // rounded a hair short of the riser: still the tread ahead
        let (x, _) = t.foothold(0.6 - 1e-9, &SOLE, 1).unwrap();
        assert!((x - 0.73).abs() < 1e-12);
        // where the sole fits, where it was meant
        let (x, _) = t.foothold(2.0, &SOLE, 2).unwrap();
        assert!((x - 2.0).abs() < 1e-12);
        // the ground before the stairs keeps the sole's toe off the first riser's face
        let (x, z) = t.foothold(0.25, &SOLE, 3).unwrap();
        assert!((x - 0.14).abs() < 1e-12 && z == 0.0);
        // on the way down, the heel off the face of the landing behind
        let (x, z) = t.foothold(3.0, &SOLE, 4).unwrap();
        assert!((x - 3.16).abs() < 1e-12 && (z - 0.6).abs() < 1e-12);
        // and the toe off the edge of the drop ahead
        let (x, _) = t.foothold(3.25, &SOLE, 5).unwrap();
        assert!((x - 3.17).abs() < 1e-12);
    }

    #[test]
    fn a_tread_shorter_than_the_sole_holds_no_foothold() {
        let t: Terrain = "stairs:rise=0.1,run=0.2,count=3".parse().unwrap();
        let e = t.foothold(0.35, &SOLE, 6).unwrap_err();
        assert!(matches!(e, TerrainError::NoFoothold { step: 6, .. }), "{e}");
    }

    #[test]
    fn specs_are_parsed_or_refused_with_what_is_wrong() {
        let t: Terrain = "stairs:rise=0.2,run=0.35,count=2,start=0.5"
            .parse()
            .unwrap();
        assert!((t.height_at(0.5, 0.0) - 0.2).abs() < 1e-12);
        assert!("flat".parse::<Terrain>().unwrap().is_flat());
        for bad in [
            "stairs:rise=0.15,run=0.3",
            "stairs:rise=x,run=0.3,count=2",
            "stairs:rise=0.15,run=0.3,count=2,depth=1",
            "hills",
            "stairs:rise=0.15,run=0.3,count=0",
        ] {
            let e = bad.parse::<Terrain>().unwrap_err();
            assert!(e.to_string().contains(bad), "{e}");
        }
    }

    /// The least height of the sole above the terrain under it along a swing from `x0` to
    /// `x1`, and that least height while the sole is over a riser.
    fn clearance(t: &Terrain, x0: f64, x1: f64) -> (f64, f64) {
        use crate::SwingTrajectory;
        let (z0, z1) = (t.height_at(x0, 0.0), t.height_at(x1, 0.0));
        let start = SolePose::flat(Vector3::new(x0, 0.0, z0), 0.0);
        let land = SolePose::flat(Vector3::new(x1, 0.0, z1), 0.0);
        let swing = SwingTrajectory::new(&start, &land, apex_over_levels(z0, z1, 0.05), 0.6);
        let (mut least, mut over_riser) = (f64::INFINITY, f64::INFINITY);
        for i in 0..=600 {
            let p = swing.sample(i as f64 * 1e-3).linear.pos;
            let under: Vec<f64> = (-11..=11)
                .map(|d| t.height_at(p.x + d as f64 * 0.01, 0.0))
                .collect();
            let top = under.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            least = least.min(p.z - top);
            if under.iter().any(|&z| z != under[0]) {
                over_riser = over_riser.min(p.z - top);
            }
        }
        (least, over_riser)
    }

    /// The soles square at `x0` and the `n` footsteps of 0.3 m a walk from them takes on the
    /// flight `t`, on their footholds.
    fn walk_on(t: &Terrain, x0: f64, n: usize) -> ([SolePose; 2], Vec<Footstep>) {
        use crate::{footstep, StepLimits, WalkRequest};
        let feet = [0.11, -0.11].map(|y| SolePose::flat(Vector3::new(x0, y, 0.0), 0.0));
        let req = WalkRequest {
            n_steps: n,
            step_length: 0.3,
            ..WalkRequest::in_place(0)
        };
        let mut steps = footstep::generate(&feet, &req, &StepLimits::default()).unwrap();
        let origin = footstep::mid_frame(&feet[0], &feet[1]);
        place_footsteps(t, &origin, &mut steps, &SOLE).unwrap();
        (feet, steps)
    }

    #[test]
    fn every_swing_of_a_walk_up_and_down_the_flight_clears_the_risers_under_the_sole() {
        let t = five();
        let (_, steps) = walk_on(&t, 0.0, 16);
        let mut x = [0.0; 2];
        let mut level_changes = 0;
        for s in &steps {
            let k = s.side.index();
            let x1 = s.pose.position.x;
            let (least, over_riser) = clearance(&t, x[k], x1);
            assert!(least > -1e-9, "{} → {x1}: {least}", x[k]);
            assert!(over_riser > 0.01, "{} → {x1}: {over_riser}", x[k]);
            level_changes += (t.height_at(x[k], 0.0) != t.height_at(x1, 0.0)) as usize;
            x[k] = x1;
        }
        // six swings up, three across the landing, six down, the last squaring up
        assert_eq!(level_changes, 12);
    }

    #[test]
    fn a_walk_onto_the_stairs_lands_each_sole_on_a_tread_and_lifts_it_above_both_levels() {
        let t = five();
        // the terrain's frame at the mid-foot, 5 cm ahead of the world's origin
        let (feet, steps) = walk_on(&t, 0.05, 6);
        let x: Vec<f64> = steps.iter().map(|s| s.pose.position.x - 0.05).collect();
        let z: Vec<f64> = steps.iter().map(|s| s.pose.position.z).collect();
        for (k, want) in [0.43, 0.73, 1.03, 1.33, 1.63, 1.63].iter().enumerate() {
            assert!((x[k] - want).abs() < 1e-9, "{x:?}");
            assert!((z[k] - t.height_at(x[k], 0.0)).abs() < 1e-12, "{z:?}");
        }
        let mut planned: Vec<PlannedStep> = steps
            .iter()
            .map(|&footstep| PlannedStep {
                footstep,
                t_liftoff: 0.0,
                t_touchdown: 0.6,
                swing_height: 0.05,
            })
            .collect();
        raise_swings(&mut planned, &feet);
        // the right sole: ground → tread 1, then tread 1 → tread 3
        assert!((planned[0].swing_height - (0.05 + 0.075)).abs() < 1e-12);
        assert!((planned[2].swing_height - (0.05 + 0.15)).abs() < 1e-12);
        // onto the landing: the right sole from tread 3, the left squaring up from tread 4
        assert!((planned[4].swing_height - (0.05 + 0.15)).abs() < 1e-12);
        assert!((planned[5].swing_height - (0.05 + 0.075)).abs() < 1e-12);
    }

    #[test]
    fn the_apex_clears_the_higher_level_by_the_swing_height() {
        // apex above the mid-foot, so above the higher end by the height
        let (z0, z1, h) = (0.15, 0.45, 0.05);
        let apex = (z0 + z1) / 2.0 + apex_over_levels(z0, z1, h);
        assert!((apex - (z1 + h)).abs() < 1e-12);
        assert_eq!(apex_over_levels(0.0, 0.0, h), h);
    }
}
