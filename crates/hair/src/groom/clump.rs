//! Clump: strands gather toward their clump's centre strand, more toward the tip.

use super::{GroomContext, GroomOp, GroomState};
use crate::style::StyleParams;
use crate::HairError;
use glam::Vec3;
use rand::Rng;
use strandhead_geom::strands::polyline_length;
pub use strandhead_spec::groom::Clump;

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl GroomOp for Clump {
    fn prepare(&self, p: &mut StyleParams) {
        // The layout shares combing noise and clump lengths within clumps of this size.
        p.clump_size = self.size.max(1);
        p.clump_strength = self.tightness;
        p.clump_profile = self.profile;
        p.clump_length_spread = self.length_spread;
    }

    fn apply(&self, state: &mut GroomState, ctx: &GroomContext) -> Result<(), HairError> {
        if self.tightness <= 0.0 {
            return Ok(());
        }
        let before = state.strands.clone();
        let (clump, centre, roots) = (&state.clump, &state.clump_centre, &state.roots);
        let strays = self.strays.clamp(0.0, 1.0);
        let new: Vec<Vec<Vec3>> = {
            use rayon::prelude::*;
            (0..before.num_strands())
                .into_par_iter()
                .map(|i| {
                    let line = before.strand(i);
                    let c = centre.get(clump[i] as usize).copied().unwrap_or(u32::MAX) as usize;
                    if c == i || c >= before.num_strands() {
                        return line.to_vec();
                    }
                    if strays > 0.0 && ctx.rng(i, 0xc1a5).gen::<f32>() < strays {
                        return line.to_vec();
                    }
                    let cl = before.strand(c);
                    gather(line, cl, roots[i].position - roots[c].position, self.tightness, self.profile)
                })
                .collect()
        };
        state.set_strands(new);
        Ok(())
    }
}

/// Pulls `line` toward the centre strand `centre` (both sampled alike), by
/// `tightness · t^profile` at fraction t of the points, keeping a quarter of the root offset
/// toward the root so the clump keeps some width there. Strands that do not go the way the
/// centre goes are left alone.
pub(crate) fn gather(line: &[Vec3], centre: &[Vec3], offset: Vec3, tightness: f32, profile: f32) -> Vec<Vec3> {
    let mut line = line.to_vec();
    let n = line.len().min(centre.len());
    if n < 2 {
        return line;
    }
    // Only strands that go the same way gather: a clump centre across the parting (or the
    // whorl) hangs on the other side of the head, and pulling toward it dragged tips
    // through the jaw, where the push-out threw them sideways (hooks under a bob's hem).
    let len = polyline_length(&line).max(1e-4);
    let dev = line.iter().zip(centre).map(|(a, b)| ((*a - line[0]) - (*b - centre[0])).length()).sum::<f32>()
        / line.len() as f32;
    let agree = 1.0 - smoothstep(0.1 * len, 0.2 * len, dev);
    let last = (line.len() - 1) as f32;
    for (j, p) in line.iter_mut().enumerate().take(n) {
        let t = j as f32 / last;
        let a = agree * tightness * t.powf(profile);
        let target = centre[j] + offset * 0.25 * (1.0 - t);
        *p = p.lerp(target, a);
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn members_converge_toward_the_tip_by_the_tightness() {
        let n = 50;
        let centre: Vec<Vec3> = (0..n).map(|j| Vec3::new(0.0, -0.004 * j as f32, 0.0)).collect();
        let off = Vec3::new(0.01, 0.0, 0.0);
        let member: Vec<Vec3> = centre.iter().map(|p| *p + off).collect();
        for tight in [0.3f32, 0.6, 0.9] {
            let g = gather(&member, &centre, off, tight, 1.5);
            // At the root nothing moves; at the tip the distance to the centre shrinks by the
            // tightness (the 25 % root offset is gone there).
            assert!((g[0] - member[0]).length() < 1e-6);
            let tip = (g[n - 1] - centre[n - 1]).length();
            assert!((tip - 0.01 * (1.0 - tight)).abs() < 1e-5, "tightness {tight}: tip gap {tip}");
            // And the gap closes monotonically from root to tip.
            let gaps: Vec<f32> = g.iter().zip(&centre).map(|(a, b)| (*a - *b).length()).collect();
            assert!(gaps.windows(2).all(|w| w[1] <= w[0] + 1e-6));
        }
        // A strand going the other way is left alone.
        let away: Vec<Vec3> = (0..n).map(|j| off + Vec3::new(0.004 * j as f32, 0.0, 0.0)).collect();
        let g = gather(&away, &centre, off, 0.9, 1.5);
        assert_eq!(g, away);
    }
}
