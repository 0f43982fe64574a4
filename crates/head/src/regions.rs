//! Head regions (scalp, face, ears, neck) from landmarks found on the morphed mesh.
//!
//! MPFB2's `helper-hair` group is a long-hair proxy that floats in front of the face, not
//! a scalp cap, so the hairline is drawn from anatomy instead, in cylindrical
//! coordinates about a vertical axis through the ears (azimuth φ: 0° at the front, ±90°
//! at the ears, 180° at the back; the head is symmetric, so |φ| is used):
//! - front hairline at 52 % of the way from the eyes to the crown (the upper third of the
//!   face), a little higher at ±32° (the temple corners), dropping at the temples;
//! - sideburns in front of the ears down to the ears' mid height;
//! - over the ears, 10 mm above their top (hair does not grow on the ears);
//! - behind the ears down to the bottom of the ears, and at the nape 10 mm lower.
//!
//! Distances scale with the head's crown-to-chin height (0.235 m for the default adult).
//! Ear vertices come from the vertices MakeHuman's ear targets move; every vertex within
//! 6 mm (scaled) of an ear is excluded from the scalp. The face is the skin in front of
//! the sideburns, below the hairline and above the chin, not facing down.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// What a head-mesh vertex belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Region {
    Scalp,
    Face,
    Ear,
    Neck,
    /// Other skin (behind the jaw, below the hairline at the temples, ...).
    Skin,
}

/// Landmarks on the built head (metres).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Landmarks {
    /// Centre of the avatar's left eyeball (+x side).
    pub eye_left: Vec3,
    /// Centre of the avatar's right eyeball (−x side).
    pub eye_right: Vec3,
    /// Highest point of the head.
    pub crown: Vec3,
    /// Lowest point of the chin (menton) on the face's midline.
    pub chin: Vec3,
    /// Centroids of the ear vertices.
    pub ear_left: Vec3,
    pub ear_right: Vec3,
    /// Mean top and bottom heights of the two ears.
    pub ear_top_y: f32,
    pub ear_bottom_y: f32,
    /// Azimuths (degrees, |φ|) of the ears' front and back edges.
    pub ear_front_deg: f32,
    pub ear_back_deg: f32,
    /// z of the vertical axis the azimuth is measured about (x = 0).
    pub axis_z: f32,
}

impl Landmarks {
    /// Crown-to-chin height.
    pub fn head_height(&self) -> f32 {
        self.crown.y - self.chin.y
    }

    /// |φ| in degrees of a point about the head's vertical axis.
    pub fn azimuth_deg(&self, p: Vec3) -> f32 {
        p.x.atan2(p.z - self.axis_z).abs().to_degrees()
    }

    /// Scale of the anatomical margins (1 for the default adult head).
    pub fn scale(&self) -> f32 {
        (self.head_height() / 0.235).clamp(0.4, 1.6)
    }

    /// Height of the hairline at azimuth |φ| (degrees).
    pub fn hairline_y(&self, phi_deg: f32) -> f32 {
        let s = self.scale();
        let eye_y = 0.5 * (self.eye_left.y + self.eye_right.y);
        let front = eye_y + 0.52 * (self.crown.y - eye_y);
        let ear_mid = 0.5 * (self.ear_top_y + self.ear_bottom_y);
        let (ef, eb) = (self.ear_front_deg, self.ear_back_deg);
        let mut keys = [
            (0.0, front),
            (32.0, front + 0.004 * s),
            (ef - 14.0, front - 0.012 * s),
            (ef - 6.0, ear_mid),
            (ef - 1.0, ear_mid),
            (0.5 * (ef + eb), self.ear_top_y + 0.010 * s),
            (eb + 14.0, self.ear_bottom_y),
            (180.0, self.ear_bottom_y - 0.010 * s),
        ];
        // Keep the keys increasing whatever the ear angles are.
        for k in 1..keys.len() {
            if keys[k].0 <= keys[k - 1].0 {
                keys[k].0 = keys[k - 1].0 + 0.5;
            }
        }
        let phi = phi_deg.clamp(0.0, 180.0);
        for w in keys.windows(2) {
            let ((a, ya), (b, yb)) = (w[0], w[1]);
            if phi <= b {
                let t = ((phi - a) / (b - a)).clamp(0.0, 1.0);
                return ya + (yb - ya) * t;
            }
        }
        keys[keys.len() - 1].1
    }
}

/// Finds the landmarks. `ear_l` / `ear_r` are head-vertex indices of each ear.
pub fn landmarks(pos: &[Vec3], eye_l: Vec3, eye_r: Vec3, ear_l: &[u32], ear_r: &[u32]) -> Option<Landmarks> {
    let centroid = |ix: &[u32]| ix.iter().map(|&i| pos[i as usize]).sum::<Vec3>() / ix.len().max(1) as f32;
    if ear_l.is_empty() || ear_r.is_empty() || pos.is_empty() {
        return None;
    }
    let crown = *pos.iter().max_by(|a, b| a.y.total_cmp(&b.y))?;
    let (el, er) = (centroid(ear_l), centroid(ear_r));
    let axis_z = 0.5 * (el.z + er.z);
    let eye_z = 0.5 * (eye_l.z + eye_r.z);
    let eye_y = 0.5 * (eye_l.y + eye_r.y);
    // The chin: lowest midline vertex in front of the jaw angle, below the eyes.
    let zmin = axis_z + 0.6 * (eye_z - axis_z);
    let chin =
        *pos.iter().filter(|p| p.x.abs() < 0.004 && p.z > zmin && p.y < eye_y).min_by(|a, b| a.y.total_cmp(&b.y))?;
    let yr = |ix: &[u32]| {
        ix.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &i| {
            (lo.min(pos[i as usize].y), hi.max(pos[i as usize].y))
        })
    };
    let (lb, lt) = yr(ear_l);
    let (rb, rt) = yr(ear_r);
    let mut lm = Landmarks {
        eye_left: eye_l,
        eye_right: eye_r,
        crown,
        chin,
        ear_left: el,
        ear_right: er,
        ear_top_y: 0.5 * (lt + rt),
        ear_bottom_y: 0.5 * (lb + rb),
        ear_front_deg: 0.0,
        ear_back_deg: 0.0,
        axis_z,
    };
    // Ear edges in azimuth: robust quantiles (5 % / 95 %) of the ear vertices' |φ|.
    let mut phis: Vec<f32> = ear_l.iter().chain(ear_r).map(|&i| lm.azimuth_deg(pos[i as usize])).collect();
    phis.sort_by(f32::total_cmp);
    lm.ear_front_deg = phis[phis.len() / 20];
    lm.ear_back_deg = phis[phis.len() * 19 / 20];
    Some(lm)
}

/// Labels every head vertex. `is_ear[v]` marks ear vertices; `normals` are unit vertex
/// normals.
pub fn classify(pos: &[Vec3], normals: &[Vec3], is_ear: &[bool], lm: &Landmarks) -> Vec<Region> {
    let s = lm.scale();
    let margin = 0.006 * s;
    let ears: Vec<Vec3> = (0..pos.len()).filter(|&v| is_ear[v]).map(|v| pos[v]).collect();
    let near_ear = |p: Vec3| ears.iter().any(|e| e.distance_squared(p) < margin * margin);
    let eye_y = 0.5 * (lm.eye_left.y + lm.eye_right.y);
    (0..pos.len())
        .map(|v| {
            let p = pos[v];
            if is_ear[v] {
                return Region::Ear;
            }
            let phi = lm.azimuth_deg(p);
            let hair_y = lm.hairline_y(phi);
            let close_to_ear = near_ear(p);
            if p.y > hair_y && !close_to_ear {
                return Region::Scalp;
            }
            let in_front = phi < lm.ear_front_deg - 6.0;
            if in_front && !close_to_ear && p.y >= lm.chin.y - 0.002 * s && p.y < hair_y && normals[v].y > -0.6 {
                // Below the eyes the face ends at the jaw: skip the neck side under it.
                if p.y > eye_y || p.z > lm.axis_z + 0.2 * (lm.eye_left.z - lm.axis_z) {
                    return Region::Face;
                }
            }
            if p.y < lm.ear_bottom_y - 0.01 * s && (p.y < lm.chin.y || phi > lm.ear_front_deg - 6.0) {
                return Region::Neck;
            }
            Region::Skin
        })
        .collect()
}
