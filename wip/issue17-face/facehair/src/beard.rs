//! Facial hair on a beard zone map with a density field.
//!
//! Every head vertex in front of the ears and below the cheekbones gets a [`Zone`] (upper
//! lip, chin, cheek, jaw, neck, sideburn) and a density in 0..1 that fades over the zone's
//! border, from landmarks scaled with the head:
//! - the mouth line at 40 % of the way from the chin to the eyes, the nose base at 55 %
//!   (measured on the base mesh's midline profile: menton 6.16 dm, stomion 6.61, subnasale
//!   6.77, eyes 7.28); the lips are the band from 7 mm below to 8 mm above the mouth line;
//! - the cheek line, the beard's upper edge on the cheek, runs from the sideburn's foot
//!   (the ear's lower third, in front of it) down to 1 cm above the mouth corner;
//! - the neckline 4.5 cm below the chin at the front, rising to the ear lobes;
//! - sideburns in the band 2–14° in front of the ears, from mid-ear to the ear's foot.
//!
//! A style picks zones and a length class (stubble 1–3 mm, short 0.5–2 cm, full 2–6 cm,
//! long 9–16 cm; goatee: chin and the band around the mouth, 1–4 cm). Roots are drawn by
//! area × density over the zone's triangles. Hairs leave the skin 15–25° along the
//! surface's downhill direction (under the chin: forward, then down) and are grown step by
//! step with collision against the exact SDF, so they fall along the face and neck and
//! hang free below the chin; no point ends inside the head.

use crate::{keep_outside, surface_at, HairGroup, GREY_HAIR, SKIN_CLEARANCE};
use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use strandhead_head::{Head, Region};
use strandhead_spec::face_words::{BeardStyle, FaceSpec, MoustacheStyle};

/// A part of the beard zone map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Zone {
    UpperLip,
    Chin,
    Cheek,
    Jaw,
    Neck,
    Sideburn,
}

/// Hairs per square centimetre of zone at density 1, per style (real beards carry 20–60;
/// one strand stands for a few hairs here, as on the scalp).
fn hairs_per_cm2(b: Option<BeardStyle>) -> f32 {
    match b {
        Some(BeardStyle::Stubble) => 14.0,
        Some(BeardStyle::Short) => 10.0,
        Some(BeardStyle::Full) | Some(BeardStyle::Goatee) => 8.0,
        Some(BeardStyle::Long) => 6.0,
        None => 9.0,
    }
}

/// Length range of a beard class (m).
pub fn length_range(b: BeardStyle) -> (f32, f32) {
    match b {
        BeardStyle::Stubble => (0.0012, 0.0028),
        BeardStyle::Short => (0.006, 0.018),
        BeardStyle::Full => (0.025, 0.055),
        BeardStyle::Long => (0.09, 0.16),
        BeardStyle::Goatee => (0.012, 0.04),
    }
}

/// Length range of a moustache style (m).
pub fn moustache_length(m: MoustacheStyle) -> (f32, f32) {
    match m {
        MoustacheStyle::Plain => (0.010, 0.018),
        MoustacheStyle::Pencil => (0.003, 0.006),
        MoustacheStyle::Handlebar => (0.025, 0.045),
        MoustacheStyle::Walrus => (0.025, 0.040),
        MoustacheStyle::Chevron => (0.012, 0.024),
    }
}

/// The zone map: per head vertex, its zone and density.
#[derive(Clone, Debug, PartialEq)]
pub struct BeardZones {
    pub zone: Vec<Option<Zone>>,
    pub density: Vec<f32>,
    /// Heights used to draw the map (m): the mouth line and the nose base.
    pub mouth_y: f32,
    pub nose_base_y: f32,
}

impl BeardZones {
    /// Draws the map on `head`.
    pub fn new(head: &Head) -> BeardZones {
        let l = &head.landmarks;
        let s = l.scale();
        let eye_y = 0.5 * (l.eye_left.y + l.eye_right.y);
        let eye_x = 0.5 * (l.eye_left.x - l.eye_right.x);
        let span = eye_y - l.chin.y;
        let mouth_y = l.chin.y + 0.40 * span;
        let nose_base_y = l.chin.y + 0.55 * span;
        let mouth_half = 0.8 * eye_x;
        let ef = l.ear_front_deg;
        let ear_foot = l.ear_bottom_y + 0.33 * (l.ear_top_y - l.ear_bottom_y);
        let neck_front = l.chin.y - 0.045 * s;
        let fade = |d: f32, w: f32| (d / w).clamp(0.0, 1.0);
        let mut zone = vec![None; head.mesh.positions.len()];
        let mut density = vec![0.0; head.mesh.positions.len()];
        for (v, &p) in head.mesh.positions.iter().enumerate() {
            if matches!(head.regions[v], Region::Ear | Region::Scalp) || v >= head.mesh.positions.len() {
                continue;
            }
            let n = head.normals[v];
            let phi = l.azimuth_deg(p);
            if phi > ef - 2.0 {
                continue;
            }
            // The cheek line: from the sideburn's foot (φ = ef − 8°) to above the mouth
            // corner (φ of |x| = mouth_half + 5 mm).
            let corner_phi = l.azimuth_deg(Vec3::new(mouth_half + 0.005 * s, mouth_y, l.eye_left.z));
            let w = ((phi - corner_phi) / (ef - 8.0 - corner_phi)).clamp(0.0, 1.0);
            let cheek_line = (mouth_y + 0.010 * s) + (ear_foot - mouth_y - 0.010 * s) * w.powf(0.8);
            // The neckline rises from the front toward the ear lobes.
            let neck_line = neck_front + (l.ear_bottom_y - 0.02 * s - neck_front) * (phi / ef).clamp(0.0, 1.0).powi(2);
            if p.y
                > cheek_line.max(if phi > ef - 14.0 { l.ear_top_y - 0.4 * (l.ear_top_y - l.ear_bottom_y) } else { 0.0 })
                || p.y < neck_line
            {
                continue;
            }
            let front = n.z > 0.35 && p.z > l.axis_z;
            let z = if phi > ef - 14.0 && p.y > ear_foot - 0.01 * s {
                Zone::Sideburn
            } else if front && p.x.abs() < mouth_half + 0.006 * s && p.y > mouth_y + 0.008 * s {
                if p.y > nose_base_y - 0.002 * s {
                    continue;
                }
                Zone::UpperLip
            } else if front && p.x.abs() < mouth_half + 0.004 * s && p.y > mouth_y - 0.007 * s {
                continue; // the lips
            } else if p.x.abs() < 0.9 * mouth_half && p.y > l.chin.y - 0.006 * s && n.y > -0.7 && p.y < mouth_y {
                Zone::Chin
            } else if p.y < l.chin.y - 0.004 * s || n.y < -0.55 {
                Zone::Neck
            } else if p.y < mouth_y - 0.01 * s && n.y < -0.1 {
                Zone::Jaw
            } else {
                Zone::Cheek
            };
            // Density fades over the cheek line and the neckline, thinner high on the cheek.
            let d = fade(cheek_line - p.y, 0.008 * s) * fade(p.y - neck_line, 0.012 * s);
            let d = match z {
                Zone::Cheek => d * (0.55 + 0.45 * fade(cheek_line - p.y, 0.02 * s)),
                Zone::Neck => d * 0.8,
                _ => d,
            };
            if d > 0.02 {
                zone[v] = Some(z);
                density[v] = d;
            }
        }
        BeardZones { zone, density, mouth_y, nose_base_y }
    }

    /// The zone of the surface point nearest to `p` (its triangle's majority zone).
    pub fn zone_at(&self, head: &Head, p: Vec3) -> Option<Zone> {
        let c = head.exact_sdf.closest(p);
        let f = head.mesh.faces[c.triangle as usize];
        let k = (0..3).max_by(|&a, &b| c.barycentric[a].total_cmp(&c.barycentric[b]))?;
        self.zone[f[k] as usize]
    }
}

/// Which zones a style covers.
fn beard_zones(face: &FaceSpec) -> Vec<Zone> {
    let mut z = Vec::new();
    match face.beard {
        Some(BeardStyle::Goatee) => z.extend([Zone::Chin]),
        Some(_) => z.extend([Zone::Chin, Zone::Cheek, Zone::Jaw, Zone::Neck, Zone::Sideburn]),
        None => {}
    }
    if face.mutton_chops {
        z.extend([Zone::Cheek, Zone::Jaw, Zone::Sideburn]);
    }
    if face.beard == Some(BeardStyle::Stubble) {
        z.push(Zone::UpperLip);
    }
    z.sort();
    z.dedup();
    z
}

/// Grows a hair step by step from `root` (on the skin, normal `n`): along `dir0`, turning
/// toward `pull` by `turn` per step, pushed out of the head when it would enter it.
fn grow_hair(head: &Head, root: Vec3, dir0: Vec3, pull: Vec3, turn: f32, length: f32, points: usize) -> Vec<Vec3> {
    let step = length / (points - 1) as f32;
    let mut pts = vec![root];
    let mut d = dir0;
    let mut p = root;
    for _ in 1..points {
        let mut q = p + d * step;
        if !crate::clearly_outside(head, q) && head.exact_sdf.distance(q) < SKIN_CLEARANCE * 3.0 {
            let (s, n) = surface_at(head, q);
            q = s + n * SKIN_CLEARANCE * 3.0;
            // Keep the step length along the surface.
            q = p + (q - p).normalize_or(d) * step;
            if head.exact_sdf.distance(q) < SKIN_CLEARANCE * 3.0 {
                let (s2, n2) = surface_at(head, q);
                q = s2 + n2 * SKIN_CLEARANCE * 3.0;
            }
        }
        d = ((q - p).normalize_or(d) + pull * turn).normalize_or(d);
        pts.push(q);
        p = q;
    }
    pts
}

/// Skin triangles (their vertex indices) whose three vertices are in `zones`, with the
/// area × mean density of each.
fn zone_triangles(head: &Head, map: &BeardZones, zones: &[Zone]) -> Vec<([u32; 3], f32)> {
    head.mesh.faces[..head.neck_cap_start]
        .iter()
        .filter(|f| f.iter().all(|&v| map.zone[v as usize].is_some_and(|z| zones.contains(&z))))
        .map(|f| {
            let [a, b, c] = f.map(|v| head.mesh.positions[v as usize]);
            let dens = f.iter().map(|&v| map.density[v as usize]).sum::<f32>() / 3.0;
            (*f, 0.5 * (b - a).cross(c - a).length() * dens)
        })
        .collect()
}

/// Roots over `tris` (area × density weighted): (point, normal, zone of the triangle).
fn sample_roots(
    head: &Head,
    map: &BeardZones,
    tris: &[([u32; 3], f32)],
    n: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<(Vec3, Vec3, Zone)> {
    let total: f32 = tris.iter().map(|t| t.1).sum();
    if total <= 0.0 || n == 0 {
        return Vec::new();
    }
    let mut cdf = Vec::with_capacity(tris.len());
    let mut acc = 0.0;
    for t in tris {
        acc += t.1 / total;
        cdf.push(acc);
    }
    (0..n)
        .filter_map(|_| {
            let x: f32 = rng.gen();
            let i = cdf.partition_point(|&c| c < x).min(tris.len() - 1);
            let f = tris[i].0;
            let (mut a, mut b) = (rng.gen::<f32>(), rng.gen::<f32>());
            if a + b > 1.0 {
                (a, b) = (1.0 - a, 1.0 - b);
            }
            let w = [1.0 - a - b, a, b];
            let p = f.iter().zip(w).map(|(&v, w)| head.mesh.positions[v as usize] * w).sum::<Vec3>();
            let nrm = f.iter().zip(w).map(|(&v, w)| head.normals[v as usize] * w).sum::<Vec3>().normalize_or(Vec3::Z);
            let k = (0..3).max_by(|&x, &y| w[x].total_cmp(&w[y]))?;
            Some((p + nrm * SKIN_CLEARANCE * 2.0, nrm, map.zone[f[k] as usize]?))
        })
        .collect()
}

/// Downhill along the surface; under the chin (normal facing down) forward first.
fn downhill(n: Vec3) -> Vec3 {
    let g = if n.y < -0.5 { Vec3::new(0.0, -0.3, 1.0).normalize() } else { -Vec3::Y };
    (g - n * g.dot(n)).normalize_or(Vec3::new(0.0, -0.6, 0.8).normalize())
}

/// sRGB colour of one hair: the base, shaded, or grey by age.
fn hair_color(base: &[f32; 3], age: f32, rng: &mut ChaCha8Rng) -> [f32; 3] {
    // Beards grey earlier than scalp hair.
    if rng.gen::<f32>() < (crate::grey_fraction(age) * 1.1).min(0.95) {
        return GREY_HAIR;
    }
    let shade = 0.85 + 0.3 * rng.gen::<f32>();
    base.map(|c| (c * shade).min(1.0))
}

/// Grows the facial hair groups the spec asks for: "beard" (stubble, beard classes,
/// goatee, mutton chops), "moustache", "sideburns".
pub fn grow(head: &Head, face: &FaceSpec, color: &[f32; 3], age: f32, seed: u64) -> Vec<HairGroup> {
    if !face.has_facial_hair() {
        return Vec::new();
    }
    let map = BeardZones::new(head);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    let zones = beard_zones(face);
    if !zones.is_empty() {
        let class = face.beard.unwrap_or(BeardStyle::Short);
        let (lo, hi) = length_range(class);
        let tris = zone_triangles(head, &map, &zones);
        let area_cm2 = tris.iter().map(|t| t.1).sum::<f32>() * 1e4;
        let n = (area_cm2 * hairs_per_cm2(face.beard)).round() as usize;
        let points = if class == BeardStyle::Stubble {
            3
        } else if class == BeardStyle::Long {
            24
        } else {
            10
        };
        let mut g = HairGroup::new("beard", false);
        for (root, nrm, _) in sample_roots(head, &map, &tris, n, &mut rng) {
            let along = downhill(nrm);
            let lift = (15.0 + 10.0 * rng.gen::<f32>()).to_radians();
            let dir0 = (along * lift.cos() + nrm * lift.sin()).normalize();
            let length = rng.gen_range(lo..hi);
            let turn = if class == BeardStyle::Long { 0.25 } else { 0.12 };
            let mut strand = grow_hair(head, root, dir0, -Vec3::Y, turn, length, points);
            keep_outside(head, &mut strand);
            g.push(&strand, hair_color(color, age, &mut rng));
        }
        out.push(g);
    } else if face.sideburns {
        let tris = zone_triangles(head, &map, &[Zone::Sideburn]);
        let n = (tris.iter().map(|t| t.1).sum::<f32>() * 1e4 * 10.0).round() as usize;
        let mut g = HairGroup::new("sideburns", false);
        for (root, nrm, _) in sample_roots(head, &map, &tris, n, &mut rng) {
            let dir0 = (downhill(nrm) * 0.9 + nrm * 0.35).normalize();
            let mut strand = grow_hair(head, root, dir0, -Vec3::Y, 0.1, rng.gen_range(0.008..0.016), 8);
            keep_outside(head, &mut strand);
            g.push(&strand, hair_color(color, age, &mut rng));
        }
        out.push(g);
    }
    if let Some(m) = face.moustache.filter(|_| face.beard != Some(BeardStyle::Stubble)) {
        out.push(moustache(head, &map, m, color, age, &mut rng));
    }
    out
}

/// The moustache: roots on the upper lip zone, hairs down and outward from the philtrum;
/// a pencil moustache keeps a thin band over the lip, a handlebar's ends curl up, a walrus
/// hangs over the mouth, a chevron is thick and wide.
fn moustache(
    head: &Head,
    map: &BeardZones,
    style: MoustacheStyle,
    color: &[f32; 3],
    age: f32,
    rng: &mut ChaCha8Rng,
) -> HairGroup {
    let s = head.landmarks.scale();
    let mut tris = zone_triangles(head, map, &[Zone::UpperLip]);
    if style == MoustacheStyle::Pencil {
        let top = map.mouth_y + 0.014 * s;
        tris.retain(|(f, _)| f.iter().all(|&v| head.mesh.positions[v as usize].y < top));
    }
    let per_cm2 = match style {
        MoustacheStyle::Chevron | MoustacheStyle::Walrus => 30.0,
        MoustacheStyle::Pencil => 25.0,
        _ => 20.0,
    };
    let n = (tris.iter().map(|t| t.1).sum::<f32>() * 1e4 * per_cm2).round() as usize;
    let (lo, hi) = moustache_length(style);
    let mut g = HairGroup::new("moustache", false);
    let half = 0.8 * 0.5 * (head.landmarks.eye_left.x - head.landmarks.eye_right.x);
    for (root, nrm, _) in sample_roots(head, map, &tris, n, rng) {
        let out = Vec3::new(root.x.signum(), 0.0, 0.0);
        let side = (root.x.abs() / half).clamp(0.0, 1.0);
        let along = (downhill(nrm) + out * (0.25 + 0.6 * side)).normalize();
        let lift = (12.0 + 8.0 * rng.gen::<f32>()).to_radians();
        let dir0 = (along * lift.cos() + nrm * lift.sin()).normalize();
        let length = rng.gen_range(lo..hi);
        let (pull, turn, points) = match style {
            // The ends sweep outward and curl up.
            MoustacheStyle::Handlebar => ((out * 0.8 + Vec3::Y * 0.6 * side).normalize(), 0.35 * side, 14),
            MoustacheStyle::Walrus => (-Vec3::Y, 0.2, 12),
            _ => (-Vec3::Y, 0.1, 8),
        };
        let mut strand = grow_hair(head, root, dir0, pull, turn, length, points);
        keep_outside(head, &mut strand);
        g.push(&strand, hair_color(color, age, rng));
    }
    g
}
