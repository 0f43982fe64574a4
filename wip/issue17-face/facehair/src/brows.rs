//! Eyebrows: hairs on a brow zone over each eye, lying nearly flat.
//!
//! The zone is drawn in the face's front view about each eye, scaled by the eye's distance
//! from the midline (x) and the head's size: from the brow head (45 % of the eye's |x|,
//! over the inner corner of the eye) to the tail (165 %), its centre line 1.6 eyeball radii
//! above the eye centre at the head, rising to an arch at 65 % of the way (higher with
//! "arched", flat with "straight") and dropping at the tail; its height tapers from
//! 11 mm at the head to 3 mm at the tail (× the width words). Each root is the head's
//! surface seen from the front at its (x, y).
//!
//! Hair directions follow the brow's growth pattern: up (and slightly out) at the head,
//! turning outward along the body and outward-and-down at the tail; hairs above the centre
//! line point a little down and those below a little up, so the brow converges on its
//! centre line. Each hair leaves the skin 10–20° (more when "bushy") and bends back toward
//! it. Counts: ~330 hairs per brow at density 1; lengths 6–10 mm (shorter at the head).

use crate::{bent_strand, keep_outside, surface_from_front, BrowColor, HairGroup, GREY_HAIR};
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_head::Head;
use strandhead_spec::face_words::BrowSpec;

/// Hairs per brow at density 1.
pub const HAIRS_PER_BROW: usize = 330;
/// Points per brow hair.
pub const POINTS: usize = 6;

/// The brow zone of one side in the front view: centre line and half height at `t`
/// (0 = brow head by the nose, 1 = tail), in metres.
#[derive(Clone, Copy, Debug)]
pub struct BrowZone {
    /// +1 for the avatar's left (+x), −1 for its right.
    pub side: f32,
    pub x_head: f32,
    pub x_tail: f32,
    pub y_head: f32,
    pub arch: f32,
    pub drop: f32,
    pub half_height_head: f32,
    pub half_height_tail: f32,
}

impl BrowZone {
    /// The zone over `eye_center` (radius `eye_radius`) for a head of scale `s`.
    pub fn new(eye_center: Vec3, eye_radius: f32, s: f32, spec: &BrowSpec) -> BrowZone {
        let ex = eye_center.x.abs();
        BrowZone {
            side: eye_center.x.signum(),
            x_head: 0.45 * ex,
            x_tail: 1.65 * ex,
            y_head: eye_center.y + 1.6 * eye_radius,
            arch: (0.001 + 0.008 * spec.arch) * s,
            drop: 0.004 * s,
            half_height_head: 0.0055 * s * spec.width,
            half_height_tail: 0.0015 * s * spec.width,
        }
    }

    /// Centre-line height at `t`.
    pub fn center_y(&self, t: f32) -> f32 {
        // Rise to the arch's peak at t = 0.65, then fall to `drop` below the head's height.
        let rise = if t < 0.65 { (t / 0.65 * std::f32::consts::FRAC_PI_2).sin() } else { 1.0 };
        let fall = if t > 0.65 { ((t - 0.65) / 0.35).powi(2) } else { 0.0 };
        self.y_head + self.arch * rise - (self.arch + self.drop) * fall
    }

    /// Half height of the zone at `t`.
    pub fn half_height(&self, t: f32) -> f32 {
        self.half_height_head + (self.half_height_tail - self.half_height_head) * t.powf(1.3)
    }

    /// Front-view point at (t, v), v in −1..1 across the zone (+1 at the top).
    pub fn point(&self, t: f32, v: f32) -> Vec2 {
        let x = self.x_head + (self.x_tail - self.x_head) * t;
        Vec2::new(self.side * x, self.center_y(t) + v * self.half_height(t))
    }

    /// Where (x, y) lies in the zone: (t, v), inside when both are within their ranges.
    pub fn locate(&self, q: Vec2) -> (f32, f32) {
        let t = (q.x * self.side - self.x_head) / (self.x_tail - self.x_head);
        let tc = t.clamp(0.0, 1.0);
        (t, (q.y - self.center_y(tc)) / self.half_height(tc).max(1e-6))
    }
}

/// The eyeball radius of eye `k` (12 mm when the head has no such eye).
pub fn eye_radius(head: &Head, k: usize) -> f32 {
    head.eyeball(k).map_or(0.012, |(_, r)| r)
}

/// Direction (front view, unit, x outward on the brow's side) of a hair at (t, v).
fn growth_angle(t: f32, v: f32) -> f32 {
    // Degrees from "outward": 75° (up) at the head, 8° along the body, −22° at the tail.
    let a = if t < 0.25 {
        75.0 + (8.0 - 75.0) * (t / 0.25).powf(0.8)
    } else {
        8.0 + (-22.0 - 8.0) * ((t - 0.25) / 0.75).powi(2)
    };
    // Converge on the centre line: top hairs down, bottom hairs up (less at the head).
    let converge = -16.0 * v * t.clamp(0.3, 1.0);
    (a + converge).to_radians()
}

/// Grows both brows.
pub fn grow(head: &Head, spec: &BrowSpec, color: &BrowColor, seed: u64) -> HairGroup {
    let mut group = HairGroup::new("eyebrows", true);
    let s = head.landmarks.scale();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let n = ((HAIRS_PER_BROW as f32) * spec.density.clamp(0.1, 4.0)).round() as usize;
    for (k, eye_c) in head.eye_centers().into_iter().enumerate() {
        let zone = BrowZone::new(eye_c, eye_radius(head, k), s, spec);
        for _ in 0..n {
            // Fewer hairs toward the tail and the zone's edges.
            let t: f32 = rng.gen::<f32>().powf(1.15);
            let v: f32 = rng.gen_range(-1.0f32..1.0);
            if rng.gen::<f32>() > (1.0 - 0.45 * t) * (1.0 - 0.5 * v.abs().powi(3)) {
                continue;
            }
            let q = zone.point(t, v);
            let Some((surf, normal)) = surface_from_front(head, q.x, q.y) else { continue };
            let jitter = (8.0 + 30.0 * spec.unruly) * rng.gen_range(-1.0f32..1.0);
            let a = growth_angle(t, v) + jitter.to_radians();
            let along = Vec3::new(zone.side * a.cos(), a.sin(), 0.0);
            let tangent = (along - normal * along.dot(normal)).normalize_or(Vec3::Y);
            let lift = (10.0 + 10.0 * rng.gen::<f32>() + 15.0 * spec.unruly).to_radians();
            let dir0 = tangent * lift.cos() + normal * lift.sin();
            let toward = (tangent - normal * 0.15).normalize_or(tangent);
            let length = (0.006 + 0.004 * rng.gen::<f32>()) * spec.length * s * (0.75 + 0.25 * (t * 3.0).min(1.0));
            let root = surf + normal * crate::SKIN_CLEARANCE * 2.0;
            let mut strand = bent_strand(root, dir0, toward, 1.0, length, POINTS);
            keep_outside(head, &mut strand);
            let grey = rng.gen::<f32>() < color.grey_fraction;
            let shade = 0.85 + 0.3 * rng.gen::<f32>();
            let c = if grey { GREY_HAIR } else { color.base.map(|x| (x * shade).min(1.0)) };
            group.push(&strand, c);
        }
    }
    if spec.unibrow {
        let l = head.landmarks;
        let zl = BrowZone::new(l.eye_left, eye_radius(head, 0), s, spec);
        let span = zl.x_head;
        for _ in 0..(n / 6) {
            let x = rng.gen_range(-span..span);
            let y = zl.y_head + rng.gen_range(-0.6f32..0.6) * zl.half_height_head;
            let Some((surf, normal)) = surface_from_front(head, x, y) else { continue };
            let up = (Vec3::Y - normal * normal.y).normalize_or(Vec3::Y);
            let out = Vec3::new(x.signum(), 0.0, 0.0);
            let along = (up * 0.8 + out * 0.3).normalize();
            let tangent = (along - normal * along.dot(normal)).normalize_or(up);
            let dir0 = (tangent + normal * 0.3).normalize();
            let length = (0.004 + 0.003 * rng.gen::<f32>()) * spec.length * s;
            let mut strand =
                bent_strand(surf + normal * crate::SKIN_CLEARANCE * 2.0, dir0, tangent, 1.0, length, POINTS);
            keep_outside(head, &mut strand);
            group.push(&strand, color.base);
        }
    }
    group
}
