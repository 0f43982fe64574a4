//! Frizz: fine noise over each strand, growing from nothing at the root to its full
//! amplitude at the tip, in the plane across the strand.

use super::{GroomContext, GroomOp, GroomState};
use crate::HairError;
use glam::Vec3;
use rand::Rng;
pub use strandhead_spec::groom::Frizz;

impl GroomOp for Frizz {
    fn apply(&self, state: &mut GroomState, ctx: &GroomContext) -> Result<(), HairError> {
        if self.amount_m <= 0.0 {
            return Ok(());
        }
        let k = std::f32::consts::TAU / self.wavelength_m.max(1e-3);
        let amount = self.amount_m;
        state.map_strands(|i, line| {
            let mut rng = ctx.rng(i, 0xf122);
            let ph = [rng.gen_range(0.0..6.3f32), rng.gen_range(0.0..6.3f32), rng.gen_range(0.0..6.3f32)];
            let kk = [k * rng.gen_range(0.8..1.25f32), k * rng.gen_range(1.6..2.4f32), k * rng.gen_range(3.0..4.5f32)];
            frizz_line(line, amount, &kk, &ph)
        });
        Ok(())
    }
}

/// Displaces `line` across its tangent by a sum of three sinusoids of arc length, scaled by
/// t^1.5 (t = fraction of the length).
pub(crate) fn frizz_line(line: &[Vec3], amount: f32, k: &[f32; 3], ph: &[f32; 3]) -> Vec<Vec3> {
    let n = line.len();
    if n < 3 {
        return line.to_vec();
    }
    let total = strandhead_geom::strands::polyline_length(line).max(1e-6);
    let mut out = Vec::with_capacity(n);
    let mut s = 0.0f32;
    for j in 0..n {
        if j > 0 {
            s += line[j].distance(line[j - 1]);
        }
        let tan = (line[(j + 1).min(n - 1)] - line[j.saturating_sub(1)]).normalize_or(Vec3::NEG_Y);
        let a = tan.any_orthonormal_vector();
        let b = tan.cross(a);
        let t = (s / total).powf(1.5);
        let u = (k[0] * s + ph[0]).sin() * 0.6 + (k[2] * s + ph[2]).sin() * 0.25;
        let v = (k[1] * s + ph[1]).sin() * 0.6 + (k[0] * s + ph[2]).cos() * 0.25;
        out.push(line[j] + (a * u + b * v) * (amount * t));
    }
    out[0] = line[0];
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frizz_grows_toward_the_tip_and_stays_within_its_amount() {
        let line: Vec<Vec3> = (0..200).map(|j| Vec3::new(0.0, -0.001 * j as f32, 0.0)).collect();
        let f = frizz_line(&line, 0.003, &[300.0, 600.0, 1100.0], &[0.1, 1.0, 2.0]);
        let d: Vec<f32> = f.iter().zip(&line).map(|(a, b)| (*a - *b).length()).collect();
        assert_eq!(d[0], 0.0);
        assert!(d.iter().all(|&x| x <= 0.003 * 1.2), "max {}", d.iter().fold(0.0f32, |a, &b| a.max(b)));
        let near_root = d[..40].iter().fold(0.0f32, |a, &b| a.max(b));
        let near_tip = d[160..].iter().fold(0.0f32, |a, &b| a.max(b));
        assert!(near_tip > 4.0 * near_root, "root {near_root} tip {near_tip}");
    }
}
