//! Eyeballs with a sclera, an iris and a pupil.
//!
//! MakeHuman's eye helpers (`helper-l-eye`, `helper-r-eye`) follow the same targets as the
//! body, so they sit in the sockets of every morphed head, but they are coarse balls (a few
//! dozen vertices) that cannot hold a round iris. Each helper is replaced by a sphere fitted
//! to it (centre and radius from the helper's extent across the gaze) and rebuilt in polar
//! rings about the gaze axis (+z, straight ahead): the pupil's and the iris's edges are
//! ring boundaries, so both are exact circles whatever the vertex colours are interpolated
//! by. The cornea over the iris bulges a little (a human cornea rises about 0.6 mm above
//! the sclera's sphere at the limbus' centre, measured on a 12 mm eyeball), so the
//! renders that shade by normal catch a highlight on it.
//!
//! Albedo is per vertex, sRGB: a warm off-white sclera, pinker toward the corners of the
//! eye; an iris from a named colour (an inner collarette colour, an outer colour, radial
//! fibres and a dark limbal ring at its edge); a near-black pupil.

use glam::Vec3;
use strandhead_geom::TriMesh;
use strandhead_spec::head_words::HeadSpec;

/// Segments around the gaze axis.
pub const EYE_SEGMENTS: usize = 64;
/// Pupil radius over eyeball radius (a 2 mm pupil, indoor light, on MakeHuman's 13.8 mm
/// eyeball).
pub const PUPIL_FRACTION: f32 = 0.15;
/// Iris radius over eyeball radius (a 6 mm iris on MakeHuman's 13.8 mm eyeball; a human
/// eyeball is ~12 mm, MakeHuman's helper is larger, and the iris keeps its human size).
pub const IRIS_FRACTION: f32 = 0.44;
/// Height of the cornea above the eyeball's sphere at the gaze axis, over the radius, when
/// the helper does not show one (MakeHuman's shows 0.12: 1.7 mm on a 13.8 mm radius).
pub const CORNEA_BULGE: f32 = 0.1;

/// One eyeball.
#[derive(Clone, Debug, PartialEq)]
pub struct Eye {
    pub mesh: TriMesh,
    /// sRGB albedo per vertex of [`mesh`](Self::mesh).
    pub albedo: Vec<[f32; 3]>,
    /// Centre of the fitted sphere.
    pub center: Vec3,
    pub radius: f32,
    /// Unit gaze direction (the pupil's centre is at `center + gaze * radius`, plus the
    /// cornea bulge).
    pub gaze: Vec3,
}

/// An iris colour: the inner ring (collarette) and the outer field, sRGB.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IrisColor {
    pub inner: [f32; 3],
    pub outer: [f32; 3],
}

/// The iris of a colour name from [`strandhead_spec::head_words::EYE_COLORS`]; `None` for
/// another name.
pub fn iris_color(name: &str) -> Option<IrisColor> {
    let (inner, outer) = match name {
        "blue" => ([0.40, 0.50, 0.58], [0.22, 0.38, 0.58]),
        "light blue" => ([0.55, 0.64, 0.70], [0.38, 0.55, 0.72]),
        "grey" => ([0.50, 0.50, 0.47], [0.43, 0.48, 0.53]),
        "green" => ([0.55, 0.48, 0.22], [0.30, 0.44, 0.28]),
        "hazel" => ([0.50, 0.32, 0.14], [0.42, 0.44, 0.24]),
        "amber" => ([0.68, 0.46, 0.14], [0.58, 0.38, 0.12]),
        "light brown" => ([0.48, 0.30, 0.14], [0.52, 0.36, 0.18]),
        "brown" => ([0.30, 0.17, 0.08], [0.38, 0.23, 0.11]),
        "dark brown" => ([0.16, 0.09, 0.05], [0.22, 0.13, 0.07]),
        _ => return None,
    };
    Some(IrisColor { inner, outer })
}

/// The iris colour name for a spec: the prompt's, else a plausible one for the ancestry
/// mix (brown eyes for most of the world; the lighter shades only where the mix is mostly
/// European, the light ones chosen by a hash of the spec so one prompt always gets the
/// same eyes).
pub fn eye_color_name(spec: &HeadSpec) -> String {
    if let Some(name) = spec.eye_color.as_deref().filter(|n| iris_color(n).is_some()) {
        return name.to_string();
    }
    let sum = (spec.african + spec.asian + spec.caucasian).max(1e-6);
    let caucasian = spec.caucasian / sum;
    if caucasian < 0.5 {
        return if caucasian < 0.2 { "dark brown" } else { "brown" }.to_string();
    }
    // Mostly European: the common shades, by a hash of the attributes.
    let key = format!("{:.3}{:.3}{:.3}{:.3}", spec.gender, spec.age_years, spec.caucasian, spec.skin_tone);
    let h = hash(key.bytes().fold(0u64, |a, b| a.wrapping_mul(131).wrapping_add(b as u64)));
    const LIGHT: [&str; 6] = ["brown", "light brown", "blue", "hazel", "grey", "green"];
    LIGHT[(h % LIGHT.len() as u64) as usize].to_string()
}

/// A 64-bit mix (splitmix64's finaliser): a cheap, well-spread hash for colour jitter.
fn hash(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

fn unit(x: u64) -> f32 {
    (hash(x) >> 40) as f32 / (1u64 << 24) as f32
}

/// The sphere an eye helper approximates and the height of its cornea: radius = the mean
/// half-extent across the gaze (x and y), centre = the middle of the helper across the
/// gaze and one radius in front of its back (MakeHuman's helper has a cornea bump that
/// lengthens it along z: 29.3 mm against 27.6 mm across on the base mesh); the bump over
/// the radius is returned as the cornea's bulge (at most 0.15; [`CORNEA_BULGE`] for a
/// plain sphere).
pub fn fit_sphere(helper: &TriMesh) -> Option<(Vec3, f32, f32)> {
    let (lo, hi) = helper.bounds()?;
    let r = 0.25 * ((hi.x - lo.x) + (hi.y - lo.y));
    let mid = 0.5 * (lo + hi);
    let bump = ((hi.z - lo.z) - 2.0 * r) / r.max(1e-9);
    let bulge = if bump < 0.01 { CORNEA_BULGE } else { bump.min(0.15) };
    (r > 0.0).then_some((Vec3::new(mid.x, mid.y, lo.z + r), r, bulge))
}

/// Polar angles (radians from the gaze axis) of the rings: fine over the iris, a pair of
/// close rings at the pupil's and the iris's edges (sharp, round colour steps), coarser
/// behind.
fn ring_angles() -> Vec<f32> {
    let pupil = PUPIL_FRACTION.asin();
    let iris = IRIS_FRACTION.asin();
    let step = 0.004;
    let mut a = Vec::new();
    for k in 1..=3 {
        a.push(pupil * k as f32 / 4.0);
    }
    a.extend([pupil - step, pupil + step]);
    for k in 1..=5 {
        a.push(pupil + (iris - pupil) * k as f32 / 6.0);
    }
    a.extend([iris - step, iris + step]);
    let back = std::f32::consts::PI - iris;
    for k in 1..16 {
        a.push(iris + back * k as f32 / 16.0);
    }
    a
}

/// The eyeball mesh and albedo for a sphere, facing `gaze`. `side` (0 left, 1 right)
/// varies the iris fibres between the eyes; `seed` varies them between heads.
pub fn build_eye(center: Vec3, radius: f32, bulge: f32, gaze: Vec3, iris: &IrisColor, side: u64, seed: u64) -> Eye {
    let g = gaze.normalize_or(Vec3::Z);
    // Around-axis frame: `u` toward the eye's outer corner side is not needed; any
    // perpendicular pair works, with `v` kept up (y) so the ring starts at the top.
    let up = (Vec3::Y - g * g.y).normalize_or(Vec3::X);
    let side_dir = up.cross(g);
    let rings = ring_angles();
    let n = EYE_SEGMENTS;
    let pupil = PUPIL_FRACTION.asin();
    let iris_edge = IRIS_FRACTION.asin();
    let mut positions = vec![center + g * radius * (1.0 + bulge)];
    let mut albedo = vec![[0.02, 0.02, 0.025]];
    for (ri, &theta) in rings.iter().enumerate() {
        let bulge = if theta < iris_edge { bulge * (1.0 - (theta / iris_edge).powi(2)) } else { 0.0 };
        for s in 0..n {
            let phi = s as f32 / n as f32 * std::f32::consts::TAU;
            let dir = g * theta.cos() + (up * phi.cos() + side_dir * phi.sin()) * theta.sin();
            positions.push(center + dir * radius * (1.0 + bulge));
            let fibre = unit(seed ^ (side << 56) ^ (s as u64) ^ ((ri as u64) << 20));
            let strand = unit(seed.wrapping_add(side * 977) ^ (s as u64).wrapping_mul(0x1F3));
            albedo.push(if theta < pupil {
                [0.02, 0.02, 0.025]
            } else if theta < iris_edge {
                let t = (theta - pupil) / (iris_edge - pupil);
                // Collarette colour near the pupil blending to the outer field by 45 %.
                let w = ((t - 0.15) / 0.3).clamp(0.0, 1.0);
                let base: [f32; 3] = std::array::from_fn(|c| iris.inner[c] + (iris.outer[c] - iris.inner[c]) * w);
                // Radial fibres: brightness per segment, a little per ring.
                let fib = 0.82 + 0.3 * strand + 0.08 * fibre;
                // Limbal ring: the outer 15 % darkens toward the edge.
                let limbus = 1.0 - 0.55 * ((t - 0.85) / 0.15).clamp(0.0, 1.0);
                base.map(|c| (c * fib * limbus).clamp(0.0, 1.0))
            } else {
                // Sclera: off-white, pinker and darker toward the corners (where the eye
                // turns away from the gaze sideways) and at the back.
                let sideways = (phi.sin().abs() * ((theta - iris_edge) / 0.6).clamp(0.0, 1.0)).powi(2);
                let back = ((theta - 1.6) / 1.0).clamp(0.0, 1.0);
                let j = 0.03 * (fibre - 0.5);
                [0.90 - 0.04 * sideways + j, 0.86 - 0.14 * sideways + j, 0.82 - 0.14 * sideways + j]
                    .map(|c| c * (1.0 - 0.5 * back))
            });
        }
    }
    positions.push(center - g * radius);
    albedo.push([0.45, 0.35, 0.33]);
    let faces = sphere_faces(rings.len(), n);
    Eye { mesh: TriMesh::new(positions, faces), albedo, center, radius, gaze: g }
}

/// Triangles of a polar-ring sphere: vertex 0 the front pole, `rings` rings of `n`
/// vertices, the back pole last; counter-clockwise seen from outside.
fn sphere_faces(rings: usize, n: usize) -> Vec<[u32; 3]> {
    let at = |r: usize, s: usize| (1 + r * n + s % n) as u32;
    let back = (1 + rings * n) as u32;
    let mut f = Vec::with_capacity(2 * rings * n);
    for s in 0..n {
        f.push([0, at(0, s + 1), at(0, s)]);
    }
    for r in 0..rings - 1 {
        for s in 0..n {
            f.push([at(r, s), at(r, s + 1), at(r + 1, s + 1)]);
            f.push([at(r, s), at(r + 1, s + 1), at(r + 1, s)]);
        }
    }
    for s in 0..n {
        f.push([back, at(rings - 1, s), at(rings - 1, s + 1)]);
    }
    f
}

/// Both eyes for a head: spheres fitted to the helpers (left first), looking straight
/// ahead, with the spec's iris colour. Returns the eyes and the colour name used.
pub fn build_eyes(helpers: &[TriMesh], spec: &HeadSpec) -> Option<(Vec<Eye>, String)> {
    let name = eye_color_name(spec);
    let iris = iris_color(&name)?;
    let seed = hash((spec.age_years.to_bits() as u64) << 32 | spec.gender.to_bits() as u64);
    let eyes = helpers
        .iter()
        .enumerate()
        .map(|(k, h)| {
            let (c, r, bulge) = fit_sphere(h)?;
            Some(build_eye(c, r, bulge, Vec3::Z, &iris, k as u64, seed))
        })
        .collect::<Option<Vec<_>>>()?;
    Some((eyes, name))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn eye(name: &str) -> Eye {
        build_eye(Vec3::new(0.03, 1.6, 0.08), 0.012, CORNEA_BULGE, Vec3::Z, &iris_color(name).unwrap(), 0, 7)
    }

    #[test]
    fn eyeball_is_a_closed_sphere_with_a_bulging_cornea() {
        let e = eye("blue");
        assert!(e.mesh.is_closed_consistent());
        assert!(e.mesh.signed_volume() > 0.0);
        let want = 4.0 / 3.0 * std::f64::consts::PI * 0.012f64.powi(3);
        let v = e.mesh.signed_volume();
        assert!((v / want - 1.0).abs() < 0.05, "volume {v} vs sphere {want}");
        let front = e.mesh.positions.iter().map(|p| p.z).fold(f32::MIN, f32::max);
        assert!((front - (0.08 + 0.012 * (1.0 + CORNEA_BULGE))).abs() < 1e-6);
        for p in &e.mesh.positions {
            let d = (*p - e.center).length();
            assert!((0.012 - 1e-5..=0.012 * (1.0 + CORNEA_BULGE) + 1e-5).contains(&d));
        }
    }

    #[test]
    fn iris_and_pupil_are_round_and_centred_on_the_gaze() {
        let e = eye("green");
        let iris = iris_color("green").unwrap();
        let dark = |c: [f32; 3]| c.iter().all(|&x| x < 0.05);
        let scleral = |c: [f32; 3]| c.iter().all(|&x| x > 0.6);
        // Distance from the gaze axis of every pupil, iris and sclera vertex on the front
        // half: the classes are separated by circles.
        let (mut pupil_max, mut iris_min, mut iris_max, mut sclera_min) = (0f32, f32::MAX, 0f32, f32::MAX);
        for (p, &c) in e.mesh.positions.iter().zip(&e.albedo) {
            let d = *p - e.center;
            if d.z <= 0.0 {
                continue;
            }
            // Sine of the angle from the gaze (the cornea's bulge moves points outward).
            let rho = (d.x * d.x + d.y * d.y).sqrt() / d.length();
            if dark(c) {
                pupil_max = pupil_max.max(rho);
            } else if scleral(c) {
                sclera_min = sclera_min.min(rho);
            } else {
                iris_min = iris_min.min(rho);
                iris_max = iris_max.max(rho);
            }
        }
        assert!(pupil_max <= PUPIL_FRACTION && iris_min > pupil_max, "pupil {pupil_max} iris from {iris_min}");
        assert!(iris_max <= IRIS_FRACTION && sclera_min > iris_max, "iris to {iris_max} sclera from {sclera_min}");
        assert!((iris_max - IRIS_FRACTION).abs() < 0.01 && (pupil_max - PUPIL_FRACTION).abs() < 0.01);
        // The iris reads as its colour: mean iris albedo is greener than it is red or blue.
        let mid: Vec<[f32; 3]> = e
            .mesh
            .positions
            .iter()
            .zip(&e.albedo)
            .filter(|(p, c)| (**p - e.center).z > 0.0 && !dark(**c) && !scleral(**c))
            .map(|(_, c)| *c)
            .collect();
        let mean: [f32; 3] = std::array::from_fn(|k| mid.iter().map(|c| c[k]).sum::<f32>() / mid.len() as f32);
        assert!(mean[1] > mean[2], "green iris {mean:?} from {iris:?}");
    }

    #[test]
    fn every_named_colour_has_an_iris_and_the_default_is_plausible() {
        for name in strandhead_spec::head_words::EYE_COLORS {
            assert!(iris_color(name).is_some(), "{name}");
        }
        let blue = iris_color("blue").unwrap();
        let brown = iris_color("brown").unwrap();
        assert!(blue.outer[2] > blue.outer[0] && brown.outer[0] > brown.outer[2]);
        let african = HeadSpec { african: 1.0, asian: 0.0, caucasian: 0.0, ..Default::default() };
        assert_eq!(eye_color_name(&african), "dark brown");
        let even = HeadSpec::default();
        assert_eq!(eye_color_name(&even), "brown");
        let named = HeadSpec { eye_color: Some("hazel".into()), ..african };
        assert_eq!(eye_color_name(&named), "hazel");
        let european = HeadSpec { african: 0.0, asian: 0.0, caucasian: 1.0, ..Default::default() };
        assert_eq!(eye_color_name(&european), eye_color_name(&european.clone()), "deterministic");
    }
}
