//! Small geometric helpers for the 3-D scene.

use std::collections::VecDeque;

/// Centre of pressure of a wrench `[τ; f]` (world frame, about the sole origin `p`) on the
/// sole plane, taken horizontal: r = (−τ_y / f_z, τ_x / f_z) from τ = r × f with r_z = 0
/// (Vukobratović's ZMP for one flat foot). `None` below `fz_min` newtons.
pub fn center_of_pressure(wrench: &[f64; 6], p: [f64; 3], fz_min: f64) -> Option<[f64; 3]> {
    let fz = wrench[5];
    (fz > fz_min).then(|| [p[0] - wrench[1] / fz, p[1] + wrench[0] / fz, p[2]])
}

/// Convex hull of points in the plane (Andrew's monotone chain), counter-clockwise, closed
/// (first point repeated at the end) when it has at least three vertices.
pub fn convex_hull(mut pts: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    // lower hull left to right, then upper hull right to left
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    let add = |hull: &mut Vec<[f64; 2]>, start: usize, p: [f64; 2]| {
        while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(p);
    };
    for &p in &pts {
        add(&mut hull, 0, p);
    }
    hull.pop();
    let start = hull.len();
    for &p in pts.iter().rev() {
        add(&mut hull, start, p);
    }
    hull.pop();
    hull.push(hull[0]);
    hull
}

/// The last `capacity` positions of a point, for drawing its trail as a line strip.
#[derive(Debug, Clone)]
pub struct Trail {
    points: VecDeque<[f32; 3]>,
    capacity: usize,
}

impl Trail {
    /// A trail of at most `capacity` points.
    pub fn new(capacity: usize) -> Self {
        Trail {
            points: VecDeque::with_capacity(capacity),
            capacity,
        }
    }

    /// Append a point, forgetting the oldest when full.
    pub fn push(&mut self, p: [f64; 3]) {
        if self.points.len() == self.capacity {
            self.points.pop_front();
        }
        self.points
            .push_back([p[0] as f32, p[1] as f32, p[2] as f32]);
    }

    /// The points, oldest first.
    pub fn points(&self) -> impl Iterator<Item = [f32; 3]> + '_ {
        self.points.iter().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_two_feet_is_their_outline() {
        // two 0.2 x 0.1 feet, 0.2 apart, plus an interior point
        let mut pts = Vec::new();
        for y in [0.1, -0.1] {
            for (dx, dy) in [(0.1, 0.05), (0.1, -0.05), (-0.1, 0.05), (-0.1, -0.05)] {
                pts.push([dx, y + dy]);
            }
        }
        pts.push([0.0, 0.0]);
        let h = convex_hull(pts);
        assert_eq!(h.len(), 5);
        assert_eq!(h.first(), h.last());
        let area: f64 = h
            .windows(2)
            .map(|w| w[0][0] * w[1][1] - w[1][0] * w[0][1])
            .sum::<f64>()
            / 2.0;
        assert!((area - 0.2 * 0.3).abs() < 1e-12, "area {area}");
    }

    #[test]
    fn cop_of_an_offset_load() {
        // 100 N pressing 2 cm ahead and 1 cm left of the sole origin
        let (rx, ry, fz) = (0.02, 0.01, 100.0);
        let w = [ry * fz, -rx * fz, 0.0, 0.0, 0.0, fz];
        let c = center_of_pressure(&w, [1.0, 2.0, 0.0], 5.0).unwrap();
        assert!((c[0] - 1.02).abs() < 1e-12 && (c[1] - 2.01).abs() < 1e-12);
        assert!(center_of_pressure(&w, [0.0; 3], 200.0).is_none());
    }
}
