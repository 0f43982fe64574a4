//! Locs: tight cylindrical clumps of hair, each strand kept inside the loc's radius, with
//! the inner frizz that matted hair has (strands wander inside the clump instead of lying
//! parallel) and a rounded tip. A loc is a [`Section`] with [`Pattern::Loc`]; this module
//! owns its frizz and its radius profile along the length.

use crate::braid::{Pattern, Section};
use glam::Vec2;

/// A loc of `radius` (metres) whose strands wander by `frizz` of the radius.
pub fn loc(radius: f32, frizz: f32) -> Section {
    Section {
        taper: 1.0,
        flare: 0.0,
        ..Section::plait(radius).with_pattern(Pattern::Loc { frizz: frizz.clamp(0.0, 0.5) })
    }
}

/// A member's place in the loc's disc `s` metres along, with the frizz added: the result
/// times the loc's half-width (1 − frizz) stays inside the unit disc.
pub fn frizzed(offset: Vec2, s: f32, frizz: f32, seed: u32) -> Vec2 {
    let frizz = frizz.clamp(0.0, 0.5);
    if frizz <= 0.0 {
        return offset;
    }
    // Two incommensurate wobbles per strand with their own phases, on a centimetre scale
    // (the matting), scaled so their sum never exceeds 1.
    let h = |k: u32| {
        ((seed.wrapping_mul(0x9E37_79B9).wrapping_add(k.wrapping_mul(0x85EB_CA6B))) >> 8) as f32 / (1 << 24) as f32
    };
    let (f1, f2) = (140.0 + 80.0 * h(1), 310.0 + 150.0 * h(2));
    let tau = std::f32::consts::TAU;
    let (p1, p2, p3) = (h(3) * tau, h(4) * tau, h(5) * tau);
    let wob = Vec2::new(
        (f1 * s + p1).sin() * 0.6 + (f2 * s + p2).sin() * 0.4,
        (f1 * s + p3).cos() * 0.6 + (f2 * s + p1).cos() * 0.4,
    );
    offset + wob.clamp_length_max(1.0) * (frizz / (1.0 - frizz))
}

/// Radius of a loc along its length: a slight irregular thickness (locs are not turned on a
/// lathe) and a rounded tip over the last `radius` · 2.
pub fn loc_radius(radius: f32, len: f32, seed: u32) -> impl Fn(f32) -> f32 {
    let ph = (seed % 628) as f32 * 0.01;
    move |s: f32| {
        let bumps = 1.0 - 0.06 * (0.5 + 0.5 * (s * 90.0 + ph).sin());
        let to_tip = ((len - s) / (2.0 * radius)).clamp(0.0, 1.0);
        let tip = (0.35 + 0.65 * (1.0 - (1.0 - to_tip) * (1.0 - to_tip)).sqrt()).min(1.0);
        radius * bumps * tip
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::braid::{even_members, follow, transport_frames};
    use glam::Vec3;

    #[test]
    fn every_strand_stays_inside_the_loc_and_wanders_inside_it() {
        let line: Vec<Vec3> =
            (0..800).map(|i| Vec3::new(0.01 * (i as f32 * 0.01).sin(), -0.4 * i as f32 / 799.0, 0.0)).collect();
        let frames = transport_frames(&line, Vec3::X);
        let section = loc(0.004, 0.3);
        let r = loc_radius(0.004, frames.length(), 3);
        let members = even_members(&section, 40, 9);
        let mut wander = 0.0f32;
        for m in &members {
            let p = follow(&section, &frames, &r, m);
            let mut lo = f32::INFINITY;
            let mut hi = 0.0f32;
            for (k, q) in p.iter().enumerate() {
                let d = q.distance(frames.points[k]);
                assert!(d <= 0.004 * 1.0001, "{d} m from the loc's centreline");
                lo = lo.min(d);
                hi = hi.max(d);
            }
            wander += hi - lo;
        }
        // Frizz: a strand's distance from the centre varies by a good part of the radius.
        assert!(wander / members.len() as f32 > 0.3 * 0.004, "{}", wander / members.len() as f32);
        // The tip is rounded: the radius falls toward the end.
        assert!(r(frames.length()) < 0.5 * r(frames.length() - 0.02));
    }

    #[test]
    fn no_frizz_leaves_the_offset_alone() {
        let o = Vec2::new(0.3, -0.2);
        assert_eq!(frizzed(o, 0.1, 0.0, 5), o);
        for k in 0..1000 {
            let q = frizzed(Vec2::new(0.0, 1.0), k as f32 * 1e-3, 0.4, k);
            assert!(q.length() * 0.6 <= 1.0 + 1e-5);
        }
    }
}
