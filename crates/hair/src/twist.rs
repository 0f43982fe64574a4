//! Two-strand twists: two stems wound round each other half a turn apart (two helices of
//! the same pitch, phases 0 and π), each stem twisted the other way inside (see
//! [`crate::braid::member_offset`]), which is what keeps a twist from unwinding.

use crate::braid::{Pattern, Section};

/// A two-strand twist of `radius` (metres), with a stitch every `2.5 × diameter`.
pub fn two_strand_twist(radius: f32) -> Section {
    Section { taper: 0.85, ..Section::plait(radius).with_pattern(Pattern::Twist) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::braid::{follow, free_radius, transport_frames, Member};
    use glam::{Vec2, Vec3};

    #[test]
    fn two_helices_half_a_turn_apart_inside_the_radius() {
        let line: Vec<Vec3> = (0..1500).map(|i| Vec3::new(0.0, -0.3 * i as f32 / 1499.0, 0.0)).collect();
        let frames = transport_frames(&line, Vec3::X);
        let section = Section { taper: 1.0, ..two_strand_twist(0.005) };
        let r = free_radius(&section, frames.length());
        let centre = |stem| follow(&section, &frames, &r, &Member { stem, offset: Vec2::ZERO, seed: 0 });
        let (a, b) = (centre(0), centre(1));
        let mut turns = 0.0f32;
        let mut prev: Option<f32> = None;
        for k in 0..line.len() {
            let (oa, ob) = (a[k] - line[k], b[k] - line[k]);
            // Opposite each other across the centreline, at half the radius.
            assert!((oa + ob).length() < 1e-5);
            assert!((oa.length() - 0.0025).abs() < 1e-5);
            let ang = oa.z.atan2(oa.x);
            if let Some(p) = prev {
                let mut d = ang - p;
                if d > std::f32::consts::PI {
                    d -= std::f32::consts::TAU;
                }
                if d < -std::f32::consts::PI {
                    d += std::f32::consts::TAU;
                }
                turns += d / std::f32::consts::TAU;
            }
            prev = Some(ang);
        }
        // One turn per wavelength.
        let want = 0.3 / section.wavelength;
        assert!((turns.abs() - want).abs() < 0.05, "{turns} turns, want {want}");
        for m in [
            Member { stem: 0, offset: Vec2::new(0.0, 1.0), seed: 0 },
            Member { stem: 1, offset: Vec2::new(0.7, -0.7), seed: 0 },
        ] {
            for (k, p) in follow(&section, &frames, &r, &m).iter().enumerate() {
                assert!(p.distance(line[k]) <= 0.005 * 1.0001);
            }
        }
    }
}
