//! Where the zones and the hairline are on a head.
//!
//! Zones are soft regions of the scalp, placed by the skull's centre and radius and the ear
//! line (so they follow the head's proportions): each root gets a weight per zone (they sum
//! to 1) for the quantities that must vary smoothly (length, lift, density), and its
//! dominant zone for what cannot be blended (the flow it is combed along).

use crate::surface::{HeadLandmarks, HeadSurface};
use glam::Vec3;
use strandhead_spec::groom::{Hairline, Zone, Zones};

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A soft step of half-width 0.05 (skull radii) at `edge`.
fn step(x: f32, edge: f32) -> f32 {
    smoothstep(edge - 0.05, edge + 0.05, x)
}

/// The head frame zones are laid out in.
#[derive(Clone, Copy, Debug)]
pub struct ZoneFrame {
    /// Approximate skull centre and radius (half the scalp's width).
    pub c: Vec3,
    pub r: f32,
    /// Height of the ear line (mean of the ear centroids).
    pub ear_y: f32,
    pub lm: HeadLandmarks,
}

impl ZoneFrame {
    pub fn new(head: &dyn HeadSurface) -> ZoneFrame {
        let lm = head.landmarks();
        let (lo, hi) = head.scalp_mesh().bounds().unwrap_or((lm.crown, lm.crown));
        let r = 0.5 * (hi.x - lo.x).max(0.05);
        let c = Vec3::new(0.5 * (lm.ear_left.x + lm.ear_right.x), lm.crown.y - 1.05 * r, 0.5 * (lo.z + hi.z));
        ZoneFrame { c, r, ear_y: 0.5 * (lm.ear_left.y + lm.ear_right.y), lm }
    }

    /// (forward, sideways (unsigned), height above the ear line), in skull radii.
    fn coords(&self, p: Vec3) -> (f32, f32, f32) {
        let q = p - self.c;
        (q.z / self.r, q.x.abs() / self.r, (p.y - self.ear_y) / self.r)
    }

    /// The zone weights at `p`, in [`Zone::ALL`] order; they sum to 1.
    pub fn weights(&self, p: Vec3) -> [f32; 6] {
        let (f, s, h) = self.coords(p);
        let fringe = step(f, 0.45) * (1.0 - step(s, 0.75));
        let temples = step(f, 0.2) * step(s, 0.6) * (1.0 - fringe);
        let sides = step(s, 0.6) * (1.0 - step(f, 0.2)) * (1.0 - step(h, 0.75));
        let nape = (1.0 - step(f, -0.3)) * (1.0 - step(h, 0.35)) * (1.0 - sides);
        let crown = (1.0 - step(f, -0.2)) * step(h, 0.35) * (1.0 - step(s, 0.6));
        let top = (1.0 - fringe) * (1.0 - temples) * (1.0 - sides) * (1.0 - nape) * (1.0 - crown);
        let w = [fringe, top, crown, temples, sides, nape];
        let sum: f32 = w.iter().sum();
        if sum <= 1e-6 {
            return [0.0, 1.0, 0.0, 0.0, 0.0, 0.0];
        }
        w.map(|x| x / sum)
    }

    /// A zone-weighted blend of a per-zone quantity (exactly the common value when every
    /// zone has the same, so an even layout changes nothing by rounding).
    pub fn blend(&self, p: Vec3, zones: &Zones, f: impl Fn(&strandhead_spec::groom::ZoneSpec) -> f32) -> f32 {
        let first = f(zones.get(Zone::Fringe));
        if Zone::ALL.iter().all(|&z| f(zones.get(z)) == first) {
            return first;
        }
        self.weights(p).iter().zip(Zone::ALL).map(|(w, z)| w * f(zones.get(z))).sum()
    }

    /// Density (0..1) the hairline field leaves at `p`, `hairline_distance` metres from the
    /// scalp's boundary.
    pub fn hairline_density(&self, hl: &Hairline, p: Vec3, hairline_distance: f32) -> f32 {
        let (f, _, h) = self.coords(p);
        let q = p - self.c;
        let x = q.x / self.r;
        let mut w = 1.0;
        // The front edge: roots nearer the front hairline than the recession are gone. The
        // recession deepens toward the temples (an M) and is shortened at the centre by a
        // widow's peak (a V).
        let front = smoothstep(0.05, 0.35, f);
        if front > 0.0 && (hl.recession_m > 0.0 || hl.temple_recession_m > 0.0 || hl.widows_peak_m > 0.0) {
            // Base line: a young hairline is the scalp boundary; a widow's peak is a V that
            // reaches forward of a receded line (it cannot reach past the boundary).
            let temple = smoothstep(0.15, 0.65, x.abs());
            let peak = (1.0 - x.abs() / 0.3).max(0.0);
            let back = (hl.recession_m + hl.temple_recession_m * temple - hl.widows_peak_m * peak).max(0.0);
            if back > 0.0 {
                let keep = smoothstep(back - 0.003, back + 0.003, hairline_distance);
                w *= 1.0 - front * (1.0 - keep);
            }
        }
        if hl.crown_thinning > 0.0 {
            let crown = self.crown_point();
            let rad = hl.crown_radius_m.max(0.005);
            let d = p.distance(crown);
            w *= 1.0 - hl.crown_thinning * (1.0 - smoothstep(0.6 * rad, rad, d));
        }
        if hl.horseshoe > 0.0 {
            // Bald above a line a little over the temples, rising toward the back.
            let line = 0.75 + 0.35 * smoothstep(0.0, -0.8, f);
            w *= 1.0 - hl.horseshoe * smoothstep(line - 0.08, line + 0.08, h);
        }
        w.clamp(0.0, 1.0)
    }

    /// The crown's whorl point (where thinning starts), on the scalp's outer side.
    pub fn crown_point(&self) -> Vec3 {
        self.c + Vec3::new(0.0, 0.55, -0.8).normalize() * self.r * 1.1
    }
}

/// The dominant zone of a root at `p`.
pub fn zone_of(frame: &ZoneFrame, p: Vec3) -> Zone {
    let w = frame.weights(p);
    let mut best = 0;
    for k in 1..6 {
        if w[k] > w[best] {
            best = k;
        }
    }
    Zone::ALL[best]
}

/// Root density at `p` from the layout: hairline field × zone densities × strip.
pub fn layout_density(frame: &ZoneFrame, hairline: &Hairline, zones: &Zones, p: Vec3, hairline_distance: f32) -> f32 {
    frame.hairline_density(hairline, p, hairline_distance) * frame.blend(p, zones, |z| z.density.clamp(0.0, 1.0))
}
