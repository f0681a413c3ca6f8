//! The reach map as a PNG: one square per target, y to the right and z upward (the first
//! grid values at the bottom left); a reachable target coloured by its most-loaded actuator's
//! torque over its limit (blue 0, through green and yellow, to red at the limit), an
//! unreachable one light grey, one whose run fell dark grey; black lines between squares.

use super::Map;
use anyhow::Context;
use std::path::Path;

/// Side of a target's square (px).
const CELL: usize = 32;

type Rgb = [u8; 3];

const UNREACHABLE: Rgb = [215, 215, 215];
const FELL: Rgb = [90, 90, 90];
const LINE: Rgb = [0, 0, 0];

/// A blue-green-yellow-red ramp over `s` in [0, 1].
fn ramp(s: f64) -> Rgb {
    let stops: [[f64; 3]; 4] = [
        [40.0, 70.0, 200.0],
        [40.0, 180.0, 90.0],
        [240.0, 220.0, 40.0],
        [220.0, 40.0, 30.0],
    ];
    let x = s.clamp(0.0, 1.0) * 3.0;
    let i = (x.floor() as usize).min(2);
    let f = x - i as f64;
    std::array::from_fn(|k| (stops[i][k] * (1.0 - f) + stops[i + 1][k] * f).round() as u8)
}

/// The colour of each square, rows from the top.
fn squares(m: &Map) -> Vec<Vec<Rgb>> {
    m.z.iter()
        .rev()
        .map(|&z| {
            m.y.iter()
                .map(|&y| {
                    let c = m.cells.iter().find(|c| c.target.y == y && c.target.z == z);
                    match c {
                        Some(c) if c.reachable => ramp(c.tau_ratio_max.unwrap_or(0.0)),
                        Some(c) if c.fell => FELL,
                        _ => UNREACHABLE,
                    }
                })
                .collect()
        })
        .collect()
}

/// Writes the map to `path`.
pub fn write_png(path: &Path, m: &Map) -> anyhow::Result<()> {
    let sq = squares(m);
    let (w, h) = (m.y.len() * CELL + 1, m.z.len() * CELL + 1);
    let mut px = vec![0u8; w * h * 3];
    for r in 0..h {
        for c in 0..w {
            let colour = if r % CELL == 0 || c % CELL == 0 {
                LINE
            } else {
                sq[r / CELL][c / CELL]
            };
            px[(r * w + c) * 3..][..3].copy_from_slice(&colour);
        }
    }
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut e = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    e.set_color(png::ColorType::Rgb);
    e.set_depth(png::BitDepth::Eight);
    e.write_header()?.write_image_data(&px)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ramp_runs_from_blue_to_red() {
        assert_eq!(ramp(0.0), [40, 70, 200]);
        assert_eq!(ramp(1.0), [220, 40, 30]);
        assert_eq!(ramp(2.0), ramp(1.0));
    }
}
