//! Eyelashes along the lid margins.
//!
//! The margins are found on the eyeball itself: for each direction φ around the gaze (seen
//! from the front), walk from the pupil outward over the eyeball's sphere until the point
//! goes under the skin (the head's SDF turns negative); that is where the lid meets the
//! eye. The upper margin is the half with the direction pointing up. Lashes root just
//! outside it on the lid's edge, leave forward and up (upper) or forward and down (lower),
//! and curl away from the eye. Upper lashes: 130 per eye, 8–11 mm in the middle of the lid
//! and shorter toward the corners; lower: 60, 4–6 mm.

use crate::{bent_strand, keep_outside, surface_at, HairGroup};
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_head::Head;

/// Upper lashes per eye.
pub const UPPER: usize = 130;
/// Lower lashes per eye.
pub const LOWER: usize = 60;
/// Points per lash.
pub const POINTS: usize = 6;
/// Directions sampled around the gaze to find the margin.
const MARGIN_SAMPLES: usize = 120;

/// The lid margin of one eye: for each sampled φ (radians from "outward along x", counter-
/// clockwise seen from the front), the margin point on the eyeball, or `None` where the
/// eye is not covered within 85° of the gaze.
pub fn lid_margin(head: &Head, eye: usize) -> Vec<(f32, Option<Vec3>)> {
    let Some((c, r)) = head.eyeball(eye) else { return Vec::new() };
    let g = Vec3::Z;
    (0..MARGIN_SAMPLES)
        .map(|k| {
            let phi = k as f32 / MARGIN_SAMPLES as f32 * std::f32::consts::TAU;
            let u = Vec3::new(phi.cos(), phi.sin(), 0.0);
            let mut hit = None;
            let mut th = 0.05f32;
            while th < 85f32.to_radians() {
                // A hair outside the sphere, so the eyeball's own tessellation does not count.
                let q = c + (g * th.cos() + u * th.sin()) * (r * 1.02);
                if head.exact_sdf.distance(q) < 0.0 {
                    hit = Some(q);
                    break;
                }
                th += 0.5f32.to_radians();
            }
            (phi, hit)
        })
        .collect()
}

/// Grows the lashes of both eyes.
pub fn grow(head: &Head, color: &[f32; 3], seed: u64) -> HairGroup {
    let mut group = HairGroup::new("eyelashes", true);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let s = head.landmarks.scale();
    for eye in 0..head.eyes.len().min(2) {
        let margin = lid_margin(head, eye);
        let Some((c, _)) = head.eyeball(eye) else { continue };
        for (upper, count, len) in [(true, UPPER, 0.0095), (false, LOWER, 0.005)] {
            let pts: Vec<(f32, Vec3)> = margin
                .iter()
                .filter_map(|&(phi, p)| p.map(|p| (phi, p)))
                .filter(|(phi, _)| if upper { phi.sin() > 0.12 } else { phi.sin() < -0.15 })
                .collect();
            if pts.len() < 4 {
                continue;
            }
            for _ in 0..count {
                // Along the margin, by arc position between its sampled points.
                let f = rng.gen::<f32>() * (pts.len() - 1) as f32;
                let i = (f as usize).min(pts.len() - 2);
                let (phi, p) = (pts[i].0, pts[i].1.lerp(pts[i + 1].1, f - i as f32));
                let radial = (p - c).normalize_or(Vec3::Z);
                // Onto the lid's skin just outside the margin.
                let (surf, normal) = surface_at(head, p + radial * 0.0008);
                let lid = if upper { Vec3::Y } else { -Vec3::Y };
                // The middle of the lid has the longest lashes.
                let middle = phi.sin().abs().powf(0.6);
                let length = len * s * (0.45 + 0.55 * middle) * (0.85 + 0.3 * rng.gen::<f32>());
                let dir0 = (Vec3::Z * 0.8 + lid * 0.45 + normal * 0.2).normalize();
                let toward = (lid * 0.9 + Vec3::Z * 0.25).normalize();
                let root = surf + normal * crate::SKIN_CLEARANCE * 2.0;
                let mut strand = bent_strand(root, dir0, toward, 0.9, length, POINTS);
                keep_outside(head, &mut strand);
                group.push(&strand, *color);
            }
        }
    }
    group
}
