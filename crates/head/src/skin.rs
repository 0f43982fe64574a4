//! The skin's albedo texture on MakeHuman's UV layout.
//!
//! The texture covers MakeHuman's whole UV square at `size` × `size` texels (the head's
//! islands are spread over it); every head triangle is rasterised in UV space, and each
//! texel's colour comes from the point of the head it shows:
//! - the skin colour of the spec ([`crate::skin_color`]), in linear light;
//! - MPFB's region masks in `textures/` (sampled at MakeHuman's own UVs): lips a deeper,
//!   redder tone, eyelids a little darker and cooler, ears a little redder;
//! - redness on the cheeks and the tip of the nose (Gaussians about points placed from
//!   the eyes and the nose tip, scaled with the head);
//! - variation: low-frequency blotches and fine grain from a 3D value noise of the surface
//!   point (so the texture has no seams where the UV islands meet), rosier and smoother
//!   for children, sallower with age spots for the old.
//!
//! Texels no head triangle covers take the colour of their covered neighbours over a few
//! texels (so filtering at island edges does not bleed the background), the rest the plain
//! skin colour.

use crate::{Assets, Head, HeadError};
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};
use strandhead_spec::hair_words::srgb_to_linear;

/// Default width of the skin texture in texels.
pub const SKIN_TEXTURE_SIZE: u32 = 1024;
/// The MPFB masks (grey JPEGs on MakeHuman's UV layout) the texture reads.
pub const MASKS: [&str; 4] =
    ["textures/mpfb_lips.jpg", "textures/mpfb_eyelids.jpg", "textures/mpfb_ears.jpg", "textures/mpfb_face.jpg"];
/// Texels of gutter grown around the UV islands.
const GUTTER: usize = 4;

/// An sRGB albedo image, 8 bits per channel, rows from the top (v = 1) down.
#[derive(Clone, Debug, PartialEq)]
pub struct SkinTexture {
    pub width: u32,
    pub height: u32,
    /// `width * height * 3` bytes.
    pub rgb: Vec<u8>,
}

impl SkinTexture {
    /// The sRGB colour (0..1) at texture coordinates `uv` (nearest texel; v up).
    pub fn sample(&self, uv: Vec2) -> [f32; 3] {
        let x = ((uv.x.clamp(0.0, 1.0) * self.width as f32) as u32).min(self.width - 1);
        let y = (((1.0 - uv.y.clamp(0.0, 1.0)) * self.height as f32) as u32).min(self.height - 1);
        let i = 3 * (y * self.width + x) as usize;
        [0, 1, 2].map(|c| self.rgb[i + c] as f32 / 255.0)
    }
}

/// A grey mask on MakeHuman's UV layout, 0..1.
struct Mask {
    w: usize,
    h: usize,
    v: Vec<f32>,
}

impl Mask {
    /// The mask at `rel` under the assets, decoded once per process (four 2048² JPEGs
    /// take ~0.1 s to decode).
    fn load(assets: &Assets, rel: &str) -> Result<Arc<Mask>, HeadError> {
        type Cache = Mutex<HashMap<PathBuf, Arc<Mask>>>;
        static CACHE: OnceLock<Cache> = OnceLock::new();
        let path = assets.path(rel);
        let cache = CACHE.get_or_init(Default::default);
        if let Some(m) = cache.lock().unwrap_or_else(|e| e.into_inner()).get(&path) {
            return Ok(m.clone());
        }
        let m = Arc::new(Mask::decode(&path)?);
        cache.lock().unwrap_or_else(|e| e.into_inner()).insert(path, m.clone());
        Ok(m)
    }

    fn decode(path: &std::path::Path) -> Result<Mask, HeadError> {
        let img = image::open(path)
            .map_err(|e| HeadError::Assets(format!("{}: not a readable mask image ({e})", path.display())))?
            .into_luma8();
        let (w, h) = (img.width() as usize, img.height() as usize);
        Ok(Mask { w, h, v: img.into_raw().into_iter().map(|b| b as f32 / 255.0).collect() })
    }

    /// Bilinear sample at MakeHuman texture coordinates (v up).
    fn sample(&self, uv: Vec2) -> f32 {
        let x = (uv.x.clamp(0.0, 1.0) * self.w as f32 - 0.5).clamp(0.0, (self.w - 1) as f32);
        let y = ((1.0 - uv.y.clamp(0.0, 1.0)) * self.h as f32 - 0.5).clamp(0.0, (self.h - 1) as f32);
        let (x0, y0) = (x as usize, y as usize);
        let (x1, y1) = ((x0 + 1).min(self.w - 1), (y0 + 1).min(self.h - 1));
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let at = |x: usize, y: usize| self.v[y * self.w + x];
        let top = at(x0, y0) * (1.0 - fx) + at(x1, y0) * fx;
        let bottom = at(x0, y1) * (1.0 - fx) + at(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

fn hash3(x: i32, y: i32, z: i32, seed: u32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8DA6_B343)
        ^ (y as u32).wrapping_mul(0xD816_3841)
        ^ (z as u32).wrapping_mul(0xCB1A_B31F)
        ^ seed.wrapping_mul(0x2545_F491);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0xFF_FFFF) as f32 / 0xFF_FFFF as f32
}

/// Smooth 3D value noise in 0..1 with features about `scale` metres apart.
fn value_noise(p: Vec3, scale: f32, seed: u32) -> f32 {
    let q = p / scale;
    let f = q.floor();
    let t = q - f;
    let s = t * t * (Vec3::splat(3.0) - 2.0 * t);
    let (x, y, z) = (f.x as i32, f.y as i32, f.z as i32);
    let mut acc = 0.0;
    for (dz, wz) in [(0, 1.0 - s.z), (1, s.z)] {
        for (dy, wy) in [(0, 1.0 - s.y), (1, s.y)] {
            for (dx, wx) in [(0, 1.0 - s.x), (1, s.x)] {
                acc += wx * wy * wz * hash3(x + dx, y + dy, z + dz, seed);
            }
        }
    }
    acc
}

/// Where a texel lands on the head: the triangle and its barycentric weights.
#[derive(Clone, Copy)]
struct Hit {
    face: u32,
    bary: Vec3,
}

/// The places the colour rules need, from the head's landmarks.
struct Anchors {
    cheeks: [Vec3; 2],
    nose_tip: Vec3,
    /// Gaussian widths (m), scaled with the head.
    cheek_sigma: f32,
    nose_sigma: f32,
}

fn anchors(head: &Head) -> Anchors {
    let l = &head.landmarks;
    let s = l.scale();
    let eye_y = 0.5 * (l.eye_left.y + l.eye_right.y);
    // The nose tip: the most forward midline point between the eyes and the chin.
    let nose_tip = head
        .mesh
        .positions
        .iter()
        .filter(|p| p.x.abs() < 0.01 && p.y < eye_y && p.y > l.chin.y + 0.3 * (eye_y - l.chin.y))
        .copied()
        .max_by(|a, b| a.z.total_cmp(&b.z))
        .unwrap_or(0.5 * (l.eye_left + l.eye_right));
    let cheek = |e: Vec3| Vec3::new(e.x * 1.1, e.y - 0.03 * s, e.z + 0.004 * s);
    Anchors { cheeks: [cheek(l.eye_left), cheek(l.eye_right)], nose_tip, cheek_sigma: 0.016 * s, nose_sigma: 0.010 * s }
}

impl Head {
    /// Paints the skin texture, `size` texels across the head's part of the UV layout.
    /// Needs the MPFB masks from `assets`; fails for a head without texture coordinates.
    pub fn skin_texture(&self, assets: &Assets, size: u32) -> Result<SkinTexture, HeadError> {
        let uv = self.uv.as_ref().ok_or_else(|| HeadError::Mesh("this head has no texture coordinates".into()))?;
        if !(16..=8192).contains(&size) {
            return Err(HeadError::Spec(format!("skin texture size {size}: use 16..=8192 texels")));
        }
        let masks: Vec<Arc<Mask>> = MASKS.par_iter().map(|m| Mask::load(assets, m)).collect::<Result<_, _>>()?;
        let (w, h) = (size as usize, size as usize);
        let hits = rasterise(self, uv, w, h);
        let a = anchors(self);
        let skin = self.skin_srgb.map(srgb_to_linear);
        let age = self.spec.age_years;
        let child = ((16.0 - age) / 12.0).clamp(0.0, 1.0);
        let old = ((age - 45.0) / 40.0).clamp(0.0, 1.0);
        let seed = (age.to_bits() ^ self.spec.gender.to_bits().rotate_left(7)) | 1;
        let texel = |hit: &Hit| -> Vec3 {
            let f = self.mesh.faces[hit.face as usize];
            let p = f.iter().zip(hit.bary.to_array()).map(|(&v, b)| self.mesh.positions[v as usize] * b).sum::<Vec3>();
            let fu = uv.faces[hit.face as usize];
            let mh = fu.iter().zip(hit.bary.to_array()).map(|(&t, b)| uv.uvs[t as usize] * b).sum::<Vec2>();
            let [lips, lids, ears, _face] = [0, 1, 2, 3].map(|k| masks[k].sample(mh));
            let mut c = Vec3::from_array(skin);
            // Low-frequency blotches and fine grain, smoother in children.
            let blotch = value_noise(p, 0.02, seed) - 0.5;
            let grain = value_noise(p, 0.0015, seed ^ 0x55) - 0.5;
            c *= 1.0 + (0.08 * blotch + 0.06 * grain) * (1.0 - 0.6 * child);
            // Redness: cheeks and nose, rosier in children and on the old nose.
            let g = |q: Vec3, s: f32| (-(p - q).length_squared() / (2.0 * s * s)).exp();
            let cheeks = g(a.cheeks[0], a.cheek_sigma).max(g(a.cheeks[1], a.cheek_sigma));
            let nose = g(a.nose_tip, a.nose_sigma);
            let red = (0.5 + 0.5 * child) * cheeks + (0.6 + 0.4 * old) * nose;
            c *= Vec3::new(1.0 + 0.04 * red, 1.0 - 0.12 * red, 1.0 - 0.10 * red);
            c *= Vec3::new(1.0 + 0.05 * ears, 1.0 - 0.06 * ears, 1.0 - 0.05 * ears);
            c *= Vec3::new(1.0 - 0.10 * lids, 1.0 - 0.14 * lids, 1.0 - 0.10 * lids);
            // Lips: deeper and redder than the skin around them.
            let lip = c * Vec3::new(0.80, 0.50, 0.53);
            c = c.lerp(lip, (lips * 1.2).clamp(0.0, 1.0));
            // Age: sallower, with age spots on the face and scalp.
            let spots = ((value_noise(p, 0.006, seed ^ 0xA5) - 0.72) / 0.1).clamp(0.0, 1.0) * old;
            c *= Vec3::new(1.0 - 0.02 * old, 1.0 - 0.03 * old, 1.0 - 0.07 * old);
            c *= Vec3::new(1.0 - 0.25 * spots, 1.0 - 0.32 * spots, 1.0 - 0.40 * spots);
            c.clamp(Vec3::ZERO, Vec3::ONE)
        };
        let mut lin: Vec<Option<Vec3>> = hits.par_iter().map(|hit| hit.as_ref().map(&texel)).collect();
        grow_gutter(&mut lin, w, h, GUTTER);
        let fill = Vec3::from_array(skin);
        let to8 = |x: f32| (linear_to_srgb(x) * 255.0 + 0.5).clamp(0.0, 255.0) as u8;
        let rgb = lin.iter().flat_map(|c| c.unwrap_or(fill).to_array().map(to8)).collect();
        Ok(SkinTexture { width: w as u32, height: h as u32, rgb })
    }
}

fn linear_to_srgb(c: f32) -> f32 {
    if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// For every texel (row 0 at v = 1), the head triangle whose UV image covers its centre.
fn rasterise(head: &Head, uv: &crate::HeadUv, w: usize, h: usize) -> Vec<Option<Hit>> {
    let mut out = vec![None; w * h];
    for (fi, f) in uv.faces.iter().enumerate().take(head.neck_cap_start) {
        let q = f.map(|t| {
            let u = uv.uvs[t as usize];
            Vec2::new(u.x * w as f32, (1.0 - u.y) * h as f32)
        });
        let area = (q[1] - q[0]).perp_dot(q[2] - q[0]);
        if area.abs() < 1e-9 {
            continue;
        }
        let lo = q[0].min(q[1]).min(q[2]).floor().max(Vec2::ZERO);
        let hi = q[0].max(q[1]).max(q[2]).ceil().min(Vec2::new(w as f32, h as f32));
        for y in lo.y as usize..hi.y as usize {
            for x in lo.x as usize..hi.x as usize {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let b0 = (q[2] - q[1]).perp_dot(c - q[1]) / area;
                let b1 = (q[0] - q[2]).perp_dot(c - q[2]) / area;
                let b2 = 1.0 - b0 - b1;
                if b0 >= -1e-6 && b1 >= -1e-6 && b2 >= -1e-6 {
                    out[y * w + x] = Some(Hit { face: fi as u32, bary: Vec3::new(b0, b1, b2) });
                }
            }
        }
    }
    out
}

/// Grows the covered texels `rounds` texels outward: an empty texel next to covered ones
/// takes their mean.
fn grow_gutter(c: &mut [Option<Vec3>], w: usize, h: usize, rounds: usize) {
    for _ in 0..rounds {
        let prev = c.to_vec();
        for y in 0..h {
            for x in 0..w {
                if prev[y * w + x].is_some() {
                    continue;
                }
                let (mut sum, mut n) = (Vec3::ZERO, 0);
                for (dx, dy) in [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)] {
                    let (nx, ny) = (x as i32 + dx, y as i32 + dy);
                    if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                        if let Some(v) = prev[ny as usize * w + nx as usize] {
                            sum += v;
                            n += 1;
                        }
                    }
                }
                if n > 0 {
                    c[y * w + x] = Some(sum / n as f32);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_noise_is_smooth_bounded_and_seeded() {
        let p = Vec3::new(0.1, 1.6, 0.05);
        let a = value_noise(p, 0.02, 3);
        assert!((0.0..=1.0).contains(&a));
        assert!((value_noise(p + Vec3::splat(1e-5), 0.02, 3) - a).abs() < 1e-3, "continuous");
        let vals: Vec<f32> = (0..200).map(|k| value_noise(Vec3::new(k as f32 * 0.013, 0.0, 0.0), 0.02, 3)).collect();
        let (lo, hi) = vals.iter().fold((1f32, 0f32), |(l, h), &v| (l.min(v), h.max(v)));
        assert!(hi - lo > 0.5, "varies: {lo}..{hi}");
        assert_ne!(value_noise(p, 0.02, 4), a, "the seed changes it");
    }

    #[test]
    fn gutter_grows_into_empty_texels_only() {
        let mut c = vec![None; 25];
        c[12] = Some(Vec3::ONE);
        grow_gutter(&mut c, 5, 5, 1);
        assert_eq!(c.iter().filter(|v| v.is_some()).count(), 5);
        grow_gutter(&mut c, 5, 5, 3);
        assert!(c.iter().all(|v| *v == Some(Vec3::ONE)));
    }
}
