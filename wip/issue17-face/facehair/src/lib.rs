//! strandhead-facehair: the hair of the face as strands on a built head: eyebrows on a
//! brow zone over the brow ridge ([`brows`]), eyelashes along the lid margins found on the
//! eyeballs ([`lashes`]), and facial hair on a beard zone map with a density field
//! ([`beard`]). Each comes out as its own [`HairGroup`] with a colour per strand.
//!
//! It reads a built [`Head`] (landmarks, eyeballs, the exact SDF) and the prompt's
//! [`FaceSpec`]; it must not know about the scalp groom, prompts as text, file formats or
//! rendering. Same head, spec and seed ⇒ the same strands.
//!
//! Conventions: metres, y up, +z forward, x to the avatar's left (as the head crate).

pub mod beard;
pub mod brows;
pub mod lashes;

use glam::Vec3;
use strandhead_geom::StrandSet;
use strandhead_head::Head;
use strandhead_spec::face_words::FaceSpec;
use strandhead_spec::hair_words::HairColor;

/// Height above the skin (m) that roots and points keep: "0 points inside the head" with a
/// margin for the SDF's float error.
pub const SKIN_CLEARANCE: f32 = 1e-4;

/// One group of face hair.
#[derive(Clone, Debug, PartialEq)]
pub struct HairGroup {
    /// "eyebrows", "eyelashes", "beard", "moustache", "sideburns".
    pub name: String,
    pub strands: StrandSet,
    /// sRGB colour per strand.
    pub color_srgb: Vec<[f32; 3]>,
    /// Brows and lashes are short and stiff: they move with the head, not simulated.
    pub follows_head: bool,
}

impl HairGroup {
    fn new(name: &str, follows_head: bool) -> HairGroup {
        HairGroup { name: name.into(), strands: StrandSet::new(), color_srgb: Vec::new(), follows_head }
    }

    fn push(&mut self, strand: &[Vec3], color: [f32; 3]) {
        self.strands.push_strand(strand);
        self.color_srgb.push(color);
    }
}

/// Everything the face grows: brows, lashes, and the facial hair the spec asks for.
pub fn grow(head: &Head, face: &FaceSpec, hair_color: &HairColor, seed: u64) -> Vec<HairGroup> {
    let mut groups = vec![
        brows::grow(head, &face.brows, &brow_color(hair_color, head.spec.age_years), seed),
        lashes::grow(head, &lash_color(hair_color), seed ^ 0x1A5),
    ];
    let beard_color = face
        .facial_hair_color
        .as_deref()
        .and_then(strandhead_spec::hair_words::color_by_name)
        .unwrap_or_else(|| hair_color.clone());
    groups.extend(beard::grow(head, face, &natural(&beard_color), head.spec.age_years, seed ^ 0xBEA));
    groups.retain(|g| !g.strands.is_empty());
    groups
}

/// A hair colour with dye removed: brows and lashes keep the natural colour of dyed hair
/// (a melanin brown for its melanin value).
fn natural(c: &HairColor) -> [f32; 3] {
    if c.tint_srgb.is_none() {
        return c.srgb;
    }
    let m = c.melanin.clamp(0.0, 1.0);
    let light = [0.55, 0.42, 0.28];
    let dark = [0.06, 0.045, 0.035];
    std::array::from_fn(|k| light[k] + (dark[k] - light[k]) * m.max(0.5))
}

/// Greying: the share of grey hairs at `age` years (none before 35, most by 85).
pub fn grey_fraction(age: f32) -> f32 {
    ((age - 35.0) / 55.0).clamp(0.0, 0.85)
}

/// Brow colour: the natural hair colour a little darker, with grey hairs by age.
pub struct BrowColor {
    pub base: [f32; 3],
    pub grey_fraction: f32,
}

fn brow_color(hair: &HairColor, age: f32) -> BrowColor {
    BrowColor { base: natural(hair).map(|c| c * 0.85), grey_fraction: 0.8 * grey_fraction(age) }
}

/// Lashes: darker than the hair (they stay dark on blond and grey heads).
fn lash_color(hair: &HairColor) -> [f32; 3] {
    natural(hair).map(|c| (c * 0.5).min(0.18))
}

/// The grey of greying hair, sRGB.
pub const GREY_HAIR: [f32; 3] = [0.72, 0.71, 0.69];

/// The surface point of the head seen straight from the front (+z) at (x, y), with its
/// unit normal: sphere tracing the exact SDF along −z from in front of the head.
pub fn surface_from_front(head: &Head, x: f32, y: f32) -> Option<(Vec3, Vec3)> {
    let (_, hi) = head.bounds();
    let mut p = Vec3::new(x, y, hi.z + 0.02);
    for _ in 0..96 {
        let d = head.exact_sdf.distance(p);
        if d < 2e-5 {
            return Some(surface_at(head, p));
        }
        p.z -= d.max(2e-5);
        if p.z < head.bounds().0.z {
            return None;
        }
    }
    None
}

/// The closest surface point of the head to `p` and the interpolated vertex normal there.
pub fn surface_at(head: &Head, p: Vec3) -> (Vec3, Vec3) {
    let c = head.exact_sdf.closest(p);
    let f = head.mesh.faces[c.triangle as usize];
    let n = f.iter().zip(c.barycentric).map(|(&v, b)| head.normals[v as usize] * b).sum::<Vec3>();
    (c.point, n.normalize_or(Vec3::Z))
}

/// Moves every point that is inside the head (or closer than [`SKIN_CLEARANCE`]) out to
/// the clearance along the surface normal.
pub fn keep_outside(head: &Head, strand: &mut [Vec3]) {
    for p in strand.iter_mut() {
        if clearly_outside(head, *p) {
            continue;
        }
        let c = head.exact_sdf.closest(*p);
        if c.signed_distance < SKIN_CLEARANCE {
            let (q, n) = surface_at(head, *p);
            *p = q + n * SKIN_CLEARANCE * 1.5;
        }
    }
}

/// True when the head's SDF grid puts `p` well outside (by two grid cells plus 2 mm, more
/// than the trilinear error of a grid of any resolution), so the exact query can be
/// skipped.
pub fn clearly_outside(head: &Head, p: Vec3) -> bool {
    head.sdf.value(p) > 2.0 * head.sdf.cell + 0.002
}

/// A polyline of `n` points from `root`, starting along `dir0` and turning at a constant
/// rate toward `toward` (unit vectors), `length` long.
pub fn bent_strand(root: Vec3, dir0: Vec3, toward: Vec3, bend: f32, length: f32, n: usize) -> Vec<Vec3> {
    let mut pts = Vec::with_capacity(n);
    let mut p = root;
    pts.push(p);
    let step = length / (n - 1).max(1) as f32;
    for k in 1..n {
        let t = (k as f32 - 0.5) / (n - 1) as f32;
        let d = dir0.lerp(toward, (bend * t).clamp(0.0, 1.0)).normalize_or(dir0);
        p += d * step;
        pts.push(p);
    }
    pts
}
