//! Cut: where the ends are.
//!
//! The hem ([`Hem`]) is applied while the layout grows: hanging hair stops on a cut plane
//! (blunt, A-line, U-shaped, feathered), so [`GroomOp::prepare`] hands it to the growth
//! parameters. [`GroomOp::apply`] then trims strands by the rest of the cut, each to the
//! smallest of its limits:
//! - the length field (clipper guard, fade, undercut) by where the root is;
//! - layers: hair rooted higher is cut shorter;
//! - point cutting: each tip shortened by its own random share;
//! - asymmetry: one side shorter.
//!
//! A trimmed strand keeps its point count (trimmed at the arc length and resampled), and
//! its target length becomes the trimmed length, so a later curl winds within it.

use super::{GroomContext, GroomOp, GroomState, ZoneFrame};
use crate::style::StyleParams;
use crate::HairError;
use glam::Vec3;
use rand::Rng;
use strandhead_geom::strands::{polyline_length, resample_polyline_into};
pub use strandhead_spec::groom::{Cut, Hem, LengthField};

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

impl GroomOp for Cut {
    fn prepare(&self, p: &mut StyleParams) {
        match self.hem {
            Hem::Length => p.cut = crate::style::Cut::Length,
            Hem::Plane { above_chin, back_rise, curve, jitter } => {
                p.cut = crate::style::Cut::Plane { above_chin, back_rise };
                p.hem_curve = curve;
                p.hem_jitter = jitter;
            }
        }
    }

    fn apply(&self, state: &mut GroomState, ctx: &GroomContext) -> Result<(), HairError> {
        let trims =
            self.field != LengthField::None || self.layers > 0.0 || self.point_cut > 0.0 || self.asymmetry != 0.0;
        if !trims {
            return Ok(());
        }
        let n = state.num_strands();
        let grown: Vec<f32> = (0..n).map(|i| polyline_length(state.strands.strand(i))).collect();
        let limits: Vec<f32> = (0..n)
            .map(|i| {
                let u = ctx.rng(i, 0xc07).gen::<f32>();
                cut_limit(self, &ctx.frame, state.roots[i].position, grown[i], u)
            })
            .collect();
        state.map_strands(|i, line| trim(line, limits[i]));
        for i in 0..n {
            if limits[i] < grown[i] {
                state.target_len[i] = Some(state.target_len[i].map_or(limits[i], |t| t.min(limits[i])));
            }
        }
        Ok(())
    }
}

/// The longest a strand rooted at `p` may be under `cut`, given its grown length `len` and
/// its own random number `u` in 0..1 (point cutting).
pub fn cut_limit(cut: &Cut, frame: &ZoneFrame, p: Vec3, len: f32, u: f32) -> f32 {
    let h = (p.y - frame.ear_y) / frame.r;
    let x = (p.x - frame.c.x) / frame.r;
    let mut l = len;
    match cut.field {
        LengthField::None => {}
        LengthField::Clipper { guard_m } => l = l.min(guard_m),
        LengthField::Fade { bottom_m, band_lo, band_hi } => {
            // Graded from the bottom guard to the full length across the band.
            let t = smoothstep(band_lo, band_hi.max(band_lo + 1e-3), h);
            l = l.min(bottom_m + (len - bottom_m).max(0.0) * t);
        }
        LengthField::Undercut { side_m, above_ear } => {
            // A step (over ±2 % of the skull radius), not a grade.
            let t = smoothstep(above_ear - 0.02, above_ear + 0.02, h);
            l = l.min(side_m + (len - side_m).max(0.0) * t);
        }
    }
    if cut.layers > 0.0 {
        // Upper hair shorter: full length at the ear line, (1 − layers) at the top.
        let t = smoothstep(0.0, 1.2, h);
        l = l.min(len * (1.0 - cut.layers.clamp(0.0, 0.95) * t));
    }
    if cut.point_cut > 0.0 {
        l = l.min(len * (1.0 - cut.point_cut.clamp(0.0, 0.9) * u));
    }
    if cut.asymmetry != 0.0 {
        // The shorter side is the one the sign points away from.
        let short_side = smoothstep(-0.3, 0.3, -x * cut.asymmetry.signum());
        l = l.min(len * (1.0 - cut.asymmetry.abs().clamp(0.0, 0.9) * short_side));
    }
    l.max(0.0005)
}

/// `line` cut at arc length `limit` and resampled to its point count (unchanged if it is
/// no longer than that).
pub(crate) fn trim(line: &[Vec3], limit: f32) -> Vec<Vec3> {
    let total = polyline_length(line);
    if total <= limit || line.len() < 2 {
        return line.to_vec();
    }
    let mut cut = vec![line[0]];
    let mut s = 0.0;
    for w in line.windows(2) {
        let seg = w[0].distance(w[1]);
        if s + seg >= limit {
            let f = ((limit - s) / seg.max(1e-9)).clamp(0.0, 1.0);
            cut.push(w[0].lerp(w[1], f));
            break;
        }
        s += seg;
        cut.push(w[1]);
    }
    let mut out = Vec::with_capacity(line.len());
    resample_polyline_into(&cut, line.len(), &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surface::HeadLandmarks;

    fn frame() -> ZoneFrame {
        let lm = HeadLandmarks {
            crown: Vec3::new(0.0, 0.18, 0.0),
            chin: Vec3::new(0.0, -0.05, 0.08),
            ear_left: Vec3::new(0.075, 0.05, 0.0),
            ear_right: Vec3::new(-0.075, 0.05, 0.0),
            eye_left: Vec3::new(0.03, 0.07, 0.09),
            eye_right: Vec3::new(-0.03, 0.07, 0.09),
        };
        ZoneFrame { c: Vec3::new(0.0, 0.1, 0.0), r: 0.075, ear_y: 0.05, lm }
    }

    #[test]
    fn trim_cuts_at_the_arc_length_and_keeps_the_point_count() {
        let line: Vec<Vec3> = (0..50).map(|j| Vec3::new(0.0, -0.002 * j as f32, 0.0)).collect();
        let t = trim(&line, 0.03);
        assert_eq!(t.len(), 50);
        assert!((polyline_length(&t) - 0.03).abs() < 1e-5);
        assert_eq!(trim(&line, 1.0), line);
    }

    #[test]
    fn clipper_fade_and_undercut_limits_follow_the_guard_and_the_height() {
        let f = frame();
        let low_side = Vec3::new(0.08, 0.055, 0.0); // just above the ear line
        let top = Vec3::new(0.0, 0.18, 0.0);
        let clip = Cut { field: LengthField::Clipper { guard_m: 0.006 }, ..Cut::default() };
        assert_eq!(cut_limit(&clip, &f, low_side, 0.06, 0.5), 0.006);
        assert_eq!(cut_limit(&clip, &f, top, 0.06, 0.5), 0.006);
        let fade = Cut { field: LengthField::Fade { bottom_m: 0.0005, band_lo: 0.0, band_hi: 0.6 }, ..Cut::default() };
        let low = cut_limit(&fade, &f, Vec3::new(0.08, 0.05, 0.0), 0.06, 0.5);
        let mid = cut_limit(&fade, &f, Vec3::new(0.08, 0.05 + 0.3 * 0.075, 0.0), 0.06, 0.5);
        assert!(low < 0.001, "skin at the bottom: {low}");
        assert!(mid > 0.02 && mid < 0.04, "half way up the band: {mid}");
        assert_eq!(cut_limit(&fade, &f, top, 0.06, 0.5), 0.06);
        let under = Cut { field: LengthField::Undercut { side_m: 0.003, above_ear: 0.5 }, ..Cut::default() };
        assert_eq!(cut_limit(&under, &f, low_side, 0.12, 0.5), 0.003);
        assert_eq!(cut_limit(&under, &f, top, 0.12, 0.5), 0.12);
    }

    #[test]
    fn layers_point_cut_and_asymmetry_shorten_where_they_should() {
        let f = frame();
        let layered = Cut { layers: 0.4, ..Cut::default() };
        let top = cut_limit(&layered, &f, Vec3::new(0.0, 0.18, 0.0), 0.3, 0.5);
        let ear = cut_limit(&layered, &f, Vec3::new(0.08, 0.05, 0.0), 0.3, 0.5);
        assert!(top < 0.2 && ear == 0.3, "top {top} ear {ear}");
        let pc = Cut { point_cut: 0.2, ..Cut::default() };
        assert!((cut_limit(&pc, &f, Vec3::ZERO, 0.1, 1.0) - 0.08).abs() < 1e-6);
        let asym = Cut { asymmetry: 0.4, ..Cut::default() };
        let left = cut_limit(&asym, &f, Vec3::new(0.07, 0.1, 0.0), 0.2, 0.5);
        let right = cut_limit(&asym, &f, Vec3::new(-0.07, 0.1, 0.0), 0.2, 0.5);
        assert!(left > 0.19 && right < 0.13, "left {left} right {right}");
    }
}
